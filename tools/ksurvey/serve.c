/* SPDX-License-Identifier: MIT */
/*
 * serve.c - ksurvey's HTTP server on libmicrohttpd.
 *
 * The routes (all others are 404; nothing maps a URL to a file name):
 *	GET  /style.css                 the stylesheet
 *	GET  /s/TOKEN/                  redirect to the next unanswered item
 *	GET  /s/TOKEN/K                 item K of the participant's order
 *	POST /s/TOKEN/K                 its answer: committed, then 303
 *	GET  /s/TOKEN/m/N               the media file of study item N
 *	GET  /s/TOKEN/done              the last page
 * Every reply is sent after the database call it depends on returned, so
 * a 303 after a POST means the answer is on disk.
 */
#include <config.h>

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <microhttpd.h>

#include "common.h"
#include "ksurvey.h"

#if MHD_VERSION < 0x00097002
typedef int MHD_RESULT;
#else
typedef enum MHD_Result MHD_RESULT;
#endif

struct server {
	sqlite3 *db;
	const char *path;
	const ks_study *s;
	pthread_mutex_t lock;	/* one connection, one writer at a time */
};

struct request {
	ks_buf body;
	int too_big;
};

static MHD_RESULT
reply(struct MHD_Connection *c, unsigned status, const char *type, const char *data,
    size_t len, const char *location)
{
	struct MHD_Response *r = MHD_create_response_from_buffer(len, (void *)data,
	    MHD_RESPMEM_MUST_COPY);
	MHD_RESULT ret;

	if (r == NULL)
		return MHD_NO;
	MHD_add_response_header(r, "Content-Type", type);
	MHD_add_response_header(r, "Cache-Control", "no-store");
	/* The token is in every URL: never send it on as a referrer, and
	 * run no script but our own (there is none). */
	MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
	MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
	MHD_add_response_header(r, "Content-Security-Policy", "default-src 'none'; "
	    "style-src 'self'; media-src 'self'; img-src 'self'; form-action 'self'; "
	    "frame-ancestors 'none'; base-uri 'none'");
	if (location != NULL)
		MHD_add_response_header(r, "Location", location);
	ret = MHD_queue_response(c, status, r);
	MHD_destroy_response(r);
	return ret;
}

static MHD_RESULT
reply_page(struct MHD_Connection *c, unsigned status, ks_buf *b)
{
	MHD_RESULT ret;

	if (b->failed) {
		ks_buf_free(b);
		return MHD_NO;
	}
	ret = reply(c, status, "text/html; charset=utf-8", b->p, b->len, NULL);
	ks_buf_free(b);
	return ret;
}

static MHD_RESULT
reply_error(struct MHD_Connection *c, unsigned status, const char *msg)
{
	ks_buf b = { 0 };

	ks_page_error(&b, (int)status, msg);
	return reply_page(c, status, &b);
}

static MHD_RESULT
redirect(struct MHD_Connection *c, const char *to)
{
	static const char none[] = "";

	return reply(c, MHD_HTTP_SEE_OTHER, "text/plain", none, 0, to);
}

static int
is_token(const char *s, size_t n)
{
	size_t i;

	if (n != 32)
		return 0;
	for (i = 0; i < n; i++)
		if (!((s[i] >= '0' && s[i] <= '9') || (s[i] >= 'a' && s[i] <= 'f')))
			return 0;
	return 1;
}

/* A positive decimal number without sign or leading zero, at most MAX. */
static int
parse_index(const char *s, long max)
{
	long v = 0;

	if (*s < '1' || *s > '9')
		return -1;
	for (; *s != '\0'; s++) {
		if (*s < '0' || *s > '9')
			return -1;
		v = v * 10 + (*s - '0');
		if (v > max)
			return -1;
	}
	return (int)v;
}

static const char *
media_type(const char *path)
{
	const char *dot = strrchr(path, '.');

	if (dot == NULL)
		return "application/octet-stream";
	if (strcmp(dot, ".mp4") == 0)
		return "video/mp4";
	if (strcmp(dot, ".webm") == 0)
		return "video/webm";
	if (strcmp(dot, ".ogv") == 0)
		return "video/ogg";
	if (strcmp(dot, ".png") == 0)
		return "image/png";
	if (strcmp(dot, ".jpg") == 0 || strcmp(dot, ".jpeg") == 0)
		return "image/jpeg";
	if (strcmp(dot, ".gif") == 0)
		return "image/gif";
	return "application/octet-stream";
}

