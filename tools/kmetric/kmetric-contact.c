/* SPDX-License-Identifier: MIT */
/* kmetric-contact.c - --contact-model: foot contacts from the classifier, not the labels */
#include <config.h>

#include <stdlib.h>

#include "contact.h"
#include "kmetric.h"

int
km_contact_apply(const km_opts *o, km_take *t)
{
	cn_model cm;
	cn_data d;
	cn_joints j;
	cn_motion m;
	const char *why;
	double rate;
	int rc;

	if (o->contact_model == NULL)
		return 0;
	if (t->space != KSK_SPACE_WORLD) {
		tool_header_error(t->path, "camera-space stream; the contact classifier "
		    "needs world space (kfloor -w)");
		return -1;
	}
	if (cn_joints_from_skel(&j, &t->skel, &why) < 0) {
		tool_header_error(t->path, "joint set lacks %s", why);
		return -1;
	}
	if ((rate = km_rate(t->path, t->rate, o->rate)) < 0)
		return -1;
	if (cn_model_load(&cm, o->contact_model, 256) < 0)
		return -1;
	m.n = t->n;
	m.nj = t->nj;
	m.pose = t->pose;
	m.index = t->index;
	m.segment = t->segment;
	m.rate = rate;
	rc = cn_features(&d, t->path, &m, &j, cm.period_ms);
	if (rc == 0) {
		/* every frame gets a contact: the labels the stream had, or not */
		cn_predict(&cm, &d, t->contact, NULL);
		t->fields |= KSK_F_LABELS;
		cn_data_free(&d);
	}
	cn_model_free(&cm);
	return rc;
}
