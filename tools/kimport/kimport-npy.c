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

/* One entry of a zip archive's central directory. */
typedef struct zip_entry {
	char name[KSK_MAX_NAME * 4 + 1];        /* "" when longer */
	uint32_t namelen;
	uint64_t usize, csize, off;             /* zip64 values where set */
	uint32_t crc, method, flags;
} zip_entry;

/* The end of central directory record of D: its offset in *EOCD. */
static int
zip_eocd(kimp_motion *m, const unsigned char *d, size_t len, size_t *eocd)
{
	size_t e;

	if (len < 22)
		return kimp_fail(m, 0, "zip archive: truncated");
	for (e = len - 22;; e--) {
		if (memcmp(d + e, "PK\5\6", 4) == 0 && e + 22 + le16(d + e + 20) == len)
			break;
		if (e == 0 || len - e > 22 + 65535)
			return kimp_fail(m, 0, "zip archive: no end of central directory");
	}
	*eocd = e;
	return 0;
}

/* Central directory entry I (from 0) at *K, before CDEND, into Z; *K
 * moves past it.  np.savez writes zip64 sizes in the local headers, the
 * plain ones here, so these are the sizes to trust. */
static int
zip_entry_read(kimp_motion *m, const unsigned char *d, size_t *k, size_t cdend, uint32_t i,
    zip_entry *z)
{
	const unsigned char *x, *p = d + *k;
	uint32_t n, e, cm;

	if (cdend - *k < 46 || memcmp(p, "PK\1\2", 4) != 0)
		return kimp_fail(m, 0, "zip archive: bad central directory entry %lu",
		    (unsigned long)i + 1);
	n = le16(p + 28);
	e = le16(p + 30);
	cm = le16(p + 32);
	if (cdend - *k - 46 < (size_t)n + e + cm)
		return kimp_fail(m, 0, "zip archive: bad central directory entry %lu",
		    (unsigned long)i + 1);
	z->usize = le32(p + 24);
	z->csize = le32(p + 20);
	z->off = le32(p + 42);
	z->crc = le32(p + 16);
	z->method = le16(p + 10);
	z->flags = le16(p + 8);
	/* Zip64 extra field: the 64-bit values of the fields set to ~0, in order. */
	for (x = p + 46 + n; x + 4 <= p + 46 + n + e;) {
		uint32_t id = le16(x), sz = le16(x + 2);
		const unsigned char *v = x + 4, *vend = x + 4 + sz;

		if (vend > p + 46 + n + e)
			break;
		if (id == 1) {
			if (z->usize == 0xffffffff && v + 8 <= vend)
				z->usize = le64(v), v += 8;
			if (z->csize == 0xffffffff && v + 8 <= vend)
				z->csize = le64(v), v += 8;
			if (z->off == 0xffffffff && v + 8 <= vend)
				z->off = le64(v);
		}
		x = vend;
	}
	z->namelen = n;
	if (n < sizeof z->name) {
		memcpy(z->name, p + 46, n);
		z->name[n] = '\0';
	} else {
		z->name[0] = '\0';
	}
	*k += 46 + (size_t)n + e + cm;
	return 0;
}

/* Whether entry Z is the member NAME (or NAME.npy). */
static int
zip_entry_is(const zip_entry *z, const char *name)
{
	size_t want = strlen(name);

	return z->namelen < sizeof z->name && (strcmp(z->name, name) == 0 ||
	    (z->namelen == want + 4 && memcmp(z->name, name, want) == 0 &&
	    strcmp(z->name + want, ".npy") == 0));
}

/* The bytes of member Z, whose local header must lie before the central
 * directory at CD: *OUT points into D when stored, else to *BUF, inflated
 * and allocated.  Sizes are checked before allocating, the CRC after. */
static int
zip_member_data(kimp_motion *m, const unsigned char *d, size_t cd, const zip_entry *z,
    const unsigned char **out, size_t *olen, unsigned char **buf)
{
	size_t k;

	if (z->flags & 1)
		return kimp_fail(m, 0, "member '%s': encrypted", z->name);
	if (z->method != 0 && z->method != 8)
		return kimp_fail(m, 0, "member '%s': compression method %lu is not stored or deflate",
		    z->name, (unsigned long)z->method);
	if (z->usize > NPZ_MAX_MEMBER ||
	    (z->method == 8 && z->usize > z->csize * NPZ_MAX_RATIO + 1024) ||
	    (z->method == 0 && z->usize != z->csize))
		return kimp_fail(m, 0, "member '%s': size %llu is impossible", z->name,
		    (unsigned long long)z->usize);
	if (z->off > cd || cd - z->off < 30 || memcmp(d + z->off, "PK\3\4", 4) != 0)
		return kimp_fail(m, 0, "member '%s': bad local header", z->name);
	k = (size_t)z->off + 30 + le16(d + z->off + 26) + le16(d + z->off + 28);
	if (k > cd || cd - k < z->csize)
		return kimp_fail(m, 0, "member '%s': data out of bounds", z->name);
	if (z->method == 0) {
		*out = d + k;
	} else {
		z_stream zs;
		int rc;

		if ((*buf = malloc(z->usize ? (size_t)z->usize : 1)) == NULL)
			return kimp_fail(m, 0, "out of memory");
		memset(&zs, 0, sizeof zs);
		if (inflateInit2(&zs, -15) != Z_OK)
			return kimp_fail(m, 0, "out of memory");
		zs.next_in = (unsigned char *)(d + k);
		zs.avail_in = (uInt)z->csize;
		zs.next_out = *buf;
		zs.avail_out = (uInt)z->usize;
		rc = inflate(&zs, Z_FINISH);
		inflateEnd(&zs);
		if (rc != Z_STREAM_END || zs.total_out != z->usize)
			return kimp_fail(m, 0, "member '%s': bad deflate data", z->name);
		*out = *buf;
	}
	*olen = (size_t)z->usize;
	if (crc32(0L, *out, (uInt)*olen) != z->crc)
		return kimp_fail(m, 0, "member '%s': CRC mismatch", z->name);
	return 0;
}