/* One file named by the study, with a single byte range when asked (a
 * browser seeking in a video). */
static MHD_RESULT
send_media(struct MHD_Connection *c, const char *path)
{
	const char *range = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Range");
	struct MHD_Response *r;
	struct stat st;
	unsigned status = MHD_HTTP_OK;
	uint64_t from = 0, to;
	MHD_RESULT ret;
	int fd;

	if ((fd = open(path, O_RDONLY | O_CLOEXEC)) < 0 || fstat(fd, &st) != 0 ||
	    !S_ISREG(st.st_mode)) {
		if (fd >= 0)
			close(fd);
		return reply_error(c, MHD_HTTP_NOT_FOUND, "no such file");
	}
	to = st.st_size > 0 ? (uint64_t)st.st_size - 1 : 0;
	if (range != NULL && st.st_size > 0) {
		unsigned long long a, b;
		char dash[2], extra;

		if (sscanf(range, "bytes=%llu-%llu%c", &a, &b, &extra) == 2 && a <= b &&
		    a < (uint64_t)st.st_size) {
			from = a;
			to = b < (uint64_t)st.st_size ? b : (uint64_t)st.st_size - 1;
			status = MHD_HTTP_PARTIAL_CONTENT;
		} else if (sscanf(range, "bytes=%llu%1[-]%c", &a, dash, &extra) == 2 &&
		    a < (uint64_t)st.st_size) {
			from = a;
			status = MHD_HTTP_PARTIAL_CONTENT;
		} else {
			char cr[64];

			close(fd);
			r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
			if (r == NULL)
				return MHD_NO;
			snprintf(cr, sizeof cr, "bytes */%lld", (long long)st.st_size);
			MHD_add_response_header(r, "Content-Range", cr);
			ret = MHD_queue_response(c, 416, r);
			MHD_destroy_response(r);
			return ret;
		}
	}
	r = MHD_create_response_from_fd_at_offset64(st.st_size > 0 ? to - from + 1 : 0, fd,
	    (int64_t)from);
	if (r == NULL) {
		close(fd);
		return MHD_NO;
	}
	MHD_add_response_header(r, "Content-Type", media_type(path));
	MHD_add_response_header(r, "Accept-Ranges", "bytes");
	MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
	MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
	if (status == MHD_HTTP_PARTIAL_CONTENT) {
		char cr[96];

		snprintf(cr, sizeof cr, "bytes %llu-%llu/%lld", (unsigned long long)from,
		    (unsigned long long)to, (long long)st.st_size);
		MHD_add_response_header(r, "Content-Range", cr);
	}
	ret = MHD_queue_response(c, status, r);
	MHD_destroy_response(r);
	return ret;
}

/* The first position P has not answered, or -1 when all are. */
static int
next_position(struct server *sv, const ks_participant *p, int *answered)
{
	unsigned char *done = malloc((size_t)p->npos);
	int i, next = -1;

	*answered = 0;
	if (done == NULL || ks_db_answered(sv->db, p, done) != 0) {
		free(done);
		return -2;
	}
	for (i = 0; i < p->npos; i++) {
		if (done[i])
			++*answered;
		else if (next < 0)
			next = i;
	}
	free(done);
	return next;
}

/* GET of the participant's page ("", resuming where they left off) or
 * of "done" (the end page, once every position is answered). */
static MHD_RESULT
participant_progress(struct server *sv, struct MHD_Connection *c,
    const ks_participant *p, const char *rest)
{
	ks_buf b = { 0 };
	char loc[64];
	int pos, answered;

	pthread_mutex_lock(&sv->lock);
	pos = next_position(sv, p, &answered);
	pthread_mutex_unlock(&sv->lock);
	if (pos == -2)
		return reply_error(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "database error");
	if (*rest == '\0') {
		/* Resuming: wherever the participant left off. */
		if (pos >= 0)
			snprintf(loc, sizeof loc, "%d", pos + 1);
		else
			snprintf(loc, sizeof loc, "done");
		return redirect(c, loc);
	}
	if (pos >= 0) {
		snprintf(loc, sizeof loc, "%d", pos + 1);
		return redirect(c, loc);
	}
	ks_page_done(&b, sv->s, p, answered);
	return reply_page(c, MHD_HTTP_OK, &b);
}

