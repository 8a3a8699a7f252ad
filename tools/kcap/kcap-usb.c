/* SPDX-License-Identifier: MIT */
/*
 * kcap-usb.c - Kinect sensors on USB: --list, --reset and the checks
 * before a capture (usbfs nodes this user cannot open, usbfs buffers).
 * Works without any OpenNI2 driver; with OpenNI2 built in, --list also
 * shows the devices OpenNI2 can open.  tests/fake-libusb.c is the libusb
 * these run over in the tests.
 */
#include <config.h>

#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef HAVE_LIBUSB
#include <libusb.h>
#endif
#ifdef HAVE_OPENNI2
#include "oni-capi.h"
#endif

#include "common.h"
#include "kcap.h"

#define KINECT_VID 0x045e
#define USBFS_PARAM "/sys/module/usbcore/parameters/usbfs_memory_mb"
/* One Kinect v2 needs about 16.5 MB of usbfs buffers. */
#define V2_USBFS_MB 17

static int
is_v2(int vid, int pid)
{
	return vid == KINECT_VID && (pid == 0x02d8 || pid == 0x02c4);
}

/* usbfs_memory_mb, or -1 when it cannot be read. */
static long
usbfs_memory_mb(void)
{
	FILE *fp = fopen(USBFS_PARAM, "r");
	long mb = -1;

	if (fp == NULL)
		return -1;
	if (fscanf(fp, "%ld", &mb) != 1)
		mb = -1;
	fclose(fp);
	return mb;
}

#ifdef HAVE_LIBUSB
static const struct kinect_id {
	int pid;
	const char *model;
	int camera;             /* resettable sensor (counted by --reset) */
} kinect_ids[] = {
	{ 0x02ae, "Kinect v1 camera", 1 },
	{ 0x02bf, "Kinect for Windows v1 camera", 1 },
	{ 0x02b0, "Kinect v1 motor", 0 },
	{ 0x02ad, "Kinect v1 audio", 0 },
	{ 0x02d8, "Kinect v2", 1 },
	{ 0x02c4, "Kinect v2 (preview)", 1 },
	{ 0x02d9, "Kinect v2 hub", 0 },
};

static const struct kinect_id *
kinect_lookup(int vid, int pid)
{
	size_t i;

	if (vid != KINECT_VID)
		return NULL;
	for (i = 0; i < sizeof kinect_ids / sizeof kinect_ids[0]; i++)
		if (kinect_ids[i].pid == pid)
			return &kinect_ids[i];
	return NULL;
}

/* Bus and port path ("1-2.3") of DEV into BUF. */
static void
port_path(libusb_device *dev, char *buf, size_t size)
{
	uint8_t ports[8];
	int n = libusb_get_port_numbers(dev, ports, (int)sizeof ports), i;
	size_t len;

	snprintf(buf, size, "%u-", (unsigned)libusb_get_bus_number(dev));
	if (n <= 0) {
		snprintf(buf, size, "%u", (unsigned)libusb_get_bus_number(dev));
		return;
	}
	for (i = 0; i < n; i++) {
		len = strlen(buf);
		snprintf(buf + len, size - len, i == 0 ? "%u" : ".%u", (unsigned)ports[i]);
	}
}

/* One Kinect device on the bus. */
typedef struct kdev {
	libusb_device *dev;
	struct libusb_device_descriptor d;
	const struct kinect_id *id;
	char port[48];
	int sensor;             /* its sensor's number (its camera's), or -1 */
} kdev;

/* The Kinect devices of one look at the bus; the list holds them. */
typedef struct kbus {
	libusb_context *ctx;
	libusb_device **list;
	kdev *k;
	int n;
	int cameras;
} kbus;

/* Whether companion device C (a v1's motor or audio, a v2's hub) belongs
 * to camera K: a v1's devices hang from the hub inside the sensor, so
 * they are siblings under a hub that is not the root; a v2's camera hangs
 * from its own hub. */
static int
same_sensor(const kdev *c, const kdev *k)
{
	const char *cdot = strrchr(c->port, '.'), *kdot = strrchr(k->port, '.');
	size_t len = strlen(c->port);

	if (libusb_get_bus_number(c->dev) != libusb_get_bus_number(k->dev))
		return 0;
	if (strncmp(k->port, c->port, len) == 0 && k->port[len] == '.' &&
	    strchr(k->port + len + 1, '.') == NULL)
		return 1;
	return cdot != NULL && kdot != NULL && cdot - c->port == kdot - k->port &&
	    strncmp(c->port, k->port, (size_t)(cdot - c->port)) == 0;
}

/*
 * Finds the Kinect devices on the bus into B: the cameras numbered in the
 * order libusb lists them (the numbers of --reset), each other device
 * given its camera's number where the USB topology shows it.  Returns 0,
 * or -1 after a message unless QUIET.
 */