/*
 * The member of a zip archive named NAME (or NAME.npy), or the only
 * member if NAME is empty, found through the central directory.  Its
 * bytes go to *OUT: a pointer into DATA when stored, else *BUF, allocated;
 * its name to MNAME.
 */
static int
npz_member(kimp_motion *m, const unsigned char *d, size_t len, const char *name,
    const unsigned char **out, size_t *olen, unsigned char **buf, char *mname, size_t mn)
{
	size_t eocd = 0, cd, cdend, k, nl = 0;
	uint32_t entries, i, npick = 0;
	char names[160] = "";
	zip_entry z, pick;
	int found = 0;

	*buf = NULL;
	if (zip_eocd(m, d, len, &eocd) < 0)
		return -1;
	entries = le16(d + eocd + 10);
	cd = le32(d + eocd + 16);
	cdend = cd + le32(d + eocd + 12);
	if (le16(d + eocd + 4) != 0 || le16(d + eocd + 6) != 0 || entries != le16(d + eocd + 8))
		return kimp_fail(m, 0, "zip archive: multi-disk archives are not supported");
	if (cd > eocd || cdend > eocd || cdend < cd)
		return kimp_fail(m, 0, "zip archive: central directory out of bounds");
	for (k = cd, i = 0; i < entries; i++) {
		int match;

		if (zip_entry_read(m, d, &k, cdend, i, &z) < 0)
			return -1;
		if (nl + z.namelen + 4 < sizeof names && z.namelen < sizeof z.name)
			nl += (size_t)snprintf(names + nl, sizeof names - nl, "%s'%s'", nl ? ", " : "",
			    z.name);
		if (name[0] == '\0') {
			npick++;
			match = 1;
		} else {
			match = zip_entry_is(&z, name);
		}
		if (match && !found) {
			found = 1;
			pick = z;
			snprintf(mname, mn, "%s", z.name);
		}
	}
	if (entries == 0)
		return kimp_fail(m, 0, "zip archive: no arrays");
	if (name[0] == '\0' && npick > 1)
		return kimp_fail(m, 0, "%lu arrays in the archive (%s%s); choose one with --member",
		    (unsigned long)entries, names, nl + 8 >= sizeof names ? ", ..." : "");
	if (!found)
		return kimp_fail(m, 0, "no array '%s' in the archive (%s)", name, names);
	return zip_member_data(m, d, cd, &pick, out, olen, buf);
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

/* The array of DATA: the .npy itself, or the --member of a .npz (its
 * bytes in *BUF when inflated); its header checked and parsed into A, and
 * the prefix of its messages in WHERE. */
static int
npy_array(kimp_motion *m, const unsigned char *d, size_t len, const kimp_opts *o, npy *a,
    unsigned char **buf, char *where, size_t wn)
{
	const unsigned char *arr = d;
	size_t alen = len;
	char mname[KSK_MAX_NAME * 4 + 1];

	if (len >= 4 && (memcmp(d, "PK\3\4", 4) == 0 || memcmp(d, "PK\5\6", 4) == 0)) {
		if (npz_member(m, d, len, o->member, &arr, &alen, buf, mname, sizeof mname) < 0)
			return -1;
		snprintf(where, wn, "member '%s': ", mname);
	} else if (o->member[0] != '\0') {
		return kimp_fail(m, 0, "--member needs a .npz archive");
	}
	if (npy_header(m, where, arr, alen, a) < 0)
		return -1;
	if (a->object)
		return kimp_fail(m, 0, "%sa pickled Python object (as in MDM's results.npy), not an "
		    "array of joint positions; see kimport(1) for the conversion", where);
	if (a->ndim != 3 || a->shape[2] != 3 || a->shape[1] == 0) {
		char sh[128];

		shape_str(a, sh, sizeof sh);
		return kimp_fail(m, 0, "%sheader: shape %s is not (frames, joints, 3)", where, sh);
	}
	if (a->shape[1] > NPY_MAX_JOINTS)
		return kimp_fail(m, 0, "%sheader: %llu joints, more than %d", where,
		    (unsigned long long)a->shape[1], NPY_MAX_JOINTS);
	return 0;
}

/* The source joint of each NiTE joint, for arrays of NJ joints: --joint
 * indexes, else SMPL's 22 or NiTE's own 15. */
static int
npy_joint_map(kimp_motion *m, const kimp_opts *o, uint64_t nj, int map[KSK_NITE_JOINTS])
{
	int j;

	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		const char *s = o->map.name[j];
		char *e;
		long v;

		if (s[0] != '\0') {
			v = strtol(s, &e, 10);
			if (*e != '\0' || e == s || v < 0 || (uint64_t)v >= nj)
				return kimp_fail(m, 0, "joint map: '%s' is not a joint index below %llu", s,
				    (unsigned long long)nj);
			map[j] = (int)v;
		} else if (nj == 22) {
			map[j] = smpl22[j];
		} else if (nj == KSK_NITE_JOINTS) {
			map[j] = j;
		} else {
			return kimp_fail(m, 0, "no built-in joint map for %llu joints; map every NiTE "
			    "joint with --joint JOINT=INDEX", (unsigned long long)nj);
		}
	}
	return 0;
}

