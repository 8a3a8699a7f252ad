/* SPDX-License-Identifier: MIT */
/*
 * header.c - the stream header object, its encoding, and the encoding of
 * frames (which depends on the header's fields, views and joints).
 */
#include <config.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk-internal.h"

typedef struct channel {
	char name[KSK_MAX_NAME + 1];
	char unit[KSK_MAX_UNIT + 1];
} channel;

typedef struct meta {
	char *key;
	char *value;
} meta;

struct ksk_header {
	int kind;
	int space;
	unsigned fields;
	int nviews;
	double rate;
	char units[KSK_MAX_UNIT + 1];
	int njoints;
	char joint[KSK_MAX_JOINTS][KSK_MAX_NAME + 1];
	int parent[KSK_MAX_JOINTS];
	int nchannels, capchannels;
	channel *channels;
	int nmeta, capmeta;
	meta *meta;
};

static const char *const nite_names[KSK_NITE_JOINTS] = {
	"head", "neck", "l_shoulder", "r_shoulder", "l_elbow", "r_elbow",
	"l_hand", "r_hand", "torso", "l_hip", "r_hip", "l_knee", "r_knee",
	"l_foot", "r_foot"
};

static const int nite_parents[KSK_NITE_JOINTS] = {
	KSK_J_NECK, KSK_J_TORSO, KSK_J_NECK, KSK_J_NECK, KSK_J_L_SHOULDER,
	KSK_J_R_SHOULDER, KSK_J_L_ELBOW, KSK_J_R_ELBOW, -1, KSK_J_TORSO,
	KSK_J_TORSO, KSK_J_L_HIP, KSK_J_R_HIP, KSK_J_L_KNEE, KSK_J_R_KNEE
};

ksk_header *
ksk_header_new(int kind)
{
	ksk_header *h;

	if (kind < KSK_KIND_SKELETON || kind > KSK_KIND_MODEL)
		return NULL;
	h = calloc(1, sizeof(*h));
	if (h == NULL)
		return NULL;
	h->kind = kind;
	h->space = KSK_SPACE_CAMERA;
	h->fields = kind == KSK_KIND_SKELETON ? KSK_F_ALL : 0;
	h->nviews = 1;
	strcpy(h->units, "mm");
	return h;
}

void
ksk_header_free(ksk_header *h)
{
	int i;

	if (h == NULL)
		return;
	for (i = 0; i < h->nmeta; i++) {
		free(h->meta[i].key);
		free(h->meta[i].value);
	}
	free(h->meta);
	free(h->channels);
	free(h);
}

ksk_header *
ksk_header_dup(const ksk_header *h)
{
	ksk_header *d;
	int i;

	d = malloc(sizeof(*d));
	if (d == NULL)
		return NULL;
	*d = *h;
	d->channels = NULL;
	d->meta = NULL;
	d->nchannels = d->capchannels = d->nmeta = d->capmeta = 0;
	if (h->nchannels > 0) {
		d->channels = malloc(h->nchannels * sizeof(channel));
		if (d->channels == NULL)
			goto fail;
		memcpy(d->channels, h->channels, h->nchannels * sizeof(channel));
		d->nchannels = d->capchannels = h->nchannels;
	}
	for (i = 0; i < h->nmeta; i++)
		if (ksk_header_set_meta(d, h->meta[i].key, h->meta[i].value) != KSK_OK)
			goto fail;
	return d;
fail:
	ksk_header_free(d);
	return NULL;
}

int
ksk_header_kind(const ksk_header *h)
{
	return h->kind;
}

int
ksk_header_space(const ksk_header *h)
{
	return h->space;
}

int
ksk_header_set_space(ksk_header *h, int space)
{
	if (space < KSK_SPACE_CAMERA || space > KSK_SPACE_ROOT)
		return KSK_E_USAGE;
	h->space = space;
	return KSK_OK;
}

unsigned
ksk_header_fields(const ksk_header *h)
{
	return h->fields;
}