static int
kbus_open(kbus *b, int quiet)
{
	ssize_t n, i;
	int rc, j, c;

	memset(b, 0, sizeof *b);
	if ((rc = libusb_init(&b->ctx)) != 0) {
		if (!quiet)
			tool_error("cannot use USB: %s", libusb_strerror(rc));
		return -1;
	}
	if ((n = libusb_get_device_list(b->ctx, &b->list)) < 0) {
		if (!quiet)
			tool_error("cannot list USB devices: %s", libusb_strerror((int)n));
		libusb_exit(b->ctx);
		return -1;
	}
	if (n > 0 && (b->k = calloc((size_t)n, sizeof *b->k)) == NULL) {
		if (!quiet)
			tool_error("out of memory");
		libusb_free_device_list(b->list, 1);
		libusb_exit(b->ctx);
		return -1;
	}
	for (i = 0; i < n; i++) {
		kdev *k = &b->k[b->n];

		if (libusb_get_device_descriptor(b->list[i], &k->d) != 0)
			continue;
		if ((k->id = kinect_lookup(k->d.idVendor, k->d.idProduct)) == NULL)
			continue;
		k->dev = b->list[i];
		port_path(k->dev, k->port, sizeof k->port);
		k->sensor = k->id->camera ? b->cameras++ : -1;
		b->n++;
	}
	for (j = 0; j < b->n; j++)
		for (c = 0; c < b->n && b->k[j].sensor < 0 && !b->k[j].id->camera; c++)
			if (b->k[c].id->camera && same_sensor(&b->k[j], &b->k[c]))
				b->k[j].sensor = b->k[c].sensor;
	return 0;
}

static void
kbus_close(kbus *b)
{
	free(b->k);
	libusb_free_device_list(b->list, 1);
	libusb_exit(b->ctx);
}

/* Camera number S of B, or NULL. */
static const kdev *
kbus_camera(const kbus *b, int s)
{
	int i;

	for (i = 0; i < b->n; i++)
		if (b->k[i].id->camera && b->k[i].sensor == s)
			return &b->k[i];
	return NULL;
}

/*
 * Says that camera K's usbfs node cannot be opened by this user, and what
 * fixes it: the udev rule that comes with its driver.  OpenNI2's Kinect
 * drivers open the node through libusb as kcap does.
 */
static void
warn_access(const kdev *k)
{
	int v2 = is_v2(k->d.idVendor, k->d.idProduct);

	tool_warn("sensor %d (%s at %s): /dev/bus/usb/%03u/%03u is not writable by "
	    "this user; install %s udev rule (%s) in /etc/udev/rules.d, then "
	    "'sudo udevadm control --reload-rules && sudo udevadm trigger' or replug "
	    "the sensor", k->sensor, k->id->model, k->port,
	    (unsigned)libusb_get_bus_number(k->dev),
	    (unsigned)libusb_get_device_address(k->dev),
	    v2 ? "libfreenect2's" : "libfreenect's",
	    v2 ? "platform/linux/udev/90-kinect2.rules" : "platform/linux/udev/51-kinect.rules");
}

/* Opens K; 0, or libusb's error after warn_access() for a camera whose
 * node is not writable. */
static int
kdev_open(const kdev *k, libusb_device_handle **h)
{
	int rc = libusb_open(k->dev, h);

	if (rc == LIBUSB_ERROR_ACCESS && k->id->camera)
		warn_access(k);
	return rc;
}

/* K's serial number into BUF ("-" when it has none or cannot be opened). */
static void
serial_of(const kdev *k, char *buf, size_t size)
{
	libusb_device_handle *h;
	int n, i;

	snprintf(buf, size, "-");
	if (k->d.iSerialNumber == 0) {
		/* Still tried, for the warning: the driver must open it. */
		if (k->id->camera && kdev_open(k, &h) == 0)
			libusb_close(h);
		return;
	}
	if (kdev_open(k, &h) != 0)
		return;
	n = libusb_get_string_descriptor_ascii(h, k->d.iSerialNumber,
	    (unsigned char *)buf, (int)size - 1);
	if (n > 0) {
		buf[n] = '\0';
		for (i = 0; i < n; i++)
			if (buf[i] < 0x21 || buf[i] > 0x7e)
				buf[i] = '?';
	} else
		snprintf(buf, size, "-");
	libusb_close(h);
}

static void
list_one(const kdev *k)
{
	char serial[128], num[16];

	serial_of(k, serial, sizeof serial);
	if (k->sensor >= 0)
		snprintf(num, sizeof num, "%d", k->sensor);
	else
		snprintf(num, sizeof num, "-");
	printf("%s\t%03u\t%s\t%04x:%04x\t%s\t%s\n", num,
	    (unsigned)libusb_get_bus_number(k->dev), k->port, (unsigned)k->d.idVendor,
	    (unsigned)k->d.idProduct, serial, k->id->model);
}

