/* SPDX-License-Identifier: MIT */
/*
 * ksync/offset.c - ksync -e: the clock offset of two views from joint speeds
 *
 * Each joint's speed is the same whichever camera sees it (a rigid motion
 * between the cameras changes positions, not distances travelled), so
 * each joint gives one pair of signals to line up; depth noise, inferred
 * (occluded) joints and a side view disturb some joints much more than
 * others, so every joint is correlated on its own, weighted by its
 * confidence, and the correlations are averaged with those weights.
 *
 * The speeds are resampled onto a common grid by a Gaussian kernel of one
 * frame period (the slower input's median step between tracked frames).
 * A narrower kernel, or linear interpolation, averages two noisy frames between the frames and none at
 * them, so the resampled noise, and with it the correlation, swings with
 * the fraction of a frame by which the grids are shifted: that bias alone
 * moved the estimate by a whole frame on a real three-camera take.  With
 * sigma = one period the kernel's summed weight and summed squared weight
 * vary with that fraction by about 1e-4 of their mean (2 exp(-pi^2)).
 * The overlap of the windows chooses between peaks but does not move one.
 * The uncertainty comes from jackknifes over the joints and over time,
 * near the peak only, from each joint's speeds resampled again.
 *
 * For weights w = wa(m + L) wb(m), every sum a weighted correlation needs
 * (sum w, w a, w b, w a^2, w b^2, w a b) is a cross-correlation of two
 * per-input sequences, so all lags cost six FFTs per input and joint.
 */
#include <config.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "offset.h"
#include "take.h"

/* In-place iterative radix-2 FFT of N (a power of 2) complex values
 * RE, IM; INV: inverse, unscaled. */
static void
fft(double *re, double *im, long n, int inv)
{
	long i, j, k, len;

	for (i = 1, j = 0; i < n; i++) {
		long bit = n >> 1;

		for (; j & bit; bit >>= 1)
			j ^= bit;
		j ^= bit;
		if (i < j) {
			double t = re[i]; re[i] = re[j]; re[j] = t;
			t = im[i]; im[i] = im[j]; im[j] = t;
		}
	}
	for (len = 2; len <= n; len <<= 1) {
		double ang = 2 * M_PI / (double)len * (inv ? 1 : -1);
		double wr = cos(ang), wi = sin(ang);

		for (i = 0; i < n; i += len) {
			double cr = 1, ci = 0;

			for (k = 0; k < len / 2; k++) {
				long a = i + k, b = i + k + len / 2;
				double xr = re[b] * cr - im[b] * ci;
				double xi = re[b] * ci + im[b] * cr;
				double t;

				re[b] = re[a] - xr;
				im[b] = im[a] - xi;
				re[a] += xr;
				im[a] += xi;
				t = cr * wr - ci * wi;
				ci = cr * wi + ci * wr;
				cr = t;
			}
		}
	}
}

/*
 * Joint J's speed in T, resampled at T0 + k GRID for k < NG by a Gaussian
 * kernel of SIGMA µs: weight W[k] (the kernel-weighted confidence of the
 * speed samples near it) and value X[k] (their weighted mean, less the
 * weighted mean over the window).  Speeds are taken between consecutive
 * tracked frames only (take.h's breaks, a little more tolerant of dropped
 * frames, at STEP µs a frame).  Returns the summed weight.
 */
