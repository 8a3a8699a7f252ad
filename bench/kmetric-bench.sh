#!/bin/sh
# SPDX-License-Identifier: MIT
# kmetric-bench.sh - the Body Matching Error benchmark: kmetric's exact
# vantage-point tree against a scan of every reference pose.
#
#   make check TESTS=   (builds bench/kmetric-bench without running tests)
#   sh bench/kmetric-bench.sh [BUILDDIR]
#
# Two cases: the peers' rate (30 fps: a 60 s rollout against 10 min of
# reference, single poses and 1 s windows of 30 poses) and the thesis'
# (5 fps: 60 s against 10 min, poses and 1 s windows of 5 poses).  Takes
# about 30 s on a 2-core build machine; figures vary by +-30% there from
# run to run, so compare the two columns of one line, not lines of runs.
b=${1:-.}
exe=$b/bench/kmetric-bench
[ -x "$exe" ] || { echo "kmetric-bench.sh: build $exe first (make check TESTS=)" >&2; exit 1; }
echo "# $(uname -m), $(grep -c ^processor /proc/cpuinfo 2>/dev/null || echo '?') cpus, $(date -u +%Y-%m-%d)"
echo "# 30 fps: 18000 reference frames, 1800 pose queries, 300 window queries"
"$exe" 18000 1800 30 300 || exit 1
echo "# 5 fps: 3000 reference frames, 300 pose and window queries"
"$exe" 3000 300 5 300
