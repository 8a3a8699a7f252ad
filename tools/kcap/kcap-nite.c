/* SPDX-License-Identifier: MIT */
/*
 * kcap-nite.c - capture through the NiTE2 user tracker, loaded at run time.
 *
 * One reader thread per sensor reads NiTE's frames, converts them and puts
 * them, stamped with the host clock, into that sensor's bounded queue; the
 * main thread writes the queues out.  A full queue drops the new frame and
 * counts it.  SIGINT and SIGTERM only set a flag: the readers stop, the
 * queues are drained and every stream is closed with its end marker.
 */
#include <config.h>

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#ifdef HAVE_OPENNI2
#include "oni-capi.h"
#endif

#include "ksk.h"
#include "common.h"
#include "kcap.h"
#include "nite2.h"
#include "kcap-device.h"

/* The next step after any failure to find NiTE2. */
#define NITE_HINT "NiTE 2.2 for Linux x64 (NiTE-Linux-x64-2.2, not free software, " \
	"not in Debian) must be unpacked and its Redist folder given with --nite or " \
	"KSKEL_NITE2 (see kcap(1), HARDWARE SETUP); kcap --sim needs no sensor or NiTE2"

/* Seconds without a frame after OpenNI2 reports the end of a recording
 * before its sensor is taken as done (OniFile reports the end as soon as it
 * has sent the last frame, which may still be on its way). */
#define EOF_IDLE 0.5
/* Seconds an .oni device is kept open at least; see close_all(). */
#define PLAYER_SETTLE 0.2
/* Seconds a reader may take to notice the end before it is left behind. */
#define JOIN_WAIT 2
#define STATUS_EVERY 0.5
#define FLUSH_EVERY 0.2

static struct nite_api {
	void *dl;
	char lib[4096];
	char dir[4096];
	nite_initialize_fn initialize;
	nite_shutdown_fn shutdown;
	nite_init_tracker_fn init_tracker;
	nite_init_tracker_by_device_fn init_tracker_by_device;
	nite_shutdown_tracker_fn shutdown_tracker;
	nite_start_skeleton_fn start_skeleton;
	nite_stop_skeleton_fn stop_skeleton;
	nite_set_smoothing_fn set_smoothing;
	nite_read_frame_fn read_frame;
	nite_release_frame_fn release_frame;
} api;

typedef struct sensor {
	int id;
	char device[512];
	NiteUserTrackerHandle ut;
	int have_ut;
	void *cppdev;           /* the openni::Device handed to NiTE2 */
#ifdef HAVE_OPENNI2
	OniDeviceHandle dev;
#endif
	int have_dev;
	int recording;          /* an .oni file played once */
	double opened_at;       /* tool_now() when the device was opened */
	int eof;                /* OpenNI2 said the recording ended (under lock) */
	double last_at;         /* tool_now() of the last frame queued (under lock) */
	int user_pref;
	int follow;             /* user being followed, 0 = none */
	long limit;             /* frames to read, 0 = no limit */
	pthread_t thread;
	int started;
	/* The reader's scratch frame. */
	ksk_frame scratch;
	/* Shared with the writer under the lock. */
	ksk_frame *ring;
	int cap, head, count;
	long nread, dropped, written;
	long lost;              /* gaps in the tracker's frame index */
	int64_t last_index;
	int ended, end_status, exited;
	int cur_user, cur_state;
	/* Writer side. */
	tool_out *out;
	ksk_writer *w;
	double fps;
	long fps_n;
	double fps_t;
	long unflushed;
	double flushed_at;
} sensor;

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t wake = PTHREAD_COND_INITIALIZER;
static volatile int stopping;   /* under lock */

