/* SPDX-License-Identifier: MIT */
/* kmetric.c - measure predicted and generated motion the thesis' way and the peers' */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "kmetric.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp,
	    "usage: %s --truth FILE [-o FILE] [--name NAME] [--rate HZ] [--bones FILE]\n"
	    "               [--model FILE] [--weights FILE] [--weight GLOB=W] [PRED...]\n"
	    "       %s --long --ref FILE [-o FILE] [--name NAME] [--rate HZ]\n"
	    "               [--window S,...] [--foot-rate HZ,...] [--match-window S]\n"
	    "               [--start-frames N] [--deadlock X] [--chaos X] [--cover-mse MM2]\n"
	    "               [--contact-height MM] [--curve FILE] [--scan]\n"
	    "               [--recovery FILE --push-at S [--pre S] [--hold S] [--band X]\n"
	    "               [--band-mm2 MM2]] [ROLLOUT...]\n"
	    "       (either form) [--contact-model FILE]\n",
	    progname, progname);
	if (status == EXIT_SUCCESS)
		fputs("Measure predictions against the truth (direct metrics), or generated\n"
		    "motion against reference motion (--long), as a TSV table.\n\n"
		    "  -t, --truth FILE       the true frames the predictions are compared with\n"
		    "  -l, --long             long-term metrics of rollouts against --ref\n"
		    "  -r, --ref FILE         reference motion for --long (repeatable)\n"
		    "  -o, --output FILE      write the table to FILE (default standard output)\n"
		    "  -n, --name NAME        row key for the only input (default its file name)\n"
		    "      --rate HZ          frame rate when a header gives none\n"
		    "      --bones FILE       average bone lengths from FILE (default: the truth)\n"
		    "      --model FILE       weights from the model's 'loss.weights' metadata\n"
		    "      --weights FILE     weights, one GLOB=W per line\n"
		    "      --weight GLOB=W    weight W for channels matching GLOB (repeatable)\n"
		    "  -w, --window S,...     long-term windows in seconds (default 5,10,20,60)\n"
		    "      --foot-rate HZ,... foot metrics also at these rates (default none)\n"
		    "      --match-window S   window for the windowed body matching (default 1)\n"
		    "      --start-frames N   frames whose bones are the LLE reference (default 1)\n"
		    "      --deadlock X       flag energy below X times the reference (default 0.1)\n"
		    "      --chaos X          flag energy above X times the reference (default 4)\n"
		    "      --cover-mse MM2    count a window match for coverage only up to MM2\n"
		    "      --contact-height MM\n"
		    "                         a foot below MM is in contact (not the labels)\n"
		    "      --contact-model FILE\n"
		    "                         contacts of the predictions and rollouts from the\n"
		    "                         foot-contact classifier FILE (kcontact train)\n"
		    "      --curve FILE       write the energy and body matching curve to FILE\n"
		    "      --scan             match poses by scanning the reference (slow; a check)\n"
		    "      --recovery FILE    write the recovery from a push to FILE\n"
		    "      --push-at S        the push's time in the rollout, seconds\n"
		    "      --pre S            the level before the push over S seconds (default 2)\n"
		    "      --hold S           recovered once S seconds are in the band (default 1)\n"
		    "      --band X           within X times the level before (default 0.25)\n"
		    "      --band-mm2 MM2     plus MM2 for the body matching error (default 1)\n"
		    "  -h, --help             display this help and exit\n"
		    "  -V, --version          output version information and exit\n", fp);
	exit(status);
}


/* Parses "5,10,20" into OUT (at most MAX values in (0, 1e6]); exits with a
 * usage error on anything else. */
static int
parse_list(const char *optname, const char *arg, double *out, int max)
{
	char buf[256], *p, *save = NULL;
	int n = 0;

	if (strlen(arg) >= sizeof(buf)) {
		tool_error("invalid value '%.40s...' for --%s: too long", arg, optname);
		exit(EXIT_USAGE);
	}
	strcpy(buf, arg);
	for (p = strtok_r(buf, ",", &save); p != NULL; p = strtok_r(NULL, ",", &save)) {
		if (n == max) {
			tool_error("invalid value '%s' for --%s: more than %d values",
			    arg, optname, max);
			exit(EXIT_USAGE);
		}
		out[n++] = opt_double(optname, p, 1e-6, 1e6);
	}
	if (n == 0) {
		tool_error("invalid value '%s' for --%s: no value", arg, optname);
		exit(EXIT_USAGE);
	}
	return n;
}

enum { O_RATE = 256, O_BONES, O_MODEL, O_WEIGHTS, O_WEIGHT, O_FOOT_RATE,
    O_MATCH_WINDOW, O_START_FRAMES, O_DEADLOCK, O_CHAOS, O_COVER_MSE,
    O_CURVE, O_SCAN, O_CONTACT_HEIGHT, O_RECOVERY, O_PUSH_AT, O_PRE, O_HOLD,
    O_BAND, O_BAND_MM2, O_CONTACT_MODEL };