static double
smooth_speed(const offset_track *t, double step, int j, double t0, long ng, double sigma,
    double *w, double *x)
{
	double reach = 4 * sigma, sw = 0, sx = 0;
	long c, k;

	for (k = 0; k < ng; k++)
		w[k] = x[k] = 0;
	for (c = 1; c < t->n; c++) {
		const offset_frame *a = &t->fr[c - 1], *b = &t->fr[c];
		const offset_joint *q = &t->jt[c * t->nj + j];
		double dt = (double)(b->host_us - a->host_us), v, tm, cf = q->conf;
		long k0, k1;

		if (take_breaks(a->segment != b->segment, 1, dt, 2.5 * step) || !(cf > 0))
			continue;
		v = (double)q->dist / dt;
		if (!isfinite(v))
			continue;
		tm = ((double)a->host_us + (double)b->host_us) / 2;
		k0 = (long)ceil((tm - reach - t0) / OFFSET_GRID_US);
		k1 = (long)floor((tm + reach - t0) / OFFSET_GRID_US);
		if (k0 < 0)
			k0 = 0;
		for (k = k0; k <= k1 && k < ng; k++) {
			double u = (t0 + (double)k * OFFSET_GRID_US - tm) / sigma;
			double g = cf * exp(-0.5 * u * u);

			w[k] += g;
			x[k] += g * v;
		}
	}
	for (k = 0; k < ng; k++)
		if (w[k] > 1e-9) {
			x[k] /= w[k];
			sw += w[k];
			sx += w[k] * x[k];
		} else
			w[k] = x[k] = 0;
	for (k = 0; k < ng && sw > 0; k++)
		if (w[k] > 0)
			x[k] -= sx / sw;
	return sw;
}

/* Work space for the correlations of one joint. */
struct corr_ws {
	long n;			/* FFT size */
	double *br[3], *bi[3];	/* spectra of wb, wb b, wb b^2 */
	double *or[3], *oi[3];	/* sums, two real sequences per complex one */
	double *tr, *ti;	/* one spectrum of the first input */
};

static void
ws_free(struct corr_ws *ws)
{
	for (int i = 0; i < 3; i++) {
		free(ws->br[i]); free(ws->bi[i]);
		free(ws->or[i]); free(ws->oi[i]);
	}
	free(ws->tr); free(ws->ti);
}

static int
ws_alloc(struct corr_ws *ws, long n)
{
	int ok = 1;

	memset(ws, 0, sizeof *ws);
	ws->n = n;
	for (int i = 0; i < 3; i++) {
		ok &= (ws->br[i] = calloc((size_t)n, sizeof(double))) != NULL;
		ok &= (ws->bi[i] = calloc((size_t)n, sizeof(double))) != NULL;
		ok &= (ws->or[i] = calloc((size_t)n, sizeof(double))) != NULL;
		ok &= (ws->oi[i] = calloc((size_t)n, sizeof(double))) != NULL;
	}
	ok &= (ws->tr = calloc((size_t)n, sizeof(double))) != NULL;
	ok &= (ws->ti = calloc((size_t)n, sizeof(double))) != NULL;
	if (!ok)
		ws_free(ws);
	return ok ? 0 : -1;
}

/* Loads W X^P (P = 0, 1, 2) of NG points, zero-padded to the FFT size,
 * into RE, IM = 0, and transforms it. */
static void
load_spectrum(const struct corr_ws *ws, const double *w, const double *x, long ng, int p,
    double *re, double *im)
{
	for (long k = 0; k < ws->n; k++) {
		double v = k < ng ? w[k] : 0;

		if (k < ng && p >= 1)
			v *= x[k];
		if (k < ng && p == 2)
			v *= x[k];
		re[k] = v;
		im[k] = 0;
	}
	fft(re, im, ws->n, 0);
}

/* O += A conj(B), or with I, O += i A conj(B): the inverse transform of
 * O then holds the cross-correlation of two real sequences in its real
 * part and that of two more in its imaginary part. */
static void
acc(long n, double *or, double *oi, const double *ar, const double *ai, const double *br, const double *bi, int i)
{
	for (long k = 0; k < n; k++) {
		double pr = ar[k] * br[k] + ai[k] * bi[k], pi = ai[k] * br[k] - ar[k] * bi[k];

		if (i) {
			or[k] -= pi;
			oi[k] += pr;
		} else {
			or[k] += pr;
			oi[k] += pi;
		}
	}
}

/* A weighted correlation from its six sums Q (sum w, w a, w b, w a^2,
 * w b^2, w a b), times the weight, added to *NUM and the weight to *DEN;
 * nothing without weight or variance (no variance below 1e-9 of the
 * sums: rounding in the FFT). */
