/* SPDX-License-Identifier: MIT */
/*
 * kmetric-recovery.c - how long a rollout takes to recover from a push
 * (krollout --push): the time until the windowed body matching error and
 * the energy are back within a band of their level before the push, and
 * stay there.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>

#include "kmetric.h"

static void
put(FILE *fp, double v)
{
	if (isnan(v))
		fputs("\tnan", fp);
	else if (fabs(v) < KM_ZERO)
		fputs("\t0", fp);
	else
		fprintf(fp, "\t%.6g", v);
}

/*
 * B(t), the body matching error of the window of W frames that ends at
 * frame t, is BMEW[t - W + 1]; E(t) = SMOOTH[t] is the energy of the
 * second up to t over the reference's.  Both look back, so neither sees
 * the push before it happens.
 */
static double
b_at(const double *bmew, long t, int W)
{
	return t - W + 1 >= 0 ? bmew[t - W + 1] : NAN;
}

/*
 * The band: the range each measure swept in the PRE seconds before the
 * push (a cyclic motion's error and energy swing with the cycle), widened
 * by the factor band on both sides, plus band_mm2 for the error.
 */
typedef struct band {
	double b_hi, e_lo, e_hi;
} band;

static int
within(const band *bd, double b, double e)
{
	return b <= bd->b_hi && e >= bd->e_lo && e <= bd->e_hi;
}

int
km_recovery_rows(FILE *fp, int *header, const km_opts *o, const char *key,
    const char *path, const double *bmew, const double *smooth, long n, int W,
    double rate)
{
	long kp = lround(o->push_at * rate), pre = lround(o->pre * rate);
	long hold = lround(o->hold * rate), after = kp + lround(rate), t, u, nb = 0, ne = 0;
	double pre_b = 0, pre_e = 0, peak_b = -INFINITY, peak_e = -INFINITY;
	double emin = INFINITY, emax = -INFINITY, rec = NAN;
	double pre_bmax = -INFINITY, pre_emin = INFINITY, pre_emax = -INFINITY;
	long from;
	band bd;

	if (hold < 1)
		hold = 1;
	if (kp >= n) {
		tool_frame_error(path, -1, "the push at %g s is not before the end (%g s)",
		    o->push_at, n / rate);
		return -1;
	}
	for (t = kp - pre > 0 ? kp - pre : 0; t < kp; t++) {
		double b = b_at(bmew, t, W);

		if (isfinite(b)) {
			pre_b += b;
			pre_bmax = fmax(pre_bmax, b);
			nb++;
		}
		if (isfinite(smooth[t])) {
			pre_e += smooth[t];
			pre_emin = fmin(pre_emin, smooth[t]);
			pre_emax = fmax(pre_emax, smooth[t]);
			ne++;
		}
	}
	if (nb == 0 || ne == 0) {
		tool_frame_error(path, kp, "no windows before the push to measure "
		    "its level on (the push needs %d frames before it)", W);
		return -1;
	}
	pre_b /= nb;
	pre_e /= ne;
	bd.b_hi = pre_bmax * (1 + o->band) + o->band_mm2;
	bd.e_lo = pre_emin * (1 - o->band);
	bd.e_hi = pre_emax * (1 + o->band);
	for (t = kp; t < n; t++) {
		double b = b_at(bmew, t, W);

		if (isfinite(b))
			peak_b = fmax(peak_b, b);
		if (isfinite(smooth[t]))
			peak_e = fmax(peak_e, smooth[t]);
	}
	/* the first frame from which HOLD frames in a row are within the band */
	for (t = kp; t + hold <= n && isnan(rec); t++) {
		for (u = t; u < t + hold; u++)
			if (!within(&bd, b_at(bmew, u, W), smooth[u]))
				break;
		if (u == t + hold)
			rec = (t - kp) / rate;
		else
			t = u;  /* no run can start before the frame that failed */
	}
	/*
	 * Deadlock and chaos as --long flags them, from the recovery on (or,
	 * without one, from a second after the push, when the push's own
	 * energy has left the one-second average) to the end.
	 */
	from = isnan(rec) ? after : kp + lround(rec * rate);
	for (t = from; t < n; t++)
		if (isfinite(smooth[t])) {
			emin = fmin(emin, smooth[t]);
			emax = fmax(emax, smooth[t]);
		}
	if (!*header) {
		fputs("name\tpush_s\tpre_bmew_mm2\tpre_tbe_norm\tpeak_bmew_mm2\tpeak_tbe_norm"
		    "\trecovery_s\trecovered\tdeadlock\tchaos\n", fp);
		*header = 1;
	}
	for (const char *c = key; *c != '\0'; c++)
		fputc(*c == '\t' || *c == '\n' ? '_' : *c, fp);
	put(fp, o->push_at);
	put(fp, pre_b);
	put(fp, pre_e);
	put(fp, isfinite(peak_b) ? peak_b : NAN);
	put(fp, isfinite(peak_e) ? peak_e : NAN);
	put(fp, rec);
	put(fp, !isnan(rec));
	put(fp, isfinite(emin) ? emin < o->deadlock : NAN);
	put(fp, isfinite(emax) ? emax > o->chaos : NAN);
	fputc('\n', fp);
	return 0;
}