/* POST of the answer to position POS: stored, then on to the next
 * unanswered position. */
static MHD_RESULT
item_post(struct server *sv, struct MHD_Connection *c, const ks_participant *p,
    int pos, struct request *rq)
{
	const ks_study *s = sv->s;
	ks_answer a;
	char err[256], loc[64];
	int rc, n = -2, answered;

	if (rq->too_big)
		return reply_error(c, 413, "the form is too large");
	if (ks_form_parse(s, rq->body.p ? rq->body.p : "", rq->body.len, &a, err,
	    sizeof err) != 0)
		return reply_error(c, MHD_HTTP_BAD_REQUEST, err);
	pthread_mutex_lock(&sv->lock);
	rc = ks_db_put_answer(sv->db, s, p, pos, &a);
	if (rc == 0 || rc == 1)
		n = next_position(sv, p, &answered);
	pthread_mutex_unlock(&sv->lock);
	ks_answer_free(s, &a);
	if (rc < 0) {
		tool_error("%s: %s", sv->path, sqlite3_errmsg(sv->db));
		return reply_error(c, MHD_HTTP_SERVICE_UNAVAILABLE,
		    "the answer could not be stored; please submit it again");
	}
	if (rc == 2)
		return reply_error(c, MHD_HTTP_CONFLICT,
		    "this item was answered already, differently");
	if (n >= 0)
		snprintf(loc, sizeof loc, "%d", n + 1);
	else
		snprintf(loc, sizeof loc, n == -1 ? "done" : "./");
	return redirect(c, loc);
}

/* GET of position POS: its page, with the answer given before if any. */
static MHD_RESULT
item_get(struct server *sv, struct MHD_Connection *c, const ks_participant *p,
    int pos)
{
	const ks_study *s = sv->s;
	ks_answer a;
	ks_buf b = { 0 };
	int rc;

	pthread_mutex_lock(&sv->lock);
	rc = ks_db_get_answer(sv->db, s, p, pos, &a);
	pthread_mutex_unlock(&sv->lock);
	if (rc < 0)
		return reply_error(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "database error");
	ks_page_item(&b, s, p, pos, rc == 1 ? &a : NULL);
	if (rc == 1)
		ks_answer_free(s, &a);
	return reply_page(c, MHD_HTTP_OK, &b);
}

/* What follows the participant's token (REST, "TOKEN/..."): the media of
 * an item ("m/N"), the progress pages ("" and "done"), or position N. */
static MHD_RESULT
participant_route(struct server *sv, struct MHD_Connection *c, const char *method,
    const char *rest, struct request *rq)
{
	const int post = strcmp(method, "POST") == 0;
	const ks_study *s = sv->s;
	ks_participant p;
	char token[33], loc[64];
	const char *slash = strchr(rest, '/');
	MHD_RESULT ret;
	int found, pos, n;

	if (slash == NULL) {
		if (!is_token(rest, strlen(rest)))
			return reply_error(c, MHD_HTTP_NOT_FOUND, "no such page");
		snprintf(loc, sizeof loc, "%s/", rest);
		return redirect(c, loc);
	}
	if (!is_token(rest, (size_t)(slash - rest)))
		return reply_error(c, MHD_HTTP_NOT_FOUND, "no such page");
	memcpy(token, rest, 32);
	token[32] = '\0';
	rest = slash + 1;
	pthread_mutex_lock(&sv->lock);
	found = ks_db_participant(sv->db, token, s, &p);
	pthread_mutex_unlock(&sv->lock);
	if (found < 0)
		return reply_error(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "database error");
	if (found == 0)
		return reply_error(c, MHD_HTTP_NOT_FOUND, "unknown participant");

	if (strncmp(rest, "m/", 2) == 0 && !post) {
		n = parse_index(rest + 2, s->nitem);
		ret = n > 0 && s->item[n - 1].media != NULL ? send_media(c, s->item[n - 1].media)
		    : reply_error(c, MHD_HTTP_NOT_FOUND, "no such file");
	} else if ((*rest == '\0' || strcmp(rest, "done") == 0) && post) {
		ret = reply_error(c, MHD_HTTP_METHOD_NOT_ALLOWED, "method not allowed");
	} else if (*rest == '\0' || strcmp(rest, "done") == 0) {
		ret = participant_progress(sv, c, &p, rest);
	} else if ((pos = parse_index(rest, p.npos)) < 0) {
		ret = reply_error(c, MHD_HTTP_NOT_FOUND, "no such item");
	} else if (post) {
		ret = item_post(sv, c, &p, pos - 1, rq);
	} else {
		ret = item_get(sv, c, &p, pos - 1);
	}
	ks_participant_free(&p);
	return ret;
}

