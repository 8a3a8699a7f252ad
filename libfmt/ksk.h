/* SPDX-License-Identifier: MIT */
/*
 * ksk.h - libksk, the KSK skeleton-stream format library
 *
 * This header is the API manual.  The byte layout is in ksk(5), a tutorial
 * with examples in libksk(3).
 *
 * A KSK stream is a short prologue, one header chunk, any number of data
 * chunks and an end marker.  It comes in three kinds:
 *
 *   KSK_KIND_SKELETON  (.ksk)  frames of 1..KSK_MAX_VIEWS views of a joint set
 *   KSK_KIND_FEATURE   (.ksf)  frames of named float channels
 *   KSK_KIND_MODEL     (.ksm)  named float tensors; hyperparameters in metadata
 *
 * All lengths are millimetres and all times microseconds, unless a feature
 * channel's unit string says otherwise.
 *
 * Conventions:
 *  - Every function that can fail returns int: KSK_OK (0), a positive count
 *    where documented, or a negative KSK_E_* code.
 *  - Handles are opaque.  A reader or writer that failed stays failed
 *    ("sticky"): later calls return the same code, and ksk_reader_errmsg()
 *    / ksk_writer_errmsg() keep saying why.
 *  - The library never prints, never exits and keeps no global state; any
 *    number of handles may be used from different threads, one thread per
 *    handle at a time.
 *  - The library never opens or closes files: the caller passes a FILE *
 *    and closes it after closing the handle.
 *  - What a reader returns, a writer would write, and the other way round:
 *    both check every header and every frame or tensor against the same
 *    rules (the limits and value bounds below, the field ranges of
 *    ksk_view and ksk_frame), so code that reads a stream need not check
 *    again.  A reader refuses a value that breaks them as KSK_E_CORRUPT, a
 *    writer as KSK_E_USAGE, with the same message naming the value.
 *  - Pointer arguments are never NULL, except that ksk_header_free(),
 *    ksk_reader_close(), ksk_writer_abort() and ksk_writer_close() take a
 *    NULL handle (the last returns KSK_E_USAGE for it).
 */
#ifndef KSK_H
#define KSK_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Version of the library (not of the stream format; see ksk(5)). */
#define KSK_VERSION_MAJOR 0
#define KSK_VERSION_MINOR 1
#define KSK_VERSION_STRING "0.1"
/* Returns the version of the library actually loaded, e.g. "0.1". */
const char *ksk_version(void);

/* Version of the stream format this library writes.  Readers accept any
 * minor version of their major and refuse a newer major. */
#define KSK_FORMAT_MAJOR 1
#define KSK_FORMAT_MINOR 0

/*
 * Error codes.  Their values never change within a major ABI version.
 */
enum {
	KSK_OK = 0,
	KSK_E_IO = -1,          /* read or write failed (errno is kept) */
	KSK_E_NOMEM = -2,       /* out of memory */
	KSK_E_MAGIC = -3,       /* not a KSK stream, or damaged in transfer */
	KSK_E_VERSION = -4,     /* newer major format version */
	KSK_E_TRUNCATED = -5,   /* stream ends early (no end marker) */
	KSK_E_CORRUPT = -6,     /* CRC mismatch or inconsistent content */
	KSK_E_LIMIT = -7,       /* a length or count is over its KSK_MAX_* */
	KSK_E_USAGE = -8,       /* the caller broke a contract of this API */
	KSK_E_UNSUPPORTED = -9  /* a must-understand flag or chunk is unknown */
};

/* A static, lower-case description of an error code ("bad magic"). */
const char *ksk_strerror(int err);

/*
 * Limits.  A reader checks every count and length against these before
 * it allocates anything; a writer refuses headers or frames beyond them.
 */
#define KSK_MAX_JOINTS 64
#define KSK_MAX_VIEWS 4
#define KSK_MAX_CHANNELS 4096
#define KSK_MAX_NAME 63              /* bytes of a joint, channel or key name */
#define KSK_MAX_UNIT 15              /* bytes of a unit string */
#define KSK_MAX_META 1024            /* metadata entries */
#define KSK_MAX_VALUE (1u << 20)     /* bytes of one metadata value */
#define KSK_MAX_HEADER (4u << 20)    /* bytes of the header chunk payload */
#define KSK_MAX_CHUNK (256u << 20)   /* bytes of any chunk payload */
#define KSK_MAX_DIMS 4               /* dimensions of a tensor */

