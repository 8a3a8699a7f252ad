dnl SPDX-License-Identifier: MIT
AC_PREREQ([2.69])
AC_INIT([kskel], [0.1], [], [kskel])
AC_CONFIG_SRCDIR([libfmt/ksk.h])
AC_CONFIG_AUX_DIR([build-aux])
AC_CONFIG_MACRO_DIR([m4])
AC_REQUIRE_AUX_FILE([tap-driver.sh])
AM_INIT_AUTOMAKE([1.14 foreign subdir-objects -Wall -Werror])
AM_SILENT_RULES([yes])
AC_USE_SYSTEM_EXTENSIONS
AC_PROG_CC
dnl C++ only for kcap's openni::Device (tools/kcap/kcap-device.cpp), checked below.
AC_PROG_CXX
AM_PROG_AR
AC_PROG_AWK
LT_INIT([disable-static])
PKG_PROG_PKG_CONFIG
AC_CONFIG_HEADERS([config.h])

dnl libksk's libtool version, CURRENT:REVISION:AGE.  The rules (from
dnl libsndfile's configure.ac): if the source changed at all, REVISION++;
dnl if interfaces were added, removed or changed, CURRENT++ and REVISION = 0;
dnl if interfaces were only added, AGE++; if any were removed or changed,
dnl AGE = 0.  Never set these from the package version.
dnl Until the first release (0.1 is not released yet) it stays 0:0:0 and
dnl the ABI may still change, as it did when KSK_MAX_JOINTS went to 64.
AC_SUBST([KSK_LT_VERSION], [0:0:0])

AC_SEARCH_LIBS([sqrt], [m])
AC_SEARCH_LIBS([dlopen], [dl])
AC_SEARCH_LIBS([clock_gettime], [rt])
AC_SUBST([PTHREAD_CFLAGS], [-pthread])
AC_SUBST([PTHREAD_LIBS], [-pthread])

dnl zlib is required: CRC-32 and deflate in the format.
PKG_CHECK_MODULES([ZLIB], [zlib], [],
  [AC_MSG_ERROR([zlib not found; on Debian: apt-get install zlib1g-dev])])

dnl yajl is required: kimport's Azure Kinect JSON (a streaming parser, so
dnl very large offline-processor files are read in constant extra memory).
PKG_CHECK_MODULES([YAJL], [yajl], [],
  [AC_MSG_ERROR([yajl not found; on Debian: apt-get install libyajl-dev])])

dnl libusb: kcap --list and --reset.
AC_ARG_WITH([libusb], [AS_HELP_STRING([--without-libusb], [build kcap without USB listing and reset])],
  [], [with_libusb=check])
have_libusb=no
AS_IF([test "x$with_libusb" != xno],
  [PKG_CHECK_MODULES([LIBUSB], [libusb-1.0], [have_libusb=yes],
    [AS_IF([test "x$with_libusb" = xyes],
      [AC_MSG_ERROR([libusb-1.0 not found; on Debian: apt-get install libusb-1.0-0-dev])],
      [AC_MSG_WARN([libusb-1.0 not found (apt-get install libusb-1.0-0-dev): kcap --list and --reset disabled])])])])
AS_IF([test $have_libusb = yes], [AC_DEFINE([HAVE_LIBUSB], [1], [Define if libusb-1.0 is available.])])
AM_CONDITIONAL([HAVE_LIBUSB], [test $have_libusb = yes])

dnl OpenNI2: kcap's sensor and .oni path.  NiTE2 is loaded at run time.
AC_ARG_WITH([openni2], [AS_HELP_STRING([--without-openni2], [build kcap with the simulator only])],
  [], [with_openni2=check])
have_openni2=no
AS_IF([test "x$with_openni2" != xno],
  [PKG_CHECK_MODULES([OPENNI2], [libopenni2], [have_openni2=yes],
    [AS_IF([test "x$with_openni2" = xyes],
      [AC_MSG_ERROR([OpenNI2 not found; on Debian: apt-get install libopenni2-dev])],
      [AC_MSG_WARN([OpenNI2 not found (apt-get install libopenni2-dev): kcap has the simulator only])])])])