static MHD_RESULT
handle(void *cls, struct MHD_Connection *c, const char *url, const char *method,
    const char *version, const char *upload, size_t *upload_size, void **ctx)
{
	struct server *sv = cls;
	struct request *rq = *ctx;
	const int post = strcmp(method, "POST") == 0;

	if (rq == NULL) {
		const char *len, *type;

		if (strcmp(method, "GET") != 0 && strcmp(method, "HEAD") != 0 && !post)
			return reply_error(c, MHD_HTTP_METHOD_NOT_ALLOWED, "method not allowed");
		if ((rq = calloc(1, sizeof *rq)) == NULL)
			return MHD_NO;
		*ctx = rq;
		if (post) {
			len = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Length");
			type = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Type");
			/* Refused before the body is read. */
			if (len != NULL && (strlen(len) > 9 || atol(len) > KS_MAX_BODY))
				return reply_error(c, 413, "the form is too large");
			if (type == NULL || strncmp(type, "application/x-www-form-urlencoded", 33) != 0 ||
			    (type[33] != '\0' && type[33] != ';'))
				return reply_error(c, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE,
				    "forms must be application/x-www-form-urlencoded");
		}
		return MHD_YES;
	}
	if (*upload_size > 0) {
		if (rq->body.len + *upload_size > KS_MAX_BODY)
			rq->too_big = 1;
		else
			ks_buf_add(&rq->body, upload, *upload_size);
		*upload_size = 0;
		return MHD_YES;
	}
	if (rq->body.failed)
		return MHD_NO;
	if (strcmp(url, "/style.css") == 0 && !post)
		return reply(c, MHD_HTTP_OK, "text/css; charset=utf-8", ks_stylesheet,
		    strlen(ks_stylesheet), NULL);
	if (strncmp(url, "/s/", 3) == 0)
		return participant_route(sv, c, method, url + 3, rq);
	if (strcmp(url, "/") == 0 && !post)
		return reply_error(c, MHD_HTTP_NOT_FOUND,
		    "open the link you were given to take part in this study");
	return reply_error(c, MHD_HTTP_NOT_FOUND, "no such page");
}

static void
completed(void *cls, struct MHD_Connection *c, void **ctx, enum MHD_RequestTerminationCode t)
{
	struct request *rq = *ctx;

	if (rq != NULL) {
		ks_buf_free(&rq->body);
		free(rq);
		*ctx = NULL;
	}
}

