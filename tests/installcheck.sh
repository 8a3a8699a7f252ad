#!/bin/sh
# SPDX-License-Identifier: MIT
# installcheck.sh - run by `make installcheck` (after `make install`, with
# the same DESTDIR): the installed tree has every program, man page, the
# header, the pkg-config file, the bash completion and the Python package,
# and each works from where it was installed.  TAP output; exit 1 on any
# failure.  The Makefile passes the directories in the environment.
: "${DESTDIR=}"
n=0 fail=0
ok() { n=$((n + 1)); echo "ok $n - $1"; }
not_ok() { n=$((n + 1)); fail=1; echo "not ok $n - $1"; [ -z "${2-}" ] || printf '%s\n' "$2" | sed 's/^/# /'; }
check() { _d=$1; shift; if "$@" >/tmp/installcheck.$$ 2>&1; then ok "$_d"; else not_ok "$_d" "$(head -c 1500 /tmp/installcheck.$$)"; fi; }
trap 'rm -rf /tmp/installcheck.$$ "$work"' EXIT
work=$(mktemp -d) || exit 1
D=$DESTDIR
lib=$(ls "$D$libdir"/libksk.so.* 2>/dev/null | head -1)

for p in $PROGRAMS; do
	check "$p --version runs from $bindir" env LD_LIBRARY_PATH="$D$libdir" "$D$bindir/$p" --version
done
for m in $MANS; do
	s=${m##*.}
	check "man page ${m##*/} in $mandir/man$s" test -s "$D$mandir/man$s/${m##*/}"
done
if command -v mandoc >/dev/null; then
	check "the installed pages lint clean" mandoc -Tlint -Wwarning "$D$mandir"/man1/k*.1 "$D$mandir/man5/ksk.5" "$D$mandir/man3/libksk.3"
fi
check "ksk.h in $includedir" test -s "$D$includedir/ksk.h"
check "ksk.pc in $pkgconfigdir" test -s "$D$pkgconfigdir/ksk.pc"
check "libksk in $libdir" test -n "$lib"
cat >"$work/v.c" <<'C'
#include <stdio.h>
#include <string.h>
#include <ksk.h>
int main(void) { puts(ksk_version()); return strcmp(ksk_version(), KSK_VERSION_STRING) != 0; }
C
# pkg-config with the staged tree as its sysroot gives the staged paths.
flags=$(PKG_CONFIG_PATH="$D$pkgconfigdir" PKG_CONFIG_SYSROOT_DIR="$D" pkg-config --cflags --libs ksk 2>&1)
check "pkg-config ksk gives flags: $flags" test -n "$flags"
check "a program builds with them against the installed header and library" \
	sh -c "${CC:-cc} -o '$work/v' '$work/v.c' $flags && LD_LIBRARY_PATH='$D$libdir' '$work/v'"
check "completion 'kskel' in $bashcompdir" test -s "$D$bashcompdir/kskel"
for p in $PROGRAMS; do
	check "completion for $p" test -e "$D$bashcompdir/$p"
done
check "the installed completion registers every tool" bash -c '. "$1"; shift; for p; do complete -p "$p" >/dev/null || exit 1; done' x "$D$bashcompdir/kskel" $PROGRAMS
check "the ksk package in $python3dir" test -s "$D$python3dir/ksk/__init__.py"
if /usr/bin/python3 -c 'import numpy' 2>/dev/null; then
	env LD_LIBRARY_PATH="$D$libdir" "$D$bindir/kcap" --sim lr-step --frames 10 -o "$work/t.ksk" >/dev/null 2>&1
	check "it imports from there, over the installed libksk, and reads a stream" \
		env -u PYTHONPATH -u KSK_LIBRARY PYTHONPATH="$D$python3dir" KSK_LIBRARY="$lib" \
		/usr/bin/python3 -c "import ksk, sys; assert ksk.__file__.startswith('$D'), ksk.__file__; s = ksk.read('$work/t.ksk'); assert s.joints.shape == (10, 1, 15, 3), s.joints.shape"
fi
echo "1..$n"
exit $fail
