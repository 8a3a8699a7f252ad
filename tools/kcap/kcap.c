/* SPDX-License-Identifier: MIT */
/* kcap.c - capture skeletons from Kinect sensors, or simulate two */
#include <config.h>

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "kcap.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp,
	    "usage: %s --sim MOVEMENT [-f] [--views N] [--seconds S | --frames N] [--seed N]\n"
	    "            [--truth FILE] [--actor-scale X] [--realtime] [FAULT OPTIONS]\n"
	    "            [-o FILE ...]\n"
	    "       %s [-f] [-d DEVICE ...] [--nite PATH] [--nite-only] [--user WHO]\n"
	    "            [--seconds S | --frames N] [--queue N] [--smoothing X] [--speed X]\n"
	    "            [-o FILE ...]\n"
	    "       %s --list\n"
	    "       %s --reset N\n", progname, progname, progname, progname);
	if (status == EXIT_SUCCESS)
		fputs("Capture skeletons from one or two Kinect sensors through OpenNI2 and\n"
		    "NiTE2, or simulate two sensors watching an actor; one stream per sensor.\n\n"
		    "Simulator:\n"
		    "      --sim MOVEMENT     lr-punch, lr-step, llrr-step, llr-punch1, llr-punch2\n"
		    "      --views N          sensors to simulate, 1 or 2 (default: one per -o)\n"
		    "      --seed N           random seed (default 1)\n"
		    "      --truth FILE       also write the ground truth (world space)\n"
		    "      --actor-scale X    actor height / 1750 mm (default 1)\n"
		    "      --realtime         produce frames at 30 a second, like sensors\n"
		    "      --jitter MM        per-frame joint noise across the view (default 5)\n"
		    "      --depth-error MM   per-frame joint noise along the view (default 10)\n"
		    "      --fold-rate R      fraction of frames with a folded knee/elbow (0)\n"
		    "      --swap-rate R      fraction of frames with swapped legs (0)\n"
		    "      --loss-rate R      fraction of frames with tracking lost (0)\n"
		    "      --drop-rate R      fraction of frames missing from a stream (0)\n"
		    "      --turn DEG         amplitude of an extra slow body turn (0)\n"
		    "      --floor-tilt DEG   error of the reported floor normal (0.5)\n"
		    "      --floor-offset MM  error of the reported floor height (40)\n"
		    "      --ts-jitter MS     host timestamps late by up to this (4)\n"
		    "      --clock-offset MS  sensor 1's host timestamps minus sensor 0's (0)\n"
		    "Sensors:\n"
		    "  -d, --device DEVICE    OpenNI2 URI, device index or .oni file (repeatable)\n"
		    "      --nite PATH        libNiTE2.so or its folder (default: $KSKEL_NITE2,\n"
		    "                         $NITE2_REDIST64, then the library path)\n"
		    "      --nite-only        let NiTE2 open the default device itself\n"
		    "      --user WHO         first, largest or a user id (default first)\n"
		    "      --queue N          frames queued per sensor before drops (default 64)\n"
		    "      --smoothing X      NiTE2 skeleton smoothing, 0..1 (default: NiTE's)\n"
		    "      --speed X          play .oni recordings X times as fast (default 1)\n"
		    "      --list             list Kinect sensors on USB and OpenNI2 devices\n"
		    "      --reset N          reset Kinect sensor N of --list over USB\n"
		    "Both:\n"
		    "      --seconds S        stop after S seconds (simulator default 10)\n"
		    "      --frames N         stop after N frames per sensor\n"
		    "  -o, --output FILE      write the next sensor's stream to FILE\n"
		    "  -f, --force            write binary data even to a terminal\n"
		    "  -h, --help             display this help and exit\n"
		    "  -V, --version          output version information and exit\n", fp);
	exit(status);
}

enum {
	O_SIM = 256, O_VIEWS, O_SEED, O_TRUTH, O_SCALE, O_JITTER, O_DEPTH, O_FOLD,
	O_SWAP, O_LOSS, O_DROP, O_TURN, O_FTILT, O_FOFF, O_TSJIT, O_CLOCK,
	O_NITE, O_NITE_ONLY, O_USER, O_QUEUE, O_SMOOTH, O_LIST, O_RESET,
	O_SECONDS, O_FRAMES, O_REALTIME, O_SPEED
};

/* Sleeps until frame K of a capture that started at T0 is due at
 * KCAP_RATE; returns early on a signal. */
