/* SPDX-License-Identifier: MIT */
/*
 * kcap-uri-check.c - kcap's grouping of OpenNI2 URIs into sensors
 * (tools/kcap/kcap-uri.c), on the device lists real drivers announce:
 * libfreenect2 lists each Kinect v2 three times (bare, 640x480, 512x424).
 */
#include <config.h>

#include <stdio.h>
#include <string.h>

#include "kcap.h"
#include "tap.h"

int
main(void)
{
	/* Two Kinect v2 as libfreenect2's driver lists them, then a recording
	 * and the Dummy device. */
	static const char *const list[] = {
		"freenect2://0?serial=011054343347",
		"freenect2://0?serial=011054343347&depth-size=640x480",
		"freenect2://0?serial=011054343347&depth-size=512x424",
		"freenect2://1?serial=500467442542",
		"freenect2://1?serial=500467442542&depth-size=640x480",
		"freenect2://1?serial=500467442542&depth-size=512x424",
		"/tmp/take.oni",
		"Dummy",
	};
	int n = (int)(sizeof list / sizeof list[0]), group[8], first[8], ng, w = 0, h = 0;
	char key[256], serial[64];

	ng = kcap_uri_group(list, n, group, first);
	verdict(ng == 4, "8 URIs of 2 Kinect v2, a recording and Dummy: %d sensors", ng);
	verdict(group[0] == 0 && group[1] == 0 && group[2] == 0 && group[3] == 1
	    && group[4] == 1 && group[5] == 1 && group[6] == 2 && group[7] == 3,
	    "each URI's sensor, in order of first appearance");
	verdict(first[0] == 0 && first[1] == 3 && first[2] == 6 && first[3] == 7,
	    "each sensor's first URI");
	verdict(kcap_uri_pick(list, n, group, 0) == 1 && kcap_uri_pick(list, n, group, 1) == 4,
	    "a Kinect v2 is opened in its 640x480 depth mode, NiTE's");
	verdict(kcap_uri_pick(list, n, group, 2) == 6 && kcap_uri_pick(list, n, group, 3) == 7,
	    "a sensor with one URI is opened by it");
	kcap_uri_key(list[2], key, sizeof key);
	verdict(strcmp(key, "freenect2://0?serial=011054343347") == 0, "key of a mode URI: %s", key);
	verdict(kcap_uri_serial(list[5], serial, sizeof serial)
	    && strcmp(serial, "500467442542") == 0, "serial of a mode URI: %s", serial);
	verdict(kcap_uri_depth_size(list[2], &w, &h) && w == 512 && h == 424,
	    "depth-size of a mode URI: %dx%d", w, h);
	verdict(!kcap_uri_depth_size(list[0], &w, &h) && !kcap_uri_serial("Dummy", serial, sizeof serial),
	    "no depth-size or serial where there is none");
	verdict(kcap_uri_same_sensor("freenect2://0", "freenect2://0?depth-size=640x480"),
	    "without serials, the part before '?' names the sensor");
	verdict(!kcap_uri_same_sensor("freenect2://0?serial=A", "freenect2://0?serial=B"),
	    "the same index with other serials: other sensors (re-enumerated)");
	verdict(!kcap_uri_same_sensor("a.oni", "b.oni") && kcap_uri_same_sensor("a.oni", "a.oni"),
	    "recordings: one sensor per file");
	verdict(kcap_uri_same_sensor("freenect2://0?depth-size=640x480&serial=X",
	    "freenect2://0?serial=X"), "parameters in any order");
	verdict(!kcap_uri_depth_size("x?depth-size=640", &w, &h)
	    && !kcap_uri_depth_size("x?depth-size=0x480", &w, &h),
	    "a malformed depth-size is no mode");
	printf("1..%d\n", tap_count);
	return tap_failed;
}
