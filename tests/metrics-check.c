/* SPDX-License-Identifier: MIT */
/*
 * metrics-check.c - unit tests of tools/lib/metrics.c and tools/lib/bme.c on poses
 * built by hand, with the answers worked out by hand.  Prints TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "bme.h"
#include "metrics.h"
#include "rng.h"
#include "tap.h"

/* One TAP line per check (tap.h); DESC is printed as it is. */
static void
check(int cond, const char *desc)
{
	verdict(cond, "%s", desc);
}

static void
near(double got, double want, double tol, const char *desc)
{
	int ok = fabs(got - want) <= tol;

	check(ok, desc);
	if (!ok)
		printf("# got %.9g, expected %.9g within %g\n", got, want, tol);
}

/* A standing NiTE skeleton, torso at (x, 1000, z), feet 40 mm above the
 * floor, its left side at +X: facing +Z ((left - right) x up = +Z). */
static void
stand(float p[KSK_MAX_JOINTS][3], double x, double z)
{
	static const float rel[KSK_NITE_JOINTS][3] = {
		{ 0, 600, 0 },      /* head */
		{ 0, 400, 0 },      /* neck */
		{ 180, 380, 0 },    /* l_shoulder */
		{ -180, 380, 0 },   /* r_shoulder */
		{ 200, 100, 0 },    /* l_elbow */
		{ -200, 100, 0 },   /* r_elbow */
		{ 210, -150, 0 },   /* l_hand */
		{ -210, -150, 0 },  /* r_hand */
		{ 0, 0, 0 },        /* torso */
		{ 100, -150, 0 },   /* l_hip */
		{ -100, -150, 0 },  /* r_hip */
		{ 100, -560, 0 },   /* l_knee */
		{ -100, -560, 0 },  /* r_knee */
		{ 100, -960, 0 },   /* l_foot */
		{ -100, -960, 0 }   /* r_foot */
	};
	int j;

	memset(p, 0, sizeof(float) * KSK_MAX_JOINTS * 3);
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		p[j][0] = (float)(rel[j][0] + x);
		p[j][1] = (float)(rel[j][1] + 1000);
		p[j][2] = (float)(rel[j][2] + z);
	}
}

static void
rotate_yaw(float p[KSK_MAX_JOINTS][3], double yaw)
{
	double c = cos(yaw), s = sin(yaw);
	int j;

	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		double x = p[j][0], z = p[j][2];
		p[j][0] = (float)(x * c + z * s);
		p[j][2] = (float)(-x * s + z * c);
	}
}

static void
test_features(void)
{
	const float pred[3] = { 1, 2, 3 }, truth[3] = { 0, 0, 0 };
	const float w[3] = { 1, 0, 2 };
	met_direct m;
	met_direct_result r;

	near(met_mse(3, pred, truth), 14.0 / 3, 1e-12, "mse of (1,2,3) vs 0 is 14/3");
	near(met_mae(3, pred, truth), 2, 1e-12, "mae of (1,2,3) vs 0 is 2");
	near(met_wmse(3, pred, truth, w), 19.0 / 3, 1e-12,
	    "weighted mse with weights (1,0,2) is 19/3");
	near(met_wmse(3, pred, truth, NULL), met_mse(3, pred, truth), 0,
	    "weighted mse without weights equals mse");
	check(met_mse(3, pred, pred) == 0 && met_mae(3, pred, pred) == 0,
	    "a vector against itself has mse and mae 0");
	met_direct_init(&m, 5);
	met_direct_add_features(&m, 3, pred, truth, w);
	met_direct_add_features(&m, 3, truth, truth, w);
	met_direct_result_get(&m, &r);
	near(r.mse, 14.0 / 6, 1e-12, "accumulated mse over two vectors is 14/6");
	near(r.wmse, 19.0 / 6, 1e-12, "accumulated weighted mse is 19/6");
	check(r.samples == 2 && isnan(r.fse), "two feature samples, no fse");
}

