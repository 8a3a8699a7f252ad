/* SPDX-License-Identifier: MIT */
/*
 * nite2-double.c - a test double of NiTE2 for kcap's tests: the NiTE 2.2 C
 * functions kcap calls, with the real struct layouts (tools/nite2.h),
 * serving skeletons from a text file.  Built as a module for the tests
 * only, never installed.
 *
 * Environment:
 *   NITE2_DOUBLE_FRAMES  the file of frames (required; give an absolute
 *                        path, NiTE2 is initialised in its own folder)
 *   NITE2_DOUBLE_FPS     frames per second served, 0 = as fast as asked
 *                        (default 30)
 *   NITE2_DOUBLE_DATA    a file that must exist, relative to the working
 *                        directory, when a tracker is created: NiTE's data
 *                        folder (e.g. NiTE2/s.dat)
 *
 * The file has one frame per line ('#' lines are comments):
 *
 *   TIMESTAMP INDEX FLOORCONF PX PY PZ NX NY NZ NUSERS USER...
 *   USER = ID STATE SKELSTATE MINX MINY MINZ MAXX MAXY MAXZ (X Y Z CONF) x 15
 *
 * STATE is NiTE's user state bits (1 visible, 4 lost); the double adds the
 * "new" bit the first time it serves a user.  As in NiTE, a skeleton is
 * only calibrating or tracked after niteStartSkeletonTracking() for that
 * user; before, its state is NONE and its joints zero.  At the end of the
 * file niteReadUserTrackerFrame() fails.
 *
 * niteInitializeUserTrackerByDevice() reads the openni::Device it is given
 * as NiTE's inline calls do (the handle and the cached DeviceInfo, at the
 * offsets of kcap-device.h) and fails, as NiTE would, when that info is
 * empty or is not the device's.  It then runs the device's depth stream
 * through OpenNI2: each tracker frame waits for a depth frame and takes its
 * timestamp, index and OniFrame; the skeletons still come from the file,
 * one line per depth frame, and NITE2_DOUBLE_FPS is not used.
 */
#include <config.h>

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifdef HAVE_OPENNI2
#include "oni-capi.h"
#endif

#include "nite2.h"
#include "kcap-device.h"

/* Milliseconds to wait for a depth frame before the tracker gives up. */
#define DEPTH_WAIT_MS 1000

#define MAX_USERS 8
#define MAX_IDS 64
#define LINE_MAX_BYTES 65536

struct NiteUserTracker {
	FILE *fp;
	long line;
	double fps;
	struct timespec start;
	long served;
	NiteUserTrackerFrame frame;
	NiteUserData users[MAX_USERS];
	int outstanding;
	NiteUserId seen[MAX_IDS], tracking[MAX_IDS];
	int nseen, ntracking;
	float smoothing;
#ifdef HAVE_OPENNI2
	OniStreamHandle depth;  /* by device: its depth stream */
	OniFrame *depth_frame;  /* held until the user frame is released */
#endif
	char buf[LINE_MAX_BYTES];
};

/* The symbols kcap looks up; declared here because nite2.h only has the
 * pointer types. */
NiteStatus niteInitialize(void);
void niteShutdown(void);
NiteStatus niteInitializeUserTracker(NiteUserTrackerHandle *h);
NiteStatus niteInitializeUserTrackerByDevice(void *dev, NiteUserTrackerHandle *h);
NiteStatus niteShutdownUserTracker(NiteUserTrackerHandle h);
NiteStatus niteStartSkeletonTracking(NiteUserTrackerHandle h, NiteUserId id);
void niteStopSkeletonTracking(NiteUserTrackerHandle h, NiteUserId id);
NiteStatus niteSetSkeletonSmoothing(NiteUserTrackerHandle h, float f);
NiteStatus niteReadUserTrackerFrame(NiteUserTrackerHandle h, NiteUserTrackerFrame **f);
NiteStatus niteUserTrackerFrameRelease(NiteUserTrackerHandle h, NiteUserTrackerFrame *f);