static void
corr_of(const double *q, double *num, double *den)
{
	double sw = q[0], va, vb, cv;

	if (!(sw > 1e-6))
		return;
	va = q[3] - q[1] * q[1] / sw;
	vb = q[4] - q[2] * q[2] / sw;
	cv = q[5] - q[1] * q[2] / sw;
	if (!(va > 1e-9 * fabs(q[3])) || !(vb > 1e-9 * fabs(q[4])))
		return;
	*num += cv / sqrt(va * vb) * sw;
	*den += sw;
}

/* The geometry of the lags: L from -(NB - 1) to NA - 1, index L + NB - 1. */
struct lags {
	long na, nb, nl, n;
	double a0, b0;
	double step[2];		/* median step between tracked frames, µs */
	unsigned char *ok;	/* the lag may be chosen */
};

/*
 * One joint's resampled speeds in both inputs (smooth_speed()): weights
 * w[I] and values x[I] of input I, len[I] grid points.  Each pass over
 * the joints resamples them again (the first pass and the jackknifes):
 * keeping every joint's would cost 16 bytes per joint and grid point,
 * 2 GiB for 64 joints at the longest windows.
 */
struct speeds {
	long len[2];
	double *w[2], *x[2];
	unsigned char *has;	/* [nj] the joint has weight in both inputs */
};

/* Joint J's speeds of T on LG's grids into SP; nonzero when the joint
 * has weight in both inputs. */
static int
speeds_of(struct speeds *sp, const offset_track t[2], const struct lags *lg, double sigma, int j)
{
	return smooth_speed(&t[1], lg->step[1], j, lg->b0, lg->nb, sigma, sp->w[1], sp->x[1]) > 0 &&
	    smooth_speed(&t[0], lg->step[0], j, lg->a0, lg->na, sigma, sp->w[0], sp->x[0]) > 0;
}

/*
 * The weighted correlation at every lag of one joint's speeds WA, XA (the
 * first input) and WB, XB (the second) into NUM (weight times
 * correlation) and DEN (weight); both zero where the joint has no weight
 * or no variance.
 */
static void
joint_corr(const struct lags *lg, struct corr_ws *ws, const double *wa, const double *xa,
    const double *wb, const double *xb, double *num, double *den)
{
	long n = lg->n, l;
	int i;

	for (i = 0; i < 3; i++)
		for (long k = 0; k < n; k++)
			ws->or[i][k] = ws->oi[i][k] = 0;
	for (i = 0; i < 3; i++)
		load_spectrum(ws, wb, xb, lg->nb, i, ws->br[i], ws->bi[i]);
	/* The real and imaginary parts of or[0]: sum w, sum w a; of or[1]:
	 * sum w b, sum w a^2; of or[2]: sum w b^2, sum w a b. */
	load_spectrum(ws, wa, xa, lg->na, 0, ws->tr, ws->ti);
	acc(n, ws->or[0], ws->oi[0], ws->tr, ws->ti, ws->br[0], ws->bi[0], 0);
	acc(n, ws->or[1], ws->oi[1], ws->tr, ws->ti, ws->br[1], ws->bi[1], 0);
	acc(n, ws->or[2], ws->oi[2], ws->tr, ws->ti, ws->br[2], ws->bi[2], 0);
	load_spectrum(ws, wa, xa, lg->na, 1, ws->tr, ws->ti);
	acc(n, ws->or[0], ws->oi[0], ws->tr, ws->ti, ws->br[0], ws->bi[0], 1);
	acc(n, ws->or[2], ws->oi[2], ws->tr, ws->ti, ws->br[1], ws->bi[1], 1);
	load_spectrum(ws, wa, xa, lg->na, 2, ws->tr, ws->ti);
	acc(n, ws->or[1], ws->oi[1], ws->tr, ws->ti, ws->br[0], ws->bi[0], 1);
	for (i = 0; i < 3; i++)
		fft(ws->or[i], ws->oi[i], n, 1);
	for (l = 0; l < lg->nl; l++) {
		long L = l - (lg->nb - 1), at = (L % n + n) % n;
		/* sum w, w a, w b, w a^2, w b^2, w a b */
		double q[6] = {
			ws->or[0][at] / (double)n, ws->oi[0][at] / (double)n,
			ws->or[1][at] / (double)n, ws->oi[1][at] / (double)n,
			ws->or[2][at] / (double)n, ws->oi[2][at] / (double)n
		};

		num[l] = den[l] = 0;
		if (lg->ok[l])
			corr_of(q, &num[l], &den[l]);
	}
}