int
ksk_header_set_fields(ksk_header *h, unsigned fields)
{
	if (fields & ~KSK_F_ALL)
		return KSK_E_USAGE;
	h->fields = fields;
	return KSK_OK;
}

int
ksk_header_views(const ksk_header *h)
{
	return h->nviews;
}

int
ksk_header_set_views(ksk_header *h, int nviews)
{
	if (nviews < 1 || nviews > KSK_MAX_VIEWS)
		return KSK_E_LIMIT;
	h->nviews = nviews;
	return KSK_OK;
}

double
ksk_header_rate(const ksk_header *h)
{
	return h->rate;
}

int
ksk_header_set_rate(ksk_header *h, double hz)
{
	if (!(hz >= 0 && hz <= 1e6))
		return KSK_E_USAGE;
	h->rate = hz;
	return KSK_OK;
}

int
ksk_header_joints(const ksk_header *h)
{
	return h->njoints;
}

const char *
ksk_header_joint_name(const ksk_header *h, int joint)
{
	if (joint < 0 || joint >= h->njoints)
		return NULL;
	return h->joint[joint];
}

int
ksk_header_joint_parent(const ksk_header *h, int joint)
{
	if (joint < 0 || joint >= h->njoints)
		return -1;
	return h->parent[joint];
}

int
ksk_header_find_joint(const ksk_header *h, const char *name)
{
	int i;

	for (i = 0; i < h->njoints; i++)
		if (strcmp(h->joint[i], name) == 0)
			return i;
	return -1;
}

/* A name: 1..KSK_MAX_NAME printable ASCII bytes, no space. */
static int
valid_name(const char *s, size_t max)
{
	size_t n = 0;

	for (; s[n] != '\0'; n++)
		if ((unsigned char)s[n] <= ' ' || (unsigned char)s[n] >= 0x7f)
			return 0;
	return n > 0 && n <= max;
}

int
ksk_header_set_joints(ksk_header *h, int njoints, const char *const *names,
    const int *parents)
{
	int i, j, k;

	if (njoints < 0 || njoints > KSK_MAX_JOINTS)
		return KSK_E_LIMIT;
	for (i = 0; i < njoints; i++) {
		if (!valid_name(names[i], KSK_MAX_NAME))
			return KSK_E_USAGE;
		if (parents[i] < -1 || parents[i] >= njoints || parents[i] == i)
			return KSK_E_USAGE;
		for (j = 0; j < i; j++)
			if (strcmp(names[i], names[j]) == 0)
				return KSK_E_USAGE;
	}
	/* Walking up from any joint must reach a root within njoints steps. */
	for (i = 0; i < njoints; i++) {
		for (j = i, k = 0; j >= 0 && k <= njoints; k++)
			j = parents[j];
		if (j >= 0)
			return KSK_E_USAGE;
	}
	h->njoints = njoints;
	for (i = 0; i < njoints; i++) {
		strcpy(h->joint[i], names[i]);
		h->parent[i] = parents[i];
	}
	return KSK_OK;
}

int
ksk_header_set_nite_joints(ksk_header *h)
{
	return ksk_header_set_joints(h, KSK_NITE_JOINTS, nite_names, nite_parents);
}

const char *
ksk_nite_joint_name(int j)
{
	return j >= 0 && j < KSK_NITE_JOINTS ? nite_names[j] : NULL;
}

int
ksk_nite_joint_parent(int j)
{
	return j >= 0 && j < KSK_NITE_JOINTS ? nite_parents[j] : -1;
}

int
ksk_header_channels(const ksk_header *h)
{
	return h->nchannels;
}

const char *
ksk_header_channel_name(const ksk_header *h, int c)
{
	return c >= 0 && c < h->nchannels ? h->channels[c].name : NULL;
}

const char *
ksk_header_channel_unit(const ksk_header *h, int c)
{
	return c >= 0 && c < h->nchannels ? h->channels[c].unit : NULL;
}

