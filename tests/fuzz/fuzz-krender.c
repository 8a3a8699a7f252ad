/* SPDX-License-Identifier: MIT */
/*
 * fuzz-krender - libFuzzer harness for krender's drawing: any bytes, read
 * as a skeleton stream by krender's own load(), fitted and drawn, every
 * frame (up to 64) and as many interpolated instants, into a small
 * picture.  A hang here is a loop whose trip count a value controls.
 * Built by `make fuzz` (libksk without CRC checks) and by `make check`
 * with tests/fuzz/replay.c (tests/fuzz/replay-krender).
 */
#define main krender_main
int krender_main(int argc, char *argv[]);
#include "../../tools/krender.c"
#undef main

#include <sys/mman.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static int fd = -1;
	static char path[64];
	cairo_surface_t *surf;
	cairo_t *cr;
	scene sc;
	stream st;
	int64_t k;

	if (fd < 0) {
		progname = "fuzz-krender";
		if ((fd = memfd_create("fuzz-krender", 0)) < 0)
			return 0;
		snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
	}
	if (ftruncate(fd, 0) < 0 || pwrite(fd, data, size, 0) != (ssize_t)size)
		return 0;
	memset(&sc, 0, sizeof sc);
	sc.nviews = 3;
	sc.view[0] = V_FRONT;
	sc.view[1] = V_SIDE;
	sc.view[2] = V_TOP;
	sc.w = 96;
	sc.h = 32;
	if (load(&st, path) == 0) {
		double end = st.f[st.n - 1].t;

		sc.s[0] = &st;
		sc.nstreams = 1;
		sc.floor_y = st.floor_y;
		sc.have_floor = st.have_floor;
		fit(&sc);
		surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, sc.w, sc.h);
		cr = cairo_create(surf);
		for (k = 0; k < st.n && k < 64; k++) {
			sample(&st, st.f[k].t);
			draw(cr, &sc, k, st.f[k].t);
			sample(&st, end * (double)k / 64);
			draw(cr, &sc, k, end * (double)k / 64);
		}
		cairo_destroy(cr);
		cairo_surface_destroy(surf);
	}
	free(st.f);
	free(st.p);
	return 0;
}