static int initialized;

static void
complain(const char *fmt, const char *arg, long line)
{
	fprintf(stderr, "nite2-double: ");
	if (line > 0)
		fprintf(stderr, "line %ld: ", line);
	fprintf(stderr, fmt, arg);
	fputc('\n', stderr);
}

NiteStatus
niteInitialize(void)
{
	initialized = 1;
	return NITE_STATUS_OK;
}

void
niteShutdown(void)
{
	initialized = 0;
}

NiteStatus
niteInitializeUserTracker(NiteUserTrackerHandle *h)
{
	const char *path = getenv("NITE2_DOUBLE_FRAMES");
	const char *fps = getenv("NITE2_DOUBLE_FPS");
	const char *data = getenv("NITE2_DOUBLE_DATA");
	NiteUserTrackerHandle t;

	if (!initialized || h == NULL)
		return NITE_STATUS_OUT_OF_FLOW;
	if (data != NULL && access(data, R_OK) != 0) {
		complain("could not find data file %s", data, 0);
		return NITE_STATUS_ERROR;
	}
	if (path == NULL) {
		complain("%s", "NITE2_DOUBLE_FRAMES is not set", 0);
		return NITE_STATUS_ERROR;
	}
	if ((t = calloc(1, sizeof *t)) == NULL)
		return NITE_STATUS_ERROR;
	if ((t->fp = fopen(path, "r")) == NULL) {
		complain("cannot open %s", path, 0);
		free(t);
		return NITE_STATUS_ERROR;
	}
	t->fps = fps != NULL ? atof(fps) : 30.0;
	clock_gettime(CLOCK_MONOTONIC, &t->start);
	t->smoothing = 0.5f;
	*h = t;
	return NITE_STATUS_OK;
}

NiteStatus
niteInitializeUserTrackerByDevice(void *dev, NiteUserTrackerHandle *h)
{
#ifdef HAVE_OPENNI2
	OniDeviceHandle dh;
	OniDeviceInfo cached, real;
	NiteStatus st;

	if (dev == NULL)
		return NITE_STATUS_ERROR;
	/* What NiTE reads of the openni::Device: its handle and its info. */
	memcpy(&dh, (const char *)dev + KCAP_CPP_DEVICE_HANDLE_OFFSET, sizeof dh);
	memcpy(&cached, (const char *)dev + KCAP_CPP_DEVICE_INFO_OFFSET, sizeof cached);
	if (dh == NULL) {
		complain("%s", "the openni::Device has no handle", 0);
		return NITE_STATUS_ERROR;
	}
	/* OpenNI2's Dummy device has a vendor but no name. */
	if (cached.uri[0] == '\0' || (cached.vendor[0] == '\0' && cached.name[0] == '\0')) {
		complain("%s", "the openni::Device's DeviceInfo is empty (no URI, vendor or name)", 0);
		return NITE_STATUS_ERROR;
	}
	if (oniDeviceGetInfo(dh, &real) != ONI_STATUS_OK
	    || strcmp(real.uri, cached.uri) != 0 || strcmp(real.name, cached.name) != 0
	    || strcmp(real.vendor, cached.vendor) != 0
	    || real.usbVendorId != cached.usbVendorId || real.usbProductId != cached.usbProductId) {
		complain("the openni::Device's DeviceInfo is not its device's (%s)", cached.uri, 0);
		return NITE_STATUS_ERROR;
	}
	if ((st = niteInitializeUserTracker(h)) != NITE_STATUS_OK)
		return st;
	if (oniDeviceCreateStream(dh, ONI_SENSOR_DEPTH, &(*h)->depth) != ONI_STATUS_OK
	    || oniStreamStart((*h)->depth) != ONI_STATUS_OK) {
		complain("cannot start the depth stream of %s", cached.uri, 0);
		if ((*h)->depth != NULL)
			oniStreamDestroy((*h)->depth);
		fclose((*h)->fp);
		free(*h);
		*h = NULL;
		return NITE_STATUS_ERROR;
	}
	(*h)->fps = 0.0;        /* the device paces */
	return NITE_STATUS_OK;
#else
	(void)dev;
	(void)h;
	complain("%s", "built without OpenNI2: no tracker by device", 0);
	return NITE_STATUS_ERROR;
#endif
}

