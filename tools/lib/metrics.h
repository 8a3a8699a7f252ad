/* SPDX-License-Identifier: MIT */
/*
 * metrics.h - the thesis' performance metrics (chapter 7) and the peers'
 * variants, as plain functions over skeleton poses and feature vectors.
 * No I/O, no allocation: kmetric and ktrain call the same code.
 *
 * A pose is NJOINTS x 3 floats in millimetres, world space (+Y up, floor
 * at y = 0) unless a function says otherwise; a ksk_view's joint[] array
 * can be passed as it is.  Errors and sums are accumulated in double.
 *
 * Units of the results:
 *   feature MSE / MAE / weighted MSE   the channels' own units (squared)
 *   foot slide error (FSE)             mm^2 per step at the stream's rate
 *   limb length error (LLE)            mm^2
 *   total body MSE                     mm^2 (mean squared joint distance)
 *   MPJPE                              mm   (mean joint distance)
 *   total body energy (TBE)            mm^2 per step (mean squared joint
 *                                      displacement between two frames)
 *   unsquared slide                    mm/s
 *   skating ratio, accuracy, F1        1
 */
#ifndef KSKEL_METRICS_H
#define KSKEL_METRICS_H

#include <stdint.h>

#include "ksk.h"
#include "joints.h"

/*
 * The joint set as the metrics see it: its bones, the (joint, parent)
 * pairs, and the roles they need, taken from joints.h's roles (found once
 * per header by NiTE name).  An index is -1 where the joint set lacks the
 * joint.
 */
typedef struct met_skel {
	int njoints;
	int nbones;
	int bone[KSK_MAX_JOINTS][2];    /* child, parent */
	int root;                       /* "torso" */
	int foot[2];                    /* "l_foot", "r_foot" */
	int shoulder[2];                /* "l_shoulder", "r_shoulder" */
	int hip[2];                     /* "l_hip", "r_hip" */
} met_skel;

/* The roles met_skel holds, as joints.h's role bits. */
#define MET_SKEL_ROLES (JOINT_ROLES_BODY | JOINT_ROLES_FEET)

/* The 15 NiTE joints (KSK_J_*), with NiTE's bones. */
void met_skel_nite(met_skel *s);
/* From a skeleton header's joint set.  Returns 0, or -1 when the joint set
 * lacks the root, a foot, a shoulder or a hip (S is then still filled in
 * with -1 for those). */
int met_skel_from_header(met_skel *s, const ksk_header *h);
/* Sets S's roles (not its bones) from R, for a joint set known otherwise
 * (a feature layout).  Returns 0, or -1 as met_skel_from_header(). */
int met_skel_roles(met_skel *s, const joint_roles *r);

/*
 * Feature vectors: N values each.  W holds per-channel weights.
 * met_wmse() is the mean of w_i (p_i - t_i)^2 over the N channels (the
 * weighted-MSE loss as Keras computes it: with all weights 1 it is the MSE).
 */
double met_mse(int n, const float *pred, const float *truth);
double met_mae(int n, const float *pred, const float *truth);
double met_wmse(int n, const float *pred, const float *truth, const float *w);

/* Bone lengths of pose P into LEN[s->nbones] (mm). */
void met_bone_lengths(const met_skel *s, const float (*p)[3], double *len);
/* Limb length error of one pose: the mean over bones of
 * (length - REF[bone])^2, mm^2.  0 when the joint set has no bones. */
double met_lle(const met_skel *s, const float (*p)[3], const double *ref);
/* Mean squared distance between corresponding joints (mm^2). */
double met_joint_mse(int njoints, const float (*a)[3], const float (*b)[3]);
/* Mean distance between corresponding joints, MPJPE (mm). */
double met_mpjpe(int njoints, const float (*a)[3], const float (*b)[3]);
/* Total body energy of the step PREV -> CUR: the mean over joints of the
 * squared displacement (mm^2). */
double met_energy(int njoints, const float (*prev)[3], const float (*cur)[3]);
/* The same with both poses made root-relative first (mm^2). */
double met_energy_rel(int njoints, int root, const float (*prev)[3],
    const float (*cur)[3]);

/*
 * Re-facing (7.2): OUT = P made root-relative and turned about +Y so that
 * its forward direction, (left - right) x up with left - right the mean of
 * the shoulder and hip vectors, points along +Z.  A pose whose left-right
 * vector is vertical (or missing joints) is only made root-relative.
 * Returns the yaw removed, in radians.
 */
double met_reface(const met_skel *s, const float (*p)[3], float (*out)[3]);

/*
 * Foot metrics of one step PREV -> CUR at RATE Hz.  Contact in both frames
 * is given by CPREV / CCUR (KSK_CONTACT_YES counts as contact).
 */