static const struct option longopts[] = {
	{ "truth",        required_argument, NULL, 't' },
	{ "long",         no_argument,       NULL, 'l' },
	{ "ref",          required_argument, NULL, 'r' },
	TOOL_LONGOPT_OUTPUT,
	{ "name",         required_argument, NULL, 'n' },
	{ "window",       required_argument, NULL, 'w' },
	{ "rate",         required_argument, NULL, O_RATE },
	{ "bones",        required_argument, NULL, O_BONES },
	{ "model",        required_argument, NULL, O_MODEL },
	{ "weights",      required_argument, NULL, O_WEIGHTS },
	{ "weight",       required_argument, NULL, O_WEIGHT },
	{ "foot-rate",    required_argument, NULL, O_FOOT_RATE },
	{ "match-window", required_argument, NULL, O_MATCH_WINDOW },
	{ "start-frames", required_argument, NULL, O_START_FRAMES },
	{ "deadlock",     required_argument, NULL, O_DEADLOCK },
	{ "chaos",        required_argument, NULL, O_CHAOS },
	{ "cover-mse",    required_argument, NULL, O_COVER_MSE },
	{ "curve",        required_argument, NULL, O_CURVE },
	{ "scan",         no_argument,       NULL, O_SCAN },
	{ "contact-height", required_argument, NULL, O_CONTACT_HEIGHT },
	{ "recovery",     required_argument, NULL, O_RECOVERY },
	{ "push-at",      required_argument, NULL, O_PUSH_AT },
	{ "pre",          required_argument, NULL, O_PRE },
	{ "hold",         required_argument, NULL, O_HOLD },
	{ "band",         required_argument, NULL, O_BAND },
	{ "band-mm2",     required_argument, NULL, O_BAND_MM2 },
	{ "contact-model", required_argument, NULL, O_CONTACT_MODEL },
	TOOL_LONGOPTS_END
};

/* The weight rules' sources on the command line, read after the options
 * (later rules override earlier ones). */
typedef struct weight_args {
	const char *model, *files[KM_MAX_REFS], *rules[KM_MAX_RULES];
	int nfiles, nrules;
} weight_args;

/* O's defaults (see kmetric(1)). */
static void
opts_defaults(km_opts *o)
{
	o->windows[0] = 5;
	o->windows[1] = 10;
	o->windows[2] = 20;
	o->windows[3] = 60;
	o->nwindows = 4;
	o->match_window = 1;
	o->start_frames = 1;
	o->deadlock = 0.1;
	o->chaos = 4;
	o->cover_mse = INFINITY;
	o->contact_height = NAN;
	o->push_at = NAN;
	o->pre = 2;
	o->hold = 1;
	o->band = 0.25;
	o->band_mm2 = 1;
}

/* Reads the options into O and WA; returns the index of the first
 * operand.  Usage errors exit. */
