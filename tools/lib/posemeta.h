/* SPDX-License-Identifier: MIT */
/*
 * posemeta.h - rigid poses and numbers kept in a header's metadata.
 *
 * Several tools record where a view or a plane sits as a rigid pose: kcap
 * "sensor.N.pose" (each sensor in the rig's frame), kalign "align.pose"
 * and "align.rigid_pose" (the slave view onto the master), kfloor
 * "floor.pose" (the camera onto a frame with the floor at y = 0).  They
 * share one text form, written and read only here:
 *
 *	"w x y z tx ty tz"
 *
 * the unit quaternion (w, x, y, z) that rotates by q v q*, then the
 * translation in the stream's units (mm), printed "%.9g" and "%.6f": a
 * float's every digit, and translations to a nanometre.  A pose maps a
 * point p to q p q* + t.
 */
#ifndef KSKEL_POSEMETA_H
#define KSKEL_POSEMETA_H

#include <stddef.h>

#include "geom.h"
#include "ksk.h"

/* Room for any pose text. */
#define POSE_META_LEN 160

/* Writes Q and T in the pose text form into BUF (LEN >= POSE_META_LEN
 * always suffices). */
void pose_meta_format(char *buf, size_t len, quat q, vec3 t);
/* Parses the pose text S: seven finite numbers and nothing else, the
 * quaternion of norm 1 within 1e-3 (it is then normalised).  Returns 0,
 * or -1 with *Q and *T untouched. */
int pose_meta_parse(const char *s, quat *q, vec3 *t);
/* Sets metadata KEY of H to the pose (Q, T).  Returns KSK_OK or a KSK_E_*
 * code. */
int pose_meta_set(ksk_header *h, const char *key, quat q, vec3 t);
/* Reads metadata KEY of H as a pose: 1 found and stored, 0 absent, -1
 * present but not a pose. */
int pose_meta_get(const ksk_header *h, const char *key, quat *q, vec3 *t);

/* "sensor.N.pose" into BUF. */
void pose_meta_sensor_key(char *buf, size_t len, int sensor);
/* The sensor a single-view stream came from: its "kcap.sensor", else N of
 * its only "sensor.N.pose" key; -1 when neither tells. */
long pose_meta_sensor_of(const ksk_header *h);

/* Sets metadata KEY of H to V printed with the printf format FMT (one
 * double conversion, e.g. "%.3f").  Returns KSK_OK or a KSK_E_* code. */
int meta_set_num(ksk_header *h, const char *key, const char *fmt, double v);
/* Sets metadata KEY of H to the printf format FMT with its arguments (at
 * most 511 bytes).  Returns KSK_OK or a KSK_E_* code. */
int meta_set_fmt(ksk_header *h, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#endif