static void
pace(const struct timespec *t0, long k)
{
	struct timespec due = *t0;
	long long ns = (long long)((double)k * 1e9 / KCAP_RATE);

	due.tv_sec += (time_t)(ns / 1000000000LL);
	due.tv_nsec += (long)(ns % 1000000000LL);
	if (due.tv_nsec >= 1000000000L) {
		due.tv_sec++;
		due.tv_nsec -= 1000000000L;
	}
	clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL);
}

/*
 * The simulator: NFRAMES instants, or fewer when SIGINT or SIGTERM comes,
 * which ends every stream (truth included) cleanly, as with sensors.
 * REALTIME paces the frames at the sensors' rate.
 */
static int
run_sim(const sim_opts *so, long nframes, int realtime,
    const char *const outname[], const char *truthname, int force)
{
	int ost;
	struct timespec t0;
	tool_out *out[KCAP_MAX_SENSORS] = { NULL, NULL }, *tout = NULL;
	ksk_writer *w[KCAP_MAX_SENSORS] = { NULL, NULL }, *tw = NULL;
	ksk_header *h = NULL;
	static ksk_frame fr[KCAP_MAX_SENSORS], tf;
	ksk_frame *fp[KCAP_MAX_SENSORS] = { &fr[0], &fr[1] };
	int present[KCAP_MAX_SENSORS], i, status = EXIT_DATA;
	long k;
	sim *s;

	/* Before any output is opened; see kcap-stop.c. */
	kcap_stop_install();
	if ((s = sim_new(so)) == NULL) {
		tool_error("out of memory");
		return EXIT_DATA;
	}
	for (i = -1; i < so->views; i++) {
		tool_out **op = i < 0 ? &tout : &out[i];
		ksk_writer **wp = i < 0 ? &tw : &w[i];

		if ((h = sim_header(s, i)) == NULL) {
			tool_error("out of memory");
			goto fail;
		}
		ksk_frame_init(i < 0 ? &tf : &fr[i], h);
		if (i < 0 && truthname == NULL) {
			ksk_header_free(h);
			continue;
		}
		if ((ost = tool_out_create(op, i < 0 ? truthname : outname[i], 1, force)) != 0) {
			status = ost;
			ksk_header_free(h);
			goto fail;
		}
		*wp = tool_writer_open(*op, h, 0);
		ksk_header_free(h);
		if (*wp == NULL)
			goto fail;
	}
	clock_gettime(CLOCK_MONOTONIC, &t0);
	for (k = 0; k < nframes && !kcap_stop_requested(); k++) {
		if (realtime && k > 0) {
			pace(&t0, k);
			if (kcap_stop_requested())
				break;
		}
		sim_next(s, &tf, fp, present);
		for (i = 0; i < so->views; i++)
			if (present[i] && tool_writer_put(w[i], out[i], &fr[i]) < 0)
				goto fail;
		if (tw != NULL && tool_writer_put(tw, tout, &tf) < 0)
			goto fail;
	}
	status = EXIT_SUCCESS;
	for (i = -1; i < so->views; i++) {
		tool_out **op = i < 0 ? &tout : &out[i];
		ksk_writer **wp = i < 0 ? &tw : &w[i];

		if (*wp != NULL && tool_writer_finish(*wp, *op) < 0)
			status = EXIT_DATA;
		*wp = NULL;
		*op = NULL;
	}
	sim_free(s);
	return status;
fail:
	for (i = 0; i < so->views; i++)
		tool_writer_discard(w[i], out[i]);
	tool_writer_discard(tw, tout);
	sim_free(s);
	return status;
}

/* The command line, as read. */
typedef struct args {
	const char *outname[KCAP_MAX_SENSORS];
	const char *truth;
	int force, nout, views, list, sim_mode, realtime;
	int sim_opt;            /* a simulator option was given */
	int hw_opt;             /* a sensor option was given */
	int ndev;
	long reset, frames;
	double seconds;
	sim_opts so;
	cap_opts co;
} args;

/* Reads simulator option C (not --sim's MOVEMENT, which main() takes).
 * Returns 0, or -1 when C is not one. */
