/* SPDX-License-Identifier: MIT */
/*
 * kcap-uri.c - one physical sensor per group of OpenNI2 URIs.
 *
 * libfreenect2's OpenNI2 driver announces each Kinect v2 three times,
 * "freenect2://N?serial=S", the same with "&depth-size=640x480" and with
 * "&depth-size=512x424" (src/openni2/DeviceDriver.cpp); its deviceOpen()
 * drops everything after '?' to find the sensor.  So the sensor behind a
 * URI is the part before '?' plus its serial, when it has one; the other
 * parameters select a mode of the same sensor.  Plain C, no OpenNI2, so
 * that tests/kcap-uri-check.c can run it anywhere.
 */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kcap.h"

/* The value of query parameter NAME in URI, into BUF; 0 if absent. */
static int
uri_param(const char *uri, const char *name, char *buf, size_t size)
{
	const char *q = strchr(uri, '?'), *p, *end;
	size_t n = strlen(name), len;

	if (q == NULL)
		return 0;
	for (p = q + 1; *p != '\0'; p = *end == '\0' ? end : end + 1) {
		end = p + strcspn(p, "&");
		if ((size_t)(end - p) > n && strncmp(p, name, n) == 0 && p[n] == '=') {
			len = (size_t)(end - p) - n - 1;
			if (len >= size)
				len = size - 1;
			memcpy(buf, p + n + 1, len);
			buf[len] = '\0';
			return 1;
		}
	}
	return 0;
}

void
kcap_uri_key(const char *uri, char *key, size_t size)
{
	size_t base = strcspn(uri, "?");
	char serial[128];

	if (uri_param(uri, "serial", serial, sizeof serial))
		snprintf(key, size, "%.*s?serial=%s", (int)base, uri, serial);
	else
		snprintf(key, size, "%.*s", (int)base, uri);
}

int
kcap_uri_serial(const char *uri, char *buf, size_t size)
{
	return uri_param(uri, "serial", buf, size);
}

int
kcap_uri_depth_size(const char *uri, int *w, int *h)
{
	char v[32], x;

	if (!uri_param(uri, "depth-size", v, sizeof v))
		return 0;
	return sscanf(v, "%d%c%d", w, &x, h) == 3 && x == 'x' && *w > 0 && *h > 0;
}

int
kcap_uri_same_sensor(const char *a, const char *b)
{
	char ka[1024], kb[1024];

	kcap_uri_key(a, ka, sizeof ka);
	kcap_uri_key(b, kb, sizeof kb);
	return strcmp(ka, kb) == 0;
}

int
kcap_uri_group(const char *const uri[], int n, int group[], int first[])
{
	int i, j, ng = 0;

	for (i = 0; i < n; i++) {
		group[i] = -1;
		for (j = 0; j < ng; j++)
			if (kcap_uri_same_sensor(uri[first[j]], uri[i])) {
				group[i] = j;
				break;
			}
		if (group[i] < 0) {
			first[ng] = i;
			group[i] = ng++;
		}
	}
	return ng;
}

int
kcap_uri_pick(const char *const uri[], int n, const int group[], int g)
{
	int i, w, h, bare = -1, any = -1;

	for (i = 0; i < n; i++) {
		if (group[i] != g)
			continue;
		if (any < 0)
			any = i;
		/* NiTE 2.2 tracks 640x480 depth only. */
		if (kcap_uri_depth_size(uri[i], &w, &h)) {
			if (w == 640 && h == 480)
				return i;
		} else if (bare < 0)
			bare = i;
	}
	return bare >= 0 ? bare : any;
}