static int64_t
host_now_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int
is_dir(const char *p)
{
	struct stat st;

	return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

/*
 * Loads NiTE2: the library from --nite, $KSKEL_NITE2 or $NITE2_REDIST64
 * (a file or a folder), else from the search path; its folder is where
 * NiTE looks for NiTE.ini and its data.  Returns 0 or -1 after a message.
 */
static int
nite_load(const char *opt)
{
	const char *p = opt;
	int searched = 0;
	Dl_info info;
	char *slash;
	void *first = NULL;

	if (p == NULL || *p == '\0')
		p = getenv("KSKEL_NITE2");
	if (p == NULL || *p == '\0')
		p = getenv("NITE2_REDIST64");
	if (p == NULL || *p == '\0') {
		snprintf(api.lib, sizeof api.lib, "libNiTE2.so");
		searched = 1;
	} else if (is_dir(p)) {
		snprintf(api.lib, sizeof api.lib, "%s/libNiTE2.so", p);
		if (access(api.lib, F_OK) != 0) {
			tool_error("no libNiTE2.so in the folder '%s'; %s", p, NITE_HINT);
			return -1;
		}
	} else if (access(p, F_OK) != 0) {
		/* Neither a folder nor a file: say so, not "cannot load". */
		tool_error("%s: %s; %s", p, strerror(errno), NITE_HINT);
		return -1;
	} else
		snprintf(api.lib, sizeof api.lib, "%s", p);
	/* NiTE2 needs OpenNI2's symbols; a failure here shows up below. */
	dlopen("libOpenNI2.so.0", RTLD_NOW | RTLD_GLOBAL);
	dlerror();
	api.dl = dlopen(api.lib, RTLD_NOW | RTLD_LOCAL);
	if (api.dl == NULL) {
		if (searched)
			tool_error("cannot load NiTE2 (%s; searched --nite, KSKEL_NITE2, "
			    "NITE2_REDIST64 and the library path); %s", dlerror(), NITE_HINT);
		else
			tool_error("cannot load NiTE2 from '%s': %s; %s", api.lib, dlerror(),
			    NITE_HINT);
		return -1;
	}
#define SYM(field, name) do { \
		void *sym_ = dlsym(api.dl, name); \
		if (sym_ == NULL) { \
			tool_error("'%s' is not NiTE2: no symbol '%s'; %s", api.lib, name, \
			    NITE_HINT); \
			return -1; \
		} \
		memcpy(&api.field, &sym_, sizeof sym_); \
		if (first == NULL) \
			first = sym_; \
	} while (0)
	SYM(initialize, "niteInitialize");
	SYM(shutdown, "niteShutdown");
	SYM(init_tracker, "niteInitializeUserTracker");
	SYM(init_tracker_by_device, "niteInitializeUserTrackerByDevice");
	SYM(shutdown_tracker, "niteShutdownUserTracker");
	SYM(start_skeleton, "niteStartSkeletonTracking");
	SYM(stop_skeleton, "niteStopSkeletonTracking");
	SYM(set_smoothing, "niteSetSkeletonSmoothing");
	SYM(read_frame, "niteReadUserTrackerFrame");
	SYM(release_frame, "niteUserTrackerFrameRelease");
#undef SYM
	/* The folder of the library actually loaded. */
	if (dladdr(first, &info) != 0 && info.dli_fname != NULL)
		snprintf(api.dir, sizeof api.dir, "%s", info.dli_fname);
	else
		snprintf(api.dir, sizeof api.dir, "%s", api.lib);
	if ((slash = strrchr(api.dir, '/')) != NULL)
		*slash = '\0';
	else
		snprintf(api.dir, sizeof api.dir, ".");
	return 0;
}

/* Enters NiTE's folder, remembering the working directory in *SAVED. */
static int
enter_nite_dir(int *saved)
{
	*saved = open(".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (*saved < 0) {
		tool_syserror("cannot open the working directory");
		return -1;
	}
	if (chdir(api.dir) != 0) {
		tool_syserror("%s", api.dir);
		close(*saved);
		return -1;
	}
	return 0;
}

static int
leave_nite_dir(int saved)
{
	int rc = fchdir(saved);

	close(saved);
	if (rc != 0) {
		tool_syserror("cannot return to the working directory");
		return -1;
	}
	return 0;
}

static int
state_of(const NiteUserData *u)
{
	if (u->state & NITE_USER_STATE_LOST)
		return KSK_STATE_LOST;
	switch (u->skeleton.state) {
	case NITE_SKELETON_NONE:
		return KSK_STATE_NONE;
	case NITE_SKELETON_TRACKED:
		return KSK_STATE_TRACKED;
	default:
		return KSK_STATE_CALIBRATING;
	}
}

static double
bbox_volume(const NiteUserData *u)
{
	const NiteBoundingBox *b = &u->boundingBox;

	return fabs((double)(b->max.x - b->min.x) * (b->max.y - b->min.y)
	    * (b->max.z - b->min.z));
}

/* The user to follow in NF, or NULL. */
static const NiteUserData *
pick_user(sensor *s, const NiteUserTrackerFrame *nf)
{
	const NiteUserData *best = NULL, *u;
	int i, n = nf->userCount;

	if (n <= 0 || nf->pUser == NULL)
		return NULL;
	if (s->user_pref > 0) {
		for (i = 0; i < n; i++)
			if (nf->pUser[i].id == s->user_pref)
				return &nf->pUser[i];
		return NULL;
	}
	if (s->user_pref == CAP_USER_LARGEST) {
		for (i = 0; i < n; i++) {
			u = &nf->pUser[i];
			if (u->state & NITE_USER_STATE_LOST)
				continue;
			if (best == NULL
			    || (state_of(u) == KSK_STATE_TRACKED) > (state_of(best) == KSK_STATE_TRACKED)
			    || ((state_of(u) == KSK_STATE_TRACKED) == (state_of(best) == KSK_STATE_TRACKED)
				&& bbox_volume(u) > bbox_volume(best)))
				best = u;
		}
		return best;
	}
	/* First tracked: keep following a user until it is lost. */
	for (i = 0; i < n; i++)
		if (nf->pUser[i].id == s->follow && state_of(&nf->pUser[i]) == KSK_STATE_TRACKED)
			return &nf->pUser[i];
	for (i = 0; i < n; i++)
		if (state_of(&nf->pUser[i]) == KSK_STATE_TRACKED)
			return &nf->pUser[i];
	for (i = 0; i < n; i++)
		if (nf->pUser[i].id == s->follow)
			return &nf->pUser[i];
	for (i = 0; i < n; i++)
		if (!(nf->pUser[i].state & NITE_USER_STATE_LOST))
			return &nf->pUser[i];
	return NULL;
}