/* The mean correlation at lag index L: (NUM - XN) / (DEN - XD). */
static double
rat(const double *num, const double *den, const double *xn, const double *xd, long l)
{
	double d = den[l] - (xd ? xd[l] : 0);

	return d > 0 ? (num[l] - (xn ? xn[l] : 0)) / d : 0;
}

/* Lag index L refined by a parabola through its neighbours, in grid
 * steps from lag 0 of the index. */
static double
refine(const struct lags *lg, const double *num, const double *den, const double *xn, const double *xd, long l)
{
	double frac = 0;

	if (l > 0 && l + 1 < lg->nl && lg->ok[l - 1] && lg->ok[l + 1]) {
		double rm = rat(num, den, xn, xd, l - 1), r0 = rat(num, den, xn, xd, l);
		double rp = rat(num, den, xn, xd, l + 1);

		if (rm - 2 * r0 + rp < 0)
			frac = 0.5 * (rm - rp) / (rm - 2 * r0 + rp);
		if (frac > 0.5 || frac < -0.5)
			frac = 0;
	}
	return (double)l + frac;
}

/* The lag index from L uphill on the mean correlation without the joint
 * XN, XD, among the lags that may be chosen. */
static long
climb(const struct lags *lg, const double *num, const double *den, const double *xn, const double *xd, long l)
{
	for (;;) {
		double r = rat(num, den, xn, xd, l);

		if (l > 0 && lg->ok[l - 1] && rat(num, den, xn, xd, l - 1) > r)
			l--;
		else if (l + 1 < lg->nl && lg->ok[l + 1] && rat(num, den, xn, xd, l + 1) > r)
			l++;
		else
			return l;
	}
}

/* T's median step between tracked frames (take.h's rule; 0 if no step
 * is positive), or -1 when out of memory. */
static double
median_step(const offset_track *t)
{
	double *d = malloc((size_t)(t->n > 1 ? t->n : 1) * sizeof *d), m;
	long c;

	if (d == NULL)
		return -1;
	for (c = 1; c < t->n; c++)
		d[c - 1] = (double)(t->fr[c].host_us - t->fr[c - 1].host_us);
	m = take_median_step(d, (size_t)(t->n > 1 ? t->n - 1 : 0));
	free(d);
	return m;
}

#define JK_BLOCKS 8	/* blocks of the time jackknife */

/* The jackknife variance of the K values THETA. */
static double
jk_var(const double *theta, int k)
{
	double mean = 0, ss = 0;

	if (k < 2)
		return 0;
	for (int i = 0; i < k; i++)
		mean += theta[i] / k;
	for (int i = 0; i < k; i++)
		ss += (theta[i] - mean) * (theta[i] - mean);
	return (double)(k - 1) / k * ss;
}

#define JK_BAND 10	/* grid steps each side of the peak that it may move to */

/*
 * The jackknifes' variances (grid steps squared), the peak at lag index
 * BEST: over the joints into *VJ (when USED >= 2 joints took part), over
 * time into *VT.  Both follow the peak within JK_BAND of BEST only, where
 * each joint's six sums per lag are summed directly from its speeds (in
 * SP, for the joints SP->has),
 * split into the JK_BLOCKS blocks of the overlap at BEST (each pair of
 * points of a lag belongs to the block of its midpoint): about one pass
 * over the overlap per joint, not one set of FFTs per joint or block.
 * A joint left out takes its correlation over all blocks off the mean; a
 * block left out takes its sums off every joint's.  Returns an OFFSET_*
 * code.
 */