int
ksk_header_find_channel(const ksk_header *h, const char *name)
{
	int i;

	for (i = 0; i < h->nchannels; i++)
		if (strcmp(h->channels[i].name, name) == 0)
			return i;
	return -1;
}

int
ksk_header_add_channel(ksk_header *h, const char *name, const char *unit)
{
	channel *c;

	if (h->nchannels >= KSK_MAX_CHANNELS)
		return KSK_E_LIMIT;
	if (!valid_name(name, KSK_MAX_NAME) || !valid_name(unit, KSK_MAX_UNIT) ||
	    ksk_header_find_channel(h, name) >= 0)
		return KSK_E_USAGE;
	if (h->nchannels == h->capchannels) {
		int cap = h->capchannels ? 2 * h->capchannels : 64;

		c = realloc(h->channels, cap * sizeof(*c));
		if (c == NULL)
			return KSK_E_NOMEM;
		h->channels = c;
		h->capchannels = cap;
	}
	c = &h->channels[h->nchannels];
	strcpy(c->name, name);
	strcpy(c->unit, unit);
	return h->nchannels++;
}

void
ksk_header_clear_channels(ksk_header *h)
{
	h->nchannels = 0;
}

int
ksk_header_meta_count(const ksk_header *h)
{
	return h->nmeta;
}

const char *
ksk_header_meta_key(const ksk_header *h, int i)
{
	return i >= 0 && i < h->nmeta ? h->meta[i].key : NULL;
}

const char *
ksk_header_meta_value(const ksk_header *h, int i)
{
	return i >= 0 && i < h->nmeta ? h->meta[i].value : NULL;
}

static int
find_meta(const ksk_header *h, const char *key)
{
	int i;

	for (i = 0; i < h->nmeta; i++)
		if (strcmp(h->meta[i].key, key) == 0)
			return i;
	return -1;
}

const char *
ksk_header_get_meta(const ksk_header *h, const char *key)
{
	int i = find_meta(h, key);

	return i >= 0 ? h->meta[i].value : NULL;
}

int
ksk_header_set_meta(ksk_header *h, const char *key, const char *value)
{
	int i;
	char *v;

	if (!valid_name(key, KSK_MAX_NAME))
		return KSK_E_USAGE;
	i = find_meta(h, key);
	if (value == NULL) {
		if (i >= 0) {
			free(h->meta[i].key);
			free(h->meta[i].value);
			memmove(&h->meta[i], &h->meta[i + 1],
			    (h->nmeta - i - 1) * sizeof(meta));
			h->nmeta--;
		}
		return KSK_OK;
	}
	if (strlen(value) > KSK_MAX_VALUE)
		return KSK_E_LIMIT;
	v = strdup(value);
	if (v == NULL)
		return KSK_E_NOMEM;
	if (i >= 0) {
		free(h->meta[i].value);
		h->meta[i].value = v;
		return KSK_OK;
	}
	if (h->nmeta >= KSK_MAX_META) {
		free(v);
		return KSK_E_LIMIT;
	}
	if (h->nmeta == h->capmeta) {
		int cap = h->capmeta ? 2 * h->capmeta : 16;
		meta *m = realloc(h->meta, cap * sizeof(*m));

		if (m == NULL) {
			free(v);
			return KSK_E_NOMEM;
		}
		h->meta = m;
		h->capmeta = cap;
	}
	h->meta[h->nmeta].key = strdup(key);
	if (h->meta[h->nmeta].key == NULL) {
		free(v);
		return KSK_E_NOMEM;
	}
	h->meta[h->nmeta++].value = v;
	return KSK_OK;
}

