#!/bin/sh
# SPDX-License-Identifier: MIT
# bench/ktrain.sh - training samples per second and GFLOP/s of ktrain for
# the issue's shapes, beside the sgemm rate of the same products and
# PyTorch (Debian's python3-torch) when it is installed, in the default
# environment and with OpenBLAS' fast kernels selected for both.
#
#	bench/ktrain.sh [BUILDDIR]       (default: _build)
#	FAST=Zen bench/ktrain.sh         (the "fast" rows with Zen kernels)
#	NETS='lstm 128 64,gru 512 256' bench/ktrain.sh   (only these nets)
#	ROUNDS=5 bench/ktrain.sh         (rounds per figure, default 3)
#
# These machines are shared, and one measurement drifts by 30% and more
# with the load of the moment; so ktrain and PyTorch are measured in turn,
# ROUNDS times each, and each column is the median of its rounds.
#
# Not a test: it takes a few minutes and its figures depend on the load.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$top/_build}" && pwd) || exit 1
PATH=$build/bin:$PATH
tmp=$(mktemp -d "${TMPDIR:-/tmp}/ktrain-bench.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT
cd "$tmp" || exit 1
cc -O2 $(pkg-config --cflags openblas) "$top/bench/ktrain-sgemm.c" \
	$(pkg-config --libs openblas) -o sgemm || exit 1
# Which kernels OpenBLAS picks by itself here: the "default" rows below
# differ from the "fast" ones only where that is not the fastest set.
printf 'char *openblas_get_corename(void);\nint puts(const char *);\nint main(void) { puts(openblas_get_corename()); return 0; }\n' >corename.c &&
	cc corename.c $(pkg-config --libs openblas) -o corename || exit 1
. "$top/tests/kernels.sh"
. "$top/bench/lib.sh"
bench_torch
# 100 channels, 400 frames of one segment: 395 windows, 13 batches.
awk 'BEGIN { OFS = "\t"; print "#ksk\t1.0\tfeature"; print "#rate\t5"
	for (c = 0; c < 100; c++) print "#channel\tf" c ".x\t1"
	for (i = 0; i < 400; i++) { l = i "\t0\t" i * 200000
		for (c = 0; c < 100; c++) l = l "\t" sin(0.3 * i + c); print l } }' |
	kpack -o data.ksf || exit 1
