/* SPDX-License-Identifier: MIT */
/*
 * kimport-npy.c - NumPy joint arrays: a .npy file of shape (frames,
 * joints, 3), float32 or float64, either byte order, C or Fortran order,
 * or one such array from a .npz archive (a zip of .npy members, stored or
 * deflated).  The .npy header is a Python dict literal; it is parsed
 * strictly (a grammar, not a search for substrings), its size is bounded
 * and the shape times the item size must equal the bytes that follow it,
 * because the header is the only thing that says how much to allocate.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "kimport.h"

#define NPY_MAX_HEADER 65535    /* numpy itself refuses more than 10000 by default */
#define NPY_MAX_DIMS 32         /* numpy's NPY_MAXDIMS */
#define NPY_MAX_JOINTS 1024
#define NPZ_MAX_MEMBER ((uint64_t)1 << 31)
/* Deflate cannot expand more than about 1032:1, so a member that claims
 * more than that of its compressed size is refused before allocating. */
#define NPZ_MAX_RATIO 1040

/*
 * HumanML3D's new_joints and MDM, T2M-GPT and the other models trained on
 * it use the first 22 SMPL joints: 0 pelvis, 1 left_hip, 2 right_hip,
 * 3 spine1, 4 left_knee, 5 right_knee, 6 spine2, 7 left_ankle,
 * 8 right_ankle, 9 spine3, 10 left_foot, 11 right_foot, 12 neck,
 * 13 left_collar, 14 right_collar, 15 head, 16 left_shoulder,
 * 17 right_shoulder, 18 left_elbow, 19 right_elbow, 20 left_wrist,
 * 21 right_wrist.  NiTE's foot is at the ankle and its torso on the spine
 * about halfway from the hips to the neck, where SMPL's spine2 is; its
 * hand is the wrist.
 */
static const int smpl22[KSK_NITE_JOINTS] = {
	[KSK_J_HEAD] = 15, [KSK_J_NECK] = 12,
	[KSK_J_L_SHOULDER] = 16, [KSK_J_R_SHOULDER] = 17,
	[KSK_J_L_ELBOW] = 18, [KSK_J_R_ELBOW] = 19,
	[KSK_J_L_HAND] = 20, [KSK_J_R_HAND] = 21,
	[KSK_J_TORSO] = 6,
	[KSK_J_L_HIP] = 1, [KSK_J_R_HIP] = 2,
	[KSK_J_L_KNEE] = 4, [KSK_J_R_KNEE] = 5,
	[KSK_J_L_FOOT] = 7, [KSK_J_R_FOOT] = 8,
};

typedef struct npy {
	int big;                /* big-endian data */
	int size;               /* 4 or 8 */
	int fortran;
	int object;             /* descr 'O': pickled Python objects */
	int ndim;
	uint64_t shape[NPY_MAX_DIMS];
	char descr[16];
	const unsigned char *data;
	size_t len;             /* bytes of data after the header */
} npy;

typedef struct cursor {
	const char *p, *end;
} cursor;

static void
skip_ws(cursor *c)
{
	while (c->p < c->end && (*c->p == ' ' || *c->p == '\t'))
		c->p++;
}

static int
eat(cursor *c, char ch)
{
	skip_ws(c);
	if (c->p < c->end && *c->p == ch) {
		c->p++;
		return 1;
	}
	return 0;
}

/* A Python string literal without escapes, quoted with ' or ". */
static int
string_lit(cursor *c, char *out, size_t n)
{
	char q;
	size_t k = 0;

	skip_ws(c);
	if (c->p >= c->end || (*c->p != '\'' && *c->p != '"'))
		return -1;
	q = *c->p++;
	while (c->p < c->end && *c->p != q) {
		if (*c->p == '\\' || k + 1 >= n)
			return -1;
		out[k++] = *c->p++;
	}
	if (c->p >= c->end)
		return -1;
	c->p++;
	out[k] = '\0';
	return 0;
}

