/* SPDX-License-Identifier: MIT */
/* pairing.c - input channels and their targets (see pairing.h) */
#include <config.h>

#include <stdlib.h>
#include <string.h>

#include "pairing.h"

int
pair_is_input(const char *name)
{
	return strncmp(name, PAIR_IN_PREFIX, sizeof PAIR_IN_PREFIX - 1) == 0;
}

const char *
pair_target_of(const char *name)
{
	return pair_is_input(name) ? name + sizeof PAIR_IN_PREFIX - 1 : NULL;
}

void
pair_free(pair_layout *p)
{
	free(p->in_ch);
	free(p->out_ch);
	free(p->in_src);
	memset(p, 0, sizeof *p);
}

int
pair_split(const ksk_header *h, pair_layout *p)
{
	int n = ksk_header_channels(h), i, j;
	size_t sz = (size_t)(n > 0 ? n : 1) * sizeof(int);

	memset(p, 0, sizeof *p);
	p->bad = -1;
	p->in_ch = malloc(sz);
	p->out_ch = malloc(sz);
	p->in_src = malloc(sz);
	if (p->in_ch == NULL || p->out_ch == NULL || p->in_src == NULL) {
		pair_free(p);
		return PAIR_NOMEM;
	}
	p->nch = n;
	for (i = 0; i < n; i++) {
		if (pair_is_input(ksk_header_channel_name(h, i)))
			p->in_ch[p->nin++] = i;
		else
			p->out_ch[p->nout++] = i;
	}
	p->has_inputs = p->nin > 0;
	if (p->nout == 0)
		return PAIR_NO_TARGETS;
	if (p->nin == 0) {
		for (i = 0; i < p->nout; i++) {
			p->in_ch[i] = p->out_ch[i];
			p->in_src[i] = i;
		}
		p->nin = p->nout;
		return PAIR_OK;
	}
	/* The targets are few (at most KSK_MAX_CHANNELS): a linear search
	 * per input keeps the header order without an index. */
	for (i = 0; i < p->nin; i++) {
		const char *t = pair_target_of(ksk_header_channel_name(h, p->in_ch[i]));
		for (j = 0; j < p->nout; j++)
			if (strcmp(ksk_header_channel_name(h, p->out_ch[j]), t) == 0)
				break;
		if (j == p->nout) {
			p->bad = i;
			return PAIR_UNPAIRED;
		}
		p->in_src[i] = j;
	}
	return PAIR_OK;
}