/*
 * Value bounds.  A reader refuses a frame with a value beyond these
 * (KSK_E_CORRUPT, naming the value), and a writer refuses to write one
 * (KSK_E_USAGE), so that no tool meets a number it cannot draw or compute
 * with: no loop's trip count, pixel or time difference can overflow.
 */
#define KSK_MAX_COORD 1e5f           /* |x|, |y|, |z| of a joint, |d| of a floor, mm;
                                        a floor's |a|, |b|, |c| are at most 1.001 */
#define KSK_MAX_TIME_US INT64_C(1000000000000000000)  /* |device_us|, |host_us|: 31,700 years */
#define KSK_MAX_FEATURE 1e6f         /* |value| of a feature channel, in its unit */

/* Stream kinds. */
enum {
	KSK_KIND_SKELETON = 1,
	KSK_KIND_FEATURE = 2,
	KSK_KIND_MODEL = 3
};

/* Coordinate spaces of a skeleton stream. */
enum {
	KSK_SPACE_CAMERA = 0,  /* sensor frame: +X right, +Y up, +Z away from the sensor */
	KSK_SPACE_WORLD = 1,   /* floor-aligned: +Y up, floor at y = 0 */
	KSK_SPACE_ROOT = 2     /* root-relative: root (torso) at the origin */
};

/* Optional per-frame fields of a skeleton stream (ksk_header_fields()).
 * Joint positions are always present. */
#define KSK_F_TIME   0x01u   /* device_us and host_us */
#define KSK_F_STATE  0x02u   /* per view: tracking state and user id */
#define KSK_F_CONF   0x04u   /* per view: per-joint and averaged confidence */
#define KSK_F_FLOOR  0x08u   /* per view: floor plane and its confidence */
#define KSK_F_LABELS 0x10u   /* foot contacts and phase */
#define KSK_F_ALL    0x1Fu

/* The 15 joints of NiTE2 / OpenNI, in NiTE's order.  Streams may carry any
 * joint set; ksk_header_set_nite_joints() installs this one, and the tools
 * that need it check the names. */
enum {
	KSK_J_HEAD, KSK_J_NECK,
	KSK_J_L_SHOULDER, KSK_J_R_SHOULDER,
	KSK_J_L_ELBOW, KSK_J_R_ELBOW,
	KSK_J_L_HAND, KSK_J_R_HAND,
	KSK_J_TORSO,
	KSK_J_L_HIP, KSK_J_R_HIP,
	KSK_J_L_KNEE, KSK_J_R_KNEE,
	KSK_J_L_FOOT, KSK_J_R_FOOT,
	KSK_NITE_JOINTS
};

/* Tracking state of a view (NiTE's skeleton states, plus "no user"). */
enum {
	KSK_STATE_NONE = 0,
	KSK_STATE_CALIBRATING = 1,
	KSK_STATE_TRACKED = 2,
	KSK_STATE_LOST = 3
};

/* Foot-contact labels. */
enum {
	KSK_CONTACT_UNKNOWN = -1,
	KSK_CONTACT_NO = 0,
	KSK_CONTACT_YES = 1
};

/*
 * The header.  An opaque, growable description of the stream: kind,
 * coordinate space, fields, views, rate, joint set, feature channels and
 * key/value metadata.  Names are copied in; strings returned point into the
 * header and stay valid until it is changed or freed.
 */
typedef struct ksk_header ksk_header;

/* A new header of KIND with no joints, no channels, no metadata, one view,
 * rate 0, camera space, and fields KSK_F_ALL for a skeleton stream (none
 * for the other kinds).  NULL when out of memory or KIND is not a
 * KSK_KIND_*. */
ksk_header *ksk_header_new(int kind);
/* A deep copy, or NULL when out of memory. */
ksk_header *ksk_header_dup(const ksk_header *h);
void ksk_header_free(ksk_header *h);

/* The setters return KSK_OK, or an error and leave H unchanged. */
int ksk_header_kind(const ksk_header *h);                  /* KSK_KIND_* */
int ksk_header_space(const ksk_header *h);                 /* KSK_SPACE_* */
/* KSK_E_USAGE unless SPACE is a KSK_SPACE_*. */
int ksk_header_set_space(ksk_header *h, int space);
unsigned ksk_header_fields(const ksk_header *h);           /* KSK_F_* bits */
/* KSK_E_USAGE for a bit outside KSK_F_ALL. */
int ksk_header_set_fields(ksk_header *h, unsigned fields);
int ksk_header_views(const ksk_header *h);                 /* 1..KSK_MAX_VIEWS */
/* KSK_E_LIMIT unless 1 <= NVIEWS <= KSK_MAX_VIEWS. */
int ksk_header_set_views(ksk_header *h, int nviews);
/* Nominal frame rate in Hz, 0..1e6; 0 means unknown. */
double ksk_header_rate(const ksk_header *h);
/* KSK_E_USAGE unless HZ is finite and 0..1e6. */
int ksk_header_set_rate(ksk_header *h, double hz);

