/* SPDX-License-Identifier: MIT */
/*
 * dumpfmt.h - the names kdump prints and kpack reads back, and the
 * escaping of metadata values, so the two cannot drift apart.  The text
 * format itself is specified in kdump(1).
 */
#ifndef KSKEL_DUMPFMT_H
#define KSKEL_DUMPFMT_H

#include <stddef.h>

const char *kind_to_name(int kind);
int kind_from_name(const char *s);           /* -1 if unknown */
const char *space_to_name(int space);
int space_from_name(const char *s);          /* -1 if unknown */
/* "time,state,conf,floor,labels" (or "none") into BUF. */
void fields_to_text(unsigned fields, char *buf, size_t len);
int fields_from_text(const char *s, unsigned *fields);   /* 0 or -1 */
/* Escapes \, newline, tab and CR as \\, \n, \t, \r. Returns malloc'd. */
char *meta_escape(const char *s);
/* Undoes meta_escape() in place; -1 on a bad escape. */
int meta_unescape(char *s);

#endif
