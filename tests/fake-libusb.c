/* SPDX-License-Identifier: MIT */
/*
 * fake-libusb.c - a libusb test double for kcap: tests/kcap-fakeusb is
 * kcap's own sources linked with this file instead of libusb, so that
 * --list, --reset and the checks before a capture run over a scripted bus.
 * Only the functions kcap calls are here; OpenNI2's drivers, which load
 * the real libusb themselves, still get the real one (the program does
 * not export these symbols).
 *
 * KSKEL_FAKE_USB is the bus: devices separated by commas, each
 *
 *	VID:PID:BUS-PORT[.PORT...][:SERIAL[:ERROR]]
 *
 * in hexadecimal ids, e.g. 045e:02d8:2-1.1:012345678912:EACCES.  SERIAL
 * "-" means a device without a serial string; ERROR (EACCES, EBUSY or
 * ENODEV) is what libusb_open() fails with, as libusb reports a usbfs
 * node the user cannot open (LIBUSB_ERROR_ACCESS), one in use or one gone.
 * Unset or empty: no device.  Device addresses count from 2 per bus, in
 * the order given.  libusb_reset_device() answers LIBUSB_ERROR_NOT_FOUND,
 * as a Kinect does when it re-enumerates after the reset.
 *
 * KSKEL_FAKE_USBFS_MB is the text of
 * /sys/module/usbcore/parameters/usbfs_memory_mb (unset: the file is
 * missing): the program is linked with -Wl,--wrap=fopen, so kcap's own
 * fopen() comes here first.
 */
#include <config.h>

#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <libusb.h>

#define MAX_PORTS 7

struct libusb_device {
	uint16_t vid, pid;
	uint8_t bus, address;
	uint8_t ports[MAX_PORTS];
	int nports;
	char serial[64];        /* "" when none */
	int open_error;         /* LIBUSB_ERROR_*, or 0 */
};

struct libusb_context {
	struct libusb_device *dev;
	int n;
};

struct libusb_device_handle {
	struct libusb_device *dev;
};

static int
bad_entry(const char *e, size_t len)
{
	fprintf(stderr, "fake-libusb: KSKEL_FAKE_USB: bad device '%.*s'\n", (int)len, e);
	return LIBUSB_ERROR_INVALID_PARAM;
}

/* Parses one device of KSKEL_FAKE_USB (E, LEN bytes) into D. */
static int
parse_device(const char *e, size_t len, struct libusb_device *d)
{
	char buf[256], *f[5], *p, *end;
	unsigned long v;
	int nf = 0;

	if (len >= sizeof buf)
		return bad_entry(e, len);
	memcpy(buf, e, len);
	buf[len] = '\0';
	for (p = buf; nf < 5; nf++) {
		f[nf] = p;
		if ((p = strchr(p, ':')) == NULL) {
			nf++;
			break;
		}
		*p++ = '\0';
	}
	if (nf < 3 || p != NULL)
		return bad_entry(e, len);
	memset(d, 0, sizeof *d);
	d->vid = (uint16_t)strtoul(f[0], &end, 16);
	if (*f[0] == '\0' || *end != '\0')
		return bad_entry(e, len);
	d->pid = (uint16_t)strtoul(f[1], &end, 16);
	if (*f[1] == '\0' || *end != '\0')
		return bad_entry(e, len);
	v = strtoul(f[2], &end, 10);
	if (end == f[2] || v < 1 || v > 255 || *end != '-')
		return bad_entry(e, len);
	d->bus = (uint8_t)v;
	for (p = end + 1;; p = end + 1) {
		v = strtoul(p, &end, 10);
		if (end == p || v < 1 || v > 255 || d->nports == MAX_PORTS)
			return bad_entry(e, len);
		d->ports[d->nports++] = (uint8_t)v;
		if (*end == '\0')
			break;
		if (*end != '.')
			return bad_entry(e, len);
	}
	if (nf > 3 && strcmp(f[3], "-") != 0)
		snprintf(d->serial, sizeof d->serial, "%s", f[3]);
	if (nf > 4) {
		if (strcmp(f[4], "EACCES") == 0)
			d->open_error = LIBUSB_ERROR_ACCESS;
		else if (strcmp(f[4], "EBUSY") == 0)
			d->open_error = LIBUSB_ERROR_BUSY;
		else if (strcmp(f[4], "ENODEV") == 0)
			d->open_error = LIBUSB_ERROR_NO_DEVICE;
		else
			return bad_entry(e, len);
	}
	return 0;
}