/* Joint set.  A joint's parent is the index of the joint at the other end
 * of its bone, or -1 for a root; the parents must form a forest (no cycle,
 * checked).  Names are 1..KSK_MAX_NAME printable ASCII bytes without a
 * space, unique within the set. */
int ksk_header_joints(const ksk_header *h);                /* 0..KSK_MAX_JOINTS */
/* The name of JOINT, or NULL when JOINT is not 0..ksk_header_joints()-1. */
const char *ksk_header_joint_name(const ksk_header *h, int joint);
/* The parent of JOINT (-1 for a root), or -1 when JOINT is out of range. */
int ksk_header_joint_parent(const ksk_header *h, int joint);
/* Index of the joint called NAME, or -1. */
int ksk_header_find_joint(const ksk_header *h, const char *name);
/* Replaces the joint set.  Returns KSK_OK, or KSK_E_LIMIT (NJOINTS not
 * 0..KSK_MAX_JOINTS) or KSK_E_USAGE (a bad or repeated name, a parent out
 * of range or its own, a cycle), and then leaves the old set. */
int ksk_header_set_joints(ksk_header *h, int njoints, const char *const *names,
    const int *parents);
/* Installs the 15 NiTE joints (KSK_J_*), named "head", "neck",
 * "l_shoulder", ... "r_foot", with the torso as the root.  Always KSK_OK. */
int ksk_header_set_nite_joints(ksk_header *h);
/* The name ksk_header_set_nite_joints() gives NiTE joint J (KSK_J_*):
 * "head" for KSK_J_HEAD ... "r_foot" for KSK_J_R_FOOT; NULL for J outside
 * 0 .. KSK_NITE_JOINTS - 1.  The one table of these names: importers and
 * exporters map other skeletons onto it. */
const char *ksk_nite_joint_name(int j);
/* The parent of NiTE joint J in that joint set (KSK_J_TORSO is the root:
 * -1); -1 also for J out of range. */
int ksk_nite_joint_parent(int j);

/* Feature channels (feature streams; models use them for the feature
 * layout they read and predict).  A name is 1..KSK_MAX_NAME and a unit
 * 1..KSK_MAX_UNIT printable ASCII bytes without a space; names are unique. */
int ksk_header_channels(const ksk_header *h);              /* 0..KSK_MAX_CHANNELS */
/* The name or unit of CHANNEL, or NULL when it is not
 * 0..ksk_header_channels()-1. */
const char *ksk_header_channel_name(const ksk_header *h, int channel);
const char *ksk_header_channel_unit(const ksk_header *h, int channel);
/* Index of the channel called NAME, or -1. */
int ksk_header_find_channel(const ksk_header *h, const char *name);
/* Appends a channel; returns its index, or KSK_E_LIMIT (KSK_MAX_CHANNELS
 * already), KSK_E_USAGE (a bad name or unit, or a name already there) or
 * KSK_E_NOMEM. */
int ksk_header_add_channel(ksk_header *h, const char *name, const char *unit);
/* Removes every channel. */
void ksk_header_clear_channels(ksk_header *h);

/*
 * Metadata: ordered key/value pairs, keys unique.  Keys are 1..KSK_MAX_NAME
 * printable ASCII bytes without spaces, values any bytes but NUL, at most
 * KSK_MAX_VALUE of them; at most KSK_MAX_META entries.  "history" is
 * reserved for ksk_header_add_history().
 */
int ksk_header_meta_count(const ksk_header *h);
/* The key or value of entry I, or NULL when I is not
 * 0..ksk_header_meta_count()-1. */
const char *ksk_header_meta_key(const ksk_header *h, int i);
const char *ksk_header_meta_value(const ksk_header *h, int i);
/* The value of KEY, or NULL. */
const char *ksk_header_get_meta(const ksk_header *h, const char *key);
/* Sets KEY to VALUE (replacing an old value in its place, or appending);
 * VALUE NULL removes KEY (KSK_OK when it was absent).  Returns KSK_OK,
 * KSK_E_USAGE (a bad key), KSK_E_LIMIT (VALUE too long, or a new key when
 * KSK_MAX_META are there) or KSK_E_NOMEM, and then leaves H unchanged. */