/* NiTE's frame NF into F (camera space, mm). */
static void
convert(sensor *s, const NiteUserTrackerFrame *nf, ksk_frame *f)
{
	ksk_view *v = &f->view[0];
	const NiteUserData *u;
	double nx, ny, nz, n, sum = 0.0;
	int j;

	for (j = 0; j < nf->userCount && nf->pUser != NULL; j++)
		if (nf->pUser[j].state & NITE_USER_STATE_NEW)
			api.start_skeleton(s->ut, nf->pUser[j].id);
	u = pick_user(s, nf);
	f->index = nf->frameIndex;
	f->device_us = (int64_t)nf->timestamp;
	v->state = u != NULL ? state_of(u) : KSK_STATE_NONE;
	v->user = u != NULL && u->id > 0 ? (uint32_t)u->id : 0;
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		if (v->state == KSK_STATE_TRACKED) {
			const NiteSkeletonJoint *jt = &u->skeleton.joints[j];

			v->joint[j][0] = jt->position.x;
			v->joint[j][1] = jt->position.y;
			v->joint[j][2] = jt->position.z;
			v->conf[j] = jt->positionConfidence;
			sum += jt->positionConfidence;
		} else {
			v->joint[j][0] = v->joint[j][1] = v->joint[j][2] = 0.0f;
			v->conf[j] = 0.0f;
		}
	}
	v->avg_conf = (float)(sum / KSK_NITE_JOINTS);
	nx = nf->floor.normal.x;
	ny = nf->floor.normal.y;
	nz = nf->floor.normal.z;
	n = sqrt(nx * nx + ny * ny + nz * nz);
	if (n > 0.0 && isfinite(n)) {
		if (ny < 0.0)
			n = -n;         /* the normal points up */
		nx /= n;
		ny /= n;
		nz /= n;
		v->floor[0] = (float)nx;
		v->floor[1] = (float)ny;
		v->floor[2] = (float)nz;
		v->floor[3] = (float)-(nx * nf->floor.point.x + ny * nf->floor.point.y
		    + nz * nf->floor.point.z);
		v->floor_conf = nf->floorConfidence;
	} else {
		v->floor[0] = 0.0f;
		v->floor[1] = 1.0f;
		v->floor[2] = 0.0f;
		v->floor[3] = 0.0f;
		v->floor_conf = 0.0f;
	}
	if (u != NULL && v->state == KSK_STATE_TRACKED)
		s->follow = u->id;
	else if (u == NULL || (u->state & NITE_USER_STATE_LOST))
		s->follow = 0;
}

static void *
reader(void *arg)
{
	sensor *s = arg;
	NiteUserTrackerFrame *nf;
	NiteStatus st;
	int stop;

	for (;;) {
		pthread_mutex_lock(&lock);
		stop = stopping;
		pthread_mutex_unlock(&lock);
		if (stop)
			break;
		st = api.read_frame(s->ut, &nf);
		if (st != NITE_STATUS_OK || nf == NULL) {
			pthread_mutex_lock(&lock);
			s->ended = 1;
			s->end_status = st != NITE_STATUS_OK ? st : NITE_STATUS_ERROR;
			pthread_cond_broadcast(&wake);
			pthread_mutex_unlock(&lock);
			break;
		}
		convert(s, nf, &s->scratch);
		api.release_frame(s->ut, nf);
		s->scratch.host_us = host_now_us();
		pthread_mutex_lock(&lock);
		if (s->count == s->cap)
			s->dropped++;
		else {
			s->ring[(s->head + s->count) % s->cap] = s->scratch;
			s->count++;
		}
		/* Frames the driver or OpenNI2 lost before the tracker saw them
		 * (OpenNI2 keeps only the newest frame of a stream). */
		if (s->nread > 0 && s->scratch.index > s->last_index + 1)
			s->lost += s->scratch.index - s->last_index - 1;
		s->last_index = s->scratch.index;
		s->nread++;
		s->last_at = tool_now();
		s->cur_user = (int)s->scratch.view[0].user;
		s->cur_state = s->scratch.view[0].state;
		if (s->limit > 0 && s->nread >= s->limit)
			s->ended = 1;
		stop = s->ended;
		pthread_cond_broadcast(&wake);
		pthread_mutex_unlock(&lock);
		if (stop)
			break;
	}
	pthread_mutex_lock(&lock);
	s->exited = 1;
	pthread_cond_broadcast(&wake);
	pthread_mutex_unlock(&lock);
	return NULL;
}