static int
jackknifes(const offset_track t[2], const struct lags *lg, double sigma, struct speeds *sp,
    int nj, int used, long best, double *vj, double *vt)
{
	long lo = best - JK_BAND > 0 ? best - JK_BAND : 0;
	long hi = best + JK_BAND < lg->nl - 1 ? best + JK_BAND : lg->nl - 1, nb = hi - lo + 1;
	long L = best - (lg->nb - 1), m0 = L < 0 ? -L : 0, m1 = lg->nb < lg->na - L ? lg->nb : lg->na - L;
	double *sums = calloc((size_t)(JK_BLOCKS * nb * 6), sizeof *sums);
	/* Band lag I: block B left out at bn, bd[B nb + I]; joint J alone
	 * at jn, jd[J nb + I]; all joints at tn, td[I]. */
	double *bn = calloc((size_t)(JK_BLOCKS * nb), sizeof *bn), *bd = calloc((size_t)(JK_BLOCKS * nb), sizeof *bd);
	double *jn = calloc((size_t)nj * (size_t)nb, sizeof *jn), *jd = calloc((size_t)nj * (size_t)nb, sizeof *jd);
	double *tn = calloc((size_t)nb, sizeof *tn), *td = calloc((size_t)nb, sizeof *td);
	double *theta = calloc((size_t)(nj > JK_BLOCKS ? nj : JK_BLOCKS), sizeof *theta);
	unsigned char *ok = malloc((size_t)nb);
	struct lags band;
	int b, k, j, rc = OFFSET_NOMEM;

	*vj = *vt = 0;
	if (sums == NULL || bn == NULL || bd == NULL || jn == NULL || jd == NULL || tn == NULL ||
	    td == NULL || theta == NULL || ok == NULL)
		goto out;
	rc = OFFSET_OK;
	/* The band as lags of its own, index I for lag index lo + I. */
	memset(&band, 0, sizeof band);
	band.nl = nb;
	band.ok = ok;
	for (long i = 0; i < nb; i++)
		ok[i] = lg->ok[lo + i];
	for (j = 0; j < nj; j++) {
		const double *wa = sp->w[0], *xa = sp->x[0], *wb = sp->w[1], *xb = sp->x[1];
		double tot[6];

		if (!sp->has[j])
			continue;
		speeds_of(sp, t, lg, sigma, j);
		memset(sums, 0, (size_t)(JK_BLOCKS * nb * 6) * sizeof *sums);
		for (long l = lo; l <= hi; l++) {
			long Ll = l - (lg->nb - 1), p0 = Ll < 0 ? -Ll : 0;
			long p1 = lg->nb < lg->na - Ll ? lg->nb : lg->na - Ll;

			if (!ok[l - lo])
				continue;
			for (long m = p0; m < p1; m++) {
				double w = wa[m + Ll] * wb[m], a = xa[m + Ll], bv = xb[m], *q;
				/* The block of the pair's midpoint, the same
				 * whichever input comes first. */
				long blk = (long)floor(((double)(m - m0) + (double)(Ll - L) / 2) * JK_BLOCKS / (double)(m1 - m0));

				if (w == 0)
					continue;
				blk = blk < 0 ? 0 : blk >= JK_BLOCKS ? JK_BLOCKS - 1 : blk;
				q = &sums[(blk * nb + (l - lo)) * 6];
				q[0] += w;
				q[1] += w * a;
				q[2] += w * bv;
				q[3] += w * a * a;
				q[4] += w * bv * bv;
				q[5] += w * a * bv;
			}
		}
		for (long i = 0; i < nb; i++) {
			for (int c = 0; c < 6; c++) {
				tot[c] = 0;
				for (b = 0; b < JK_BLOCKS; b++)
					tot[c] += sums[(b * nb + i) * 6 + c];
			}
			corr_of(tot, &jn[j * nb + i], &jd[j * nb + i]);
			tn[i] += jn[j * nb + i];
			td[i] += jd[j * nb + i];
			for (b = 0; b < JK_BLOCKS; b++) {
				double q[6];

				for (int c = 0; c < 6; c++)
					q[c] = tot[c] - sums[(b * nb + i) * 6 + c];
				corr_of(q, &bn[b * nb + i], &bd[b * nb + i]);
			}
		}
	}
	if (used >= 2) {
		for (j = k = 0; j < nj; j++)
			if (sp->has[j])
				theta[k++] = (double)lo + refine(&band, tn, td, &jn[j * nb], &jd[j * nb],
				    climb(&band, tn, td, &jn[j * nb], &jd[j * nb], best - lo));
		*vj = jk_var(theta, k);
	}
	/* Blocks too short to leave out tell nothing. */
	if (m1 - m0 >= 2 * JK_BLOCKS) {
		for (b = k = 0; b < JK_BLOCKS; b++)
			if (bd[b * nb + best - lo] > 0)
				theta[k++] = (double)lo + refine(&band, &bn[b * nb], &bd[b * nb], NULL, NULL,
				    climb(&band, &bn[b * nb], &bd[b * nb], NULL, NULL, best - lo));
		*vt = jk_var(theta, k);
	}
out:
	free(sums); free(bn); free(bd); free(jn); free(jd); free(tn); free(td); free(theta); free(ok);
	return rc;
}

