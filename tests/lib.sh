# SPDX-License-Identifier: MIT
# lib.sh - a tiny TAP library for the kskel tests (after git's test-lib.sh).
# Source it first; it cd's into a fresh temporary directory removed on exit.
#
#   plan N                          number of tests that will run
#   skip_all REASON                 plan 1..0 # SKIP and exit
#   ok DESC / not_ok DESC [DIAG]    a raw verdict
#   expect_ok DESC CMD...           CMD exits 0
#   expect_exit DESC STATUS CMD...  CMD exits exactly STATUS (a crash is not 1)
#   expect_err DESC STATUS MSG CMD... exits STATUS and stderr is exactly MSG
#   expect_cmp DESC EXPECTED ACTUAL files are equal (diff -u as # comments)
#   expect_golden DESC NAME ACTUAL  ACTUAL equals tests/golden/$TOOL/NAME;
#                                   REGEN=1 rewrites the golden file instead
#   expect_near DESC A B TOL        |A - B| <= TOL (numbers)
#   expect_le DESC A B              A <= B (numbers)
#   limit_memory CMD...             run CMD with at most 256 MiB to allocate
#   kernel_sets                     OpenBLAS kernel sets, one a line: NAME,
#                                   a tab, and why this CPU cannot run it
#                                   (empty when it can)
#   fast_kernels                    the set ktrain's kernel fix asks for here
# $TOOL defaults to the script's name; $TOP_SRCDIR, $SAMPLES, $SHARED_DATA
# come from the Makefile (TESTS_ENVIRONMENT).
TOOL=${TOOL:-$(basename "$0" .test)}
: "${TOP_SRCDIR:=$(cd "$(dirname "$0")/.." && pwd)}"
: "${SAMPLES:=$TOP_SRCDIR/samples}"
: "${SHARED_DATA:=$TOP_SRCDIR/../shared/data}"
GOLDEN=$TOP_SRCDIR/tests/golden/$TOOL
TEST_TMP=$(mktemp -d "${TMPDIR:-/tmp}/kskel-$TOOL.XXXXXX") || exit 99
trap 'rm -rf "$TEST_TMP"' EXIT
cd "$TEST_TMP" || exit 99
_n=0
plan() { echo "1..$1"; }
skip_all() { echo "1..0 # SKIP $*"; exit 0; }
ok() { _n=$((_n + 1)); echo "ok $_n - $1"; }
not_ok() { _n=$((_n + 1)); echo "not ok $_n - $1"; [ -z "${2-}" ] || printf '%s\n' "$2" | sed 's/^/# /'; }
expect_ok() {
	_d=$1; shift
	if "$@" >_out 2>_err; then ok "$_d"; else not_ok "$_d" "exit $?: $(head -c 2000 _err)"; fi
}
expect_exit() {
	_d=$1 _want=$2; shift 2
	"$@" >_out 2>_err; _got=$?
	if [ "$_got" = "$_want" ]; then ok "$_d"; else not_ok "$_d" "exit $_got, expected $_want: $(head -c 2000 _err)"; fi
}
expect_err() {
	_d=$1 _want=$2 _msg=$3; shift 3
	"$@" >_out 2>_err; _got=$?
	printf '%s\n' "$_msg" >_experr
	if [ "$_got" = "$_want" ] && cmp -s _experr _err; then ok "$_d"
	else not_ok "$_d" "exit $_got (expected $_want); stderr: $(diff -u _experr _err | head -20)"; fi
}
expect_cmp() {
	if cmp -s "$2" "$3"; then ok "$1"; else not_ok "$1" "$(diff -u "$2" "$3" | head -40)"; fi
}
expect_golden() {
	if [ -n "${REGEN-}" ]; then mkdir -p "$GOLDEN" && cp "$3" "$GOLDEN/$2"; fi
	expect_cmp "$1" "$GOLDEN/$2" "$3"
}
expect_near() {
	if awk -v a="$2" -v b="$3" -v t="$4" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(a == a + 0 && b == b + 0 && d <= t) }'
	then ok "$1"; else not_ok "$1" "got $2, expected $3 within $4"; fi
}
expect_le() {
	if awk -v a="$2" -v b="$3" 'BEGIN { exit !(a == a + 0 && b == b + 0 && a <= b) }'
	then ok "$1"; else not_ok "$1" "got $2, expected at most $3"; fi
}
limit_memory() {
	# AddressSanitizer reserves terabytes of address space, so under it the
	# limit is its own allocation cap instead of ulimit -v.
	if [ "${KSKEL_SANITIZED-}" = yes ]; then
		ASAN_OPTIONS="${ASAN_OPTIONS-}:max_allocation_size_mb=256:allocator_may_return_null=1" "$@"
	else
		(ulimit -v 262144 && exec "$@")
	fi
}
# OpenBLAS' kernel sets: kernel_sets and fast_kernels.
. "$TOP_SRCDIR/tests/kernels.sh"
