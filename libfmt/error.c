/* SPDX-License-Identifier: MIT */
/* error.c - error strings and the library version. */
#include <config.h>

#include "ksk-internal.h"

static const char *const errmsg[] = {
	"success",                    /* KSK_OK */
	"i/o error",                  /* KSK_E_IO */
	"out of memory",              /* KSK_E_NOMEM */
	"bad magic",                  /* KSK_E_MAGIC */
	"unsupported format version", /* KSK_E_VERSION */
	"truncated stream",           /* KSK_E_TRUNCATED */
	"corrupt stream",             /* KSK_E_CORRUPT */
	"over a limit",               /* KSK_E_LIMIT */
	"invalid use of the library", /* KSK_E_USAGE */
	"unsupported feature"         /* KSK_E_UNSUPPORTED */
};

const char *
ksk_strerror(int err)
{
	if (err > 0 || -err >= (int)(sizeof(errmsg) / sizeof(errmsg[0])))
		return "unknown error";
	return errmsg[-err];
}

const char *
ksk_version(void)
{
	return KSK_VERSION_STRING;
}