static int
word(cursor *c, const char *w)
{
	size_t n = strlen(w);

	skip_ws(c);
	if ((size_t)(c->end - c->p) >= n && memcmp(c->p, w, n) == 0) {
		c->p += n;
		return 1;
	}
	return 0;
}

static int
shape_lit(cursor *c, npy *a)
{
	if (!eat(c, '('))
		return -1;
	a->ndim = 0;
	for (;;) {
		uint64_t v = 0;
		int digits = 0;

		if (eat(c, ')'))
			break;
		skip_ws(c);
		while (c->p < c->end && *c->p >= '0' && *c->p <= '9') {
			if (v > ((uint64_t)1 << 48))
				return -1;
			v = v * 10 + (uint64_t)(*c->p++ - '0');
			digits++;
		}
		if (digits == 0 || a->ndim == NPY_MAX_DIMS)
			return -1;
		a->shape[a->ndim++] = v;
		if (eat(c, ','))
			continue;
		if (!eat(c, ')'))
			return -1;
		break;
	}
	return 0;
}

static void
shape_str(const npy *a, char *out, size_t n)
{
	size_t k;
	int i;

	k = (size_t)snprintf(out, n, "(");
	for (i = 0; i < a->ndim && k < n; i++)
		k += (size_t)snprintf(out + k, n - k, "%s%llu", i ? ", " : "",
		    (unsigned long long)a->shape[i]);
	if (k < n)
		snprintf(out + k, n - k, a->ndim == 1 ? ",)" : ")");
}

static uint32_t
le16(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8;
}

