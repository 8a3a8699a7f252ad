#!/bin/sh
# SPDX-License-Identifier: MIT
# kmetric-bench.sh - the Body Matching Error benchmark: kmetric's exact
# vantage-point tree against a scan of every reference pose.
#
#   sh bench/kmetric-bench.sh [BUILDDIR]
#
# BUILDDIR (default .) is a configured build tree, for its config.h; the
# benchmark is compiled there as kmetric-bench from the sources (not by
# make: bench/ is distributed whole, so nothing may be built inside it).
#
# Two cases: the peers' rate (30 fps: a 60 s rollout against 10 min of
# reference, single poses and 1 s windows of 30 poses) and the thesis'
# (5 fps: 60 s against 10 min, poses and 1 s windows of 5 poses).  Takes
# about 30 s on a 2-core build machine; figures vary by +-30% there from
# run to run, so compare the two columns of one line, not lines of runs.
b=${1:-.}
src=$(cd "$(dirname "$0")/.." && pwd)
exe=$b/kmetric-bench
[ -r "$b/config.h" ] || { echo "kmetric-bench.sh: no config.h in '$b'; run configure there" >&2; exit 1; }
${CC:-cc} -std=gnu99 -O2 -I"$b" -I"$src/libfmt" -I"$src/tools/lib" -o "$exe" \
    "$src/bench/kmetric-bench.c" "$src/tools/lib/metrics.c" "$src/tools/lib/bme.c" \
    "$src/tools/lib/joints.c" "$src/tools/lib/rng.c" \
    "$src"/libfmt/*.c -lz -lm || exit 1
echo "# $(uname -m), $(grep -c ^processor /proc/cpuinfo 2>/dev/null || echo '?') cpus, $(date -u +%Y-%m-%d)"
echo "# 30 fps: 18000 reference frames, 1800 pose queries, 300 window queries"
"$exe" 18000 1800 30 300 || exit 1
echo "# 5 fps: 3000 reference frames, 300 pose and window queries"
"$exe" 3000 300 5 300