/* ADDR:PORT, [V6ADDR]:PORT or :PORT (127.0.0.1). */
static int
listen_socket(const char *spec, char *shown, size_t n, int *port)
{
	struct addrinfo hints = { 0 }, *ai = NULL;
	struct sockaddr_storage ss;
	socklen_t sl = sizeof ss;
	char host[256], *colon;
	const char *serv;
	int fd, one = 1, rc;

	if (strlen(spec) >= sizeof host) {
		tool_error("invalid value '%s' for --listen: too long", spec);
		return -2;
	}
	strcpy(host, spec);
	if ((colon = strrchr(host, ':')) == NULL) {
		tool_error("invalid value '%s' for --listen: not ADDR:PORT", spec);
		return -2;
	}
	*colon = '\0';
	serv = colon + 1;
	if (host[0] == '[' && colon > host + 1 && colon[-1] == ']') {
		colon[-1] = '\0';
		memmove(host, host + 1, strlen(host));
	}
	if (host[0] == '\0')
		strcpy(host, "127.0.0.1");
	hints.ai_family = AF_UNSPEC;
	hints.ai_socktype = SOCK_STREAM;
	hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV | AI_NUMERICHOST;
	if ((rc = getaddrinfo(host, serv, &hints, &ai)) != 0) {
		tool_error("invalid value '%s' for --listen: %s", spec, gai_strerror(rc));
		return -2;
	}
	if ((fd = socket(ai->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0)) < 0 ||
	    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
	    bind(fd, ai->ai_addr, ai->ai_addrlen) != 0 || listen(fd, 512) != 0 ||
	    getsockname(fd, (struct sockaddr *)&ss, &sl) != 0) {
		tool_syserror("%s", spec);
		if (fd >= 0)
			close(fd);
		freeaddrinfo(ai);
		return -1;
	}
	freeaddrinfo(ai);
	if (ss.ss_family == AF_INET6) {
		struct sockaddr_in6 *a = (struct sockaddr_in6 *)&ss;
		char h[INET6_ADDRSTRLEN];

		inet_ntop(AF_INET6, &a->sin6_addr, h, sizeof h);
		*port = ntohs(a->sin6_port);
		snprintf(shown, n, "[%s]:%d", h, *port);
	} else {
		struct sockaddr_in *a = (struct sockaddr_in *)&ss;
		char h[INET_ADDRSTRLEN];

		inet_ntop(AF_INET, &a->sin_addr, h, sizeof h);
		*port = ntohs(a->sin_port);
		snprintf(shown, n, "%s:%d", h, *port);
	}
	return fd;
}

int
ks_serve(sqlite3 *db, const char *path, const ks_study *s, const struct ks_serve_opts *o)
{
	struct server sv = { .db = db, .path = path, .s = s };
	struct MHD_Daemon *d;
	char shown[300];
	sigset_t set;
	int fd, port, sig;

	if ((fd = listen_socket(o->listen, shown, sizeof shown, &port)) < 0)
		return fd == -2 ? EXIT_USAGE : EXIT_DATA;
	pthread_mutex_init(&sv.lock, NULL);
	/* The signals are taken by sigwait() below, in this thread only. */
	sigemptyset(&set);
	sigaddset(&set, SIGINT);
	sigaddset(&set, SIGTERM);
	sigaddset(&set, SIGHUP);
	pthread_sigmask(SIG_BLOCK, &set, NULL);
	signal(SIGPIPE, SIG_IGN);
	d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG, 0, NULL, NULL, handle, &sv,
	    MHD_OPTION_LISTEN_SOCKET, fd,
	    MHD_OPTION_THREAD_POOL_SIZE, (unsigned)o->threads,
	    MHD_OPTION_CONNECTION_LIMIT, (unsigned)1000,
	    MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)0,
	    MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30,
	    MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)65536,
	    MHD_OPTION_NOTIFY_COMPLETED, completed, NULL,
	    MHD_OPTION_END);
	if (d == NULL) {
		tool_error("%s: cannot start the HTTP server", shown);
		close(fd);
		pthread_mutex_destroy(&sv.lock);
		return EXIT_DATA;
	}
	fprintf(stderr, "%s: serving %s on http://%s/\n", progname, path, shown);
	if (o->port_file != NULL) {
		tool_out *out = tool_out_open(o->port_file, 0, 0);

		if (out == NULL || (fprintf(tool_out_fp(out), "%d\n", port), tool_out_commit(out)) != 0) {
			MHD_stop_daemon(d);
			close(fd);
			pthread_mutex_destroy(&sv.lock);
			return EXIT_DATA;
		}
	}
	sigwait(&set, &sig);
	fprintf(stderr, "%s: stopping\n", progname);
	MHD_stop_daemon(d);
	close(fd);
	pthread_mutex_destroy(&sv.lock);
	return EXIT_SUCCESS;
}
