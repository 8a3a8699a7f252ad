#!/bin/sh
# SPDX-License-Identifier: MIT
# bench/krollout.sh - rollout steps per second of krollout (batch 1, a
# fresh 5-step window per prediction, skeletons rebuilt and written) for
# the issue's nets, beside the same rollout of the same net in PyTorch
# (Debian's python3-torch) when it is installed; then, for the thesis'
# net, batch 1 against the machine's memory bandwidth (bench/membw.c),
# and BATCH rollouts in one krollout run against as many single ones and
# against the ceiling the BLAS rate allows (bench/ktrain-sgemm.c).
#
#	bench/krollout.sh [BUILDDIR]     (default: _build)
#	NETS='lstm 1024 512' bench/krollout.sh
#	BATCH=32 bench/krollout.sh
#	FAST=Zen bench/krollout.sh       (the "fast" rows with Zen kernels)
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$top/_build}" && pwd) || exit 1
PATH=$build/bin:$PATH
tmp=$(mktemp -d "${TMPDIR:-/tmp}/krollout-bench.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT
cd "$tmp" || exit 1
. "$top/tests/kernels.sh"
. "$top/bench/lib.sh"
bench_torch
# A 40 s take at 5 fps: stepping in place, one 2 s cycle.
awk -v N=200 'BEGIN {
	split("head neck l_shoulder r_shoulder l_elbow r_elbow l_hand r_hand torso l_hip r_hip l_knee r_knee l_foot r_foot", J, " ")
	split("neck torso neck neck l_shoulder r_shoulder l_elbow r_elbow - torso torso l_hip r_hip l_knee r_knee", P, " ")
	split("0 450 0  0 300 0  170 280 0  -170 280 0  190 20 0  -190 20 0  200 -220 0  -200 -220 0  0 0 0  100 -200 0  -100 -200 0  100 -600 0  -100 -600 0  100 -1000 0  -100 -1000 0", B, " ")
	print "#ksk\t1.0\tskeleton"; print "#space\tworld"; print "#rate\t5"
	print "#views\t1"; print "#fields\ttime,labels"
	for (j = 1; j <= 15; j++) print "#joint\t" J[j] "\t" P[j]
	for (i = 0; i < N; i++) {
		k = i % 10; ph = 2 * 3.141592653589793 * k / 10; s = sin(ph)
		line = i "\t0\t" i * 200000 "\t" i * 200000 "\t" (k == 0 || k >= 5) "\t" (k <= 5) "\t" ph
		for (j = 1; j <= 15; j++) {
			x = B[3*j-2]; y = B[3*j-1]; z = B[3*j]
			if (J[j] == "l_hand") z += 150 * s; if (J[j] == "r_hand") z -= 150 * s
			if (J[j] == "l_foot") y += 80 * (s > 0 ? s : 0); if (J[j] == "r_foot") y += 80 * (s < 0 ? -s : 0)
			line = line sprintf("\t%.3f\t%.3f\t%.3f", x, 1000 + y, 2000 + z)
		}
		print line
	} }' | kpack -o take.ksk && kfeat take.ksk -o take.ksf || exit 1
bench_fast
printf 'env\tnet\tkrollout steps/s\tpytorch windows/s\tratio\n'
for env in default fast; do
	# The two environments: see bench_env in bench/lib.sh.
	set -- $(bench_env $env "$fast")
	old=$IFS; IFS=,
	for net in $(bench_nets); do
		IFS=$old
		bench_net "$net"
		[ -f "net-$c-$H.ksm" ] || ktrain --cell "$c" --units "$H" --dense-units "$D" -e 1 \
			-o "net-$c-$H.ksm" take.ksf 2>/dev/null || { echo "ktrain failed"; continue; }
		case $H in 1024) n=300 ;; 512) n=1000 ;; *) n=5000 ;; esac
		t0=$(date +%s.%N)
		"$@" krollout -n $n -o gen.ksk "net-$c-$H.ksm" take.ksk || { echo "krollout failed"; continue; }
		t1=$(date +%s.%N)
		sps=$(awk -v a="$t0" -v b="$t1" -v n=$n 'BEGIN { printf "%.1f", n / (b - a) }')
		if [ $torch = yes ]; then
			pt=$("$@" "$py" "$top/bench/ktrain-torch.py" rollout "$c" "$H" "$D" $((n / 2)))
			ratio=$(awk -v a="$sps" -v b="$pt" 'BEGIN { printf "%.1f", a / b }')
		else pt="-"; ratio="-"; fi
		printf '%s\t%s %s/%s\t%s\t%s\t%s\n' $env "$c" "$H" "$D" "$sps" "$pt" "$ratio"
	done
