/* SPDX-License-Identifier: MIT */
/*
 * kcap-usb.c - Kinect sensors on USB: --list, --reset and the usbfs
 * buffer check.  Works without any OpenNI2 driver; with OpenNI2 built in,
 * --list also shows the devices OpenNI2 can open.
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

static void
serial_of(libusb_device *dev, const struct libusb_device_descriptor *d,
    char *buf, size_t size)
{
	libusb_device_handle *h;
	int n, i;

	snprintf(buf, size, "-");
	if (d->iSerialNumber == 0 || libusb_open(dev, &h) != 0)
		return;
	n = libusb_get_string_descriptor_ascii(h, d->iSerialNumber,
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

/*
 * Calls FN for each Kinect device on the bus (SENSOR: its number among the
 * cameras, or -1); returns the number of Kinect devices, or -1 after a
 * message.
 */
typedef int (*kinect_fn)(libusb_device *dev, const struct libusb_device_descriptor *d,
    const struct kinect_id *id, int sensor, void *arg);

static int
for_each_kinect(libusb_context **ctx, kinect_fn fn, void *arg, int quiet)
{
	libusb_device **list;
	ssize_t n, i;
	int found = 0, sensor = 0, rc;

	if ((rc = libusb_init(ctx)) != 0) {
		if (!quiet)
			tool_error("cannot use USB: %s", libusb_strerror(rc));
		return -1;
	}
	if ((n = libusb_get_device_list(*ctx, &list)) < 0) {
		if (!quiet)
			tool_error("cannot list USB devices: %s", libusb_strerror((int)n));
		libusb_exit(*ctx);
		return -1;
	}
	for (i = 0; i < n; i++) {
		struct libusb_device_descriptor d;
		const struct kinect_id *id;

		if (libusb_get_device_descriptor(list[i], &d) != 0)
			continue;
		if ((id = kinect_lookup(d.idVendor, d.idProduct)) == NULL)
			continue;
		found++;
		if (fn(list[i], &d, id, id->camera ? sensor : -1, arg) < 0) {
			found = -1;
			break;
		}
		if (id->camera)
			sensor++;
	}
	libusb_free_device_list(list, 1);
	libusb_exit(*ctx);
	return found;
}

static int
list_one(libusb_device *dev, const struct libusb_device_descriptor *d,
    const struct kinect_id *id, int sensor, void *arg)
{
	char port[48], serial[128], num[16];
	int *v2 = arg;

	port_path(dev, port, sizeof port);
	serial_of(dev, d, serial, sizeof serial);
	if (sensor >= 0)
		snprintf(num, sizeof num, "%d", sensor);
	else
		snprintf(num, sizeof num, "-");
	printf("%s\t%03u\t%s\t%04x:%04x\t%s\t%s\n", num,
	    (unsigned)libusb_get_bus_number(dev), port, (unsigned)d->idVendor,
	    (unsigned)d->idProduct, serial, id->model);
	if (is_v2(d->idVendor, d->idProduct))
		(*v2)++;
	return 0;
}
#endif

#ifdef HAVE_LIBUSB
static int
count_v2(libusb_device *dev, const struct libusb_device_descriptor *d,
    const struct kinect_id *id, int sensor, void *arg)
{
	(void)dev;
	(void)id;
	(void)sensor;
	if (is_v2(d->idVendor, d->idProduct))
		(*(int *)arg)++;
	return 0;
}
#endif

/* Kinect v2 cameras on USB, found by their ids through libusb whatever
 * the OpenNI2 driver reports; 0 without libusb. */
static int
usb_v2_count(void)
{
	int v2 = 0;
#ifdef HAVE_LIBUSB
	libusb_context *ctx = NULL;

	if (for_each_kinect(&ctx, count_v2, &v2, 1) < 0)
		return 0;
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
usb_check_memory(int n)
{
	int v2;

	if (n < 2)
		return;
	v2 = usb_v2_count();
	warn_usbfs(v2 < n ? v2 : n);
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
	libusb_context *ctx = NULL;

	found = for_each_kinect(&ctx, list_one, &v2, 0);
	if (found < 0)
		return EXIT_DATA;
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

#ifdef HAVE_LIBUSB
struct reset_arg {
	long want;
	int done;
};

static int
reset_one(libusb_device *dev, const struct libusb_device_descriptor *d,
    const struct kinect_id *id, int sensor, void *arg)
{
	struct reset_arg *ra = arg;
	libusb_device_handle *h;
	char port[48];
	int rc;

	if (sensor != ra->want)
		return 0;
	port_path(dev, port, sizeof port);
	if ((rc = libusb_open(dev, &h)) != 0) {
		tool_error("sensor %ld (%s at %s): cannot open: %s", ra->want,
		    id->model, port, libusb_strerror(rc));
		return -1;
	}
	rc = libusb_reset_device(h);
	/* A device that re-enumerates after the reset reports NOT_FOUND. */
	if (rc != 0 && rc != LIBUSB_ERROR_NOT_FOUND) {
		tool_error("sensor %ld (%s at %s): reset failed: %s", ra->want,
		    id->model, port, libusb_strerror(rc));
		libusb_close(h);
		return -1;
	}
	libusb_close(h);
	printf("reset sensor %ld: %s at %s\n", ra->want, id->model, port);
	ra->done = 1;
	(void)d;
	return 0;
}
#endif

int
usb_reset(long n)
{
#ifdef HAVE_LIBUSB
	libusb_context *ctx = NULL;
	struct reset_arg ra = { n, 0 };
	int found = for_each_kinect(&ctx, reset_one, &ra, 0);

	if (found < 0)
		return EXIT_DATA;
	if (!ra.done) {
		tool_error("no Kinect sensor %ld on USB (see kcap --list)", n);
		return EXIT_DATA;
	}
	return close_stdout() < 0 ? EXIT_DATA : EXIT_SUCCESS;
#else
	tool_error("built without libusb: cannot reset sensor %ld", n);
	return EXIT_DATA;
#endif
}