int
ksk_header_add_history(ksk_header *h, const char *line)
{
	const char *old = ksk_header_get_meta(h, "history");
	size_t n;
	char *v;
	int rc;

	if (strchr(line, '\n') != NULL)
		return KSK_E_USAGE;
	if (old == NULL || *old == '\0')
		return ksk_header_set_meta(h, "history", line);
	n = strlen(old) + strlen(line) + 2;
	if (n > KSK_MAX_VALUE + 1)
		return KSK_E_LIMIT;
	v = malloc(n);
	if (v == NULL)
		return KSK_E_NOMEM;
	memcpy(v, old, strlen(old));
	v[strlen(old)] = '\n';
	memcpy(v + strlen(old) + 1, line, strlen(line) + 1);
	rc = ksk_header_set_meta(h, "history", v);
	free(v);
	return rc;
}

/*
 * Header payload.  See ksk(5) for the layout.
 */
static int
put_str8(ksk__buf *b, const char *s)
{
	unsigned char n = (unsigned char)strlen(s);
	int rc = ksk__buf_put(b, &n, 1);

	return rc != KSK_OK ? rc : ksk__buf_put(b, s, n);
}

static int
put_u32(ksk__buf *b, uint32_t v)
{
	unsigned char p[4];

	ksk__put_u32(p, v);
	return ksk__buf_put(b, p, 4);
}

int
ksk__header_encode(const ksk_header *h, ksk__buf *b)
{
	unsigned char p[8];
	int i, rc = KSK_OK;

	rc |= put_u32(b, h->kind);
	rc |= put_u32(b, h->space);
	rc |= put_u32(b, h->fields);
	rc |= put_u32(b, h->nviews);
	ksk__put_f64(p, h->rate);
	rc |= ksk__buf_put(b, p, 8);
	rc |= put_str8(b, h->units);
	rc |= put_u32(b, h->njoints);
	for (i = 0; i < h->njoints; i++) {
		rc |= put_str8(b, h->joint[i]);
		rc |= put_u32(b, (uint32_t)h->parent[i]);
	}
	rc |= put_u32(b, h->nchannels);
	for (i = 0; i < h->nchannels; i++) {
		rc |= put_str8(b, h->channels[i].name);
		rc |= put_str8(b, h->channels[i].unit);
	}
	rc |= put_u32(b, h->nmeta);
	for (i = 0; i < h->nmeta; i++) {
		size_t n = strlen(h->meta[i].value);

		rc |= put_str8(b, h->meta[i].key);
		rc |= put_u32(b, (uint32_t)n);
		rc |= ksk__buf_put(b, h->meta[i].value, n);
	}
	if (rc != KSK_OK)
		return KSK_E_NOMEM;
	if (b->len > KSK_MAX_HEADER)
		return KSK_E_LIMIT;
	return KSK_OK;
}

/* A cursor over a payload for decoding, with bounds checks. */
typedef struct cursor {
	const unsigned char *p;
	size_t n, off;
	char *msg;
	size_t msglen;
} cursor;

static int
fail(cursor *c, int code, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(c->msg, c->msglen, fmt, ap);
	va_end(ap);
	return code;
}

static int
need(cursor *c, size_t n, const char *what)
{
	if (c->n - c->off < n)
		return fail(c, KSK_E_CORRUPT,
		    "header ends inside %s (byte %zu of %zu)", what, c->off, c->n);
	return KSK_OK;
}

static int
get_u32(cursor *c, uint32_t *v, const char *what)
{
	int rc = need(c, 4, what);

	if (rc == KSK_OK) {
		*v = ksk__get_u32(c->p + c->off);
		c->off += 4;
	}
	return rc;
}

/* Reads a str8 into S (capacity MAX + 1) and checks it is a name. */
static int
get_name(cursor *c, char *s, size_t max, const char *what)
{
	size_t n, i;
	int rc = need(c, 1, what);

	if (rc != KSK_OK)
		return rc;
	n = c->p[c->off++];
	if (n == 0 || n > max)
		return fail(c, KSK_E_CORRUPT, "%s is %zu bytes long (1 to %zu allowed)",
		    what, n, max);
	if ((rc = need(c, n, what)) != KSK_OK)
		return rc;
	for (i = 0; i < n; i++) {
		unsigned char ch = c->p[c->off + i];

		if (ch <= ' ' || ch >= 0x7f)
			return fail(c, KSK_E_CORRUPT,
			    "%s contains byte 0x%02x", what, ch);
		s[i] = (char)ch;
	}
	s[n] = '\0';
	c->off += n;
	return KSK_OK;
}