/* Element (frame F, joint JJ, axis C) of A. */
static double
npy_at(const npy *a, uint64_t f, uint64_t jj, uint64_t c)
{
	uint64_t nf = a->shape[0], nj = a->shape[1];

	return value(a, a->fortran ? f + nf * (jj + nj * c) : (f * nj + jj) * 3 + c);
}

/* Frame F of A: 1 when every value is finite, 0 when all are NaN (a frame
 * without the body, what kexport writes for untracked frames), -1 (error
 * set) for anything else. */
static int
npy_frame_state(kimp_motion *m, const npy *a, uint64_t f, const char *where)
{
	uint64_t nj = a->shape[1], nan = 0, i;

	for (i = 0; i < nj * 3; i++) {
		double v = npy_at(a, f, i / 3, i % 3);

		if (isnan(v))
			nan++;
		else if (!isfinite(v))
			break;
	}
	if (nan == nj * 3)
		return 0;
	if (i < nj * 3 || nan > 0)
		return kimp_fail(m, 0, "%sframe %llu: a joint is not a finite number", where,
		    (unsigned long long)f);
	return 1;
}

/* The NiTE joints of frame F of A into FR, in mm, Y up. */
static int
npy_frame(kimp_motion *m, const npy *a, uint64_t f, const int map[KSK_NITE_JOINTS],
    double unit, int up_axis, const char *where, kimp_frame *fr)
{
	int j, k;

	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		double p[3];

		for (k = 0; k < 3; k++)
			p[k] = npy_at(a, f, (uint64_t)map[j], (uint64_t)k) * unit;
		if (up_axis == 'z') {
			/* Z up to Y up, right-handed: (x, y, z) -> (x, z, -y). */
			double y = p[1];

			p[1] = p[2];
			p[2] = -y;
		}
		for (k = 0; k < 3; k++) {
			if (!(fabs(p[k]) < 3.4e38))
				return kimp_fail(m, 0, "%sframe %llu: a joint is out of range", where,
				    (unsigned long long)f);
			fr->joint[j][k] = (float)p[k];
		}
		fr->conf[j] = 1;
	}
	return 0;
}

int
kimp_parse_npy(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	unsigned char *buf = NULL;
	char where[KSK_MAX_NAME * 4 + 16] = "";
	int map[KSK_NITE_JOINTS], rc = -1, st;
	uint64_t f;
	double unit = o->unit > 0 ? o->unit : 1000, rate = o->rate > 0 ? o->rate : 20;
	kimp_track *t;
	npy a;

	m->space = KSK_SPACE_WORLD;
	m->rate = rate;
	m->unit = unit;
	if (npy_array(m, (const unsigned char *)data, len, o, &a, &buf, where, sizeof where) < 0 ||
	    npy_joint_map(m, o, a.shape[1], map) < 0 || (t = kimp_track_get(m, 0)) == NULL)
		goto done;
	m->nsrc = (int64_t)a.shape[0];
	for (f = 0; f < a.shape[0]; f++) {
		kimp_frame *fr;

		if ((st = npy_frame_state(m, &a, f, where)) < 0)
			goto done;
		if (st == 0)
			continue;
		if ((fr = kimp_frame_add(m, t)) == NULL)
			goto done;
		fr->src = (int64_t)f;
		fr->time_us = llround((double)f * 1e6 / rate);
		if (npy_frame(m, &a, f, map, unit, o->up_axis, where, fr) < 0)
			goto done;
	}
	rc = 0;
done:
	free(buf);
	return rc;
}