static const char *
state_name(int st)
{
	switch (st) {
	case KSK_STATE_TRACKED: return "tracked";
	case KSK_STATE_CALIBRATING: return "calibrating";
	case KSK_STATE_LOST: return "lost";
	default: return "not tracked";
	}
}

/* The live status line (stderr is a terminal); under the lock. */
static void
show_status(sensor *sv, int n, double now)
{
	char line[512];
	size_t len = 0;
	int i;

	for (i = 0; i < n; i++) {
		sensor *s = &sv[i];
		double dt = now - s->fps_t;

		if (dt >= 1.0) {
			s->fps = (s->nread - s->fps_n) / dt;
			s->fps_n = s->nread;
			s->fps_t = now;
		}
		char who[48];

		if (s->cur_user > 0)
			snprintf(who, sizeof who, "user %d %s", s->cur_user, state_name(s->cur_state));
		else
			snprintf(who, sizeof who, "no user");
		len += (size_t)snprintf(line + len, sizeof line - len,
		    "%ssensor %d: %.1f fps, %s, %ld dropped, queue %d",
		    i > 0 ? " | " : "", s->id, s->fps, who, s->dropped, s->count);
		if (len >= sizeof line)
			len = sizeof line - 1;
	}
	/* A progress line, rewritten in place; not a message. */
	fprintf(stderr, "\r%s: %s\033[K", progname, line);
	fflush(stderr);
}

/*
 * Why niteInitializeUserTracker*() failed, as far as can be told from
 * outside, and what to do next.  The working directory is NiTE's folder.
 */
static void
tracker_failed(const sensor *s, int st, int nite_only)
{
	struct stat sb;

	if (stat("NiTE2/s.dat", &sb) != 0)
		tool_error("sensor %d: cannot start the NiTE2 user tracker (status %d): "
		    "no data file '%s/NiTE2/s.dat'; unpack NiTE 2.2's whole Redist folder, "
		    "with NiTE.ini and NiTE2/, and give that folder", s->id, st, api.dir);
	else if (nite_only)
		tool_error("sensor %d: NiTE2 found no device to track (status %d); is a "
		    "Kinect attached with its OpenNI2 driver? see kcap --list, or give a "
		    "device or .oni recording with -d", s->id, st);
	else
		tool_error("sensor %d: NiTE2 would not track '%s' (status %d); NiTE 2.2 "
		    "tracks only a Kinect with 640x480 depth and a complete NiTE2/ data "
		    "folder in '%s' (see kcap(1), HARDWARE SETUP)", s->id, s->device, st,
		    api.dir);
}

static ksk_header *
capture_header(const sensor *s)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	char buf[32];

	if (h == NULL)
		return NULL;
	snprintf(buf, sizeof buf, "%d", s->id);
	if (ksk_header_set_nite_joints(h) != KSK_OK
	    || ksk_header_set_space(h, KSK_SPACE_CAMERA) != KSK_OK
	    || ksk_header_set_fields(h, KSK_F_ALL) != KSK_OK
	    || ksk_header_set_rate(h, KCAP_RATE) != KSK_OK
	    || ksk_header_set_meta(h, "kcap.sensor", buf) != KSK_OK
	    || ksk_header_set_meta(h, "kcap.device", s->device) != KSK_OK
	    || ksk_header_set_meta(h, "kcap.nite", api.lib) != KSK_OK) {
		ksk_header_free(h);
		return NULL;
	}
	return h;
}

#ifdef HAVE_OPENNI2
/* OpenNI2's last error on one line, without its surrounding newlines. */
static const char *
oni_error(void)
{
	static char buf[512];
	const char *e = oniGetExtendedError();
	size_t i, n = 0;

	if (e == NULL)
		e = "";
	for (i = 0; e[i] != '\0' && n + 3 < sizeof buf; i++) {
		if ((unsigned char)e[i] < 0x20) {
			if (n > 0 && buf[n - 1] != ' ' && e[i + 1] != '\0') {
				buf[n++] = ';';
				buf[n++] = ' ';
			}
		} else
			buf[n++] = e[i];
	}
	while (n > 0 && (buf[n - 1] == ' ' || buf[n - 1] == ';'))
		n--;
	buf[n] = '\0';
	return n > 0 ? buf : "unknown error";
}

static sensor *cb_sv;          /* the sensors, for the device callback */
static int cb_n;