int
ksk__header_decode(const unsigned char *p, size_t n, ksk_header **out,
    char *msg, size_t msglen)
{
	cursor c = { p, n, 0, msg, msglen };
	uint32_t kind, space, fields, nviews, nj, nc, nm, v, i;
	ksk_header *h = NULL;
	char name[KSK_MAX_NAME + 1], unit[KSK_MAX_UNIT + 1];
	const char *names[KSK_MAX_JOINTS];
	char jnames[KSK_MAX_JOINTS][KSK_MAX_NAME + 1];
	int parents[KSK_MAX_JOINTS];
	int rc;
	double rate;

	*out = NULL;
	if ((rc = get_u32(&c, &kind, "kind")) != KSK_OK)
		return rc;
	if (kind < KSK_KIND_SKELETON || kind > KSK_KIND_MODEL)
		return fail(&c, KSK_E_CORRUPT, "unknown stream kind %u", kind);
	if ((rc = get_u32(&c, &space, "space")) != KSK_OK ||
	    (rc = get_u32(&c, &fields, "fields")) != KSK_OK ||
	    (rc = get_u32(&c, &nviews, "views")) != KSK_OK ||
	    (rc = need(&c, 8, "rate")) != KSK_OK)
		return rc;
	if (space > KSK_SPACE_ROOT)
		return fail(&c, KSK_E_CORRUPT, "unknown coordinate space %u", space);
	if (fields & ~KSK_F_ALL)
		return fail(&c, KSK_E_UNSUPPORTED, "unknown frame fields 0x%x",
		    fields & ~KSK_F_ALL);
	if (nviews < 1 || nviews > KSK_MAX_VIEWS)
		return fail(&c, KSK_E_LIMIT, "%u views (1 to %d allowed)", nviews,
		    KSK_MAX_VIEWS);
	rate = ksk__get_f64(p + c.off);
	c.off += 8;
	if (!(rate >= 0 && rate <= 1e6))
		return fail(&c, KSK_E_CORRUPT, "frame rate %g is not in 0..1e6", rate);
	if ((rc = get_name(&c, unit, KSK_MAX_UNIT, "length unit")) != KSK_OK)
		return rc;
	if (strcmp(unit, "mm") != 0)
		return fail(&c, KSK_E_UNSUPPORTED, "length unit '%s' (only mm)", unit);
	if ((rc = get_u32(&c, &nj, "joint count")) != KSK_OK)
		return rc;
	if (nj > KSK_MAX_JOINTS)
		return fail(&c, KSK_E_LIMIT, "%u joints (at most %d)", nj,
		    KSK_MAX_JOINTS);
	for (i = 0; i < nj; i++) {
		if ((rc = get_name(&c, jnames[i], KSK_MAX_NAME, "joint name")) != KSK_OK ||
		    (rc = get_u32(&c, &v, "joint parent")) != KSK_OK)
			return rc;
		names[i] = jnames[i];
		parents[i] = (int32_t)v;
	}
	h = ksk_header_new((int)kind);
	if (h == NULL)
		return fail(&c, KSK_E_NOMEM, "out of memory");
	h->space = (int)space;
	h->fields = fields;
	h->nviews = (int)nviews;
	h->rate = rate;
	if (ksk_header_set_joints(h, (int)nj, names, parents) != KSK_OK) {
		rc = fail(&c, KSK_E_CORRUPT,
		    "joint set has a duplicate name, a bad parent or a cycle");
		goto bad;
	}
	if ((rc = get_u32(&c, &nc, "channel count")) != KSK_OK)
		goto bad;
	if (nc > KSK_MAX_CHANNELS) {
		rc = fail(&c, KSK_E_LIMIT, "%u channels (at most %d)", nc,
		    KSK_MAX_CHANNELS);
		goto bad;
	}
	for (i = 0; i < nc; i++) {
		if ((rc = get_name(&c, name, KSK_MAX_NAME, "channel name")) != KSK_OK ||
		    (rc = get_name(&c, unit, KSK_MAX_UNIT, "channel unit")) != KSK_OK)
			goto bad;
		rc = ksk_header_add_channel(h, name, unit);
		if (rc == KSK_E_NOMEM)
			goto nomem;
		if (rc < 0) {
			rc = fail(&c, KSK_E_CORRUPT, "channel '%s' appears twice", name);
			goto bad;
		}
	}
	if ((rc = get_u32(&c, &nm, "metadata count")) != KSK_OK)
		goto bad;
	if (nm > KSK_MAX_META) {
		rc = fail(&c, KSK_E_LIMIT, "%u metadata entries (at most %d)", nm,
		    KSK_MAX_META);
		goto bad;
	}
	for (i = 0; i < nm; i++) {
		char *val;

		if ((rc = get_name(&c, name, KSK_MAX_NAME, "metadata key")) != KSK_OK ||
		    (rc = get_u32(&c, &v, "metadata value length")) != KSK_OK)
			goto bad;
		if (v > KSK_MAX_VALUE) {
			rc = fail(&c, KSK_E_LIMIT,
			    "metadata '%s' is %u bytes (at most %u)", name, v,
			    KSK_MAX_VALUE);
			goto bad;
		}
		if ((rc = need(&c, v, "metadata value")) != KSK_OK)
			goto bad;
		if (memchr(p + c.off, '\0', v) != NULL) {
			rc = fail(&c, KSK_E_CORRUPT, "metadata '%s' contains a NUL byte",
			    name);
			goto bad;
		}
		if (ksk_header_get_meta(h, name) != NULL) {
			rc = fail(&c, KSK_E_CORRUPT, "metadata key '%s' appears twice",
			    name);
			goto bad;
		}
		val = malloc(v + 1);
		if (val == NULL)
			goto nomem;
		memcpy(val, p + c.off, v);
		val[v] = '\0';
		c.off += v;
		rc = ksk_header_set_meta(h, name, val);
		free(val);
		if (rc != KSK_OK)
			goto nomem;
	}
	/* Bytes after the last known field belong to later minor versions. */
	*out = h;
	return KSK_OK;
nomem:
	rc = fail(&c, KSK_E_NOMEM, "out of memory");
bad:
	ksk_header_free(h);
	return rc;
}