dnl NiTE2 takes a C++ openni::Device: OpenNI2 support needs a C++ compiler
dnl that can compile OpenNI.h.
AS_IF([test $have_openni2 = yes], [
  AC_LANG_PUSH([C++])
  save_CPPFLAGS=$CPPFLAGS; CPPFLAGS="$CPPFLAGS $OPENNI2_CFLAGS"
  AC_MSG_CHECKING([whether $CXX compiles OpenNI.h])
  AC_COMPILE_IFELSE([AC_LANG_PROGRAM([[#include <OpenNI.h>]], [[openni::Device d;]])],
    [AC_MSG_RESULT([yes])],
    [AC_MSG_RESULT([no]); have_openni2=no
     AS_IF([test "x$with_openni2" = xyes],
       [AC_MSG_ERROR([OpenNI2 needs a C++ compiler for kcap; on Debian: apt-get install g++])],
       [AC_MSG_WARN([no C++ compiler for OpenNI.h (apt-get install g++): kcap has the simulator only])])])
  CPPFLAGS=$save_CPPFLAGS
  AC_LANG_POP([C++])])
AS_IF([test $have_openni2 = yes], [AC_DEFINE([HAVE_OPENNI2], [1], [Define if OpenNI2 is available.])])
AM_CONDITIONAL([HAVE_OPENNI2], [test $have_openni2 = yes])

dnl A CBLAS for ktrain and krollout.  --with-blas=openblas (default), blis,
dnl or any pkg-config module that provides cblas.h.
AC_ARG_WITH([blas], [AS_HELP_STRING([--with-blas=PKG],
  [pkg-config module of the CBLAS for ktrain/krollout: openblas (default), blis, cblas, or no])],
  [], [with_blas=openblas])
have_blas=no
AS_IF([test "x$with_blas" != xno],
  [PKG_CHECK_MODULES([BLAS], [$with_blas], [have_blas=yes],
    [AC_MSG_WARN([CBLAS '$with_blas' not found (apt-get install libopenblas-dev): ktrain and krollout fall back to slow plain-C products])])])
AS_IF([test $have_blas = yes], [
  AC_DEFINE([HAVE_CBLAS], [1], [Define if a CBLAS is available.])
  AS_CASE([$with_blas], [openblas*], [AC_DEFINE([HAVE_OPENBLAS], [1], [Define if the CBLAS is OpenBLAS.])])
  AC_DEFINE_UNQUOTED([KSK_BLAS_NAME], ["$with_blas"], [The CBLAS module linked.])])
AM_CONDITIONAL([HAVE_CBLAS], [test $have_blas = yes])

dnl oneDNN (libdnnl-dev): ktrain's and krollout's bf16 products (--bf16),
dnl on CPUs with AVX512-BF16 or AMX.  It runs on libgomp, which each
dnl product limits to the calling thread.
AC_ARG_WITH([dnnl], [AS_HELP_STRING([--without-dnnl],
  [build without oneDNN (no bf16 products)])], [], [with_dnnl=check])
have_dnnl=no
AS_IF([test "x$with_dnnl" != xno], [
  AC_CHECK_HEADER([oneapi/dnnl/dnnl.h],
    [AC_CHECK_LIB([dnnl], [dnnl_primitive_create],
      [AC_CHECK_LIB([gomp], [omp_set_num_threads], [have_dnnl=yes])])])])
AS_IF([test $have_dnnl = yes], [
  AC_DEFINE([HAVE_DNNL], [1], [Define if oneDNN is available.])
  DNNL_LIBS="-ldnnl -lgomp"],
  [AS_IF([test "x$with_dnnl" = xyes], [AC_MSG_ERROR([oneDNN not found (apt-get install libdnnl-dev)])])
   AC_MSG_WARN([oneDNN not found (apt-get install libdnnl-dev): no bf16 products])])
AC_SUBST([DNNL_LIBS])

dnl Cairo: krender.
have_cairo=no
PKG_CHECK_MODULES([CAIRO], [cairo], [have_cairo=yes],
  [AC_MSG_WARN([cairo not found (apt-get install libcairo2-dev): krender is not built])])
AM_CONDITIONAL([HAVE_CAIRO], [test $have_cairo = yes])

dnl libmicrohttpd and SQLite: ksurvey, the questionnaire server.
have_ksurvey=no
PKG_CHECK_MODULES([MHD], [libmicrohttpd >= 0.9.71],
  [PKG_CHECK_MODULES([SQLITE], [sqlite3 >= 3.22], [have_ksurvey=yes],
    [AC_MSG_WARN([sqlite3 not found (apt-get install libsqlite3-dev): ksurvey is not built])])],
  [AC_MSG_WARN([libmicrohttpd not found (apt-get install libmicrohttpd-dev): ksurvey is not built])])
AM_CONDITIONAL([HAVE_KSURVEY], [test $have_ksurvey = yes])

AC_ARG_ENABLE([sanitizers], [AS_HELP_STRING([--enable-sanitizers],
  [build with AddressSanitizer and UndefinedBehaviorSanitizer])], [], [enable_sanitizers=no])
AS_IF([test "x$enable_sanitizers" = xyes], [
  SAN_CFLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
  CFLAGS="$CFLAGS $SAN_CFLAGS"
  CXXFLAGS="$CXXFLAGS $SAN_CFLAGS"
  LDFLAGS="$LDFLAGS -fsanitize=address,undefined"])
AC_SUBST([enable_sanitizers])

dnl libFuzzer: make fuzz (clang with libclang-rt-14-dev).
AC_ARG_VAR([FUZZ_CC], [C compiler with -fsanitize=fuzzer for make fuzz (default: clang)])
: ${FUZZ_CC:=clang}

dnl The ksk Python package (issue 23): pure Python over libksk, installed
dnl where Debian's /usr/bin/python3 looks (PREFIX/lib/python3/dist-packages,
dnl not a version's site-packages); bash completions where bash-completion
dnl looks, else DATADIR/bash-completion/completions.
AC_ARG_WITH([python3dir], [AS_HELP_STRING([--with-python3dir=DIR],
  [install the ksk Python package in DIR (default: PREFIX/lib/python3/dist-packages)])],
  [python3dir=$withval], [python3dir='${prefix}/lib/python3/dist-packages'])
AC_SUBST([python3dir])
AC_ARG_VAR([PYTHON3], [Python 3 for the tests of the ksk package (default: /usr/bin/python3)])
: ${PYTHON3:=/usr/bin/python3}
AC_ARG_WITH([bash-completion-dir], [AS_HELP_STRING([--with-bash-completion-dir=DIR],
  [install bash completions in DIR (default: bash-completion's completionsdir under PREFIX)])],
  [bashcompdir=$withval],
  [bashcompdir=`$PKG_CONFIG --define-variable=prefix='${prefix}' --define-variable=datadir='${datadir}' --variable=completionsdir bash-completion 2>/dev/null`
   test -n "$bashcompdir" || bashcompdir='${datadir}/bash-completion/completions'])
AC_SUBST([bashcompdir])

WARN_CFLAGS="-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wno-unused-parameter"
AC_SUBST([WARN_CFLAGS])

AC_CONFIG_FILES([Makefile libfmt/ksk.pc])
AC_OUTPUT

AC_MSG_NOTICE([
  kskel $PACKAGE_VERSION
    libusb (kcap --list/--reset): $have_libusb
    OpenNI2 (kcap sensors):       $have_openni2
    CBLAS (ktrain, krollout):     $have_blas ($with_blas; without it, slow plain-C products)
    oneDNN (bf16 products):       $have_dnnl
    cairo (krender):              $have_cairo
    libmicrohttpd+SQLite (ksurvey): $have_ksurvey
    sanitizers:                   $enable_sanitizers])