static void
test_lle(void)
{
	float p[KSK_MAX_JOINTS][3], q[KSK_MAX_JOINTS][3];
	double ref[KSK_MAX_JOINTS];
	met_skel s;

	met_skel_nite(&s);
	check(s.nbones == 14, "the NiTE joint set has 14 bones");
	stand(p, 0, 2000);
	met_bone_lengths(&s, (const float (*)[3])p, ref);
	near(ref[KSK_J_L_KNEE - 1], 410, 1e-9, "thigh (hip to knee) length is 410 mm");
	stand(q, 350, -120);
	rotate_yaw(q, 1.1);
	near(met_lle(&s, (const float (*)[3])q, ref), 0, 1e-6,
	    "a moved and turned rigid skeleton has lle 0");
	q[KSK_J_L_FOOT][1] -= 10;       /* shin 400 -> 410 mm */
	near(met_lle(&s, (const float (*)[3])q, ref), 100.0 / 14, 1e-4,
	    "one bone 10 mm too long gives lle 100/14 mm^2");
}

static void
test_feet(void)
{
	float a[KSK_MAX_JOINTS][3], b[KSK_MAX_JOINTS][3];
	const int8_t both[2] = { KSK_CONTACT_YES, KSK_CONTACT_YES };
	const int8_t left[2] = { KSK_CONTACT_YES, KSK_CONTACT_NO };
	const int8_t none[2] = { KSK_CONTACT_NO, KSK_CONTACT_NO };
	met_feet f;
	met_skel s;

	met_skel_nite(&s);
	stand(a, 0, 2000);
	a[KSK_J_L_FOOT][1] = a[KSK_J_R_FOOT][1] = 20;
	memcpy(b, a, sizeof(a));
	b[KSK_J_L_FOOT][0] += 7;        /* planted left foot slides 7 mm */
	met_feet_init(&f, 5);
	met_feet_add(&f, &s, (const float (*)[3])a, left, (const float (*)[3])b, left);
	near(met_feet_fse(&f), 49, 1e-9, "a planted foot moving 7 mm gives fse 49");
	near(met_feet_slide(&f), 35, 1e-9, "and slides 7 mm x 5 Hz = 35 mm/s");

	memcpy(b, a, sizeof(a));
	b[KSK_J_L_FOOT][0] += 3;
	b[KSK_J_R_FOOT][2] += 4;
	b[KSK_J_R_FOOT][1] += 12;       /* vertical: 3-D only */
	met_feet_init(&f, 5);
	met_feet_add(&f, &s, (const float (*)[3])a, both, (const float (*)[3])b, both);
	near(met_feet_fse(&f), (9.0 + 16 + 144) / 2, 1e-9,
	    "both feet in contact: fse is the mean of the squared moves");
	near(met_feet_slide_h(&f), (3.0 + 4) / 2 * 5, 1e-9,
	    "horizontal slide (3 + 4) / 2 mm x 5 Hz = 17.5 mm/s");
	near(met_feet_slide(&f), (3.0 + sqrt(160.0)) / 2 * 5, 1e-9,
	    "3-D unsquared slide in mm/s");
	met_feet_add(&f, &s, (const float (*)[3])a, none, (const float (*)[3])b, both);
	near(met_feet_fse(&f), (9.0 + 16 + 144) / 2, 1e-9,
	    "a step without contact in the first frame adds nothing");

	/* skating: 120 mm in a 5 Hz step = 600 mm/s at 20 mm height */
	memcpy(b, a, sizeof(a));
	b[KSK_J_L_FOOT][0] += 120;
	b[KSK_J_R_FOOT][0] += 90;       /* 450 mm/s: not skating */
	met_feet_init(&f, 5);
	met_feet_add(&f, &s, (const float (*)[3])a, none, (const float (*)[3])b, none);
	near(met_feet_skate(&f), 0.5, 0, "one of two low feet faster than 0.5 m/s skates");
	check(isnan(met_feet_fse(&f)), "no contact: fse undefined");
	a[KSK_J_R_FOOT][1] = 60;
	b[KSK_J_R_FOOT][0] += 100;      /* fast but 60 mm high */
	met_feet_init(&f, 5);
	met_feet_add(&f, &s, (const float (*)[3])a, none, (const float (*)[3])b, none);
	near(met_feet_skate(&f), 0.5, 0, "a foot 60 mm high does not skate");
}