done
[ $torch = yes ] || echo "pytorch: python3-torch is not installed, its columns are skipped"

# The thesis' net (or ROLL_NET='cell H D') in the fast environment from
# here on.
envp="env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE ${fast:+OPENBLAS_CORETYPE=$fast}"
set -- ${ROLL_NET:-lstm 1024 512}
c=$1 H=$2 D=$3 net=net-$1-$2.ksm
[ -f "$net" ] || ktrain --cell "$c" --units "$H" --dense-units "$D" -e 1 \
	-o "$net" take.ksf 2>/dev/null || { echo "ktrain failed"; exit 1; }
cc -O3 -march=native "$top/bench/membw.c" -o membw -lpthread &&
cc -O2 $(pkg-config --cflags openblas) "$top/bench/ktrain-sgemm.c" \
	$(pkg-config --libs openblas) -o sgemm || exit 1
# Seconds of krollout's run with the rest of the arguments.
timed() {
	t0=$(date +%s.%N)
	$envp krollout "$@" >/dev/null || return 1
	t1=$(date +%s.%N)
	awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }'
}
# Batch 1: each step reads every weight matrix once per product call:
# each layer's kernel once (the window's 5 input steps in one product),
# its recurrent kernel 4 times (the first state is zero), the dense
# layers once: 4 bytes a weight.
n=300
t=$(timed -n $n -o gen.ksk "$net" take.ksk) || { echo "krollout failed"; exit 1; }
bytes=$(awk -v c="$c" -v H="$H" -v D="$D" 'BEGIN { G = c == "lstm" ? 4 : c == "gru" ? 3 : 1; print 4 * (100 * G * H + 4 * H * G * H + H * G * H + 4 * H * G * H + H * D + D * D + D * 100) }')
bw1=$($envp ./membw 1)
awk -v c="$c" -v H="$H" -v D="$D" -v n=$n -v t="$t" -v b="$bytes" -v m="$bw1" 'BEGIN {
	s = n / t; g = s * b * 1e-9
	printf "batch 1, %s %d/%d: %.1f steps/s, %.0f MB read a step: %.1f GB/s, %.0f%% of one core'"'"'s read bandwidth (%.1f GB/s)\n", c, H, D, s, b * 1e-6, g, 100 * g / m, m }'
# BATCH rollouts together, against one alone times BATCH.
N=${BATCH:-32}
seeds=; outs=; i=0
while [ $i -lt "$N" ]; do i=$((i + 1)); seeds="$seeds take.ksk"; outs="$outs -o g$i.ksk"; done
for j in 1 2; do
	tb=$(timed -j "$j" -n $n $outs "$net" $seeds) || { echo "krollout failed"; exit 1; }
	t1=$(timed -j "$j" -n $n -o gen.ksk "$net" take.ksk)
	ceil=$(OPENBLAS_NUM_THREADS=$j $envp ./sgemm "$c" "$H" "$D" rollout "$N")
	awk -v n=$n -v N="$N" -v tb="$tb" -v t1="$t1" -v c="$ceil" -v j=$j 'BEGIN {
		split(c, f, " "); ceil = f[1] * 1e9 / f[3] * N
		printf "%d rollouts in one run, -j %d: %.0f rollout steps/s against %.0f one at a time: %.1fx; ceiling at %s GFLOP/s: %.0f (%.0f%%)\n",
		    N, j, N * n / tb, n / t1, (N * n / tb) / (n / t1), f[1], ceil, 100 * (N * n / tb) / ceil }'
done