/* Lists B's devices grouped by sensor, each camera first, then those
 * that kcap cannot place; returns the number of Kinect v2 cameras. */
static int
list_usb(const kbus *b)
{
	int s, i, v2 = 0;

	for (s = 0; s < b->cameras; s++) {
		const kdev *k = kbus_camera(b, s);

		list_one(k);
		if (is_v2(k->d.idVendor, k->d.idProduct))
			v2++;
		for (i = 0; i < b->n; i++)
			if (b->k[i].sensor == s && &b->k[i] != k)
				list_one(&b->k[i]);
	}
	for (i = 0; i < b->n; i++)
		if (b->k[i].sensor < 0)
			list_one(&b->k[i]);
	return v2;
}
#endif

/* Before a capture: warns for each Kinect camera on USB this user cannot
 * open, and returns the number of Kinect v2 cameras, found by their ids
 * through libusb whatever the OpenNI2 driver reports; 0 without libusb. */
static int
usb_check_cameras(void)
{
	int v2 = 0;
#ifdef HAVE_LIBUSB
	kbus b;
	int s;

	if (kbus_open(&b, 1) < 0)
		return 0;
	for (s = 0; s < b.cameras; s++) {
		const kdev *k = kbus_camera(&b, s);
		libusb_device_handle *h;

		if (kdev_open(k, &h) == 0)
			libusb_close(h);
		if (is_v2(k->d.idVendor, k->d.idProduct))
			v2++;
	}
	kbus_close(&b);
#endif
	return v2;
}

static void
warn_usbfs(int v2)
{
	long mb;

	if (v2 < 2)
		return;
	mb = usbfs_memory_mb();
	/* 0 means no limit. */
	if (mb > 0 && mb < (long)v2 * V2_USBFS_MB)
		tool_warn("usbfs_memory_mb is %ld but %d Kinect v2 need at least %d; "
		    "raise it with 'echo 256 | sudo tee " USBFS_PARAM "'",
		    mb, v2, v2 * V2_USBFS_MB);
}

void
usb_check(int n)
{
	int v2 = usb_check_cameras();

	if (n >= 2)
		warn_usbfs(v2 < n ? v2 : n);
}

int
usb_describe(char *buf, size_t size)
{
	int cameras = 0;
#ifdef HAVE_LIBUSB
	kbus b;

	if (kbus_open(&b, 1) < 0)
		return 0;
	if ((cameras = b.cameras) > 0) {
		const kdev *k = kbus_camera(&b, 0);

		snprintf(buf, size, "%s (%04x:%04x) at %s", k->id->model,
		    (unsigned)k->d.idVendor, (unsigned)k->d.idProduct, k->port);
	}
	kbus_close(&b);
#else
	(void)buf;
	(void)size;
#endif
	return cameras;
}

#ifdef HAVE_OPENNI2
/* The folder OpenNI2 loads its drivers from: Drivers/ next to the library
 * (Debian's default; OpenNI.ini's [Drivers] Repository= overrides it). */
const char *
oni_drivers_dir(void)
{
	static char dir[4096];
	Dl_info info;
	char *slash;
	void *sym = dlsym(RTLD_DEFAULT, "oniInitialize");

	if (sym == NULL || dladdr(sym, &info) == 0 || info.dli_fname == NULL)
		return "OpenNI2/Drivers next to libOpenNI2.so.0";
	snprintf(dir, sizeof dir, "%s", info.dli_fname);
	if ((slash = strrchr(dir, '/')) != NULL)
		*slash = '\0';
	snprintf(dir + strlen(dir), sizeof dir - strlen(dir), "/OpenNI2/Drivers");
	return dir;
}

const char *
oni_device_hint(void)
{
	static char buf[1024];

	snprintf(buf, sizeof buf,
	    "a Kinect needs an OpenNI2 driver, libfreenect2's libfreenect2-openni2.so (v2) "
	    "or libfreenect's libFreenectDriver.so (v1), copied as NAME.so.0 into %s, "
	    "with its udev rules; check 'lsusb -d 045e:' (Kinect v2 045e:02d8, v1 "
	    "045e:02ae) and kcap --list; kcap --sim needs no sensor", oni_drivers_dir());
	return buf;
}

/* Prints OpenNI2's device list, one line per sensor; returns the number
 * of sensors or -1. */