/*
 * Frames.
 */
size_t
ksk__frame_size(const ksk_header *h)
{
	size_t n, view;

	if (h->kind == KSK_KIND_FEATURE)
		return 8 + 4 + 8 + 4 * (size_t)h->nchannels;
	n = 8 + 4;
	if (h->fields & KSK_F_TIME)
		n += 16;
	if (h->fields & KSK_F_LABELS)
		n += 6;
	view = 12 * (size_t)h->njoints;
	if (h->fields & KSK_F_STATE)
		view += 8;
	if (h->fields & KSK_F_CONF)
		view += 4 * (size_t)h->njoints + 4;
	if (h->fields & KSK_F_FLOOR)
		view += 20;
	return n + view * h->nviews;
}

void
ksk_frame_init(ksk_frame *f, const ksk_header *h)
{
	int v, j;

	memset(f, 0, sizeof(*f));
	f->contact[0] = f->contact[1] = KSK_CONTACT_UNKNOWN;
	f->phase = NAN;
	f->nviews = h->kind == KSK_KIND_SKELETON ? h->nviews : 0;
	for (v = 0; v < KSK_MAX_VIEWS; v++) {
		ksk_view *w = &f->view[v];

		w->state = KSK_STATE_TRACKED;
		for (j = 0; j < KSK_MAX_JOINTS; j++)
			w->conf[j] = 1;
		w->avg_conf = 1;
		w->floor[1] = 1;
	}
}

