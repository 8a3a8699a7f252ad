/* SPDX-License-Identifier: MIT */
/* posemeta.c - pose and number metadata in one text form (see posemeta.h) */
#include <config.h>

#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "posemeta.h"

void
pose_meta_format(char *buf, size_t len, quat q, vec3 t)
{
	snprintf(buf, len, "%.9g %.9g %.9g %.9g %.6f %.6f %.6f",
	    q.w, q.x, q.y, q.z, t.x, t.y, t.z);
}

int
pose_meta_parse(const char *s, quat *q, vec3 *t)
{
	double v[7], n;
	char *end;
	int i;

	for (i = 0; i < 7; i++) {
		errno = 0;
		v[i] = strtod(s, &end);
		if (end == s || errno == ERANGE || !isfinite(v[i]))
			return -1;
		s = end;
	}
	while (*s == ' ' || *s == '\t')
		s++;
	if (*s != '\0')
		return -1;
	n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
	if (!(fabs(n - 1) <= 1e-3))
		return -1;
	q->w = v[0] / n;
	q->x = v[1] / n;
	q->y = v[2] / n;
	q->z = v[3] / n;
	*t = v3(v[4], v[5], v[6]);
	return 0;
}

int
pose_meta_set(ksk_header *h, const char *key, quat q, vec3 t)
{
	char buf[POSE_META_LEN];

	pose_meta_format(buf, sizeof buf, q, t);
	return ksk_header_set_meta(h, key, buf);
}

int
pose_meta_get(const ksk_header *h, const char *key, quat *q, vec3 *t)
{
	const char *s = ksk_header_get_meta(h, key);

	if (s == NULL)
		return 0;
	return pose_meta_parse(s, q, t) == 0 ? 1 : -1;
}

void
pose_meta_sensor_key(char *buf, size_t len, int sensor)
{
	snprintf(buf, len, "sensor.%d.pose", sensor);
}

long
pose_meta_sensor_of(const ksk_header *h)
{
	const char *ks = ksk_header_get_meta(h, "kcap.sensor");
	int i, n = ksk_header_meta_count(h), found = 0;
	long id = -1, v;

	if (ks != NULL && parse_long(ks, &v) == 0 && v >= 0)
		return v;
	for (i = 0; i < n; i++) {
		const char *k = ksk_header_meta_key(h, i);
		char *end;

		if (strncmp(k, "sensor.", 7) != 0 || k[7] < '0' || k[7] > '9')
			continue;
		v = strtol(k + 7, &end, 10);
		if (strcmp(end, ".pose") != 0)
			continue;
		id = v;
		found++;
	}
	return found == 1 ? id : -1;
}

int
meta_set_num(ksk_header *h, const char *key, const char *fmt, double v)
{
	return meta_set_fmt(h, key, fmt, v);
}

int
meta_set_fmt(ksk_header *h, const char *key, const char *fmt, ...)
{
	char buf[512];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(buf, sizeof buf, fmt, ap);
	va_end(ap);
	return ksk_header_set_meta(h, key, buf);
}