# Forward FLOPs of one window (the issue's count: 2 G H (in + H) per
# recurrent layer step, plus the dense layers); training = 3 x forward.
flops() {
	awk -v c="$1" -v H="$2" -v D="$3" 'BEGIN { G = c == "lstm" ? 4 : c == "gru" ? 3 : 1
		f = 5 * 2 * G * H * (100 + H) + 5 * 2 * G * H * (H + H) + 2 * (H * D + D * D + D * 100)
		print 3 * f }'
}
# The median of the numbers in file $1, one per line.
median() {
	sort -n "$1" | awk '{ v[NR] = $1 } END { printf "%.1f", NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}
bench_fast
# The machine's practical FMA peak: one 2048^3 sgemm on the fast kernels.
for t in 2 1; do
	echo "sgemm 2048^3, $t thread(s), ${fast:-default} kernels: $(env -u OPENBLAS_L2_SIZE ${fast:+OPENBLAS_CORETYPE=$fast} OPENBLAS_NUM_THREADS=$t ./sgemm peak 2048) GFLOP/s"
done
echo "openblas picks by itself: $(env -u OPENBLAS_CORETYPE ./corename) kernels"
printf 'env\tnet\tktrain samples/s\tGFLOP/s\tsgemm GFLOP/s\t%% of sgemm\tpytorch samples/s\tratio\n'
for env in default fast; do
	# The two environments: see bench_env in bench/lib.sh.
	set -- $(bench_env $env "$fast")
	old=$IFS; IFS=,
	for net in $(bench_nets); do
		IFS=$old
		bench_net "$net"
		case $H in 1024) e=3 ;; 512) e=4 ;; *) e=10 ;; esac
		case $H in 1024) nb=6 ;; 512) nb=15 ;; *) nb=60 ;; esac
		: >ks.txt; : >pt.txt; : >sg.txt
		r=0
		while [ $r -lt "${ROUNDS:-3}" ]; do
			r=$((r + 1))
			# No dropout: PyTorch's nets have none (it has no recurrent
			# dropout).
			"$@" ktrain --cell "$c" --units "$H" --dense-units "$D" -e $e \
				--patience 100 --dropout 0 --recurrent-dropout 0 \
				--log log.tsv -o /dev/null -f data.ksf 2>/dev/null || break
			# Epochs after the first (which pays for start-up effects).
			awk -F'\t' 'NR > 2 { s += $NF; n++ } END { printf "%.1f\n", n * 395 / s }' \
				log.tsv >>ks.txt
			# The BLAS rate with the kernels ktrain runs in both
			# environments.
			env -u OPENBLAS_L2_SIZE ${fast:+OPENBLAS_CORETYPE=$fast} ./sgemm "$c" "$H" "$D" >>sg.txt
			[ $torch = yes ] &&
				"$@" "$py" "$top/bench/ktrain-torch.py" train "$c" "$H" "$D" $nb >>pt.txt
		done
		[ -s ks.txt ] || { echo "ktrain failed"; continue; }
		sps=$(median ks.txt)
		sg=$(median sg.txt)
		gf=$(awk -v s="$sps" -v f="$(flops "$c" "$H" "$D")" 'BEGIN { printf "%.1f", s * f * 1e-9 }')
		pct=$(awk -v a="$gf" -v b="$sg" 'BEGIN { printf "%.0f", 100 * a / b }')
		if [ $torch = yes ]; then
			pt=$(median pt.txt)
			ratio=$(awk -v a="$sps" -v b="$pt" 'BEGIN { printf "%.1f", a / b }')
		else pt="-"; ratio="-"; fi
		printf '%s\t%s %s/%s\t%s\t%s\t%s\t%s\t%s\t%s\n' $env "$c" "$H" "$D" "$sps" "$gf" "$sg" "$pct" "$pt" "$ratio"
	done
done
# The cost of Keras' dropout (per-gate masks, 0.3 and 0.2) on the thesis' net.
ktrain -e 3 --patience 100 --log log.tsv -o /dev/null -f data.ksf 2>/dev/null &&
	awk -F'\t' 'NR > 2 { s += $NF; n++ } END { printf "default\tlstm 1024/512, dropout 0.3/0.2\t%.1f\n", n * 395 / s }' log.tsv
# bf16 products (ktrain --bf16) where the CPU has them, against float32,
# in turn ROUNDS times on the thesis' net (BF16_NET='cell H D' another).
set -- ${BF16_NET:-lstm 1024 512}
if ktrain --bf16 --cell "$1" --units 8 --dense-units 8 -e 1 -o /dev/null -f data.ksf 2>bf.err; then
	: >f32.txt; : >bf.txt; r=0
	while [ $r -lt "${ROUNDS:-3}" ]; do
		r=$((r + 1))
		for p in f32 bf; do
			[ $p = bf ] && b=--bf16 || b=
			env -u OPENBLAS_L2_SIZE ${fast:+OPENBLAS_CORETYPE=$fast} ktrain $b --cell "$1" --units "$2" \
				--dense-units "$3" -e 3 --patience 100 --dropout 0 --recurrent-dropout 0 \
				--log log.tsv -o /dev/null -f data.ksf 2>/dev/null &&
			awk -F'\t' 'NR > 2 { s += $NF; n++ } END { printf "%.1f\n", n * 395 / s }' log.tsv >>$p.txt
		done
	done
	awk -v a="$(median f32.txt)" -v b="$(median bf.txt)" -v n="$1 $2/$3" 'BEGIN {
		printf "bf16\t%s\tfloat32 %.1f, bf16 %.1f samples/s: %.2fx\n", n, a, b, b / a }'
else
	echo "bf16: $(cat bf.err)"
fi
[ $torch = yes ] || echo "pytorch: python3-torch is not installed, its columns are skipped"
