/* SPDX-License-Identifier: MIT */
/* nn-model-file.c - what of the model file needs no net (see nn-model.h):
 * error reports, vectors and their checks, the loss weights alone, so
 * that kmetric reads them without linking the engine */
#include <config.h>

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "nn-model.h"

void
nn_model_err_set(nn_model_err *e, long at, const char *fmt, ...)
{
	va_list ap;

	e->tensor = at;
	va_start(ap, fmt);
	vsnprintf(e->why, sizeof e->why, fmt, ap);
	va_end(ap);
}

void
nn_model_error(const char *path, const ksk_reader *r, const nn_model_err *e)
{
	if (e->why[0] == '\0')
		tool_reader_error(path, r);
	else if (e->tensor < 0)
		tool_header_error(path, "%s", e->why);
	else
		tool_error("%s: tensor %ld: %s", tool_name(path), e->tensor, e->why);
}

int
nn_model_vec_copy(const ksk_tensor *t, size_t n, float **out, long at,
    nn_model_err *e)
{
	if (t->ndim != 1 || ksk_tensor_size(t) != n) {
		nn_model_err_set(e, at, "tensor '%s' has the wrong shape", t->name);
		return -1;
	}
	if ((*out = malloc((n ? n : 1) * sizeof **out)) == NULL) {
		nn_model_err_set(e, at, "out of memory");
		return -1;
	}
	memcpy(*out, t->data, n * sizeof **out);
	return 0;
}

int
nn_model_loss_ok(const float *w, int n)
{
	int i;

	for (i = 0; i < n; i++)
		if (!(w[i] >= 0 && w[i] <= NN_MAX_LOSS_W))
			return 0;
	return 1;
}

int
nn_model_read_loss_weights(ksk_reader *r, float **w, nn_model_err *e)
{
	const ksk_header *h = ksk_reader_header(r);
	int n = h != NULL ? ksk_header_channels(h) : 0, rc;
	ksk_tensor t;
	long at;

	*w = NULL;
	e->why[0] = '\0';
	e->tensor = -1;
	if (h == NULL)
		return -1;
	for (at = 0; (rc = ksk_reader_next_tensor(r, &t)) == 1; at++) {
		if (strcmp(t.name, NN_LOSS_WEIGHTS) != 0)
			continue;
		if (*w != NULL) {
			nn_model_err_set(e, at, "tensor '%s' twice", t.name);
			goto bad;
		}
		if (nn_model_vec_copy(&t, (size_t)n, w, at, e) < 0)
			goto bad;
		if (!nn_model_loss_ok(*w, n)) {
			nn_model_err_set(e, at, "bad loss weights");
			goto bad;
		}
	}
	if (rc < 0)
		goto bad;
	if (*w == NULL) {
		nn_model_err_set(e, at, "no tensor '%s'", NN_LOSS_WEIGHTS);
		return -1;
	}
	return 0;
bad:
	free(*w);
	*w = NULL;
	return -1;
}
