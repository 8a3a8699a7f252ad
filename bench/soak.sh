#!/bin/sh
# soak.sh - peak memory of the cleaning pipeline over a long capture.
#
#   sh bench/soak.sh [BUILD_DIR] [MINUTES...]
#
# Simulates MINUTES (default 1 and 60) of two-view capture at 30 fps, then
# runs ksmooth on each view and ksync | kalign | kfloor on the pair,
# printing each stage's peak resident set size in KiB (GNU time's %M).  A
# stage with constant memory shows the same figure for 60 minutes as for 1.
set -eu
b=${1:-_build}
shift 2>/dev/null || true
[ $# -gt 0 ] || set -- 1 60
PATH=$(cd "$b/bin" && pwd):$PATH
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T"
printf 'minutes\tframes\tkcap_kb\tksmooth_kb\tksync_kb\tkalign_kb\tkfloor_kb\tseconds\n'
for m in "$@"; do
	t0=$(date +%s)
	/usr/bin/time -f %M -o rss.kcap kcap --sim lr-step --seconds $((m * 60)) -o v0.ksk -o v1.ksk
	/usr/bin/time -f %M -o rss.sm ksmooth v0.ksk -o s0.ksk
	ksmooth v1.ksk -o s1.ksk
	/usr/bin/time -f %M -o rss.sync ksync -q s0.ksk s1.ksk |
	    /usr/bin/time -f %M -o rss.align kalign -q |
	    /usr/bin/time -f %M -o rss.floor kfloor -q -w |
	    kinfo | sed -n 's/^frames: //p' >frames
	t1=$(date +%s)
	printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' $m "$(cat frames)" "$(cat rss.kcap)" \
	    "$(cat rss.sm)" "$(cat rss.sync)" "$(cat rss.align)" "$(cat rss.floor)" $((t1 - t0))
	rm -f v0.ksk v1.ksk s0.ksk s1.ksk
done
