# SPDX-License-Identifier: MIT
# One non-recursive Makefile for the whole suite.  Each group of tools adds
# itself in its own fragment under mk/ (included at the end), appending to
# the lists defined here with +=.
ACLOCAL_AMFLAGS = -I m4

AM_CPPFLAGS = -I$(top_srcdir)/libfmt -I$(top_srcdir)/tools/lib -I$(top_srcdir)/tools/kcap \
	-I$(top_srcdir)/tools/kimport -I$(top_srcdir)/tools/klabel -I$(top_srcdir)/tools/kmetric
AM_CFLAGS = $(WARN_CFLAGS)

# libksk: the format library.
lib_LTLIBRARIES = libfmt/libksk.la
libfmt_libksk_la_SOURCES = libfmt/reader.c libfmt/writer.c libfmt/header.c \
	libfmt/error.c libfmt/endian.c libfmt/ksk-internal.h
libfmt_libksk_la_CFLAGS = $(AM_CFLAGS) $(ZLIB_CFLAGS)
libfmt_libksk_la_LIBADD = $(ZLIB_LIBS)
libfmt_libksk_la_LDFLAGS = -version-info $(KSK_LT_VERSION) -export-symbols-regex '^ksk_' -no-undefined
include_HEADERS = libfmt/ksk.h
pkgconfigdir = $(libdir)/pkgconfig
pkgconfig_DATA = libfmt/ksk.pc

# Code shared by the tools (tools/lib, see HACKING.md), compiled once
# into a convenience library that every program links: a program gets
# only the objects it uses.  Those of the recurrent-net engine (nn.c,
# blas.c) need the CBLAS and oneDNN: a program that uses them adds
# $(NN_LIBS).  The fuzzing harnesses build the same list (FUZZ_LIB).
noinst_LTLIBRARIES = tools/libcommon.la
TOOLS_LIB_SOURCES = tools/lib/common.c tools/lib/common.h tools/lib/geom.c tools/lib/geom.h \
	tools/lib/dumpfmt.c tools/lib/dumpfmt.h tools/lib/rng.c tools/lib/rng.h \
	tools/lib/joints.c tools/lib/joints.h tools/lib/posemeta.c tools/lib/posemeta.h \
	tools/lib/featmap.c tools/lib/featmap.h tools/lib/metrics.c tools/lib/metrics.h \
	tools/lib/bme.c tools/lib/bme.h tools/lib/stats.c tools/lib/stats.h \
	tools/lib/kcorr-table.c tools/lib/kcorr-table.h tools/lib/ktab-file.c \
	tools/lib/bvh.c tools/lib/bvh.h tools/lib/bodyup.c tools/lib/bodyup.h tools/lib/spool.h tools/lib/spool-error.h \
	tools/lib/take.c tools/lib/take.h tools/lib/options.c tools/lib/options.h \
	tools/lib/grow.c tools/lib/grow.h tools/lib/frozen.h \
	tools/lib/pairing.c tools/lib/pairing.h tools/lib/contact.c tools/lib/contact.h \
	tools/lib/nn.c tools/lib/nn.h tools/lib/nn-real.h tools/lib/nn-cell.c tools/lib/nn-cell.h \
	tools/lib/nn-model.c tools/lib/nn-model-file.c tools/lib/nn-model.h \
	tools/lib/blas.c tools/lib/blas.h tools/lib/blas-bf16.c
tools_libcommon_la_SOURCES = $(TOOLS_LIB_SOURCES)
# blas.c includes the CBLAS's cblas.h.
tools_libcommon_la_CFLAGS = $(AM_CFLAGS) $(BLAS_CFLAGS) $(PTHREAD_CFLAGS)
LDADD = tools/libcommon.la libfmt/libksk.la $(LIBM)
NN_LIBS = $(BLAS_LIBS) $(DNNL_LIBS) $(PTHREAD_LIBS)

bin_PROGRAMS = bin/kinfo bin/kdump bin/kpack bin/kcat
bin_kinfo_SOURCES = tools/kinfo.c tools/kinfo/check.c tools/kinfo/check.h
bin_kdump_SOURCES = tools/kdump.c
bin_kpack_SOURCES = tools/kpack.c
bin_kcat_SOURCES = tools/kcat.c

dist_man1_MANS = man/kinfo.1 man/kdump.1 man/kpack.1 man/kcat.1
dist_man3_MANS = man/libksk.3
dist_man5_MANS = man/ksk.5
dist_man7_MANS = man/kskel.7

check_PROGRAMS = tests/mkbad tests/ksk-check tests/fuzz/replay-reader tests/shared-rules-check
tests_shared_rules_check_SOURCES = tests/shared-rules-check.c tests/tap.h
tests_shared_rules_check_LDADD = $(LDADD) $(NN_LIBS)
tests_mkbad_SOURCES = tests/mkbad.c
tests_mkbad_LDADD = $(LDADD) $(ZLIB_LIBS)
tests_mkbad_CFLAGS = $(AM_CFLAGS) $(ZLIB_CFLAGS)
tests_ksk_check_SOURCES = tests/ksk-check.c
# A fuzzing harness is replayed in `make check` by linking it with
# tests/fuzz/replay.c: tests/fuzz/replay-NAME for tests/fuzz/fuzz-NAME.c.
tests_fuzz_replay_reader_SOURCES = tests/fuzz/replay.c tests/fuzz/fuzz-reader.c
check_LTLIBRARIES =
check_SCRIPTS =