NiteStatus
niteShutdownUserTracker(NiteUserTrackerHandle h)
{
	if (h == NULL)
		return NITE_STATUS_ERROR;
#ifdef HAVE_OPENNI2
	if (h->depth_frame != NULL)
		oniFrameRelease(h->depth_frame);
	if (h->depth != NULL) {
		struct timespec settle = { 0, 100 * 1000000L };

		oniStreamStop(h->depth);
		oniStreamDestroy(h->depth);
		/* OpenNI2's DummyDevice stops its frame thread without joining
		 * it (it sleeps 33 ms between frames): let it end before kcap's
		 * oniShutdown() unloads the driver under it. */
		nanosleep(&settle, NULL);
	}
#endif
	fclose(h->fp);
	free(h);
	return NITE_STATUS_OK;
}

static int
find(const NiteUserId *v, int n, NiteUserId id)
{
	int i;

	for (i = 0; i < n; i++)
		if (v[i] == id)
			return i;
	return -1;
}

NiteStatus
niteStartSkeletonTracking(NiteUserTrackerHandle h, NiteUserId id)
{
	if (h == NULL || find(h->seen, h->nseen, id) < 0)
		return NITE_STATUS_BAD_USER_ID;
	if (find(h->tracking, h->ntracking, id) < 0 && h->ntracking < MAX_IDS)
		h->tracking[h->ntracking++] = id;
	return NITE_STATUS_OK;
}

void
niteStopSkeletonTracking(NiteUserTrackerHandle h, NiteUserId id)
{
	int i;

	if (h == NULL || (i = find(h->tracking, h->ntracking, id)) < 0)
		return;
	h->tracking[i] = h->tracking[--h->ntracking];
}

NiteStatus
niteSetSkeletonSmoothing(NiteUserTrackerHandle h, float f)
{
	if (h == NULL || !(f >= 0.0f && f <= 1.0f))
		return NITE_STATUS_ERROR;
	h->smoothing = f;
	return NITE_STATUS_OK;
}

static int
num(char **p, double *out)
{
	char *end;

	errno = 0;
	*out = strtod(*p, &end);
	if (end == *p || errno != 0)
		return -1;
	*p = end;
	return 0;
}

static int
parse_point(char **p, NitePoint3f *pt)
{
	double x, y, z;

	if (num(p, &x) < 0 || num(p, &y) < 0 || num(p, &z) < 0)
		return -1;
	pt->x = (float)x;
	pt->y = (float)y;
	pt->z = (float)z;
	return 0;
}