static int
sim_option(args *a, int c, const char *arg)
{
	sim_opts *so = &a->so;

	switch (c) {
	case O_SEED: so->seed = (uint64_t)opt_long("seed", arg, 0, 0x7fffffffL); break;
	case O_TRUTH: a->truth = arg; break;
	case O_SCALE: so->actor_scale = opt_double("actor-scale", arg, 0.5, 1.5); break;
	case O_JITTER: so->jitter = opt_double("jitter", arg, 0, 200); break;
	case O_DEPTH: so->depth_error = opt_double("depth-error", arg, 0, 200); break;
	case O_FOLD: so->fold_rate = opt_double("fold-rate", arg, 0, 0.9); break;
	case O_SWAP: so->swap_rate = opt_double("swap-rate", arg, 0, 0.9); break;
	case O_LOSS: so->loss_rate = opt_double("loss-rate", arg, 0, 0.9); break;
	case O_DROP: so->drop_rate = opt_double("drop-rate", arg, 0, 0.9); break;
	case O_TURN: so->turn = opt_double("turn", arg, 0, 90); break;
	case O_FTILT: so->floor_tilt = opt_double("floor-tilt", arg, 0, 30); break;
	case O_FOFF: so->floor_offset = opt_double("floor-offset", arg, 0, 500); break;
	case O_TSJIT: so->ts_jitter = opt_double("ts-jitter", arg, 0, 30); break;
	case O_CLOCK: so->clock_offset = opt_double("clock-offset", arg, -1000, 1000); break;
	case O_REALTIME: a->realtime = 1; break;
	default: return -1;
	}
	a->sim_opt = 1;
	return 0;
}

/* Reads sensor option C.  Returns 0, EXIT_USAGE after a message, or -1
 * when C is not one. */
static int
sensor_option(args *a, int c, const char *arg)
{
	cap_opts *co = &a->co;

	switch (c) {
	case 'd':
		if (a->ndev == KCAP_MAX_SENSORS) {
			tool_error("at most %d sensors", KCAP_MAX_SENSORS);
			return EXIT_USAGE;
		}
		co->device[a->ndev++] = arg;
		break;
	case O_NITE: co->nite = arg; break;
	case O_NITE_ONLY: co->nite_only = 1; break;
	case O_USER:
		if (strcmp(arg, "first") == 0)
			co->user = CAP_USER_FIRST;
		else if (strcmp(arg, "largest") == 0)
			co->user = CAP_USER_LARGEST;
		else
			co->user = (int)opt_long("user", arg, 1, 32767);
		break;
	case O_QUEUE: co->queue = (int)opt_long("queue", arg, 1, 4096); break;
	case O_SMOOTH: co->smoothing = (float)opt_double("smoothing", arg, 0, 1); break;
	case O_SPEED: co->speed = opt_double("speed", arg, 0.1, 100); break;
	default: return -1;
	}
	a->hw_opt = 1;
	return 0;
}

/* Checks the options of a capture or simulation together and settles the
 * number of sensors.  Returns 0, or EXIT_USAGE after a message. */