typedef struct met_feet {
	/* Thesis FSE: feet in contact in both frames. */
	double fse_sum;     /* sum over steps of the per-step mean of |d|^2 */
	int64_t fse_steps;  /* steps with at least one foot in contact */
	/* The same in two planes: XY, the front view the questionnaire asked
	 * about (thesis 11.2, Table 11.2), and XZ, the floor plane. */
	double fse_xy_sum, fse_xz_sum;
	/* Peers: per foot in contact in both frames. */
	double slide_sum;   /* sum of |d| (mm) */
	double slide_h_sum; /* sum of the horizontal |d| (mm) */
	int64_t slide_n;    /* foot-steps in contact */
	/* Skating: height < skate_height in both frames and horizontal
	 * speed > skate_speed. */
	int64_t skate_n;    /* skating foot-steps */
	int64_t foot_steps; /* all foot-steps (2 per step) */
	double rate;        /* Hz, for the per-second figures */
	double skate_height; /* mm */
	double skate_speed;  /* mm/s */
} met_feet;

/* Zeroes the sums; RATE in Hz; skating thresholds 50 mm and 500 mm/s. */
void met_feet_init(met_feet *f, double rate);
void met_feet_add(met_feet *f, const met_skel *s, const float (*prev)[3],
    const int8_t cprev[2], const float (*cur)[3], const int8_t ccur[2]);
/* Results: NaN where nothing was counted. */
double met_feet_fse(const met_feet *f);        /* mm^2 per step */
double met_feet_fse_xy(const met_feet *f);     /* mm^2 per step, front view */
double met_feet_fse_xz(const met_feet *f);     /* mm^2 per step, floor plane */
double met_feet_slide(const met_feet *f);      /* mm/s, 3-D */
double met_feet_slide_h(const met_feet *f);    /* mm/s, horizontal */
double met_feet_skate(const met_feet *f);      /* ratio */

/*
 * Contact classification: predicted vs true labels per foot.  True labels
 * KSK_CONTACT_UNKNOWN are skipped; a predicted UNKNOWN counts as "no".
 */
typedef struct met_contacts {
	int64_t agree, total;
	int64_t tp[2], fp[2], fn[2], tn[2];
} met_contacts;

void met_contacts_init(met_contacts *c);
void met_contacts_add(met_contacts *c, const int8_t pred[2], const int8_t truth[2]);
/* Accuracy over both feet; F1 of foot I (2 tp / (2 tp + fp + fn)).
 * NaN when undefined (no labels; F1 with no positive at all). */
double met_contacts_accuracy(const met_contacts *c);
double met_contacts_f1(const met_contacts *c, int foot);
/* A contact feature value as a label (kfeat's coding): YES above 0.5, NO
 * below, UNKNOWN at exactly 0.5 or NaN. */
int8_t met_contact_from_value(float v);

/*
 * The direct metrics of 7.1 over a validation set: add one sample at a
 * time, then read the results.  A sample is a prediction, its truth and
 * the last input frame that the prediction followed.
 */
typedef struct met_direct {
	/* features */
	double se, ae, wse;
	int64_t nval, vectors;
	/* skeletons */
	met_contacts contacts;
	met_feet feet;
	double lle_sum;
	int64_t lle_n;
	double tb_se, tb_e;         /* sums of joint MSE and MPJPE */
	double tbe_sum, tbe_truth_sum;
	int64_t poses, steps;
} met_direct;

typedef struct met_direct_result {
	int64_t samples;            /* poses, or feature vectors if no poses */
	double mse, mae, wmse;      /* features; NaN without features */
	double accuracy, f1[2];     /* contacts */
	double fse;                 /* mm^2 per step */
	double fse_xy, fse_xz;      /* the same in the XY and XZ planes */
	double slide, slide_h;      /* mm/s */
	double skate;               /* ratio */
	double lle;                 /* mm^2 */
	double tbmse;               /* mm^2 */
	double mpjpe;               /* mm */
	double tbe, tbe_truth;      /* mm^2 per step */
} met_direct_result;

/* RATE: the stream's rate in Hz (for the per-second slide figures). */
void met_direct_init(met_direct *m, double rate);
/* One feature vector of N values; W NULL means all weights 1. */
void met_direct_add_features(met_direct *m, int n, const float *pred,
    const float *truth, const float *w);
/* One pose sample: LAST (the last input) with its contacts, PRED with
 * the predicted contacts, TRUTH with the true contacts.  REF holds the
 * average bone lengths of the validation data (met_bone_lengths()
 * averaged), NULL to skip LLE.  LAST NULL (a sample with no input before
 * it) counts for everything but the foot metrics and the energy. */
void met_direct_add_pose(met_direct *m, const met_skel *s,
    const float (*last)[3], const int8_t clast[2],
    const float (*pred)[3], const int8_t cpred[2],
    const float (*truth)[3], const int8_t ctruth[2], const double *ref);
void met_direct_result_get(const met_direct *m, met_direct_result *r);

#endif