/* Parses one frame line into H's frame. */
static int
parse_frame(NiteUserTrackerHandle h, char *p)
{
	NiteUserTrackerFrame *f = &h->frame;
	double ts, idx, conf, nusers, v;
	int i, j;

	memset(f, 0, sizeof *f);
	if (num(&p, &ts) < 0 || num(&p, &idx) < 0 || num(&p, &conf) < 0
	    || parse_point(&p, &f->floor.point) < 0 || parse_point(&p, &f->floor.normal) < 0
	    || num(&p, &nusers) < 0 || nusers < 0 || nusers > MAX_USERS)
		return -1;
	f->timestamp = (uint64_t)ts;
	f->frameIndex = (int)idx;
	f->floorConfidence = (float)conf;
	f->userCount = (int)nusers;
	f->pUser = h->users;
	for (i = 0; i < f->userCount; i++) {
		NiteUserData *u = &h->users[i];
		double id, state, skel;
		int requested;

		memset(u, 0, sizeof *u);
		if (num(&p, &id) < 0 || num(&p, &state) < 0 || num(&p, &skel) < 0
		    || parse_point(&p, &u->boundingBox.min) < 0
		    || parse_point(&p, &u->boundingBox.max) < 0)
			return -1;
		u->id = (NiteUserId)id;
		u->state = (int)state & (NITE_USER_STATE_VISIBLE | NITE_USER_STATE_LOST);
		if (find(h->seen, h->nseen, u->id) < 0) {
			u->state |= NITE_USER_STATE_NEW;
			if (h->nseen < MAX_IDS)
				h->seen[h->nseen++] = u->id;
		}
		requested = find(h->tracking, h->ntracking, u->id) >= 0;
		u->skeleton.state = requested ? (int)skel : NITE_SKELETON_NONE;
		for (j = 0; j < NITE_JOINT_COUNT; j++) {
			NiteSkeletonJoint *jt = &u->skeleton.joints[j];

			jt->jointType = j;
			if (parse_point(&p, &jt->position) < 0 || num(&p, &v) < 0)
				return -1;
			jt->positionConfidence = (float)v;
			jt->orientation.w = 1.0f;
			if (!requested) {
				memset(&jt->position, 0, sizeof jt->position);
				jt->positionConfidence = 0.0f;
			}
		}
		u->centerOfMass = u->skeleton.joints[NITE_JOINT_TORSO].position;
	}
	return 0;
}

/* Waits until frame N is due at H's rate. */
static void
pace(NiteUserTrackerHandle h, long n)
{
	struct timespec due = h->start;
	double t;

	if (h->fps <= 0.0)
		return;
	t = n / h->fps;
	due.tv_sec += (time_t)t;
	due.tv_nsec += (long)((t - (double)(time_t)t) * 1e9);
	if (due.tv_nsec >= 1000000000L) {
		due.tv_sec++;
		due.tv_nsec -= 1000000000L;
	}
	while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL) == EINTR)
		;
}

NiteStatus
niteReadUserTrackerFrame(NiteUserTrackerHandle h, NiteUserTrackerFrame **out)
{
	if (h == NULL || out == NULL)
		return NITE_STATUS_ERROR;
	if (h->outstanding) {
		complain("%s", "frame read before the last one was released", h->line);
		return NITE_STATUS_OUT_OF_FLOW;
	}
	for (;;) {
		if (fgets(h->buf, sizeof h->buf, h->fp) == NULL)
			return NITE_STATUS_ERROR;
		h->line++;
		if (h->buf[0] != '#' && h->buf[strspn(h->buf, " \t\r\n")] != '\0')
			break;
	}
	if (parse_frame(h, h->buf) < 0) {
		complain("%s", "bad frame", h->line);
		return NITE_STATUS_ERROR;
	}
#ifdef HAVE_OPENNI2
	if (h->depth != NULL) {
		int idx;

		if (oniWaitForAnyStream(&h->depth, 1, &idx, DEPTH_WAIT_MS) != ONI_STATUS_OK
		    || oniStreamReadFrame(h->depth, &h->depth_frame) != ONI_STATUS_OK) {
			h->depth_frame = NULL;
			return NITE_STATUS_ERROR;
		}
		h->frame.timestamp = h->depth_frame->timestamp;
		h->frame.frameIndex = h->depth_frame->frameIndex;
		h->frame.pDepthFrame = h->depth_frame;
	}
#endif
	pace(h, h->served++);
	h->outstanding = 1;
	*out = &h->frame;
	return NITE_STATUS_OK;
}

NiteStatus
niteUserTrackerFrameRelease(NiteUserTrackerHandle h, NiteUserTrackerFrame *f)
{
	if (h == NULL || f != &h->frame || !h->outstanding)
		return NITE_STATUS_ERROR;
	h->outstanding = 0;
#ifdef HAVE_OPENNI2
	if (h->depth_frame != NULL)
		oniFrameRelease(h->depth_frame);
	h->depth_frame = NULL;
#endif
	return NITE_STATUS_OK;
}
