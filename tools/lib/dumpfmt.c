/* SPDX-License-Identifier: MIT */
/* dumpfmt.c - names and escapes shared by kdump, kpack and kinfo. */
#include <config.h>

#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "dumpfmt.h"

static const char *const kinds[] = { NULL, "skeleton", "feature", "model" };
static const char *const spaces[] = { "camera", "world", "root" };
static const struct {
	unsigned bit;
	const char *name;
} field_names[] = {
	{ KSK_F_TIME, "time" }, { KSK_F_STATE, "state" }, { KSK_F_CONF, "conf" },
	{ KSK_F_FLOOR, "floor" }, { KSK_F_LABELS, "labels" }
};
#define NFIELDS (sizeof(field_names) / sizeof(field_names[0]))

const char *
kind_to_name(int kind)
{
	return kind >= KSK_KIND_SKELETON && kind <= KSK_KIND_MODEL ? kinds[kind] : "unknown";
}

int
kind_from_name(const char *s)
{
	int i;

	for (i = KSK_KIND_SKELETON; i <= KSK_KIND_MODEL; i++)
		if (strcmp(s, kinds[i]) == 0)
			return i;
	return -1;
}

const char *
space_to_name(int space)
{
	return space >= 0 && space <= KSK_SPACE_ROOT ? spaces[space] : "unknown";
}

int
space_from_name(const char *s)
{
	int i;

	for (i = 0; i <= KSK_SPACE_ROOT; i++)
		if (strcmp(s, spaces[i]) == 0)
			return i;
	return -1;
}

void
fields_to_text(unsigned fields, char *buf, size_t len)
{
	size_t i;

	buf[0] = '\0';
	for (i = 0; i < NFIELDS; i++)
		if (fields & field_names[i].bit) {
			if (buf[0] != '\0')
				strncat(buf, ",", len - strlen(buf) - 1);
			strncat(buf, field_names[i].name, len - strlen(buf) - 1);
		}
	if (buf[0] == '\0')
		snprintf(buf, len, "none");
}

int
fields_from_text(const char *s, unsigned *fields)
{
	char *copy = strdup(s), *tok, *save = NULL;
	size_t i;
	int rc = 0;

	if (copy == NULL)
		return -1;
	*fields = 0;
	if (strcmp(s, "none") == 0) {
		free(copy);
		return 0;
	}
	for (tok = strtok_r(copy, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
		for (i = 0; i < NFIELDS; i++)
			if (strcmp(tok, field_names[i].name) == 0)
				break;
		if (i == NFIELDS) {
			rc = -1;
			break;
		}
		*fields |= field_names[i].bit;
	}
	free(copy);
	return rc;
}

char *
meta_escape(const char *s)
{
	char *out = malloc(2 * strlen(s) + 1), *p = out;

	if (out == NULL)
		return NULL;
	for (; *s != '\0'; s++) {
		switch (*s) {
		case '\\': *p++ = '\\'; *p++ = '\\'; break;
		case '\n': *p++ = '\\'; *p++ = 'n'; break;
		case '\t': *p++ = '\\'; *p++ = 't'; break;
		case '\r': *p++ = '\\'; *p++ = 'r'; break;
		default: *p++ = *s;
		}
	}
	*p = '\0';
	return out;
}

int
meta_unescape(char *s)
{
	char *p = s;

	for (; *s != '\0'; s++) {
		if (*s != '\\') {
			*p++ = *s;
			continue;
		}
		switch (*++s) {
		case '\\': *p++ = '\\'; break;
		case 'n': *p++ = '\n'; break;
		case 't': *p++ = '\t'; break;
		case 'r': *p++ = '\r'; break;
		default: return -1;
		}
	}
	*p = '\0';
	return 0;
}