/* OpenNI2's device state callback: notes the end of a recording. */
static void ONI_CALLBACK_TYPE
on_device_state(const OniDeviceInfo *info, OniDeviceState state, void *cookie)
{
	int i;

	(void)cookie;
	if (state != ONI_DEVICE_STATE_EOF || info == NULL)
		return;
	pthread_mutex_lock(&lock);
	for (i = 0; i < cb_n; i++)
		if (cb_sv[i].recording && strcmp(cb_sv[i].device, info->uri) == 0)
			cb_sv[i].eof = 1;
	pthread_cond_broadcast(&wake);
	pthread_mutex_unlock(&lock);
}

/*
 * Opens sensor S's device through OpenNI2: WANT is a URI or .oni file, or
 * an index among the physical sensors OpenNI2 lists (IDX when WANT is
 * NULL); a driver may list one sensor under several URIs (kcap-uri.c).
 * SV[0..S->id-1] are the sensors already open: one is never opened twice.
 */
static int
open_device(sensor *sv, sensor *s, const char *want, int idx, double speed)
{
	OniDeviceInfo *list = NULL;
	OniBool no = 0;
	char *end = NULL;
	long k = idx;
	int n = 0, i, ng = 0, rc = 0;
	char usb[128];

	if (oniGetDeviceList(&list, &n) != ONI_STATUS_OK) {
		tool_error("OpenNI2: %s", oni_error());
		return -1;
	}
	if (want != NULL)
		k = strtol(want, &end, 10);
	if (want == NULL || (*want != '\0' && *end == '\0')) {
		const char **uri = calloc((size_t)n + 1, sizeof *uri);
		int *group = calloc((size_t)n + 1, sizeof *group);
		int *first = calloc((size_t)n + 1, sizeof *first);

		if (uri == NULL || group == NULL || first == NULL) {
			tool_error("out of memory");
			rc = -1;
		} else {
			for (i = 0; i < n; i++)
				uri[i] = list[i].uri;
			ng = kcap_uri_group(uri, n, group, first);
			if (k < 0 || k >= ng) {
				if (ng == 0 && usb_describe(usb, sizeof usb) > 0)
					tool_error("sensor %d: no OpenNI2 device %ld: OpenNI2 found "
					    "no device, though libusb sees a %s; %s", s->id, k, usb,
					    oni_device_hint());
				else if (ng == 0)
					tool_error("sensor %d: no OpenNI2 device %ld: OpenNI2 found "
					    "no device; %s", s->id, k, oni_device_hint());
				else
					tool_error("sensor %d: no OpenNI2 device %ld: OpenNI2 found "
					    "%d sensor%s (see kcap --list)", s->id, k, ng,
					    ng == 1 ? "" : "s");
				rc = -1;
			} else
				snprintf(s->device, sizeof s->device, "%s",
				    uri[kcap_uri_pick(uri, n, group, (int)k)]);
		}
		free(uri);
		free(group);
		free(first);
	} else
		snprintf(s->device, sizeof s->device, "%s", want);
	oniReleaseDeviceList(list);
	if (rc < 0)
		return -1;
	for (i = 0; i < s->id; i++)
		if (kcap_uri_same_sensor(sv[i].device, s->device)) {
			tool_error("sensor %d: '%s' is sensor %d's device '%s' again; give "
			    "two different sensors (see kcap --list)", s->id, s->device, i,
			    sv[i].device);
			return -1;
		}
	if (oniDeviceOpen(s->device, &s->dev) != ONI_STATUS_OK) {
		if (strstr(s->device, "://") == NULL && access(s->device, F_OK) != 0)
			tool_error("sensor %d: %s: %s; give an .oni recording, a device index "
			    "or a URI of kcap --list", s->id, s->device, strerror(errno));
		else
			tool_error("sensor %d: cannot open '%s': %s; see kcap --list",
			    s->id, s->device, oni_error());
		return -1;
	}
	s->have_dev = 1;
	s->opened_at = tool_now();
	/* A recording: play it once and end with it.  Its end is OpenNI2's
	 * EOF state (on_device_state()): Debian's OniFile reports 0 for the
	 * stream's NUMBER_OF_FRAMES, and a probe stream made only to ask
	 * sometimes crashed OniFile's player thread at close. */
	if (oniDeviceIsPropertySupported(s->dev, ONI_DEVICE_PROPERTY_PLAYBACK_REPEAT_ENABLED)) {
		float sp = (float)speed;

		s->recording = 1;
		oniDeviceSetProperty(s->dev, ONI_DEVICE_PROPERTY_PLAYBACK_REPEAT_ENABLED,
		    &no, (int)sizeof no);
		if (speed > 0.0 && oniDeviceSetProperty(s->dev, ONI_DEVICE_PROPERTY_PLAYBACK_SPEED,
		    &sp, (int)sizeof sp) != ONI_STATUS_OK) {
			tool_error("sensor %d: %s: cannot set the playback speed: %s",
			    s->id, s->device, oni_error());
			return -1;
		}
	}
	/* NiTE2 takes a C++ openni::Device, built by OpenNI2's own header. */
	if ((s->cppdev = kcap_cpp_device_new(s->dev)) == NULL) {
		tool_error("sensor %d: cannot make an openni::Device for '%s' (out of "
		    "memory, or OpenNI.h's layout is not NiTE 2.2's)", s->id, s->device);
		return -1;
	}
	return 0;
}
#endif

