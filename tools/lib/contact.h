/* SPDX-License-Identifier: MIT */
/*
 * contact.h - the foot-contact classifier that kcontact trains and
 * applies and kmetric --contact-model uses: a small recurrent net (nn.h)
 * that reads a window of poses and says, for the window's middle frame,
 * whether each foot touches the floor.
 *
 * It reads poses alone (never contact labels), in world space: +Y up,
 * floor at y = 0, millimetres, as kfloor -w, kcap's truth, kimport and
 * krollout write them.  Each frame gives CN_NFEAT numbers that do not
 * depend on where the body stands or which way it faces, so that one net
 * serves any take of any joint set that has a torso, feet and knees:
 *
 *	for the left foot, then the right (5 each):
 *	  foot height y - ground                                mm
 *	  foot horizontal speed |(dx, dz)| / dt                 mm/ms
 *	  foot vertical velocity dy / dt                        mm/ms
 *	  knee height - foot height                             mm
 *	  foot height - other foot's height                     mm
 *	torso height y - ground                                 mm
 *
 * The torso's speed is left out on purpose: it tells walking from
 * stepping on the spot, which a classifier trained on one kind of
 * movement would learn and then misjudge on the other.
 *
 * The ground is the lower quartile over the segment of the lower foot's
 * height (a running take's median falls in its flight phases):
 * where a foot joint stands when the foot is flat depends on the
 * skeleton (NiTE's ankle 60-70 mm above the floor, an optical ankle
 * 80-120 mm, kfloor -w's floor runs through the planted joints), so the
 * heights are taken from the take's own standing level.  A take whose
 * feet hover all the time therefore looks grounded to the classifier;
 * its speeds still show sliding.
 *
 * Velocities are backward differences over STRIDE frames (forward at the
 * start of a segment, 0 in a one-frame segment), with times from the
 * frame indices and the stream's rate, so jitter in the device clock does
 * not enter: one period of the rate is the take's usual index step (the
 * mean within segments, gaps of more than twice the median left out), so
 * that a dropped frame counts as two periods and a take cut to every k-th
 * frame, its source's numbers kept at 1 / k the rate, as one.  The window
 * of frame k is the CN steps frames k + (s - half) stride, s = 0 .. 2 half, each clamped to k's segment
 * (the edge frame repeated), so a window never crosses a change of
 * segment.  STRIDE is the rate times the model's sample period (33.3 ms
 * by default: one frame at 30 Hz, four at 120 Hz), rounded, at least 1,
 * so a model trained at 30 Hz sees the same time span at any rate of
 * 30 Hz or more.  A rate whose frames cannot make that span (5 Hz for a
 * 33.3 ms model) is refused (cn_features): a model trained on 33 ms
 * speeds and windows misjudges 200 ms ones.  A model for 5 Hz takes is
 * trained with a 200 ms period, on 5 Hz takes or faster ones.
 *
 * One net serves both feet: it reads the window as seen from one foot
 * (features 0-4 that foot's, 5-9 the other's), the right foot's window
 * mirrored (cn_mirror), so that both feet are judged alike by
 * construction, whatever the training movements did with each.
 *
 * The model is a model stream (ksk(5), nn.h) whose one channel is
 * CN_OUTPUT (unit 1), the logit of that foot's contact (the probability
 * is its sigmoid; contact when it is above 0.5), with metadata model.task "foot-contact", contact.half,
 * contact.period_ms and contact.features (the CN_NFEAT names above).  Its
 * layout.inputs tensor is all 0: the inputs copy no output channel,
 * unlike a motion model's.  krollout refuses it (its channels are not
 * kfeat's features).
 */
#ifndef KSKEL_CONTACT_H
#define KSKEL_CONTACT_H

#include <stdint.h>

#include "ksk.h"
#include "metrics.h"
#include "nn-model.h"

#define CN_NFEAT 11
#define CN_MAX_HALF 16
#define CN_TASK "foot-contact"
#define CN_OUTPUT "contact.foot.c"
#define CN_FEATURES "l_foot.y l_foot.hspeed l_foot.vy l_knee_over_foot " \
	"l_over_r r_foot.y r_foot.hspeed r_foot.vy r_knee_over_foot r_over_l " \
	"torso.y"

/* The joints the features read. */
typedef struct cn_joints {
	int torso, foot[2], knee[2];
} cn_joints;

/* From a joint set: the knee is the foot's parent.  0, or -1 when the
 * set lacks one (then *WHY names it). */
int cn_joints_from_skel(cn_joints *j, const met_skel *s, const char **why);

/* A take in memory: N frames of NJ joints (POSE is n x nj x 3), with
 * their indices, segments and RATE (Hz). */
typedef struct cn_motion {
	long n;
	int nj;
	const float *pose;
	const int64_t *index;
	const uint32_t *segment;
	double rate;
} cn_motion;

/* Features and segment bounds of a take. */
typedef struct cn_data {
	long n;
	int stride;
	float *x;		/* n x CN_NFEAT */
	long *lo, *hi;		/* first and last frame of each frame's segment run */
	float *ground;		/* each frame's ground level, mm */
} cn_data;

/* Frames between samples of a window at RATE for a sample period of
 * PERIOD_MS. */
int cn_stride(double rate, double period_ms);
/* How far the time between a window's samples at a rate may be from the
 * model's period, as a fraction of it: within it the features mean what
 * they meant in training (a 30 Hz model on 60, 100 or 120 Hz takes),
 * beyond it they do not (on a 5 Hz take, each frame 200 ms apart). */
#define CN_PERIOD_TOL 0.25
/* Computes the features of M.  0, or -1 out of memory (D is then empty).
 * A feature that is not finite (a joint that is not, or too large for its
 * speed to be a float) makes it -2,
 * with *BAD the frame. */
int cn_data_make(cn_data *d, const cn_motion *m, const cn_joints *j,
    int stride, long *bad);
/* The features of take M read from PATH for a model of PERIOD_MS: M's
 * rate must give the samples of PERIOD_MS within CN_PERIOD_TOL (else a
 * header message naming PATH and --period-ms), then cn_data_make at its
 * stride.  0, or -1 after a message naming PATH (and the frame of a joint
 * that is not finite). */
int cn_features(cn_data *d, const char *path, const cn_motion *m, const cn_joints *j,
    double period_ms);
void cn_data_free(cn_data *d);
/* Frame of sample S of the window of frame K. */
long cn_window_frame(const cn_data *d, long k, int s, int half);

/* The feature that feature Q of the mirrored frame (the feet swapped)
 * reads. */
static inline int
cn_mirror(int q)
{
	return q < 5 ? q + 5 : q < 10 ? q - 5 : q;
}

/* A loaded classifier. */
typedef struct cn_model {
	nn_model m;
	int half;
	double period_ms;
} cn_model;

/* Loads the classifier at PATH for batches of up to BMAX windows.  0, or
 * -1 after a message ("not a foot-contact model", a bad model). */
int cn_model_load(cn_model *c, const char *path, int bmax);
void cn_model_free(cn_model *c);
/* Contacts of every frame of D into CONTACT (KSK_CONTACT_YES or _NO) and,
 * when PROB is not NULL, the probabilities (n x 2). */
void cn_predict(cn_model *c, const cn_data *d, int8_t (*contact)[2],
    float *prob);

#endif