int
libusb_init(libusb_context **ctx)
{
	const char *bus = getenv("KSKEL_FAKE_USB"), *p, *comma;
	libusb_context *c = calloc(1, sizeof *c);
	size_t max = 1;
	int i, j, rc;

	if (c == NULL)
		return LIBUSB_ERROR_NO_MEM;
	if (bus == NULL)
		bus = "";
	for (p = bus; *p != '\0'; p++)
		max += *p == ',';
	if ((c->dev = calloc(max, sizeof *c->dev)) == NULL) {
		free(c);
		return LIBUSB_ERROR_NO_MEM;
	}
	for (p = bus; *p != '\0'; p = *comma != '\0' ? comma + 1 : comma) {
		comma = p + strcspn(p, ",");
		if ((rc = parse_device(p, (size_t)(comma - p), &c->dev[c->n])) != 0) {
			free(c->dev);
			free(c);
			return rc;
		}
		c->n++;
	}
	for (i = 0; i < c->n; i++) {
		c->dev[i].address = 2;
		for (j = 0; j < i; j++)
			if (c->dev[j].bus == c->dev[i].bus)
				c->dev[i].address++;
	}
	*ctx = c;
	return 0;
}

void
libusb_exit(libusb_context *ctx)
{
	if (ctx == NULL)
		return;
	free(ctx->dev);
	free(ctx);
}

ssize_t
libusb_get_device_list(libusb_context *ctx, libusb_device ***list)
{
	int i;

	if ((*list = calloc((size_t)ctx->n + 1, sizeof **list)) == NULL)
		return LIBUSB_ERROR_NO_MEM;
	for (i = 0; i < ctx->n; i++)
		(*list)[i] = &ctx->dev[i];
	return ctx->n;
}

/* The devices belong to their context. */
void
libusb_free_device_list(libusb_device **list, int unref_devices)
{
	(void)unref_devices;
	free(list);
}

int
libusb_get_device_descriptor(libusb_device *dev, struct libusb_device_descriptor *d)
{
	memset(d, 0, sizeof *d);
	d->bLength = LIBUSB_DT_DEVICE_SIZE;
	d->bDescriptorType = LIBUSB_DT_DEVICE;
	d->bcdUSB = 0x0300;
	d->idVendor = dev->vid;
	d->idProduct = dev->pid;
	d->iSerialNumber = dev->serial[0] != '\0' ? 3 : 0;
	d->bNumConfigurations = 1;
	return 0;
}

uint8_t
libusb_get_bus_number(libusb_device *dev)
{
	return dev->bus;
}

uint8_t
libusb_get_device_address(libusb_device *dev)
{
	return dev->address;
}

int
libusb_get_port_numbers(libusb_device *dev, uint8_t *ports, int len)
{
	if (len < dev->nports)
		return LIBUSB_ERROR_OVERFLOW;
	memcpy(ports, dev->ports, (size_t)dev->nports);
	return dev->nports;
}

int
libusb_open(libusb_device *dev, libusb_device_handle **h)
{
	if (dev->open_error != 0)
		return dev->open_error;
	if ((*h = calloc(1, sizeof **h)) == NULL)
		return LIBUSB_ERROR_NO_MEM;
	(*h)->dev = dev;
	return 0;
}

void
libusb_close(libusb_device_handle *h)
{
	free(h);
}

int
libusb_get_string_descriptor_ascii(libusb_device_handle *h, uint8_t index,
    unsigned char *data, int length)
{
	int n;

	if (index != 3 || h->dev->serial[0] == '\0')
		return LIBUSB_ERROR_INVALID_PARAM;
	n = (int)strlen(h->dev->serial);
	if (n > length)
		n = length;
	memcpy(data, h->dev->serial, (size_t)n);
	return n;
}

int
libusb_reset_device(libusb_device_handle *h)
{
	(void)h;
	return LIBUSB_ERROR_NOT_FOUND;
}

/* libusb's own words for its errors: the messages are then what a user
 * of the real library reads. */
const char *
libusb_strerror(int code)
{
	static const char *(*real)(int);
	void *lib;

	if (real == NULL && (lib = dlopen("libusb-1.0.so.0", RTLD_NOW | RTLD_LOCAL)) != NULL)
		*(void **)&real = dlsym(lib, "libusb_strerror");
	return real != NULL ? real(code) : "fake-libusb: no libusb-1.0.so.0 for its messages";
}

FILE *__real_fopen(const char *path, const char *mode);
FILE *__wrap_fopen(const char *path, const char *mode);

FILE *
__wrap_fopen(const char *path, const char *mode)
{
	const char *mb;

	if (strcmp(path, "/sys/module/usbcore/parameters/usbfs_memory_mb") != 0)
		return __real_fopen(path, mode);
	if ((mb = getenv("KSKEL_FAKE_USBFS_MB")) == NULL) {
		errno = ENOENT;
		return NULL;
	}
	return fmemopen((void *)mb, strlen(mb), "r");
}