static void
test_body(void)
{
	float a[KSK_MAX_JOINTS][3], b[KSK_MAX_JOINTS][3];
	float ra[KSK_MAX_JOINTS][3], rb[KSK_MAX_JOINTS][3];
	met_skel s;
	double yaw;
	int j, k, same = 1;

	met_skel_nite(&s);
	stand(a, 0, 2000);
	memcpy(b, a, sizeof(a));
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		b[j][0] += 3;
		b[j][1] += 4;
	}
	near(met_joint_mse(15, (const float (*)[3])a, (const float (*)[3])b), 25, 1e-9,
	    "every joint 5 mm off: total body mse 25 mm^2");
	near(met_mpjpe(15, (const float (*)[3])a, (const float (*)[3])b), 5, 1e-9,
	    "every joint 5 mm off: mpjpe 5 mm");
	near(met_energy(15, (const float (*)[3])a, (const float (*)[3])b), 25, 1e-9,
	    "a 5 mm translation has energy 25 mm^2");
	near(met_energy_rel(15, KSK_J_TORSO, (const float (*)[3])a,
	    (const float (*)[3])b), 0, 1e-9, "and root-relative energy 0");

	yaw = met_reface(&s, (const float (*)[3])a, ra);
	near(yaw, 0, 1e-12, "a skeleton facing +Z is not turned");
	near(ra[KSK_J_TORSO][0] + fabs(ra[KSK_J_TORSO][1]) + ra[KSK_J_TORSO][2],
	    0, 0, "re-faced pose has the root at the origin");
	near(ra[KSK_J_L_SHOULDER][0], 180, 1e-3,
	    "re-faced pose keeps its left shoulder at +X");
	memcpy(b, a, sizeof(a));
	rotate_yaw(b, 0.7);
	for (j = 0; j < KSK_NITE_JOINTS; j++)
		b[j][0] += 500;
	near(met_reface(&s, (const float (*)[3])b, rb), 0.7, 1e-6,
	    "a skeleton turned by 0.7 rad is turned back by 0.7 rad");
	for (j = 0; j < KSK_NITE_JOINTS; j++)
		for (k = 0; k < 3; k++)
			if (fabs(ra[j][k] - rb[j][k]) > 1e-3)
				same = 0;
	check(same, "a moved, turned copy re-faces to the same pose");
}

static void
test_contacts(void)
{
	static const int8_t pred[5][2] = { { 1, 1 }, { 1, 0 }, { 0, 0 }, { 1, 1 }, { 0, -1 } };
	static const int8_t truth[5][2] = { { 1, 1 }, { 1, 1 }, { 1, 0 }, { 0, 1 }, { 0, -1 } };
	met_contacts c;
	int i;

	met_contacts_init(&c);
	for (i = 0; i < 5; i++)
		met_contacts_add(&c, pred[i], truth[i]);
	/* left: tp 2 fp 1 fn 1 tn 1; right: tp 2 fn 1 tn 1 (one unknown) */
	near(met_contacts_accuracy(&c), 6.0 / 9, 1e-12, "contact accuracy 6 of 9");
	near(met_contacts_f1(&c, 0), 4.0 / 6, 1e-12, "left f1 = 4 / (4 + 1 + 1)");
	near(met_contacts_f1(&c, 1), 4.0 / 5, 1e-12, "right f1 = 4 / (4 + 0 + 1)");
	check(met_contact_from_value(0.51f) == 1 && met_contact_from_value(0.49f) == 0 &&
	    met_contact_from_value(0.5f) == -1 && met_contact_from_value(NAN) == -1,
	    "contact values thresholded at 0.5, 0.5 itself unknown");
}