static void
close_all(sensor *sv, int n, int nite_up, int oni_up)
{
	int i;

	for (i = 0; i < n; i++)
		if (sv[i].have_ut)
			api.shutdown_tracker(sv[i].ut);
	if (nite_up)
		api.shutdown();
#ifdef HAVE_OPENNI2
	for (i = 0; i < n; i++) {
		if (sv[i].cppdev != NULL)
			kcap_cpp_device_free(sv[i].cppdev);
		sv[i].cppdev = NULL;
		if (sv[i].have_dev && sv[i].recording) {
			/* Debian's OniFile crashes (SIGSEGV, about one time in
			 * three) when a recording is closed right after it was
			 * opened, before its player thread has settled; 0.1 s
			 * after the open it does not (open, close, shutdown in a
			 * loop).  Only failed starts close that early. */
			double left = PLAYER_SETTLE - (tool_now() - sv[i].opened_at);

			if (left > 0) {
				struct timespec ts = { 0, (long)(left * 1e9) };

				nanosleep(&ts, NULL);
			}
		}
		if (sv[i].have_dev)
			oniDeviceClose(sv[i].dev);
	}
	if (oni_up)
		oniShutdown();
#else
	(void)oni_up;
#endif
}

/* Moves the frames queued for S to its writer; under the lock on entry
 * and exit, released while writing. */
static int
drain(sensor *s, ksk_frame *f)
{
	while (s->count > 0) {
		*f = s->ring[s->head];
		s->head = (s->head + 1) % s->cap;
		s->count--;
		pthread_mutex_unlock(&lock);
		if (tool_writer_put(s->w, s->out, f) < 0) {
			pthread_mutex_lock(&lock);
			return -1;
		}
		pthread_mutex_lock(&lock);
		s->written++;
		s->unflushed++;
	}
	return 0;
}

/* Flushes streams with frames older than FLUSH_EVERY, so that a reader at
 * the end of a pipe sees them even when the tracker pauses. */
static int
flush_idle(sensor *sv, int n, double now)
{
	int i, rc = 0;

	for (i = 0; i < n; i++) {
		sensor *s = &sv[i];

		if (s->unflushed == 0 || now - s->flushed_at < FLUSH_EVERY)
			continue;
		if (ksk_writer_flush(s->w) != KSK_OK) {
			tool_writer_error(tool_out_name(s->out), s->w);
			rc = -1;
		}
		s->unflushed = 0;
		s->flushed_at = now;
	}
	return rc;
}

/* Allocates each sensor's queue and opens its output, OUTNAME[i].
 * Returns an exit status, after a message when it is not 0. */
static int
cap_outputs(sensor *sv, const cap_opts *o, const char *const outname[], int force)
{
	int ost;
	int i;

	for (i = 0; i < o->nsensors; i++) {
		sensor *s = &sv[i];

		s->id = i;
		s->user_pref = o->user;
		s->limit = o->frames;
		s->cap = o->queue;
		s->ring = calloc((size_t)s->cap, sizeof *s->ring);
		if (s->ring == NULL) {
			tool_error("out of memory");
			return EXIT_DATA;
		}
		if ((ost = tool_out_create(&s->out, outname[i], 1, force)) != 0)
			return ost;
	}
	return EXIT_SUCCESS;
}

#ifdef HAVE_OPENNI2
/* Starts OpenNI2 (setting *ONI_UP) and opens each sensor's device.
 * Returns 0, or -1 after a message. */
static int
cap_devices(sensor *sv, const cap_opts *o, int *oni_up)
{
	static OniDeviceCallbacks cbs;
	OniCallbackHandle cbh;
	int i;

	if (oniInitialize(ONI_API_VERSION) != ONI_STATUS_OK) {
		tool_error("OpenNI2: %s", oni_error());
		return -1;
	}
	*oni_up = 1;
	cb_sv = sv;
	cb_n = o->nsensors;
	cbs.deviceStateChanged = on_device_state;
	oniRegisterDeviceCallbacks(&cbs, NULL, &cbh);
	/* From libusb, before any sensor is opened: the driver may not
	 * fill in the USB ids. */
	usb_check(o->nsensors);
	for (i = 0; i < o->nsensors; i++)
		if (open_device(sv, &sv[i], o->device[i], i, o->speed) < 0)
			return -1;
	return 0;
}
#endif

