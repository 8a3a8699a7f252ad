/* SPDX-License-Identifier: MIT */
/*
 * kcap-stop.c - the clean Control-C stop shared by every capture source.
 *
 * SIGINT and SIGTERM only set a flag.  The simulator and the sensor loop
 * poll it, stop taking frames and close every output normally, with its
 * end marker, so an interrupted capture is a complete stream.  The handlers
 * are installed before any output is opened: tool_out_open() then leaves
 * these signals alone instead of removing the temporary files on them.
 * SA_RESTART, so that a write blocked on a slow pipe is resumed rather
 * than failed with EINTR; sleeps (clock_nanosleep) still return at once.
 */
#include <config.h>

#include <signal.h>
#include <string.h>

#include "kcap.h"

static volatile sig_atomic_t stop_flag;

static void
on_stop(int sig)
{
	(void)sig;
	stop_flag = 1;
}

void
kcap_stop_install(void)
{
	struct sigaction sa;

	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_stop;
	sa.sa_flags = SA_RESTART;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
}

int
kcap_stop_requested(void)
{
	return stop_flag != 0;
}
