/* SPDX-License-Identifier: MIT */
/* ktrain-predict.c - a net's one-step predictions as a feature stream, for
 * kmetric's direct metrics (thesis 7.1, Table 9.1's short-term columns) */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "ktrain.h"
#include "nn.h"
#include "nn-model.h"

int
kt_predict(nn_model *m, const kt_data *d, const int32_t *win, int nwin,
    const char *path, int force)
{
	nn_net *net = &m->net;
	ksk_header *h = NULL;
	tool_out *out = NULL;
	ksk_writer *w = NULL;
	ksk_frame f;
	float *v = NULL;
	int i, b, k, t, j, rc = -1;
	double rate = ksk_header_rate(d->h);

	if ((h = ksk_header_new(KSK_KIND_FEATURE)) == NULL ||
	    (rate > 0 && ksk_header_set_rate(h, rate) < 0) ||
	    (v = malloc(((size_t)d->nout + 1) * sizeof *v)) == NULL)
		goto oom;
	/* the model's targets, so kmetric pairs them with the data's */
	for (j = 0; j < d->nout; j++)
		if (ksk_header_add_channel(h, ksk_header_channel_name(m->h, j),
		    ksk_header_channel_unit(m->h, j)) < 0)
			goto oom;
	if ((out = tool_out_open(path, 1, force)) == NULL)
		goto done;
	if ((w = tool_writer_open(out, h, 0)) == NULL)
		goto done;
	ksk_frame_init(&f, h);
	f.nvalues = d->nout;
	f.values = v;
	nn_no_masks(net);
	for (i = 0; i < nwin; i += b) {
		b = nwin - i < net->bmax ? nwin - i : net->bmax;
		for (t = 0; t < d->steps; t++)
			for (k = 0; k < b; k++) {
				const float *row = d->v + (size_t)(win[i + k] + t) * d->nch;
				nn_real *x = nn_input_row(net, b, t, k);
				for (j = 0; j < d->nin; j++)
					x[j] = (row[d->in_ch[j]] - m->in_mean[j]) / m->in_std[j];
			}
		nn_forward(net, b);
		for (k = 0; k < b; k++) {
			const nn_real *y = net->y + (size_t)k * d->nout;
			int target = win[i + k] + d->steps;

			for (j = 0; j < d->nout; j++)
				v[j] = (float)(y[j] * m->out_std[j] + m->out_mean[j]);
			/* the predicted frame's own index and segment */
			f.index = d->index[target];
			f.segment = d->seg[target];
			f.device_us = d->time[target];
			if (tool_writer_put(w, out, &f) < 0)
				goto done;
		}
	}
	rc = tool_writer_finish(w, out);
	w = NULL;
	out = NULL;
	goto done;
oom:
	tool_error("out of memory");
done:
	if (w != NULL)
		tool_writer_discard(w, out);
	else if (out != NULL)
		tool_out_discard(out);
	if (h != NULL)
		ksk_header_free(h);
	free(v);
	return rc;
}