static uint32_t
le32(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t
le64(const unsigned char *p)
{
	return (uint64_t)le32(p) | (uint64_t)le32(p + 4) << 32;
}

/*
 * The header: magic, version, length, then {'descr': ..., 'fortran_order':
 * ..., 'shape': (...), } padded with spaces to a newline.  WHERE prefixes
 * the messages ("" or "member 'x.npy': ").
 */
static int
npy_header(kimp_motion *m, const char *where, const unsigned char *p, size_t len, npy *a)
{
	uint32_t hlen;
	size_t start;
	cursor c;
	int seen_descr = 0, seen_order = 0, seen_shape = 0, i;
	uint64_t n;
	char sh[128];

	memset(a, 0, sizeof *a);
	if (len < 10 || memcmp(p, "\x93NUMPY", 6) != 0)
		return kimp_fail(m, 0, "%sheader: not a NumPy .npy file", where);
	if (p[6] == 1) {
		hlen = le16(p + 8);
		start = 10;
	} else if (p[6] == 2 || p[6] == 3) {
		if (len < 12)
			return kimp_fail(m, 0, "%sheader: truncated", where);
		hlen = le32(p + 8);
		start = 12;
	} else {
		return kimp_fail(m, 0, "%sheader: .npy format version %d.%d is not supported",
		    where, p[6], p[7]);
	}
	if (hlen > NPY_MAX_HEADER)
		return kimp_fail(m, 0, "%sheader: %lu bytes, more than %d", where,
		    (unsigned long)hlen, NPY_MAX_HEADER);
	if (hlen > len - start)
		return kimp_fail(m, 0, "%sheader: truncated (%lu bytes said, %zu there)", where,
		    (unsigned long)hlen, len - start);
	c.p = (const char *)p + start;
	c.end = c.p + hlen;
	if (hlen == 0 || c.end[-1] != '\n')
		return kimp_fail(m, 0, "%sheader: does not end in a newline", where);
	c.end--;
	for (i = 0; i < (int)hlen - 1; i++)
		if ((unsigned char)c.p[i] < 0x20 || (unsigned char)c.p[i] > 0x7e)
			return kimp_fail(m, 0, "%sheader: byte %d is not printable", where, i);
	if (!eat(&c, '{'))
		return kimp_fail(m, 0, "%sheader: expected '{'", where);
	for (;;) {
		char key[32];

		if (eat(&c, '}'))
			break;
		if (string_lit(&c, key, sizeof key) < 0 || !eat(&c, ':'))
			return kimp_fail(m, 0, "%sheader: expected 'key': value", where);
		if (strcmp(key, "descr") == 0 && !seen_descr) {
			seen_descr = 1;
			skip_ws(&c);
			if (c.p < c.end && *c.p == '[')
				return kimp_fail(m, 0, "%sheader: a structured dtype, not an array "
				    "of float32 or float64", where);
			if (string_lit(&c, a->descr, sizeof a->descr) < 0)
				return kimp_fail(m, 0, "%sheader: bad 'descr'", where);
		} else if (strcmp(key, "fortran_order") == 0 && !seen_order) {
			seen_order = 1;
			if (word(&c, "True"))
				a->fortran = 1;
			else if (!word(&c, "False"))
				return kimp_fail(m, 0, "%sheader: 'fortran_order' is not True or False",
				    where);
		} else if (strcmp(key, "shape") == 0 && !seen_shape) {
			seen_shape = 1;
			if (shape_lit(&c, a) < 0)
				return kimp_fail(m, 0, "%sheader: bad 'shape'", where);
		} else {
			return kimp_fail(m, 0, "%sheader: unexpected or repeated key '%s'", where, key);
		}
		if (eat(&c, ','))
			continue;
		if (!eat(&c, '}'))
			return kimp_fail(m, 0, "%sheader: expected ',' or '}'", where);
		break;
	}
	skip_ws(&c);
	if (c.p != c.end)
		return kimp_fail(m, 0, "%sheader: text after the '}'", where);
	if (!seen_descr || !seen_order || !seen_shape)
		return kimp_fail(m, 0, "%sheader: no '%s'", where,
		    !seen_descr ? "descr" : !seen_order ? "fortran_order" : "shape");
	if (strcmp(a->descr, "|O") == 0 || strcmp(a->descr, "O") == 0 ||
	    strcmp(a->descr, "<O") == 0 || strcmp(a->descr, ">O") == 0) {
		a->object = 1;
		return 0;
	}
	if ((a->descr[0] != '<' && a->descr[0] != '>') || a->descr[1] != 'f' ||
	    (strcmp(a->descr + 2, "4") != 0 && strcmp(a->descr + 2, "8") != 0))
		return kimp_fail(m, 0, "%sheader: dtype '%s' is not float32 or float64", where,
		    a->descr);
	a->big = a->descr[0] == '>';
	a->size = a->descr[2] - '0';
	n = (uint64_t)a->size;
	for (i = 0; i < a->ndim; i++) {
		if (a->shape[i] != 0 && n > UINT64_MAX / 2 / a->shape[i]) {
			n = UINT64_MAX;
			break;
		}
		n *= a->shape[i];
	}
	a->data = p + start + hlen;
	a->len = len - start - hlen;
	if (n != a->len) {
		shape_str(a, sh, sizeof sh);
		if (n == UINT64_MAX)
			return kimp_fail(m, 0, "%sheader: shape %s is too large", where, sh);
		return kimp_fail(m, 0, "%sheader: shape %s of '%s' is %llu bytes, the data %zu",
		    where, sh, a->descr, (unsigned long long)n, a->len);
	}
	return 0;
}

/*
 * The member of a zip archive named NAME (or NAME.npy), or the only
 * member if NAME is empty, found through the central directory (np.savez
 * writes zip64 sizes in the local headers, the plain ones there).  Its
 * bytes go to *OUT: a pointer into DATA when stored, else *BUF, allocated.
 */
static int
npz_member(kimp_motion *m, const unsigned char *d, size_t len, const char *name,
    const unsigned char **out, size_t *olen, unsigned char **buf, char *mname, size_t mn)
{
	size_t eocd, cd, cdend, k;
	uint32_t entries, i, npick = 0;
	char names[160] = "";
	size_t nl = 0;
	uint64_t usize = 0, csize = 0, off = 0;
	uint32_t crc = 0, method = 0, flags = 0;
	int found = 0;

	*buf = NULL;
	if (len < 22)
		return kimp_fail(m, 0, "zip archive: truncated");
	for (eocd = len - 22;; eocd--) {
		if (memcmp(d + eocd, "PK\5\6", 4) == 0 && eocd + 22 + le16(d + eocd + 20) == len)
			break;
		if (eocd == 0 || len - eocd > 22 + 65535)
			return kimp_fail(m, 0, "zip archive: no end of central directory");
	}
	entries = le16(d + eocd + 10);
	cd = le32(d + eocd + 16);
	cdend = cd + le32(d + eocd + 12);
	if (le16(d + eocd + 4) != 0 || le16(d + eocd + 6) != 0 || entries != le16(d + eocd + 8))
		return kimp_fail(m, 0, "zip archive: multi-disk archives are not supported");
	if (cd > eocd || cdend > eocd || cdend < cd)
		return kimp_fail(m, 0, "zip archive: central directory out of bounds");
	for (k = cd, i = 0; i < entries; i++) {
		uint32_t n, e, cm;
		uint64_t us, cs, lo;
		const unsigned char *x;
		char nm[KSK_MAX_NAME * 4 + 1];
		size_t want;
		int match;

		if (cdend - k < 46 || memcmp(d + k, "PK\1\2", 4) != 0)
			return kimp_fail(m, 0, "zip archive: bad central directory entry %lu",
			    (unsigned long)i + 1);
		n = le16(d + k + 28);
		e = le16(d + k + 30);
		cm = le16(d + k + 32);
		if (cdend - k - 46 < (size_t)n + e + cm)
			return kimp_fail(m, 0, "zip archive: bad central directory entry %lu",
			    (unsigned long)i + 1);
		us = le32(d + k + 24);
		cs = le32(d + k + 20);
		lo = le32(d + k + 42);
		/* Zip64 extra field: the 64-bit values of the fields set to ~0, in order. */
		for (x = d + k + 46 + n; x + 4 <= d + k + 46 + n + e;) {
			uint32_t id = le16(x), sz = le16(x + 2);
			const unsigned char *v = x + 4, *vend = x + 4 + sz;

			if (vend > d + k + 46 + n + e)
				break;
			if (id == 1) {
				if (us == 0xffffffff && v + 8 <= vend)
					us = le64(v), v += 8;
				if (cs == 0xffffffff && v + 8 <= vend)
					cs = le64(v), v += 8;
				if (lo == 0xffffffff && v + 8 <= vend)
					lo = le64(v);
			}
			x = vend;
		}
		if (n < sizeof nm) {
			memcpy(nm, d + k + 46, n);
			nm[n] = '\0';
		} else {
			nm[0] = '\0';
		}
		if (nl + n + 4 < sizeof names && n < sizeof nm)
			nl += (size_t)snprintf(names + nl, sizeof names - nl, "%s'%s'", nl ? ", " : "", nm);
		want = strlen(name);
		if (name[0] == '\0') {
			npick++;
			match = 1;
		} else {
			match = n < sizeof nm && (strcmp(nm, name) == 0 || (n == want + 4 &&
			    memcmp(nm, name, want) == 0 && strcmp(nm + want, ".npy") == 0));
		}
		if (match) {
			if (!found) {
				found = 1;
				usize = us;
				csize = cs;
				off = lo;
				crc = le32(d + k + 16);
				method = le16(d + k + 10);
				flags = le16(d + k + 8);
				snprintf(mname, mn, "%s", nm);
			}
		}
		k += 46 + (size_t)n + e + cm;
	}
	if (entries == 0)
		return kimp_fail(m, 0, "zip archive: no arrays");
	if (name[0] == '\0' && npick > 1)
		return kimp_fail(m, 0, "%lu arrays in the archive (%s%s); choose one with --member",
		    (unsigned long)entries, names, nl + 8 >= sizeof names ? ", ..." : "");
	if (!found)
		return kimp_fail(m, 0, "no array '%s' in the archive (%s)", name, names);
	if (flags & 1)
		return kimp_fail(m, 0, "member '%s': encrypted", mname);
	if (method != 0 && method != 8)
		return kimp_fail(m, 0, "member '%s': compression method %lu is not stored or deflate",
		    mname, (unsigned long)method);
	if (usize > NPZ_MAX_MEMBER || (method == 8 && usize > csize * NPZ_MAX_RATIO + 1024) ||
	    (method == 0 && usize != csize))
		return kimp_fail(m, 0, "member '%s': size %llu is impossible", mname,
		    (unsigned long long)usize);
	if (off > cd || cd - off < 30 || memcmp(d + off, "PK\3\4", 4) != 0)
		return kimp_fail(m, 0, "member '%s': bad local header", mname);
	k = (size_t)off + 30 + le16(d + off + 26) + le16(d + off + 28);
	if (k > cd || cd - k < csize)
		return kimp_fail(m, 0, "member '%s': data out of bounds", mname);
	if (method == 0) {
		*out = d + k;
	} else {
		z_stream z;
		int rc;

		if ((*buf = malloc(usize ? (size_t)usize : 1)) == NULL)
			return kimp_fail(m, 0, "out of memory");
		memset(&z, 0, sizeof z);
		if (inflateInit2(&z, -15) != Z_OK)
			return kimp_fail(m, 0, "out of memory");
		z.next_in = (unsigned char *)(d + k);
		z.avail_in = (uInt)csize;
		z.next_out = *buf;
		z.avail_out = (uInt)usize;
		rc = inflate(&z, Z_FINISH);
		inflateEnd(&z);
		if (rc != Z_STREAM_END || z.total_out != usize)
			return kimp_fail(m, 0, "member '%s': bad deflate data", mname);
		*out = *buf;
	}
	*olen = (size_t)usize;
	if (crc32(0L, *out, (uInt)*olen) != crc)
		return kimp_fail(m, 0, "member '%s': CRC mismatch", mname);
	return 0;
}

static double
value(const npy *a, uint64_t i)
{
	const unsigned char *p = a->data + i * (uint64_t)a->size;
	unsigned char b[8];
	int k;

	for (k = 0; k < a->size; k++)
		b[k] = a->big ? p[a->size - 1 - k] : p[k];
	if (a->size == 4) {
		uint32_t u = le32(b);
		float f;

		memcpy(&f, &u, sizeof f);
		return f;
	} else {
		uint64_t u = le64(b);
		double v;

		memcpy(&v, &u, sizeof v);
		return v;
	}
}

int
kimp_parse_npy(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	const unsigned char *d = (const unsigned char *)data, *arr = d;
	unsigned char *buf = NULL;
	size_t alen = len;
	char where[KSK_MAX_NAME * 4 + 16] = "", mname[KSK_MAX_NAME * 4 + 1];
	int map[KSK_NITE_JOINTS], j, k, rc = -1;
	uint64_t nf, nj, f;
	double unit = o->unit > 0 ? o->unit : 1000, rate = o->rate > 0 ? o->rate : 20;
	kimp_track *t;
	npy a;

	m->space = KSK_SPACE_WORLD;
	m->rate = rate;
	m->unit = unit;
	if (len >= 4 && (memcmp(d, "PK\3\4", 4) == 0 || memcmp(d, "PK\5\6", 4) == 0)) {
		if (npz_member(m, d, len, o->member, &arr, &alen, &buf, mname, sizeof mname) < 0)
			goto done;
		snprintf(where, sizeof where, "member '%s': ", mname);
	} else if (o->member[0] != '\0') {
		kimp_fail(m, 0, "--member needs a .npz archive");
		goto done;
	}
	if (npy_header(m, where, arr, alen, &a) < 0)
		goto done;
	if (a.object) {
		kimp_fail(m, 0, "%sa pickled Python object (as in MDM's results.npy), not an "
		    "array of joint positions; see kimport(1) for the conversion", where);
		goto done;
	}
	if (a.ndim != 3 || a.shape[2] != 3 || a.shape[1] == 0) {
		char sh[128];

		shape_str(&a, sh, sizeof sh);
		kimp_fail(m, 0, "%sheader: shape %s is not (frames, joints, 3)", where, sh);
		goto done;
	}
	nf = a.shape[0];
	nj = a.shape[1];
	if (nj > NPY_MAX_JOINTS) {
		kimp_fail(m, 0, "%sheader: %llu joints, more than %d", where,
		    (unsigned long long)nj, NPY_MAX_JOINTS);
		goto done;
	}
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		const char *s = o->map.name[j];
		char *e;
		long v;

		if (s[0] != '\0') {
			v = strtol(s, &e, 10);
			if (*e != '\0' || e == s || v < 0 || (uint64_t)v >= nj) {
				kimp_fail(m, 0, "joint map: '%s' is not a joint index below %llu", s,
				    (unsigned long long)nj);
				goto done;
			}
			map[j] = (int)v;
		} else if (nj == 22) {
			map[j] = smpl22[j];
		} else if (nj == KSK_NITE_JOINTS) {
			map[j] = j;
		} else {
			kimp_fail(m, 0, "no built-in joint map for %llu joints; map every NiTE "
			    "joint with --joint JOINT=INDEX", (unsigned long long)nj);
			goto done;
		}
	}
	if ((t = kimp_track_get(m, 0)) == NULL)
		goto done;
	m->nsrc = (int64_t)nf;
	for (f = 0; f < nf; f++) {
		uint64_t nan = 0, i;
		kimp_frame *fr;

		/* A frame of NaN only is a frame without the body (what kexport
		 * writes for untracked frames); any other non-finite value is an error. */
		for (i = 0; i < nj * 3; i++) {
			uint64_t jj = i / 3, c = i % 3;
			double v = value(&a, a.fortran ? f + nf * (jj + nj * c) : (f * nj + jj) * 3 + c);

			if (isnan(v))
				nan++;
			else if (!isfinite(v))
				break;
		}
		if (nan == nj * 3)
			continue;
		if (i < nj * 3 || nan > 0) {
			kimp_fail(m, 0, "%sframe %llu: a joint is not a finite number", where,
			    (unsigned long long)f);
			goto done;
		}
		if ((fr = kimp_frame_add(m, t)) == NULL)
			goto done;
		fr->src = (int64_t)f;
		fr->time_us = llround((double)f * 1e6 / rate);
		for (j = 0; j < KSK_NITE_JOINTS; j++) {
			double p[3];

			for (k = 0; k < 3; k++) {
				uint64_t jj = (uint64_t)map[j];

				p[k] = value(&a, a.fortran ? f + nf * (jj + nj * (uint64_t)k)
				    : (f * nj + jj) * 3 + (uint64_t)k) * unit;
			}
			if (o->up_axis == 'z') {
				/* Z up to Y up, right-handed: (x, y, z) -> (x, z, -y). */
				double y = p[1];

				p[1] = p[2];
				p[2] = -y;
			}
			for (k = 0; k < 3; k++) {
				if (!(fabs(p[k]) < 3.4e38)) {
					kimp_fail(m, 0, "%sframe %llu: a joint is out of range", where,
					    (unsigned long long)f);
					goto done;
				}
				fr->joint[j][k] = (float)p[k];
			}
			fr->conf[j] = 1;
		}
	}
	rc = 0;
done:
	free(buf);
	return rc;
}