int ksk_header_set_meta(ksk_header *h, const char *key, const char *value);
/* Appends LINE (one tool invocation) to the "history" value, one line per
 * invocation, oldest first.  KSK_E_USAGE when LINE holds a newline,
 * KSK_E_LIMIT when the value would pass KSK_MAX_VALUE. */
int ksk_header_add_history(ksk_header *h, const char *line);

/*
 * A frame.  A plain value type; ksk_frame_init() fills in the defaults for
 * fields a stream does not carry.  Joint arrays are sized for the limit;
 * only the first ksk_header_joints() entries, and the first nviews views,
 * are meaningful.
 *
 * The ranges in the comments are checked: every frame a reader returns is
 * within them (so every coordinate is finite, every confidence 0..1), and
 * a writer refuses a frame that is not.  Nothing else is checked: the
 * index and segment may be any value, the floor's normal need not be of
 * unit length, and joints, views or fields the header does not carry are
 * neither written nor read.
 */
typedef struct ksk_view {
	int32_t state;                  /* KSK_STATE_NONE..KSK_STATE_LOST */
	uint32_t user;                  /* tracker's user id, 0 = none */
	float joint[KSK_MAX_JOINTS][3]; /* x, y, z in mm, finite, |v| <= KSK_MAX_COORD */
	float conf[KSK_MAX_JOINTS];     /* 0..1 */
	float avg_conf;                 /* 0..1 */
	float floor[4];                 /* plane a,b,c,d: a x + b y + c z + d = 0, (a,b,c) the
	                                   unit up normal, each |a|, |b|, |c| <= 1.001;
	                                   d in mm, |d| <= KSK_MAX_COORD */
	float floor_conf;               /* 0..1 */
} ksk_view;

typedef struct ksk_frame {
	int64_t index;        /* frame number as the source counted it */
	int64_t device_us;    /* sensor timestamp; feature streams: time of the frame;
	                         |t| <= KSK_MAX_TIME_US */
	int64_t host_us;      /* host CLOCK_MONOTONIC when queued, |t| <= KSK_MAX_TIME_US */
	uint32_t segment;     /* take or variant; windows never cross a change */
	int8_t contact[2];    /* left, right foot: KSK_CONTACT_UNKNOWN..KSK_CONTACT_YES */
	float phase;          /* radians in [0, 2 pi), NaN = unknown */
	int nviews;           /* skeleton streams: ksk_header_views() */
	ksk_view view[KSK_MAX_VIEWS];
	/* Feature streams: ksk_header_channels() values, each finite and
	 * |v| <= KSK_MAX_FEATURE.  For a frame read from a reader, the reader
	 * owns them until its next call; for a frame written, the caller does. */
	float *values;
	int nvalues;
} ksk_frame;

/* Sets F to the defaults for header H: index 0, times 0, segment 0,
 * contacts unknown, phase NaN, views as in H with state TRACKED,
 * confidence 1, floor (0, 1, 0, 0) with confidence 0, joints 0,
 * values NULL. */
void ksk_frame_init(ksk_frame *f, const ksk_header *h);

/* A tensor of a model stream: row-major float32.  As for frames, a reader
 * returns and a writer accepts only tensors within these ranges. */
typedef struct ksk_tensor {
	char name[KSK_MAX_NAME + 1];    /* 1..KSK_MAX_NAME printable ASCII bytes, no space */
	int ndim;                       /* 1..KSK_MAX_DIMS */
	uint32_t dim[KSK_MAX_DIMS];     /* a reader sets those past ndim to 0 */
	const float *data;              /* product of dim[] elements, each finite;
	                                   4 bytes each, at most KSK_MAX_CHUNK in all */
} ksk_tensor;

/* Number of elements of T, or 0 if a dimension is 0. */
size_t ksk_tensor_size(const ksk_tensor *t);

/*
 * Reading.
 */
typedef struct ksk_reader ksk_reader;

/* Reads the prologue and the header from FP.  Returns NULL only when out of
 * memory; otherwise check ksk_reader_error().  FP stays the caller's.
 * The header it accepts holds to every rule of the ksk_header_* setters
 * (kind, space, fields, views, rate, names, parents, limits), its length
 * unit is mm and its metadata keys are unique. */
