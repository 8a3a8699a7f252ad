/* SPDX-License-Identifier: MIT */
#include <config.h>
#include "common.h"
#include "kcap.h"
int
cap_run(const cap_opts *o, const char *const outname[], int force)
{
	(void)o; (void)outname; (void)force;
	tool_error("sensor capture is not built yet");
	return EXIT_DATA;
}