/* Starts NiTE2 (setting *NITE_UP) and one user tracker per sensor.
 * Returns 0, or -1 after a message. */
static int
cap_trackers(sensor *sv, const cap_opts *o, int *nite_up)
{
	int i, saved;

	/* NiTE reads NiTE.ini and its data folder relative to the working
	 * directory. */
	if (enter_nite_dir(&saved) < 0)
		return -1;
	if (api.initialize() != NITE_STATUS_OK) {
		tool_error("%s: niteInitialize failed", api.lib);
		leave_nite_dir(saved);
		return -1;
	}
	*nite_up = 1;
	for (i = 0; i < o->nsensors; i++) {
		sensor *s = &sv[i];
		NiteStatus st = o->nite_only ? api.init_tracker(&s->ut)
		    : api.init_tracker_by_device(s->cppdev, &s->ut);

		if (st != NITE_STATUS_OK) {
			tracker_failed(s, (int)st, o->nite_only);
			leave_nite_dir(saved);
			return -1;
		}
		s->have_ut = 1;
		if (o->smoothing >= 0.0f)
			api.set_smoothing(s->ut, o->smoothing);
	}
	return leave_nite_dir(saved);
}

/* Opens each sensor's stream writer, and WF, the frame the queues are
 * written through.  Returns 0, or -1 after a message. */
static int
cap_writers(sensor *sv, int n, ksk_frame *wf)
{
	int i;

	for (i = 0; i < n; i++) {
		ksk_header *h = capture_header(&sv[i]);

		if (h == NULL) {
			tool_error("out of memory");
			return -1;
		}
		ksk_frame_init(&sv[i].scratch, h);
		sv[i].w = tool_writer_open(sv[i].out, h, 0);
		ksk_header_free(h);
		if (sv[i].w == NULL)
			return -1;
	}
	ksk_frame_init(wf, ksk_writer_header(sv[0].w));
	return 0;
}

/* Starts the reader threads at *T0 (tool_now()).  Returns an exit status,
 * after a message when it is not 0. */
static int
cap_readers(sensor *sv, int n, double *t0)
{
	sigset_t block, old;
	int i, status = EXIT_SUCCESS;

	/* Readers do not take the signals; the main thread does. */
	sigemptyset(&block);
	sigaddset(&block, SIGINT);
	sigaddset(&block, SIGTERM);
	pthread_sigmask(SIG_BLOCK, &block, &old);
	*t0 = tool_now();
	for (i = 0; i < n; i++) {
		sv[i].fps_t = *t0;
		sv[i].last_at = *t0;
		if (pthread_create(&sv[i].thread, NULL, reader, &sv[i]) != 0) {
			tool_error("sensor %d: cannot start a reader thread", i);
			status = EXIT_DATA;
			break;
		}
		sv[i].started = 1;
	}
	pthread_sigmask(SIG_SETMASK, &old, NULL);
	return status;
}

/* Waits on the readers' signal for at most MS milliseconds; under the lock. */
static void
wait_readers(long ms)
{
	struct timespec until;

	clock_gettime(CLOCK_REALTIME, &until);
	until.tv_nsec += ms * 1000000L;
	if (until.tv_nsec >= 1000000000L) {
		until.tv_sec++;
		until.tv_nsec -= 1000000000L;
	}
	pthread_cond_timedwait(&wake, &lock, &until);
}

/*
 * The main thread's loop: writes the queues out (through WF) until every
 * sensor has ended, a signal or o->seconds (from T0) stops the capture or
 * a write fails; STATUS is how the readers started.  Returns the exit
 * status.
 */
static int
cap_write(sensor *sv, const cap_opts *o, ksk_frame *wf, double t0, int status)
{
	int n = o->nsensors, i, all_done, shown = 0;
	double last_status = 0.0;

	pthread_mutex_lock(&lock);
	if (status != EXIT_SUCCESS)
		stopping = 1;
	for (;;) {
		double now = tool_now();

		for (i = 0; i < n; i++)
			if (drain(&sv[i], wf) < 0) {
				status = EXIT_DATA;
				stopping = 1;
			}
		if (status == EXIT_SUCCESS) {
			pthread_mutex_unlock(&lock);
			if (flush_idle(sv, n, now) < 0)
				status = EXIT_DATA;
			pthread_mutex_lock(&lock);
		}
		if (status != EXIT_SUCCESS) {
			stopping = 1;
			break;
		}
		if (kcap_stop_requested() || (o->seconds > 0 && now - t0 >= o->seconds))
			stopping = 1;
		for (i = 0; i < n; i++)
			if (sv[i].eof && !sv[i].ended && now - sv[i].last_at >= EOF_IDLE) {
				/* The recording has ended and its frames are in. */
				sv[i].ended = 1;
				sv[i].end_status = NITE_STATUS_OK;
			}
		all_done = 1;
		for (i = 0; i < n; i++)
			if (sv[i].started && !sv[i].ended && !sv[i].exited)
				all_done = 0;
		if (all_done || stopping)
			break;
		if (tool_stderr_tty() && now - last_status >= STATUS_EVERY) {
			show_status(sv, n, now);
			last_status = now;
			shown = 1;
		}
		wait_readers(100);
	}
	stopping = 1;
	pthread_mutex_unlock(&lock);
	if (shown)
		fputs("\n", stderr);
	return status;
}

