/* SPDX-License-Identifier: MIT */
/* ksurvey.c - the questionnaire server's command line */
#include <config.h>

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <libgen.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "common.h"
#include "options.h"
#include "ksurvey.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s init STUDY DB\n"
	    "       %s invite [-n N] [-u URL] DB\n"
	    "       %s serve [-l ADDR:PORT] [-p FILE] [-j THREADS] DB\n"
	    "       %s export [-t scores|comments|raters] [-o FILE] DB\n"
	    "       %s template\n", progname, progname, progname, progname, progname);
	if (status == EXIT_SUCCESS)
		fputs("Run a questionnaire on generated motion: serve a study to participants'\n"
		    "browsers, store every answer in an SQLite database, export the ratings.\n\n"
		    "  init STUDY DB        create database DB for the study file STUDY\n"
		    "  invite DB            add participants, print their links\n"
		    "    -n, --count N        how many (default 1)\n"
		    "    -u, --url URL        the server's public address (default http://127.0.0.1:8080/)\n"
		    "  serve DB             serve the study until SIGINT or SIGTERM\n"
		    "    -l, --listen ADDR:PORT  where to listen (default 127.0.0.1:8080; port 0: any free)\n"
		    "    -p, --port-file FILE    write the port there once listening\n"
		    "    -j, --threads N         server threads (default 4)\n"
		    "  export DB            write the answers as a table\n"
		    "    -t, --table NAME     scores (default; kcorr's per-rater form), comments or raters\n"
		    "    -o, --output FILE    write to FILE instead of standard output\n"
		    "  template             print the thesis' questionnaire as a study file\n"
		    "  -h, --help           display this help and exit\n"
		    "  -V, --version        output version information and exit\n", fp);
	exit(status);
}

static char *
read_study(const char *path)
{
	FILE *fp = tool_fopen_in(path);
	char *buf;
	size_t n;

	if (fp == NULL)
		return NULL;
	if ((buf = malloc(KS_MAX_STUDY + 1)) == NULL) {
		tool_syserror("out of memory");
		tool_fclose_in(fp);
		return NULL;
	}
	n = fread(buf, 1, KS_MAX_STUDY + 1, fp);
	if (ferror(fp)) {
		tool_syserror("%s", tool_name(path));
		goto fail;
	}
	if (n > KS_MAX_STUDY) {
		tool_error("%s: larger than 1 MiB", tool_name(path));
		goto fail;
	}
	if (memchr(buf, '\0', n) != NULL) {
		tool_error("%s: not a text file", tool_name(path));
		goto fail;
	}
	buf[n] = '\0';
	tool_fclose_in(fp);
	return buf;
fail:
	free(buf);
	tool_fclose_in(fp);
	return NULL;
}

static int
cmd_init(int argc, char *argv[])
{
	ks_study s;
	sqlite3 *db;
	char *text, *dircopy;
	int rc;

	if (argc != 3)
		usage(stderr, EXIT_USAGE);
	if ((text = read_study(argv[1])) == NULL)
		return EXIT_DATA;
	if ((dircopy = strdup(strcmp(argv[1], "-") == 0 ? "." : argv[1])) == NULL) {
		free(text);
		tool_syserror("out of memory");
		return EXIT_DATA;
	}
	rc = ks_study_parse(&s, text, tool_name(argv[1]),
	    strcmp(argv[1], "-") == 0 ? "." : dirname(dircopy));
	free(text);
	free(dircopy);
	if (rc != 0)
		return EXIT_DATA;
	if (s.nitem == 0) {
		tool_error("%s: the study has no items", tool_name(argv[1]));
		ks_study_free(&s);
		return EXIT_DATA;
	}
	if ((db = ks_db_open(argv[2], 1)) == NULL) {
		ks_study_free(&s);
		return EXIT_DATA;
	}
	rc = ks_db_store_study(db, argv[2], &s);
	ks_db_close(db);
	if (rc != 0) {
		/* Nothing half-made stays behind. */
		char side[4096];

		remove(argv[2]);
		snprintf(side, sizeof side, "%s-wal", argv[2]);
		remove(side);
		snprintf(side, sizeof side, "%s-shm", argv[2]);
		remove(side);
	}
	ks_study_free(&s);
	return rc == 0 ? EXIT_SUCCESS : EXIT_DATA;
}

static sqlite3 *
open_study(const char *path, ks_study *s)
{
	sqlite3 *db = ks_db_open(path, 0);

	if (db != NULL && ks_db_load_study(db, path, s) != 0) {
		ks_db_close(db);
		return NULL;
	}
	return db;
}

