/* SPDX-License-Identifier: MIT */
/*
 * nite2.h - our own declarations of the parts of NiTE 2.2's C API that
 * kcap uses, with the struct layouts of its public headers (NiteCTypes.h,
 * NiteCAPI.h).  NiTE2 is proprietary and loaded at run time; nothing here
 * comes from its headers, which the suite neither needs nor ships.  The
 * checks at the end pin every size and offset to the x86-64 ABI of the
 * real library (see ../shared/reference/sensors.md).
 */
#ifndef KSKEL_NITE2_H
#define KSKEL_NITE2_H

#include <stddef.h>
#include <stdint.h>

typedef int NiteStatus;
enum {
	NITE_STATUS_OK = 0,
	NITE_STATUS_ERROR = 1,
	NITE_STATUS_BAD_USER_ID = 2,
	NITE_STATUS_OUT_OF_FLOW = 3
};

typedef short NiteUserId;
typedef struct NiteUserTracker *NiteUserTrackerHandle;

enum {
	NITE_JOINT_HEAD, NITE_JOINT_NECK,
	NITE_JOINT_LEFT_SHOULDER, NITE_JOINT_RIGHT_SHOULDER,
	NITE_JOINT_LEFT_ELBOW, NITE_JOINT_RIGHT_ELBOW,
	NITE_JOINT_LEFT_HAND, NITE_JOINT_RIGHT_HAND,
	NITE_JOINT_TORSO,
	NITE_JOINT_LEFT_HIP, NITE_JOINT_RIGHT_HIP,
	NITE_JOINT_LEFT_KNEE, NITE_JOINT_RIGHT_KNEE,
	NITE_JOINT_LEFT_FOOT, NITE_JOINT_RIGHT_FOOT,
	NITE_JOINT_COUNT
};

/* Skeleton states; 3..7 are calibration errors. */
enum {
	NITE_SKELETON_NONE = 0,
	NITE_SKELETON_CALIBRATING = 1,
	NITE_SKELETON_TRACKED = 2
};

/* User state bits (NiTE 2.2). */
enum {
	NITE_USER_STATE_VISIBLE = 1,
	NITE_USER_STATE_NEW = 2,
	NITE_USER_STATE_LOST = 4
};

typedef struct NitePoint3f {
	float x, y, z;
} NitePoint3f;

typedef struct NiteQuaternion {
	float x, y, z, w;
} NiteQuaternion;

typedef struct NiteSkeletonJoint {
	int jointType;
	NitePoint3f position;
	float positionConfidence;
	NiteQuaternion orientation;
	float orientationConfidence;
} NiteSkeletonJoint;

typedef struct NiteBoundingBox {
	NitePoint3f min, max;
} NiteBoundingBox;

typedef struct NitePoseData {
	int type;
	int state;
} NitePoseData;

typedef struct NiteSkeleton {
	NiteSkeletonJoint joints[NITE_JOINT_COUNT];
	int state;
} NiteSkeleton;

typedef struct NiteUserData {
	NiteUserId id;
	NiteBoundingBox boundingBox;
	NitePoint3f centerOfMass;
	int state;
	NiteSkeleton skeleton;
	NitePoseData poses[2];
} NiteUserData;

typedef struct NiteUserMap {
	NiteUserId *pixels;
	int width;
	int height;
	int stride;
} NiteUserMap;

typedef struct NitePlane {
	NitePoint3f point;
	NitePoint3f normal;
} NitePlane;

typedef struct NiteUserTrackerFrame {
	int userCount;
	NiteUserData *pUser;
	NiteUserMap userMap;
	void *pDepthFrame;              /* OniFrame * */
	uint64_t timestamp;             /* microseconds */
	int frameIndex;
	float floorConfidence;
	NitePlane floor;
} NiteUserTrackerFrame;

/* niteInitializeUserTrackerByDevice() takes a C++ openni::Device *: see
 * kcap-device.h. */

/* The functions kcap calls, as pointer types for dlsym(). */
typedef NiteStatus (*nite_initialize_fn)(void);
typedef void (*nite_shutdown_fn)(void);
typedef NiteStatus (*nite_init_tracker_fn)(NiteUserTrackerHandle *);
typedef NiteStatus (*nite_init_tracker_by_device_fn)(void *, NiteUserTrackerHandle *);
typedef NiteStatus (*nite_shutdown_tracker_fn)(NiteUserTrackerHandle);
typedef NiteStatus (*nite_start_skeleton_fn)(NiteUserTrackerHandle, NiteUserId);
typedef void (*nite_stop_skeleton_fn)(NiteUserTrackerHandle, NiteUserId);
typedef NiteStatus (*nite_set_smoothing_fn)(NiteUserTrackerHandle, float);
typedef NiteStatus (*nite_read_frame_fn)(NiteUserTrackerHandle, NiteUserTrackerFrame **);
typedef NiteStatus (*nite_release_frame_fn)(NiteUserTrackerHandle, NiteUserTrackerFrame *);

/*
 * Compile-time checks of the layouts against the real library's.
 */
#define NITE2_CHECK(name, cond) typedef char nite2_check_##name[(cond) ? 1 : -1]
#if UINTPTR_MAX == 0xffffffffffffffffu
NITE2_CHECK(point, sizeof(NitePoint3f) == 12);
NITE2_CHECK(quat, sizeof(NiteQuaternion) == 16);
NITE2_CHECK(joint, sizeof(NiteSkeletonJoint) == 40);
NITE2_CHECK(joint_conf, offsetof(NiteSkeletonJoint, positionConfidence) == 16);
NITE2_CHECK(joint_orient, offsetof(NiteSkeletonJoint, orientation) == 20);
NITE2_CHECK(skeleton, sizeof(NiteSkeleton) == 604);
NITE2_CHECK(skeleton_state, offsetof(NiteSkeleton, state) == 600);
NITE2_CHECK(user, sizeof(NiteUserData) == 664);
NITE2_CHECK(user_bbox, offsetof(NiteUserData, boundingBox) == 4);
NITE2_CHECK(user_com, offsetof(NiteUserData, centerOfMass) == 28);
NITE2_CHECK(user_state, offsetof(NiteUserData, state) == 40);
NITE2_CHECK(user_skeleton, offsetof(NiteUserData, skeleton) == 44);
NITE2_CHECK(user_poses, offsetof(NiteUserData, poses) == 648);
NITE2_CHECK(plane, sizeof(NitePlane) == 24);
NITE2_CHECK(frame, sizeof(NiteUserTrackerFrame) == 88);
NITE2_CHECK(frame_users, offsetof(NiteUserTrackerFrame, pUser) == 8);
NITE2_CHECK(frame_map, offsetof(NiteUserTrackerFrame, userMap) == 16);
NITE2_CHECK(frame_depth, offsetof(NiteUserTrackerFrame, pDepthFrame) == 40);
NITE2_CHECK(frame_ts, offsetof(NiteUserTrackerFrame, timestamp) == 48);
NITE2_CHECK(frame_index, offsetof(NiteUserTrackerFrame, frameIndex) == 56);
NITE2_CHECK(frame_floor_conf, offsetof(NiteUserTrackerFrame, floorConfidence) == 60);
NITE2_CHECK(frame_floor, offsetof(NiteUserTrackerFrame, floor) == 64);
#endif

#endif
