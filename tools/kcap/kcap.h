/* SPDX-License-Identifier: MIT */
/*
 * kcap.h - the parts of kcap(1): the two-sensor simulator (kcap-sim.c),
 * capture through NiTE2 (kcap-nite.c) and the USB functions (kcap-usb.c).
 */
#ifndef KSKEL_KCAP_H
#define KSKEL_KCAP_H

#include <stddef.h>
#include <stdint.h>

#include "ksk.h"

#define KCAP_MAX_SENSORS 2
#define KCAP_RATE 30.0

/*
 * Simulator.
 */
enum {
	SIM_LR_PUNCH,
	SIM_LR_STEP,
	SIM_LLRR_STEP,
	SIM_LLR_PUNCH1,
	SIM_LLR_PUNCH2,
	SIM_MOVEMENTS
};

typedef struct sim_opts {
	int movement;           /* SIM_* */
	int views;              /* 1 or 2 */
	uint64_t seed;
	double actor_scale;     /* 1 = 1750 mm tall */
	double jitter;          /* mm, s.d. of per-frame noise across the view */
	double depth_error;     /* mm, s.d. of per-frame noise along the view */
	double fold_rate;       /* fraction of frames with a folded knee or elbow */
	double swap_rate;       /* fraction of frames with the legs swapped */
	double loss_rate;       /* fraction of frames not tracked (spontaneous) */
	double drop_rate;       /* fraction of frames missing from a stream */
	double turn;            /* degrees: amplitude of an extra body turn */
	double floor_tilt;      /* degrees: error of the reported floor normal */
	double floor_offset;    /* mm: error of the reported floor height */
	double ts_jitter;       /* ms: host timestamps late by U(0, this) */
	double clock_offset;    /* ms: sensor 1's host clock minus sensor 0's */
} sim_opts;

typedef struct sim sim;

/* The index of movement NAME ("lr-punch" ...), or -1. */
int sim_movement(const char *name);
const char *sim_movement_name(int movement);
/* Fills O with the defaults: a decent recording (see kcap(1)). */
void sim_defaults(sim_opts *o);
/* NULL when out of memory. */
sim *sim_new(const sim_opts *o);
void sim_free(sim *s);
/* A new header for sensor VIEW's stream, or for the truth (VIEW -1);
 * NULL when out of memory. */
ksk_header *sim_header(const sim *s, int view);
/* Simulates the next instant: fills TRUTH (truth header) and F[v] for
 * each view, with PRESENT[v] = 0 where that sensor dropped the frame. */
void sim_next(sim *s, ksk_frame *truth, ksk_frame *f[], int present[]);

/*
 * Capture through NiTE2 (kcap-nite.c).
 */
enum { CAP_USER_FIRST = -1, CAP_USER_LARGEST = -2 };

typedef struct cap_opts {
	const char *nite;        /* --nite, or NULL */
	int nite_only;           /* let NiTE open the default device */
	int nsensors;
	const char *device[KCAP_MAX_SENSORS];   /* URI, index or .oni; NULL = next */
	int user;                /* CAP_USER_* or a user id */
	double seconds;          /* 0 = no limit */
	long frames;             /* 0 = no limit */
	int queue;               /* frames per sensor queue */
	float smoothing;         /* NiTE skeleton smoothing, <0 = leave */
	double speed;            /* playback speed of recordings, 0 = leave */
} cap_opts;

/* Captures from o->nsensors sensors into the files OUTNAME[] ("-" or NULL:
 * standard output, refused on a terminal unless FORCE).  Returns the exit
 * status, after a message when it is not 0. */
int cap_run(const cap_opts *o, const char *const outname[], int force);


/*
 * OpenNI2 URIs to sensors (kcap-uri.c): a driver may announce one sensor
 * under several URIs (libfreenect2: one per depth mode).
 */
/* The sensor's identity in URI: before '?', plus its serial if any. */
void kcap_uri_key(const char *uri, char *key, size_t size);
int kcap_uri_same_sensor(const char *a, const char *b);
/* The serial= or depth-size=WxH parameter of URI; 0 if it has none. */
int kcap_uri_serial(const char *uri, char *buf, size_t size);
int kcap_uri_depth_size(const char *uri, int *w, int *h);
/* Puts URI[i]'s sensor number in GROUP[i] (in order of first appearance)
 * and each sensor's first URI in FIRST[]; returns the number of sensors. */
int kcap_uri_group(const char *const uri[], int n, int group[], int first[]);
/* The URI to open for sensor G: its 640x480 depth mode, else the bare one. */
int kcap_uri_pick(const char *const uri[], int n, const int group[], int g);

/*
 * The clean stop on SIGINT and SIGTERM (kcap-stop.c): install the handlers
 * before opening any output, then poll.
 */
void kcap_stop_install(void);
int kcap_stop_requested(void);

/*
 * USB (kcap-usb.c).  Both return an exit status.
 */
int usb_list(void);
int usb_reset(long n);
/* Before capturing from N sensors: warns for each Kinect camera on USB
 * whose usbfs node this user cannot open (naming the udev rule), and when
 * N >= 2, libusb finds two or more Kinect v2 and usbfs_memory_mb is below
 * what they need. */
void usb_check(int n);
/* The number of Kinect cameras libusb finds (0 without libusb), with the
 * first one's model, USB id and port path in BUF when there is one. */
int usb_describe(char *buf, size_t size);
/* With OpenNI2: the folder its drivers are loaded from, and the next step
 * when it finds no device (one line, no final period). */
const char *oni_drivers_dir(void);
const char *oni_device_hint(void);

#endif