/* Waits for the readers; one stuck in NiTE is left behind.  Returns 1
 * when one was. */
static int
cap_join(sensor *sv, int n)
{
	int i, left_behind = 0;

	for (i = 0; i < n; i++) {
		struct timespec until;

		if (!sv[i].started)
			continue;
		clock_gettime(CLOCK_REALTIME, &until);
		until.tv_sec += JOIN_WAIT;
		if (pthread_timedjoin_np(sv[i].thread, NULL, &until) != 0) {
			tool_warn("sensor %d: the tracker did not return; leaving it", i);
			left_behind = 1;
		}
		sv[i].started = 0;
	}
	return left_behind;
}

/* Says how each sensor's capture ended and what it lost.  Returns STATUS,
 * or EXIT_DATA when a tracker gave no frame at all. */
static int
cap_report(const sensor *sv, int n, int status)
{
	int i;

	for (i = 0; i < n; i++) {
		const sensor *s = &sv[i];

		if (kcap_stop_requested())
			/* What was taken, for whoever pressed Control-C. */
			tool_warn("sensor %d: stopped by a signal after %ld frames", i, s->nread);
		else if (s->recording && s->eof && s->nread > 0)
			tool_warn("sensor %d: end of the recording after %ld frames", i, s->nread);
		else if (s->ended && s->end_status != NITE_STATUS_OK) {
			if (s->nread == 0) {
				tool_error("sensor %d: no frames from the tracker (NiTE status %d)",
				    i, s->end_status);
				status = EXIT_DATA;
			} else if (!kcap_stop_requested())
				tool_warn("sensor %d: tracker stopped after %ld frames (NiTE status %d)",
				    i, s->nread, s->end_status);
		}
		if (s->dropped > 0)
			tool_warn("sensor %d: %ld of %ld frames dropped (queue full)",
			    i, s->dropped, s->nread);
		if (s->lost > 0)
			tool_warn("sensor %d: %ld frames lost before the tracker (gaps in "
			    "the device's frame index)", i, s->lost);
	}
	return status;
}

/* Completes each stream when STATUS is success, else discards them all
 * (a failed run leaves no output).  Returns the exit status. */
static int
cap_close_outputs(sensor *sv, int n, int status)
{
	int i;

	for (i = 0; i < n; i++) {
		sensor *s = &sv[i];

		if (s->w != NULL && status == EXIT_SUCCESS) {
			if (tool_writer_finish(s->w, s->out) < 0)
				status = EXIT_DATA;
		} else
			tool_writer_discard(s->w, s->out);
		s->w = NULL;
		s->out = NULL;
	}
	return status;
}

int
cap_run(const cap_opts *o, const char *const outname[], int force)
{
	static sensor sv[KCAP_MAX_SENSORS];
	static ksk_frame wf;
	int n = o->nsensors, i, status, nite_up = 0, oni_up = 0, left_behind = 0;
	double t0;

	memset(sv, 0, sizeof sv);
	/* Our own handlers first: tool_out_open() then leaves them alone. */
	kcap_stop_install();
	if ((status = cap_outputs(sv, o, outname, force)) != EXIT_SUCCESS)
		goto out;
	status = EXIT_DATA;
	if (nite_load(o->nite) < 0)
		goto out;
	if (o->nite_only)
		snprintf(sv[0].device, sizeof sv[0].device, "nite:default");
	else {
#ifdef HAVE_OPENNI2
		if (cap_devices(sv, o, &oni_up) < 0)
			goto out;
#else
		tool_error("built without OpenNI2: only --nite-only can capture");
		goto out;
#endif
	}
	if (cap_trackers(sv, o, &nite_up) < 0 || cap_writers(sv, n, &wf) < 0)
		goto out;
	status = cap_readers(sv, n, &t0);
	status = cap_write(sv, o, &wf, t0, status);
	left_behind = cap_join(sv, n);
	pthread_mutex_lock(&lock);
	for (i = 0; i < n && status == EXIT_SUCCESS; i++)
		if (drain(&sv[i], &wf) < 0)
			status = EXIT_DATA;
	pthread_mutex_unlock(&lock);
	status = cap_report(sv, n, status);
out:
	status = cap_close_outputs(sv, n, status);
	if (!left_behind) {
		close_all(sv, n, nite_up, oni_up);
		for (i = 0; i < n; i++)
			free(sv[i].ring);
	}
	return status;
}
