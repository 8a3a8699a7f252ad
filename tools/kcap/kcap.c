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
		if ((*op = tool_out_open(i < 0 ? truthname : outname[i], 1, force)) == NULL) {
			ksk_header_free(h);
			status = tool_out_refused() ? EXIT_USAGE : EXIT_DATA;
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
		{ "output",       required_argument, NULL, 'o' },
		{ "force",        no_argument,       NULL, 'f' },
		{ "help",         no_argument,       NULL, 'h' },
		{ "version",      no_argument,       NULL, 'V' },
		{ NULL, 0, NULL, 0 }
	};
	const char *outname[KCAP_MAX_SENSORS] = { NULL, NULL }, *truth = NULL;
	int c, force = 0, nout = 0, views = 0, list = 0, sim_mode = 0, hw_opt = 0;
	int sim_opt = 0, ndev = 0, realtime = 0;
	long reset = -1, frames = 0;
	double seconds = 0.0;
	sim_opts so;
	cap_opts co;

	tool_init(argc, argv);
	sim_defaults(&so);
	memset(&co, 0, sizeof co);
	co.user = CAP_USER_FIRST;
	co.queue = 64;
	co.smoothing = -1.0f;
	while ((c = getopt_long(argc, argv, "d:o:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case O_SIM:
			if ((so.movement = sim_movement(optarg)) < 0) {
				tool_error("unknown movement '%s'; use lr-punch, lr-step, "
				    "llrr-step, llr-punch1 or llr-punch2", optarg);
				return EXIT_USAGE;
			}
			sim_mode = 1;
			break;
		case O_VIEWS: views = (int)opt_long("views", optarg, 1, 2); break;
		case O_SEED:
			so.seed = (uint64_t)opt_long("seed", optarg, 0, 0x7fffffffL);
			sim_opt = 1;
			break;
		case O_TRUTH: truth = optarg; sim_opt = 1; break;
		case O_SCALE: so.actor_scale = opt_double("actor-scale", optarg, 0.5, 1.5); sim_opt = 1; break;
		case O_JITTER: so.jitter = opt_double("jitter", optarg, 0, 200); sim_opt = 1; break;
		case O_DEPTH: so.depth_error = opt_double("depth-error", optarg, 0, 200); sim_opt = 1; break;
		case O_FOLD: so.fold_rate = opt_double("fold-rate", optarg, 0, 0.9); sim_opt = 1; break;
		case O_SWAP: so.swap_rate = opt_double("swap-rate", optarg, 0, 0.9); sim_opt = 1; break;
		case O_LOSS: so.loss_rate = opt_double("loss-rate", optarg, 0, 0.9); sim_opt = 1; break;
		case O_DROP: so.drop_rate = opt_double("drop-rate", optarg, 0, 0.9); sim_opt = 1; break;
		case O_TURN: so.turn = opt_double("turn", optarg, 0, 90); sim_opt = 1; break;
		case O_FTILT: so.floor_tilt = opt_double("floor-tilt", optarg, 0, 30); sim_opt = 1; break;
		case O_FOFF: so.floor_offset = opt_double("floor-offset", optarg, 0, 500); sim_opt = 1; break;
		case O_TSJIT: so.ts_jitter = opt_double("ts-jitter", optarg, 0, 30); sim_opt = 1; break;
		case O_CLOCK: so.clock_offset = opt_double("clock-offset", optarg, -1000, 1000); sim_opt = 1; break;
		case O_REALTIME: realtime = 1; sim_opt = 1; break;
		case 'd':
			if (ndev == KCAP_MAX_SENSORS) {
				tool_error("at most %d sensors", KCAP_MAX_SENSORS);
				return EXIT_USAGE;
			}
			co.device[ndev++] = optarg;
			hw_opt = 1;
			break;
		case O_NITE: co.nite = optarg; hw_opt = 1; break;
		case O_NITE_ONLY: co.nite_only = 1; hw_opt = 1; break;
		case O_USER:
			if (strcmp(optarg, "first") == 0)
				co.user = CAP_USER_FIRST;
			else if (strcmp(optarg, "largest") == 0)
				co.user = CAP_USER_LARGEST;
			else
				co.user = (int)opt_long("user", optarg, 1, 32767);
			hw_opt = 1;
			break;
		case O_QUEUE: co.queue = (int)opt_long("queue", optarg, 1, 4096); hw_opt = 1; break;
		case O_SMOOTH: co.smoothing = (float)opt_double("smoothing", optarg, 0, 1); hw_opt = 1; break;
		case O_SPEED: co.speed = opt_double("speed", optarg, 0.1, 100); hw_opt = 1; break;
		case O_LIST: list = 1; break;
		case O_RESET: reset = opt_long("reset", optarg, 0, 255); break;
		case O_SECONDS: seconds = opt_double("seconds", optarg, 0.001, 1e7); break;
		case O_FRAMES: frames = opt_long("frames", optarg, 1, 1000000000L); break;
		case 'o':
			if (nout == KCAP_MAX_SENSORS) {
				tool_error("at most %d outputs, one per sensor", KCAP_MAX_SENSORS);
				return EXIT_USAGE;
			}
			outname[nout++] = optarg;
			break;
		case 'f': force = 1; break;
		case 'h': usage(stdout, EXIT_SUCCESS); break;
		case 'V': print_version(); return EXIT_SUCCESS;
		default: usage(stderr, EXIT_USAGE); break;
		}
	}
	if (optind < argc) {
		tool_error("unexpected operand '%s'", argv[optind]);
		usage(stderr, EXIT_USAGE);
	}
	if (list || reset >= 0) {
		if (list && reset >= 0) {
			tool_error("--list and --reset exclude each other");
			return EXIT_USAGE;
		}
		if (sim_mode || sim_opt || hw_opt || nout > 0 || seconds > 0 || frames > 0) {
			tool_error("--%s takes no other options", list ? "list" : "reset");
			return EXIT_USAGE;
		}
		return list ? usb_list() : usb_reset(reset);
	}
	if (seconds > 0 && frames > 0) {
		tool_error("--seconds and --frames exclude each other");
		return EXIT_USAGE;
	}
	if (sim_mode && hw_opt) {
		tool_error("--sim takes no sensor options");
		return EXIT_USAGE;
	}
	if (!sim_mode && sim_opt) {
		tool_error("simulator options need --sim");
		return EXIT_USAGE;
	}
	if (views == 0)
		views = nout > ndev ? nout : (ndev > 0 ? ndev : 1);
	else if (hw_opt && ndev > 0 && ndev != views) {
		tool_error("%d devices for %d sensor%s", ndev, views, views == 1 ? "" : "s");
		return EXIT_USAGE;
	}
	if (nout > views) {
		tool_error("%d outputs for %d sensor%s", nout, views, views == 1 ? "" : "s");
		return EXIT_USAGE;
	}
	if (nout < views && !(views == 1 && nout == 0)) {
		tool_error("%d sensors need %d outputs (-o)", views, views);
		return EXIT_USAGE;
	}
	if (nout == 2 && (outname[0] == NULL || strcmp(outname[0], "-") == 0) &&
	    (outname[1] == NULL || strcmp(outname[1], "-") == 0)) {
		tool_error("only one output can be standard output");
		return EXIT_USAGE;
	}
	if (sim_mode) {
		long n = frames > 0 ? frames : (long)floor((seconds > 0 ? seconds : 10.0) * KCAP_RATE + 0.5);

		so.views = views;
		if (n < 1)
			n = 1;
		return run_sim(&so, n, realtime, outname, truth, force);
	}
	if (co.nite_only && (views > 1 || ndev > 0)) {
		tool_error("--nite-only captures one sensor, from NiTE2's default device");
		return EXIT_USAGE;
	}
	co.nsensors = views;
	co.seconds = seconds;
	co.frames = frames;
	return cap_run(&co, outname, force);
}