static int
check_args(args *a)
{
	if (a->seconds > 0 && a->frames > 0) {
		tool_error("--seconds and --frames exclude each other");
		return EXIT_USAGE;
	}
	if (a->sim_mode && a->hw_opt) {
		tool_error("--sim takes no sensor options");
		return EXIT_USAGE;
	}
	if (!a->sim_mode && a->sim_opt) {
		tool_error("simulator options need --sim");
		return EXIT_USAGE;
	}
	if (a->views == 0)
		a->views = a->nout > a->ndev ? a->nout : (a->ndev > 0 ? a->ndev : 1);
	else if (a->hw_opt && a->ndev > 0 && a->ndev != a->views) {
		tool_error("%d devices for %d sensor%s", a->ndev, a->views, a->views == 1 ? "" : "s");
		return EXIT_USAGE;
	}
	if (a->nout > a->views) {
		tool_error("%d outputs for %d sensor%s", a->nout, a->views, a->views == 1 ? "" : "s");
		return EXIT_USAGE;
	}
	if (a->nout < a->views && !(a->views == 1 && a->nout == 0)) {
		tool_error("%d sensors need %d outputs (-o)", a->views, a->views);
		return EXIT_USAGE;
	}
	if (a->nout == 2 && (a->outname[0] == NULL || strcmp(a->outname[0], "-") == 0) &&
	    (a->outname[1] == NULL || strcmp(a->outname[1], "-") == 0)) {
		tool_error("only one output can be standard output");
		return EXIT_USAGE;
	}
	if (!a->sim_mode && a->co.nite_only && (a->views > 1 || a->ndev > 0)) {
		tool_error("--nite-only captures one sensor, from NiTE2's default device");
		return EXIT_USAGE;
	}
	return 0;
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "sim",          required_argument, NULL, O_SIM },
		{ "views",        required_argument, NULL, O_VIEWS },
		{ "seed",         required_argument, NULL, O_SEED },
		{ "truth",        required_argument, NULL, O_TRUTH },
		{ "actor-scale",  required_argument, NULL, O_SCALE },
		{ "jitter",       required_argument, NULL, O_JITTER },
		{ "depth-error",  required_argument, NULL, O_DEPTH },
		{ "fold-rate",    required_argument, NULL, O_FOLD },
		{ "swap-rate",    required_argument, NULL, O_SWAP },
		{ "loss-rate",    required_argument, NULL, O_LOSS },
		{ "drop-rate",    required_argument, NULL, O_DROP },
		{ "turn",         required_argument, NULL, O_TURN },
		{ "floor-tilt",   required_argument, NULL, O_FTILT },
		{ "floor-offset", required_argument, NULL, O_FOFF },
		{ "ts-jitter",    required_argument, NULL, O_TSJIT },
		{ "clock-offset", required_argument, NULL, O_CLOCK },
		{ "realtime",     no_argument,       NULL, O_REALTIME },
		{ "device",       required_argument, NULL, 'd' },
		{ "nite",         required_argument, NULL, O_NITE },
		{ "nite-only",    no_argument,       NULL, O_NITE_ONLY },
		{ "user",         required_argument, NULL, O_USER },
		{ "queue",        required_argument, NULL, O_QUEUE },
		{ "smoothing",    required_argument, NULL, O_SMOOTH },
		{ "speed",        required_argument, NULL, O_SPEED },
		{ "list",         no_argument,       NULL, O_LIST },
		{ "reset",        required_argument, NULL, O_RESET },
		{ "seconds",      required_argument, NULL, O_SECONDS },
		{ "frames",       required_argument, NULL, O_FRAMES },
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	args a;
	int c, rc;

	tool_init(argc, argv);
	memset(&a, 0, sizeof a);
	a.reset = -1;
	sim_defaults(&a.so);
	a.co.user = CAP_USER_FIRST;
	a.co.queue = 64;
	a.co.smoothing = -1.0f;
	while ((c = getopt_long(argc, argv, "d:o:fhV", longopts, NULL)) != -1) {
		if ((rc = sim_option(&a, c, optarg)) >= 0 || (rc = sensor_option(&a, c, optarg)) >= 0) {
			if (rc != 0)
				return rc;
			continue;
		}
		switch (c) {
		case O_SIM:
			if ((a.so.movement = sim_movement(optarg)) < 0) {
				tool_error("unknown movement '%s'; use lr-punch, lr-step, "
				    "llrr-step, llr-punch1 or llr-punch2", optarg);
				return EXIT_USAGE;
			}
			a.sim_mode = 1;
			break;
		case O_VIEWS: a.views = (int)opt_long("views", optarg, 1, 2); break;
		case O_LIST: a.list = 1; break;
		case O_RESET: a.reset = opt_long("reset", optarg, 0, 255); break;
		case O_SECONDS: a.seconds = opt_double("seconds", optarg, 0.001, 1e7); break;
		case O_FRAMES: a.frames = opt_long("frames", optarg, 1, 1000000000L); break;
		case 'o':
			if (a.nout == KCAP_MAX_SENSORS) {
				tool_error("at most %d outputs, one per sensor", KCAP_MAX_SENSORS);
				return EXIT_USAGE;
			}
			a.outname[a.nout++] = optarg;
			break;
		default: tool_std_option(c, NULL, &a.force, usage); break;
		}
	}
	if (optind < argc) {
		tool_error("unexpected operand '%s'", argv[optind]);
		usage(stderr, EXIT_USAGE);
	}
	if (a.list || a.reset >= 0) {
		if (a.list && a.reset >= 0) {
			tool_error("--list and --reset exclude each other");
			return EXIT_USAGE;
		}
		if (a.sim_mode || a.sim_opt || a.hw_opt || a.nout > 0 || a.seconds > 0 || a.frames > 0) {
			tool_error("--%s takes no other options", a.list ? "list" : "reset");
			return EXIT_USAGE;
		}
		return a.list ? usb_list() : usb_reset(a.reset);
	}
	if ((rc = check_args(&a)) != 0)
		return rc;
	if (a.sim_mode) {
		long n = a.frames > 0 ? a.frames
		    : (long)floor((a.seconds > 0 ? a.seconds : 10.0) * KCAP_RATE + 0.5);

		a.so.views = a.views;
		if (n < 1)
			n = 1;
		return run_sim(&a.so, n, a.realtime, a.outname, a.truth, a.force);
	}
	a.co.nsensors = a.views;
	a.co.seconds = a.seconds;
	a.co.frames = a.frames;
	return cap_run(&a.co, a.outname, a.force);
}