size_t
ksk_tensor_size(const ksk_tensor *t)
{
	size_t n = 1;
	int i;

	for (i = 0; i < t->ndim; i++)
		n *= t->dim[i];
	return n;
}

/* Names of a joint's coordinates for messages. */
static const char *const axis_name = "xyz";

static int
bad_value(char *msg, size_t msglen, int code, const ksk_header *h, int view,
    int joint, const char *what, int axis, double value)
{
	if (joint >= 0 && axis >= 0 && !isfinite(value))
		snprintf(msg, msglen, "view %d joint '%s' %c is not finite", view,
		    h->joint[joint], axis_name[axis]);
	else if (joint >= 0 && axis >= 0)
		snprintf(msg, msglen, "view %d joint '%s' %c is %g, beyond +-%g mm", view,
		    h->joint[joint], axis_name[axis], value, (double)KSK_MAX_COORD);
	else if (joint >= 0)
		snprintf(msg, msglen, "view %d joint '%s' %s is not in 0..1", view,
		    h->joint[joint], what);
	else if (view >= 0)
		snprintf(msg, msglen, "view %d %s is invalid", view, what);
	else
		snprintf(msg, msglen, "%s is invalid", what);
	return code;
}

/* Finite and within +-MAX (false for a NaN). */
static int
in_bound(float v, float max)
{
	return v >= -max && v <= max;
}

/* A time within +-KSK_MAX_TIME_US, so that differences cannot overflow. */
static int
valid_time(int64_t t)
{
	return t >= -KSK_MAX_TIME_US && t <= KSK_MAX_TIME_US;
}

static int
valid_conf(float c)
{
	return c >= 0 && c <= 1;
}

/*
 * Encoding and decoding share one walk over the layout so they cannot
 * disagree: ENC nonzero writes F into P, zero reads P into F.
 */
static int
frame_walk(const ksk_header *h, ksk_frame *f, unsigned char *p, float *values,
    int enc, char *msg, size_t msglen)
{
	int code = enc ? KSK_E_USAGE : KSK_E_CORRUPT;
	int v, j, k;
	uint64_t u;

#define I64(field) do { \
		if (enc) ksk__put_u64(p, (uint64_t)(field)); \
		else { u = ksk__get_u64(p); memcpy(&(field), &u, 8); } \
		p += 8; \
	} while (0)
#define U32(field) do { \
		if (enc) ksk__put_u32(p, (uint32_t)(field)); \
		else (field) = ksk__get_u32(p); \
		p += 4; \
	} while (0)