ksk_reader *ksk_reader_open(FILE *fp);
/* The header, or NULL if it could not be read.  Owned by the reader. */
const ksk_header *ksk_reader_header(const ksk_reader *r);
/* Reads the next frame into F (skeleton and feature streams).  Returns 1
 * for a frame, 0 at the end marker (and again on each later call), or a
 * negative KSK_E_*.  A frame returned is within the ranges of ksk_frame
 * and ksk_view, has nviews == ksk_header_views() (skeleton) or
 * nvalues == ksk_header_channels() (feature), and the defaults of
 * ksk_frame_init() in the fields the stream does not carry.  A value out
 * of range is KSK_E_CORRUPT, and the message names it ("view 0 joint
 * 'torso' x is not finite").  On a model stream: KSK_E_USAGE, and the
 * reader stays usable. */
int ksk_reader_next(ksk_reader *r, ksk_frame *f);
/* Reads the next tensor (model streams).  T->data is owned by the reader
 * until its next call.  Returns 1, 0 at the end marker, or KSK_E_*; the
 * tensor is within the ranges of ksk_tensor (a non-finite element is
 * KSK_E_CORRUPT).  On another kind of stream: KSK_E_USAGE, and the reader
 * stays usable. */
int ksk_reader_next_tensor(ksk_reader *r, ksk_tensor *t);
/* The sticky status: KSK_OK, or the first error met. */
int ksk_reader_error(const ksk_reader *r);
/* What went wrong, precisely ("chunk 'kfrm' CRC is 0x1234abcd, expected
 * ..."); "" when nothing did.  Does not repeat the offset or frame. */
const char *ksk_reader_errmsg(const ksk_reader *r);
/* Frames (or tensors) returned so far: after an error, the number of the
 * last good frame plus one. */
int64_t ksk_reader_frame(const ksk_reader *r);
/* Byte offset in the stream of the chunk being read, or where an error
 * was found. */
uint64_t ksk_reader_offset(const ksk_reader *r);
void ksk_reader_close(ksk_reader *r);

/*
 * Writing.
 */
typedef struct ksk_writer ksk_writer;

/* Flags for ksk_writer_open(). */
#define KSK_WRITE_DEFLATE 0x01  /* deflate frame chunks (zlib level 6) */
#define KSK_WRITE_LIVE    0x02  /* one chunk and an fflush per frame */

/* Writes the prologue and a copy of header H to FP (any header the
 * ksk_header_* functions made can be written, up to KSK_MAX_HEADER bytes:
 * beyond, KSK_E_LIMIT).  Frames are buffered
 * into chunks of about 64 KiB.  When FP is not a regular file (a pipe, a
 * terminal, a socket), a chunk is also written, and FP flushed, when
 * 50 ms have passed since its first frame, so a reader at the other end of
 * a pipe sees the frames of a steady producer within 0.2 s; to a regular
 * file chunks are cut by size alone, so equal frames give equal bytes.
 * Returns NULL only when out of memory; otherwise check ksk_writer_error(). */
ksk_writer *ksk_writer_open(FILE *fp, const ksk_header *h, unsigned flags);
/* The writer's copy of the header. */
const ksk_header *ksk_writer_header(const ksk_writer *w);
/* Appends frame F (skeleton: F->nviews must equal the header's views;
 * feature: F->nvalues must equal its channels).  Returns KSK_OK or KSK_E_*.
 * A value outside the ranges of ksk_frame and ksk_view, a wrong count, or
 * a model stream is KSK_E_USAGE, with a message naming the value as a
 * reader would.  Like every error it is sticky: frames still buffered are
 * never written, and no end marker is. */
int ksk_writer_put(ksk_writer *w, const ksk_frame *f);
/* Appends tensor T (model streams).  A tensor outside the ranges of
 * ksk_tensor is KSK_E_USAGE (KSK_E_LIMIT when too large), as is another
 * kind of stream. */
int ksk_writer_put_tensor(ksk_writer *w, const ksk_tensor *t);
/* Writes buffered frames as a chunk and flushes FP. */
int ksk_writer_flush(ksk_writer *w);
/* Writes buffered frames and the end marker, flushes FP and frees W.
 * Returns KSK_OK or the writer's error (then no end marker is written). */
int ksk_writer_close(ksk_writer *w);
/* Frees W without writing the end marker (the stream stays truncated). */
void ksk_writer_abort(ksk_writer *w);
int ksk_writer_error(const ksk_writer *w);
const char *ksk_writer_errmsg(const ksk_writer *w);
/* Frames (or tensors) written so far. */
int64_t ksk_writer_frame(const ksk_writer *w);

#ifdef __cplusplus
}
#endif
#endif /* KSK_H */