static int
parse_options(km_opts *o, weight_args *wa, int argc, char *argv[])
{
	int c;

	while ((c = getopt_long(argc, argv, "t:lr:o:n:w:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 't': o->truth = optarg; break;
		case 'l': o->lng = 1; break;
		case 'r':
			if (o->nrefs == KM_MAX_REFS) {
				tool_error("more than %d --ref files", KM_MAX_REFS);
				exit(EXIT_USAGE);
			}
			o->refs[o->nrefs++] = optarg;
			break;
		case 'n': o->name = optarg; break;
		case 'w': o->nwindows = parse_list("window", optarg, o->windows, KM_MAX_WINDOWS); break;
		case O_RATE: o->rate = opt_double("rate", optarg, 1e-3, 1e6); break;
		case O_BONES: o->bones = optarg; break;
		case O_MODEL: wa->model = optarg; break;
		case O_WEIGHTS:
			if (wa->nfiles == KM_MAX_REFS) {
				tool_error("more than %d --weights files", KM_MAX_REFS);
				exit(EXIT_USAGE);
			}
			wa->files[wa->nfiles++] = optarg;
			break;
		case O_WEIGHT:
			if (wa->nrules == KM_MAX_RULES) {
				tool_error("more than %d --weight rules", KM_MAX_RULES);
				exit(EXIT_USAGE);
			}
			wa->rules[wa->nrules++] = optarg;
			break;
		case O_FOOT_RATE:
			o->nfoot_rates = parse_list("foot-rate", optarg, o->foot_rates, KM_MAX_RATES);
			break;
		case O_MATCH_WINDOW: o->match_window = opt_double("match-window", optarg, 1e-3, 60); break;
		case O_START_FRAMES: o->start_frames = opt_long("start-frames", optarg, 1, 1000000); break;
		case O_DEADLOCK: o->deadlock = opt_double("deadlock", optarg, 0, 1e6); break;
		case O_CHAOS: o->chaos = opt_double("chaos", optarg, 0, 1e6); break;
		case O_COVER_MSE: o->cover_mse = opt_double("cover-mse", optarg, 0, 1e12); break;
		case O_CURVE: o->curve = optarg; break;
		case O_SCAN: o->scan = 1; break;
		case O_CONTACT_HEIGHT:
			o->contact_height = opt_double("contact-height", optarg, 0, 1e6);
			break;
		case O_RECOVERY: o->recovery = optarg; break;
		case O_PUSH_AT: o->push_at = opt_double("push-at", optarg, 0, 1e7); break;
		case O_PRE: o->pre = opt_double("pre", optarg, 1e-3, 1e4); break;
		case O_HOLD: o->hold = opt_double("hold", optarg, 0, 1e4); break;
		case O_BAND: o->band = opt_double("band", optarg, 0, 1e6); break;
		case O_BAND_MM2: o->band_mm2 = opt_double("band-mm2", optarg, 0, 1e12); break;
		case O_CONTACT_MODEL: o->contact_model = optarg; break;
		default: tool_std_option(c, &o->output, NULL, usage); break;
		}
	}
	return optind;
}

/* The usage errors of option combinations, for NIN inputs. */
static void
check_options(const km_opts *o, const weight_args *wa, int nin)
{
	if (o->lng) {
		if (o->nrefs == 0) {
			tool_error("--long needs a reference: use --ref FILE");
			usage(stderr, EXIT_USAGE);
		}
		if (o->truth != NULL || o->bones != NULL || wa->model != NULL || wa->nfiles > 0 ||
		    wa->nrules > 0) {
			tool_error("--truth, --bones and weights belong to the direct metrics, not --long");
			usage(stderr, EXIT_USAGE);
		}
	} else {
		if (o->truth == NULL) {
			tool_error("no truth to compare with: use --truth FILE (or --long)");
			usage(stderr, EXIT_USAGE);
		}
		if (o->nrefs > 0 || o->curve != NULL || o->scan || !isnan(o->contact_height)) {
			tool_error("--ref, --curve, --scan and --contact-height belong to --long");
			usage(stderr, EXIT_USAGE);
		}
	}
	if (o->contact_model != NULL && !isnan(o->contact_height)) {
		tool_error("--contact-model and --contact-height are two ways to the contacts: use one");
		usage(stderr, EXIT_USAGE);
	}
	if ((o->recovery != NULL) != !isnan(o->push_at) || (o->recovery != NULL && !o->lng)) {
		tool_error("--recovery and --push-at go together, with --long");
		usage(stderr, EXIT_USAGE);
	}
	if (o->recovery != NULL && strcmp(o->recovery, "-") == 0 &&
	    (o->output == NULL || strcmp(o->output, "-") == 0)) {
		tool_error("--recovery and the table cannot both go to standard output");
		usage(stderr, EXIT_USAGE);
	}
	if (o->curve != NULL && strcmp(o->curve, "-") == 0 &&
	    (o->output == NULL || strcmp(o->output, "-") == 0)) {
		tool_error("--curve and the table cannot both go to standard output");
		usage(stderr, EXIT_USAGE);
	}
	if (o->name != NULL && nin > 1) {
		tool_error("--name names one input, not %d", nin);
		usage(stderr, EXIT_USAGE);
	}
}

/* O's weight rules: the model's, then the files', then the --weight
 * options'.  An exit status, EXIT_SUCCESS when all are read. */
static int
load_weights(km_opts *o, const weight_args *wa)
{
	int i;

	/* Later rules override earlier ones: the wa->model's, then the files',
	 * then the --weight options'. */
	if (wa->model != NULL && km_weights_from_model(&o->weights, wa->model) < 0)
		return EXIT_DATA;
	for (i = 0; i < wa->nfiles; i++)
		if (km_weights_from_file(&o->weights, wa->files[i]) < 0)
			return EXIT_DATA;
	for (i = 0; i < wa->nrules; i++)
		if (km_weights_rule(&o->weights, wa->rules[i], NULL, 0) < 0) {
			tool_error("invalid value '%s' for --weight: expected GLOB=W", wa->rules[i]);
			return EXIT_USAGE;
		}

	return EXIT_SUCCESS;
}

int
main(int argc, char *argv[])
{
	static km_opts o;
	static weight_args wa;
	int first, status;

	tool_init(argc, argv);
	opts_defaults(&o);
	first = parse_options(&o, &wa, argc, argv);
	argc -= first;
	argv += first;
	check_options(&o, &wa, argc);
	if ((status = load_weights(&o, &wa)) != EXIT_SUCCESS)
		return status;
	if (argc == 0) {
		static char *stdin_only[] = { "-", NULL };
		argc = 1;
		argv = stdin_only;
	}
	status = o.lng ? km_long(&o, argc, argv) : km_direct(&o, argc, argv);
	km_weights_free(&o.weights);
	return status;
}