static void
test_direct(void)
{
	float last[KSK_MAX_JOINTS][3], pred[KSK_MAX_JOINTS][3], truth[KSK_MAX_JOINTS][3];
	const int8_t both[2] = { 1, 1 };
	double ref[KSK_MAX_JOINTS];
	met_direct m;
	met_direct_result r;
	met_skel s;

	met_skel_nite(&s);
	stand(last, 0, 2000);
	met_bone_lengths(&s, (const float (*)[3])last, ref);
	memcpy(pred, last, sizeof(last));
	memcpy(truth, last, sizeof(last));
	pred[KSK_J_L_FOOT][1] -= 10;
	met_direct_init(&m, 5);
	met_direct_add_pose(&m, &s, (const float (*)[3])last, both,
	    (const float (*)[3])pred, both, (const float (*)[3])truth, both, ref);
	met_direct_result_get(&m, &r);
	near(r.fse, 50, 1e-9, "direct: one foot of two slid 10 mm: fse 100 / 2");
	near(r.tbmse, 100.0 / 15, 1e-9, "direct: total body mse 100 / 15");
	near(r.tbe, 100.0 / 15, 1e-9, "direct: energy of the prediction 100 / 15");
	near(r.tbe_truth, 0, 0, "direct: energy of the truth 0");
	near(r.lle, 100.0 / 14, 1e-4, "direct: lle of a 10 mm longer shin");
	near(r.accuracy, 1, 0, "direct: contacts all right");
}

/* The suite's one generator (rng.h), seeded at the start of main(). */
static rng_state rng;

static void
test_bme(void)
{
	static const int dims[3] = { 3, 45, 225 };
	int t;

	for (t = 0; t < 3; t++) {
		int n = 1500, dim = dims[t], nq = 300, i, k, same = 1;
		float *data = malloc((size_t)n * dim * sizeof(float));
		float *q = malloc((size_t)dim * sizeof(float));
		bme_index *x;
		int64_t visits = 0;
		char desc[128];

		if (data == NULL || q == NULL)
			abort();
		for (i = 0; i < n * dim; i++)
			data[i] = (float)(rng_uniform(&rng) * 1000 - 500);
		/* duplicates and ties */
		memcpy(data + 10 * dim, data + 20 * dim, dim * sizeof(float));
		x = bme_index_new(data, n, dim);
		check(x != NULL, "vp-tree built");
		if (x == NULL)
			abort();
		for (k = 0; k < nq; k++) {
			double d2a, d2b;
			int ia, ib;

			for (i = 0; i < dim; i++)
				q[i] = k % 3 == 0 ? data[(size_t)(k * 7 % n) * dim + i] +
				    (float)(rng_uniform(&rng) - 0.5) : (float)(rng_uniform(&rng) * 1000 - 500);
			ia = bme_index_nearest(x, q, &d2a, &visits);
			ib = bme_brute_nearest(data, n, dim, q, &d2b);
			if (d2a != d2b || ia < 0 || ib < 0)
				same = 0;
			/* a hint, good or bad, changes nothing */
			bme_index_nearest_hint(x, q, k * 13 % n, &d2a, NULL);
			if (d2a != d2b)
				same = 0;
		}
		snprintf(desc, sizeof(desc),
		    "vp-tree nearest, with and without a hint, equals brute force exactly "
		    "(%d-dim, %d queries)", dim, nq);
		check(same, desc);
		bme_index_free(x);
		free(data);
		free(q);
	}
}

/* Trees of one point, of one leaf and just over a leaf. */
static void
test_bme_small(void)
{
	static const int sizes[4] = { 1, 2, 8, 9 };
	float data[9 * 6], q[6];
	int t, i, k, same = 1;

	for (t = 0; t < 4; t++) {
		int n = sizes[t];
		bme_index *x;

		for (i = 0; i < n * 6; i++)
			data[i] = (float)(rng_uniform(&rng) * 10);
		if ((x = bme_index_new(data, n, 6)) == NULL)
			abort();
		for (k = 0; k < 50; k++) {
			double a, b;
			for (i = 0; i < 6; i++)
				q[i] = (float)(rng_uniform(&rng) * 10);
			bme_index_nearest(x, q, &a, NULL);
			bme_brute_nearest(data, n, 6, q, &b);
			if (a != b)
				same = 0;
		}
		bme_index_free(x);
	}
	check(same, "vp-trees of 1, 2, 8 and 9 points equal brute force");
	check(bme_index_new(data, 0, 6) == NULL, "no tree of 0 points");
}

int
main(void)
{
	rng_seed(&rng, 2463534242);
	test_features();
	test_lle();
	test_feet();
	test_body();
	test_contacts();
	test_direct();
	test_bme();
	test_bme_small();
	printf("1..%d\n", tap_count);
	return tap_failed;
}