static int
list_openni(void)
{
	OniDeviceInfo *devs = NULL;
	int n = 0, i;

	if (oniInitialize(ONI_API_VERSION) != ONI_STATUS_OK) {
		tool_error("OpenNI2: %s", oniGetExtendedError() != NULL ? oniGetExtendedError() : "unknown error");
		return -1;
	}
	if (oniGetDeviceList(&devs, &n) != ONI_STATUS_OK) {
		tool_error("OpenNI2: %s", oniGetExtendedError() != NULL ? oniGetExtendedError() : "unknown error");
		oniShutdown();
		return -1;
	}
	if (n > 0) {
		const char **uri = calloc((size_t)n, sizeof *uri);
		int *group = calloc((size_t)n, sizeof *group), *first = calloc((size_t)n, sizeof *first);
		int g, ng;

		if (uri == NULL || group == NULL || first == NULL) {
			free(uri);
			free(group);
			free(first);
			oniReleaseDeviceList(devs);
			oniShutdown();
			tool_error("out of memory");
			return -1;
		}
		for (i = 0; i < n; i++)
			uri[i] = devs[i].uri;
		ng = kcap_uri_group(uri, n, group, first);
		for (g = 0; g < ng; g++) {
			const OniDeviceInfo *d = &devs[first[g]];
			char key[1024], serial[128], modes[256];
			int w, h;
			size_t len = 0;

			kcap_uri_key(d->uri, key, sizeof key);
			if (!kcap_uri_serial(d->uri, serial, sizeof serial))
				snprintf(serial, sizeof serial, "-");
			modes[0] = '\0';
			for (i = 0; i < n; i++)
				if (group[i] == g && kcap_uri_depth_size(uri[i], &w, &h) && len < sizeof modes)
					len += (size_t)snprintf(modes + len, sizeof modes - len,
					    "%s%dx%d", len > 0 ? "," : "", w, h);
			printf("openni%d\t%s\t%s\t%s %s\t%04x:%04x\t%s\n", g, key, serial,
			    d->vendor, d->name, (unsigned)d->usbVendorId, (unsigned)d->usbProductId,
			    len > 0 ? modes : "default");
		}
		n = ng;
		free(uri);
		free(group);
		free(first);
	}
	oniReleaseDeviceList(devs);
	oniShutdown();
	return n;
}
#endif

int
usb_list(void)
{
	int found = 0, v2 = 0, onis = 0;
#ifdef HAVE_LIBUSB
	kbus b;

	if (kbus_open(&b, 0) < 0)
		return EXIT_DATA;
	found = b.n;
	v2 = list_usb(&b);
	kbus_close(&b);
#else
	tool_warn("built without libusb: USB sensors are not listed");
#endif
#ifdef HAVE_OPENNI2
	if ((onis = list_openni()) < 0)
		return EXIT_DATA;
#endif
	if (found == 0 && onis == 0) {
		printf("no Kinect sensors found\n");
		/* What was looked for, and where to look next. */
		printf("  USB: no Microsoft device 045e:02d8 or 02c4 (Kinect v2), 02ae or "
		    "02bf (Kinect v1); check 'lsusb -d 045e:', the power supply and a USB 3 port\n");
#ifdef HAVE_OPENNI2
		printf("  OpenNI2: no device; %s\n", oni_device_hint());
#endif
	} else if (found > 0 && onis == 0) {
#ifdef HAVE_OPENNI2
		printf("  OpenNI2: no device, though a Kinect is on USB; %s\n", oni_device_hint());
#endif
	}
	warn_usbfs(v2);
	if (close_stdout() < 0)
		return EXIT_DATA;
	return EXIT_SUCCESS;
}

int
usb_reset(long n)
{
#ifdef HAVE_LIBUSB
	kbus b;
	const kdev *k;
	libusb_device_handle *h;
	int rc, status = EXIT_DATA;

	if (kbus_open(&b, 0) < 0)
		return EXIT_DATA;
	if ((k = kbus_camera(&b, (int)n)) == NULL)
		tool_error("no Kinect sensor %ld on USB (see kcap --list)", n);
	else if ((rc = kdev_open(k, &h)) != 0)
		tool_error("sensor %ld (%s at %s): cannot open: %s", n, k->id->model,
		    k->port, libusb_strerror(rc));
	else {
		rc = libusb_reset_device(h);
		libusb_close(h);
		/* A device that re-enumerates after the reset reports NOT_FOUND. */
		if (rc != 0 && rc != LIBUSB_ERROR_NOT_FOUND)
			tool_error("sensor %ld (%s at %s): reset failed: %s", n,
			    k->id->model, k->port, libusb_strerror(rc));
		else {
			printf("reset sensor %ld: %s at %s\n", n, k->id->model, k->port);
			status = EXIT_SUCCESS;
		}
	}
	kbus_close(&b);
	if (status == EXIT_SUCCESS && close_stdout() < 0)
		status = EXIT_DATA;
	return status;
#else
	tool_error("built without libusb: cannot reset sensor %ld", n);
	return EXIT_DATA;
#endif
}