#define F32(field) do { \
		if (enc) ksk__put_f32(p, (field)); \
		else (field) = ksk__get_f32(p); \
		p += 4; \
	} while (0)

	I64(f->index);
	U32(f->segment);
	if (h->kind == KSK_KIND_FEATURE) {
		I64(f->device_us);
		if (!valid_time(f->device_us))
			return bad_value(msg, msglen, code, h, -1, -1, "time", -1, 0);
		if (enc && f->nvalues != h->nchannels)
			return bad_value(msg, msglen, code, h, -1, -1,
			    "number of values", -1, 0);
		if (!enc) {
			f->values = values;
			f->nvalues = h->nchannels;
		}
		for (k = 0; k < h->nchannels; k++) {
			F32(f->values[k]);
			if (!isfinite(f->values[k])) {
				snprintf(msg, msglen, "channel '%s' is not finite",
				    h->channels[k].name);
				return code;
			}
			if (!in_bound(f->values[k], KSK_MAX_FEATURE)) {
				snprintf(msg, msglen, "channel '%s' is %g, beyond +-%g",
				    h->channels[k].name, (double)f->values[k],
				    (double)KSK_MAX_FEATURE);
				return code;
			}
		}
		return KSK_OK;
	}
	if (h->fields & KSK_F_TIME) {
		I64(f->device_us);
		I64(f->host_us);
		if (!valid_time(f->device_us))
			return bad_value(msg, msglen, code, h, -1, -1, "device time", -1, 0);
		if (!valid_time(f->host_us))
			return bad_value(msg, msglen, code, h, -1, -1, "host time", -1, 0);
	}
	if (h->fields & KSK_F_LABELS) {
		for (k = 0; k < 2; k++) {
			if (enc)
				*p = (unsigned char)f->contact[k];
			else
				f->contact[k] = (int8_t)*p;
			p++;
			if (f->contact[k] < KSK_CONTACT_UNKNOWN ||
			    f->contact[k] > KSK_CONTACT_YES)
				return bad_value(msg, msglen, code, h, -1, -1,
				    k ? "right contact label" : "left contact label", -1, 0);
		}
		F32(f->phase);
		if (!isnan(f->phase) && !(f->phase >= 0 && f->phase < 6.2831855f))
			return bad_value(msg, msglen, code, h, -1, -1, "phase", -1, 0);
	}
	if (enc && f->nviews != h->nviews)
		return bad_value(msg, msglen, code, h, -1, -1, "number of views", -1, 0);
	if (!enc)
		f->nviews = h->nviews;
	for (v = 0; v < h->nviews; v++) {
		ksk_view *w = &f->view[v];

		if (h->fields & KSK_F_STATE) {
			U32(w->state);
			U32(w->user);
			if (w->state < KSK_STATE_NONE || w->state > KSK_STATE_LOST)
				return bad_value(msg, msglen, code, h, v, -1,
				    "tracking state", -1, 0);
		}
		for (j = 0; j < h->njoints; j++)
			for (k = 0; k < 3; k++) {
				F32(w->joint[j][k]);
				if (!in_bound(w->joint[j][k], KSK_MAX_COORD))
					return bad_value(msg, msglen, code, h, v, j,
					    NULL, k, w->joint[j][k]);
			}
		if (h->fields & KSK_F_CONF) {
			for (j = 0; j < h->njoints; j++) {
				F32(w->conf[j]);
				if (!valid_conf(w->conf[j]))
					return bad_value(msg, msglen, code, h, v, j,
					    "confidence", -1, 0);
			}
			F32(w->avg_conf);
			if (!valid_conf(w->avg_conf))
				return bad_value(msg, msglen, code, h, v, -1,
				    "average confidence", -1, 0);
		}
		if (h->fields & KSK_F_FLOOR) {
			for (k = 0; k < 4; k++) {
				F32(w->floor[k]);
				/* (a, b, c) is a unit normal; a little slack for rounding. */
				if (!in_bound(w->floor[k], k < 3 ? 1.001f : KSK_MAX_COORD))
					return bad_value(msg, msglen, code, h, v, -1,
					    "floor plane", -1, 0);
			}
			F32(w->floor_conf);
			if (!valid_conf(w->floor_conf))
				return bad_value(msg, msglen, code, h, v, -1,
				    "floor confidence", -1, 0);
		}
	}
	return KSK_OK;
#undef I64
#undef U32
#undef F32
}

int
ksk__frame_encode(const ksk_header *h, const ksk_frame *f, unsigned char *p,
    char *msg, size_t msglen)
{
	/* frame_walk only reads F when encoding. */
	return frame_walk(h, (ksk_frame *)f, p, NULL, 1, msg, msglen);
}

int
ksk__frame_decode(const ksk_header *h, const unsigned char *p, ksk_frame *f,
    float *values, char *msg, size_t msglen)
{
	ksk_frame_init(f, h);
	/* frame_walk only reads P when decoding. */
	return frame_walk(h, f, (unsigned char *)p, values, 0, msg, msglen);
}