static int
cmd_invite(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "count", required_argument, NULL, 'n' },
		{ "url",   required_argument, NULL, 'u' },
		{ NULL, 0, NULL, 0 }
	};
	const char *url = "http://127.0.0.1:8080/";
	long n = 1;
	int64_t *ids;
	ks_study s;
	sqlite3 *db;
	int c, i, rc = EXIT_DATA;

	while ((c = getopt_long(argc, argv, "+n:u:", longopts, NULL)) != -1)
		switch (c) {
		case 'n': n = opt_long("count", optarg, 1, 100000); break;
		case 'u': url = optarg; break;
		default: usage(stderr, EXIT_USAGE);
		}
	if (optind != argc - 1)
		usage(stderr, EXIT_USAGE);
	if ((db = open_study(argv[optind], &s)) == NULL)
		return EXIT_DATA;
	if ((ids = malloc((size_t)n * sizeof *ids)) == NULL)
		tool_syserror("out of memory");
	else if (ks_db_invite(db, argv[optind], &s, (int)n, ids) == 0) {
		const char *sep = url[0] != '\0' && url[strlen(url) - 1] == '/' ? "" : "/";

		printf("rater\ttoken\turl\n");
		for (i = 0; i < n; i++) {
			ks_participant p;

			if (ks_db_participant_by_id(db, ids[i], &s, &p) != 1) {
				tool_error("%s: lost participant %" PRId64, argv[optind], ids[i]);
				break;
			}
			printf("r%" PRId64 "\t%s\t%s%ss/%s/\n", p.id, p.token, url, sep, p.token);
			ks_participant_free(&p);
		}
		if (i == n)
			rc = close_stdout() == 0 ? EXIT_SUCCESS : EXIT_DATA;
	}
	free(ids);
	ks_study_free(&s);
	ks_db_close(db);
	return rc;
}

static int
cmd_serve(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "listen",    required_argument, NULL, 'l' },
		{ "port-file", required_argument, NULL, 'p' },
		{ "threads",   required_argument, NULL, 'j' },
		{ NULL, 0, NULL, 0 }
	};
	struct ks_serve_opts o = { .listen = "127.0.0.1:8080", .threads = 4 };
	ks_study s;
	sqlite3 *db;
	int c, rc;

	while ((c = getopt_long(argc, argv, "+l:p:j:", longopts, NULL)) != -1)
		switch (c) {
		case 'l': o.listen = optarg; break;
		case 'p': o.port_file = optarg; break;
		case 'j': o.threads = (int)opt_long("threads", optarg, 1, 64); break;
		default: usage(stderr, EXIT_USAGE);
		}
	if (optind != argc - 1)
		usage(stderr, EXIT_USAGE);
	if ((db = open_study(argv[optind], &s)) == NULL)
		return EXIT_DATA;
	rc = ks_serve(db, argv[optind], &s, &o);
	ks_study_free(&s);
	ks_db_close(db);
	return rc;
}

static int
cmd_export(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "table",  required_argument, NULL, 't' },
		TOOL_LONGOPT_OUTPUT,
		{ NULL, 0, NULL, 0 }
	};
	const char *table = "scores", *output = NULL;
	tool_out *out;
	ks_study s;
	sqlite3 *db;
	int c, rc;

	while ((c = getopt_long(argc, argv, "+t:o:", longopts, NULL)) != -1)
		switch (c) {
		case 't': table = optarg; break;
		default: tool_std_option(c, &output, NULL, usage); break;
		}
	if (optind != argc - 1)
		usage(stderr, EXIT_USAGE);
	if (strcmp(table, "scores") != 0 && strcmp(table, "comments") != 0 &&
	    strcmp(table, "raters") != 0) {
		tool_error("invalid value '%s' for --table: not scores, comments or raters", table);
		return EXIT_USAGE;
	}
	if ((db = open_study(argv[optind], &s)) == NULL)
		return EXIT_DATA;
	if ((out = tool_out_open(output, 0, 0)) == NULL) {
		ks_study_free(&s);
		ks_db_close(db);
		return EXIT_DATA;
	}
	/* One read transaction: a consistent snapshot while the server runs. */
	sqlite3_exec(db, "BEGIN", NULL, NULL, NULL);
	rc = table[0] == 's' ? ks_db_export_scores(db, argv[optind], &s, tool_out_fp(out))
	    : table[0] == 'c' ? ks_db_export_comments(db, argv[optind], &s, tool_out_fp(out))
	    : ks_db_export_raters(db, argv[optind], &s, tool_out_fp(out));
	sqlite3_exec(db, "COMMIT", NULL, NULL, NULL);
	if (rc == 0)
		rc = tool_out_commit(out);
	else
		tool_out_discard(out);
	ks_study_free(&s);
	ks_db_close(db);
	return rc == 0 ? EXIT_SUCCESS : EXIT_DATA;
}

int
main(int argc, char *argv[])
{
	const char *cmd;

	tool_init(argc, argv);
	if (argc < 2)
		usage(stderr, EXIT_USAGE);
	cmd = argv[1];
	if (strcmp(cmd, "-h") == 0 || strcmp(cmd, "--help") == 0)
		usage(stdout, EXIT_SUCCESS);
	if (strcmp(cmd, "-V") == 0 || strcmp(cmd, "--version") == 0) {
		print_version();
		return EXIT_SUCCESS;
	}
	argc--;
	argv++;
	if (strcmp(cmd, "init") == 0)
		return cmd_init(argc, argv);
	if (strcmp(cmd, "invite") == 0)
		return cmd_invite(argc, argv);
	if (strcmp(cmd, "serve") == 0)
		return cmd_serve(argc, argv);
	if (strcmp(cmd, "export") == 0)
		return cmd_export(argc, argv);
	if (strcmp(cmd, "template") == 0) {
		if (argc != 1)
			usage(stderr, EXIT_USAGE);
		fputs(ks_thesis_template, stdout);
		return close_stdout() == 0 ? EXIT_SUCCESS : EXIT_DATA;
	}
	tool_error("unknown command '%s'", cmd);
	usage(stderr, EXIT_USAGE);
	return EXIT_USAGE;
}