TEST_EXTENSIONS = .test
TEST_LOG_DRIVER = env AM_TAP_AWK='$(AWK)' $(SHELL) $(top_srcdir)/build-aux/tap-driver.sh
AM_TESTS_ENVIRONMENT = PATH='$(abs_top_builddir)/bin:$(abs_top_builddir)/tests:'"$$PATH"; export PATH; \
	SAMPLES='$(abs_top_srcdir)/samples'; TOP_SRCDIR='$(abs_top_srcdir)'; \
	TOP_BUILDDIR='$(abs_top_builddir)'; CC='$(CC)'; CXX='$(CXX)'; \
	SHARED_DATA='$(abs_top_srcdir)/../shared/data'; \
	KSKEL_SANITIZED='$(enable_sanitizers)'; \
	export SAMPLES TOP_SRCDIR TOP_BUILDDIR CC CXX SHARED_DATA KSKEL_SANITIZED;
TESTS = tests/header.test tests/shared-rules.test tests/manlint.test tests/ksk.test tests/bad.test \
	tests/kinfo.test tests/kinfo-check.test tests/kdump.test tests/kpack.test tests/kcat.test \
	tests/common.test tests/fuzz.test tests/limits.test tests/faults.test \
	tests/manexamples.test
EXTRA_DIST = $(TESTS) tests/lib.sh tests/kernels.sh tests/golden samples README.md HACKING.md \
	bench/README bench/soak.sh bench/kmetric-bench.c bench/kmetric-bench.sh \
	tests/fuzz/corpus

# Golden files: `make regen-golden` rewrites them; review the diff.
regen-golden: all
	REGEN=1 $(MAKE) $(AM_MAKEFLAGS) check

# libFuzzer harnesses (clang + libclang-rt-14-dev); each runs FUZZ_SECONDS,
# and an input slower than FUZZ_TIMEOUT seconds is a finding (both set on
# the command line: make fuzz FUZZ_SECONDS=600 FUZZ_TIMEOUT=25).
FUZZ_SECONDS = 60
FUZZ_TIMEOUT = 5
# The ktrain commands that made tests/fuzz/corpus/model/seed-*.
EXTRA_DIST += tests/fuzz/model-seeds.sh
# KSK_FUZZ_NO_CRC: the harnesses' libksk skips CRC checks, so mutations
# reach the decoders behind them (libpng's and zlib's fuzzers do the same).
FUZZ_CFLAGS = -g -O1 -fsanitize=fuzzer,address,undefined -DKSK_FUZZ_NO_CRC
FUZZERS = tests/fuzz/fuzz-reader
# libksk and tools/lib compiled once for the harnesses, into an archive
# from which each takes what it uses.
FUZZ_LIB = tests/fuzz/libfuzz.a
FUZZ_LIB_SRC = $(libfmt_libksk_la_SOURCES) $(TOOLS_LIB_SOURCES)
FUZZ_CPPFLAGS = -I$(top_builddir) $(AM_CPPFLAGS)
FUZZ_LIBS = $(FUZZ_LIB) $(ZLIB_LIBS) -lm
$(FUZZ_LIB): $(FUZZ_LIB_SRC:%=$(top_srcdir)/%)
	@mkdir -p tests/fuzz/lib
	rm -f $@ tests/fuzz/lib/*.o
	for f in $(FUZZ_LIB_SRC); do \
	  case $$f in *.c) ;; *) continue ;; esac; \
	  o=tests/fuzz/lib/$$(echo $$f | tr / _ | sed 's/\.c$$/.o/'); \
	  $(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_CPPFLAGS) $(BLAS_CFLAGS) -c -o $$o $(top_srcdir)/$$f || exit 1; \
	done
	$(AR) cr $@ tests/fuzz/lib/*.o
	$(RANLIB) $@
fuzz: $(FUZZERS)
	@for f in $(FUZZERS); do \
	  n=$$(basename $$f); mkdir -p fuzz-corpus/$$n; \
	  echo "fuzz: $$n for $(FUZZ_SECONDS) s"; \
	  ./$$f -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=1024 -timeout=$(FUZZ_TIMEOUT) \
	    fuzz-corpus/$$n $(abs_top_srcdir)/samples $(abs_top_srcdir)/samples/bad \
	    $(abs_top_srcdir)/tests/fuzz/corpus || exit 1; \
	done
tests/fuzz/fuzz-reader: $(top_srcdir)/tests/fuzz/fuzz-reader.c $(FUZZ_LIB)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_CPPFLAGS) -o $@ $(top_srcdir)/tests/fuzz/fuzz-reader.c \
	  $(FUZZ_LIBS)
CLEANFILES = $(FUZZERS) $(FUZZ_LIB) tests/fuzz/lib/*.o
.PHONY: fuzz regen-golden demo

# The README's main job: the reduced study of experiments/experiment.mk on
# the simulator, with this build's tools, in ./demo.
demo: all
	PATH='$(abs_top_builddir)/bin:'"$$PATH" $(MAKE) -f $(abs_top_srcdir)/experiments/experiment.mk \
	    SAMPLES='$(abs_top_srcdir)/samples' OUT=demo demo

# The tool groups.  Each fragment owns its tools, pages, tests and samples.
include mk/kcap.am
include mk/io.am
include mk/clean.am
include mk/align.am
include mk/feat.am
include mk/train.am
include mk/metric.am
include mk/contact.am
include mk/corr.am
include mk/experiment.am
include mk/survey.am
include mk/python.am
include mk/completion.am
include mk/hostile.am