static void
speeds_free(struct speeds *sp)
{
	for (int i = 0; i < 2; i++) {
		free(sp->w[i]);
		free(sp->x[i]);
	}
	free(sp->has);
}

/* Room for one joint's speeds on LG's grids, and NJ flags; -1 out of
 * memory. */
static int
speeds_alloc(struct speeds *sp, const struct lags *lg, int nj)
{
	int ok = 1;

	memset(sp, 0, sizeof *sp);
	sp->len[0] = lg->na;
	sp->len[1] = lg->nb;
	for (int i = 0; i < 2; i++) {
		ok &= (sp->w[i] = malloc((size_t)sp->len[i] * sizeof(double))) != NULL;
		ok &= (sp->x[i] = malloc((size_t)sp->len[i] * sizeof(double))) != NULL;
	}
	ok &= (sp->has = calloc((size_t)nj, 1)) != NULL;
	if (!ok)
		speeds_free(sp);
	return ok ? 0 : -1;
}

int
offset_estimate(const offset_track t[2], double max_offset, offset_result *r)
{
	struct lags lg;
	struct corr_ws ws;
	struct speeds sp;
	double *num = NULL, *den = NULL, *jn = NULL, *jd = NULL;
	double sigma, da, db, maxden = 0, bestscore = -HUGE_VAL;
	long minover, l, best = -1;
	int j, nj = t[0].nj, rc = OFFSET_NOMEM, used = 0;

	memset(&lg, 0, sizeof lg);
	lg.a0 = (double)t[0].fr[0].host_us;
	lg.b0 = (double)t[1].fr[0].host_us;
	da = (double)t[0].fr[t[0].n - 1].host_us - lg.a0;
	db = (double)t[1].fr[t[1].n - 1].host_us - lg.b0;
	if (da / OFFSET_GRID_US + db / OFFSET_GRID_US + 2 > (double)OFFSET_MAX_GRID)
		return OFFSET_TOO_LONG;
	lg.na = (long)(da / OFFSET_GRID_US) + 1;
	lg.nb = (long)(db / OFFSET_GRID_US) + 1;
	lg.nl = lg.na + lg.nb - 1;
	for (lg.n = 1; lg.n < lg.na + lg.nb; lg.n <<= 1)
		;
	/* The kernel follows the frames as they came, whatever the headers
	 * say; never narrower than the grid. */
	if ((lg.step[0] = median_step(&t[0])) < 0 || (lg.step[1] = median_step(&t[1])) < 0)
		return OFFSET_NOMEM;
	sigma = fmax(OFFSET_GRID_US, fmax(lg.step[0], lg.step[1]));
	if (ws_alloc(&ws, lg.n) < 0)
		return OFFSET_NOMEM;
	if (speeds_alloc(&sp, &lg, nj) < 0) {
		ws_free(&ws);
		return OFFSET_NOMEM;
	}
	lg.ok = calloc((size_t)lg.nl, 1);
	num = calloc((size_t)lg.nl, sizeof *num);
	den = calloc((size_t)lg.nl, sizeof *den);
	jn = calloc((size_t)lg.nl, sizeof *jn);
	jd = calloc((size_t)lg.nl, sizeof *jd);
	if (lg.ok == NULL || num == NULL || den == NULL || jn == NULL || jd == NULL)
		goto out;
	/* Lags at which the windows overlap by half the shorter one, within
	 * MAX_OFFSET. */
	minover = (lg.na < lg.nb ? lg.na : lg.nb) / 2;
	if (minover < 2)
		minover = 2;
	for (l = 0; l < lg.nl; l++) {
		long L = l - (lg.nb - 1), m0 = L < 0 ? -L : 0, m1 = lg.nb < lg.na - L ? lg.nb : lg.na - L;

		lg.ok[l] = m1 - m0 >= minover &&
		    !(max_offset > 0 && fabs(lg.a0 - lg.b0 + (double)L * OFFSET_GRID_US) > max_offset);
		if (lg.ok[l])
			best = l;
	}
	if (best < 0) {
		rc = OFFSET_NO_LAG;
		goto out;
	}
	for (j = 0; j < nj; j++) {
		if (!speeds_of(&sp, t, &lg, sigma, j))
			continue;
		sp.has[j] = 1;
		used++;
		joint_corr(&lg, &ws, sp.w[0], sp.x[0], sp.w[1], sp.x[1], jn, jd);
		for (l = 0; l < lg.nl; l++) {
			num[l] += jn[l];
			den[l] += jd[l];
		}
	}
	for (l = 0; l < lg.nl; l++)
		maxden = fmax(maxden, den[l]);
	/*
	 * The peak: of the local maxima of the mean correlation, the one
	 * with the largest correlation times overlap (weighted sum over the
	 * largest weight), so that of two equally good matches of a periodic
	 * motion the one with the larger overlap wins.  The overlap only
	 * chooses between peaks and does not move one: it is largest where
	 * the windows' starts line up, and would pull every estimate there.
	 */
	for (l = 0; l < lg.nl; l++) {
		double rr = rat(num, den, NULL, NULL, l), score;

		if (!lg.ok[l])
			continue;
		if (l > 0 && lg.ok[l - 1] && rat(num, den, NULL, NULL, l - 1) > rr)
			continue;
		if (l + 1 < lg.nl && lg.ok[l + 1] && rat(num, den, NULL, NULL, l + 1) >= rr)
			continue;
		score = maxden > 0 ? num[l] / maxden : 0;
		if (score > bestscore) {
			bestscore = score;
			best = l;
		}
	}
	r->offset = lg.a0 - lg.b0 + (refine(&lg, num, den, NULL, NULL, best) - (double)(lg.nb - 1)) * OFFSET_GRID_US;
	r->corr = rat(num, den, NULL, NULL, best);
	r->uncertainty = NAN;
	/*
	 * The uncertainty, from two jackknifes: over the joints (each left
	 * out in turn), for the disagreement between them, and over
	 * JK_BLOCKS blocks of the overlap (each left out of both inputs in
	 * turn), for the noise of the motion over time.  Each one left out
	 * moves the peak (followed uphill from the chosen one, within
	 * JK_BAND grid steps); the spread of those peaks gives a standard
	 * error, and the two are added as variances: the joints' noise is
	 * not independent (one body, one depth error), so neither alone is
	 * enough.
	 */
	{
		double vj, vt;

		if ((rc = jackknifes(t, &lg, sigma, &sp, nj, used, best, &vj, &vt)) != OFFSET_OK)
			goto out;
		/* A peak at the edge of the lags searched (-m) is no maximum:
		 * the jackknifes cannot move it, and no spread means nothing. */
		if (used >= 1 && (used >= 2 || vt > 0) && best > 0 && best + 1 < lg.nl &&
		    lg.ok[best - 1] && lg.ok[best + 1])
			r->uncertainty = sqrt(vj + vt) * OFFSET_GRID_US;
	}
	rc = OFFSET_OK;
out:
	ws_free(&ws);
	speeds_free(&sp);
	free(lg.ok); free(num); free(den); free(jn); free(jd);
	return rc;
}
