#!/bin/sh
# SPDX-License-Identifier: MIT
# bench/ktrain-profile.sh - where a training step's time goes: perf's
# samples of ktrain training the thesis' net (LSTM 2x1024, dense 2x512)
# on bench/ktrain.sh's data, summed into the parts issue 22 names:
# the products (OpenBLAS' kernels, and its packing of operands), the gate
# math, Adam, copies, thread hand-offs (the pool's waits, the kernel) and
# the rest.
#
#	bench/ktrain-profile.sh [BUILDDIR]      (default: _build)
#	THREADS=1 bench/ktrain-profile.sh       (-j 1; default 2)
#	NET='lstm 128 64' bench/ktrain-profile.sh
#
# Start-up (the orthogonal initialisation is a few seconds of dgemm) is
# left out: perf starts recording after the time a one-epoch run takes
# beyond its epoch.  The shares are of the process's own samples, so the
# load of the moment moves them little; hand-offs between the two threads
# are the exception (a waiting thread spins, then sleeps): measure those
# on a quiet machine.  Not a test.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$top/_build}" && pwd) || exit 1
PATH=$build/bin:$PATH
command -v perf >/dev/null || { echo "perf is not installed" >&2; exit 2; }
tmp=$(mktemp -d "${TMPDIR:-/tmp}/ktrain-profile.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT
cd "$tmp" || exit 1
awk 'BEGIN { OFS = "\t"; print "#ksk\t1.0\tfeature"; print "#rate\t5"
	for (c = 0; c < 100; c++) print "#channel\tf" c ".x\t1"
	for (i = 0; i < 400; i++) { l = i "\t0\t" i * 200000
		for (c = 0; c < 100; c++) l = l "\t" sin(0.3 * i + c); print l } }' |
	kpack -o data.ksf || exit 1
. "$top/tests/kernels.sh"
. "$top/bench/lib.sh"
fast=$(bench_kernels) || exit 2
set -- ${NET:-lstm 1024 512}
j=${THREADS:-2}
# How long start-up takes: a one-epoch run's wall time less its epoch.
t0=$(date +%s.%N)
env -u OPENBLAS_L2_SIZE ${fast:+OPENBLAS_CORETYPE=$fast} ktrain -j "$j" \
	--cell "$1" --units "$2" --dense-units "$3" -e 1 --patience 100 --dropout 0 \
	--recurrent-dropout 0 --log log.tsv -o /dev/null -f data.ksf 2>/dev/null || exit 1
t1=$(date +%s.%N)
skip=$(awk -v a="$t0" -v b="$t1" -v e="$(tail -1 log.tsv | cut -f11)" \
	'BEGIN { s = b - a - e; printf "%d", (s > 0 ? s : 0) * 1000 + 500 }')
perf record -q -F 999 -D "$skip" -o perf.data -- \
	env -u OPENBLAS_L2_SIZE ${fast:+OPENBLAS_CORETYPE=$fast} ktrain -j "$j" \
	--cell "$1" --units "$2" --dense-units "$3" -e 4 --patience 100 --dropout 0 \
	--recurrent-dropout 0 --log log.tsv -o /dev/null -f data.ksf 2>/dev/null || exit 1
sps=$(awk -F'\t' 'NR > 2 { s += $NF; n++ } END { printf "%.1f", n * 395 / s }' log.tsv)
bench_cpu
echo "net: $1 $2/$3, -j $j, ${fast:-default} kernels, $sps samples/s while profiled"
perf report -i perf.data --no-children --sort sym --stdio 2>/dev/null |
awk '/^#/ || NF < 3 { next }
	{ p = $1; sub(/%/, "", p); s = $NF
	  if (s ~ /gemm_kernel|gemm_beta|gemm_small|^blas_sgemm|^cblas_/) c = "products: kernels"
	  else if (s ~ /gemm_.*copy/) c = "products: packing operands"
	  else if (s ~ /^nn_cell_|^nn_bias_act|^nn_gates|^nn_colsum|exp|tanh/) c = "gate math, biases, activations"
	  else if (s ~ /^adam_|^nn_backward_adam|^nn_adam/) c = "Adam"
	  else if (s ~ /mem(cpy|move|set)|^nn_input_row/) c = "copies and clears"
	  else if (s ~ /^pool_|^spin_for|sched_yield|futex|^blas_parallel/ || $2 == "[k]") c = "thread hand-offs and the kernel"
	  else c = "the rest"
	  t[c] += p; all += p
	  if (!(c in top) || p > topv[c]) { top[c] = s; topv[c] = p } }
	END { for (c in t) printf "%6.1f%%  %-34s (most: %s)\n", 100 * t[c] / all, c, top[c] }' |
sort -rn
