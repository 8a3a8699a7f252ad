#!/bin/sh
# SPDX-License-Identifier: MIT
# contact.sh - train the foot-contact classifier of kcontact(1) and measure it.
#
#   sh experiments/contact.sh [OUT]        (the kskel tools on PATH)
#
# 1. Simulated takes: kcap --sim, for each of the five movements, one
#    sensor view of SECONDS seconds; the true contacts (--truth) put on it
#    as a label file with klabel -l (experiments/truth-labels.awk), then
#    kfloor -w.  Leave one movement out: a classifier trained on the other
#    four (sensor takes and truth streams) labels the held-out sensor
#    take, and kmetric --truth scores it against the simulator's truth.
#    klabel -a's own contacts are scored beside it.
# 2. Optical motion capture ($SHARED_DATA, skipped without it): the CMU,
#    PFNN and assimp BVH takes, imported and labelled by klabel -a, join
#    the five simulated movements to train the final classifier (OUT/
#    contact.ksm); it labels the Bandai-Namco takes, which it never saw,
#    and is scored against contacts derived from their full skeletons
#    (ankle and toe heights and speeds, tests/kcontact-ref.py).
#
# Prints one TSV table, set, take, frames, f1_l, f1_r (per foot, 2 TP /
# (2 TP + FP + FN)); "pooled" rows sum over the takes above them.  The
# bvh-bandai-simonly rows score a classifier of the simulated takes alone
# on the same optical takes.
# Variables: SECONDS_SIM (60), SEED (1), TRAIN_OPTS (kcontact train options).
set -e
OUT=${1:-contact}
SECONDS_SIM=${SECONDS_SIM:-60}
SEED=${SEED:-1}
TRAIN_OPTS=${TRAIN_OPTS:-}
HERE=$(cd "$(dirname "$0")" && pwd)
SHARED_DATA=${SHARED_DATA:-$HERE/../../shared/data}
MOVES="lr-punch lr-step llrr-step llr-punch1 llr-punch2"
mkdir -p "$OUT"
cd "$OUT"

# F1 of two 0/1 columns per foot: stdin "ref_l ref_r cls_l cls_r" lines;
# prints "frames tp_l fp_l fn_l tp_r fp_r fn_r".
counts() {
	awk '{ for (f = 0; f < 2; f++) { r = $(1 + f); c = $(3 + f)
		tp[f] += r && c; fp[f] += !r && c; fn[f] += r && !c } }
	END { print NR, tp[0] + 0, fp[0] + 0, fn[0] + 0, tp[1] + 0, fp[1] + 0, fn[1] + 0 }'
}
row() {	# set take < counts
	awk -v s="$1" -v t="$2" 'function f1(tp, fp, fn) { return tp + fp + fn ? 2 * tp / (2 * tp + fp + fn) : 1 }
	{ printf "%s\t%s\t%d\t%.4f\t%.4f\n", s, t, $1, f1($2, $3, $4), f1($5, $6, $7) }'
}
contacts() {	# the contact columns of a stream, 0/1 (unknown as 0)
	kdump "$1" | awk '!/^#/ { print ($5 == 1), ($6 == 1) }'
}

for m in $MOVES; do
	kcap --sim $m --views 1 --seconds "$SECONDS_SIM" --seed "$SEED" \
	    --truth $m-truth.ksk -o $m-v0.ksk
	kdump $m-truth.ksk | awk -f "$HERE/truth-labels.awk" >$m.labels
	klabel -l $m.labels $m-v0.ksk -o $m-l.ksk
	kfloor -w $m-l.ksk -o $m-take.ksk 2>/dev/null
	klabel -a $m-v0.ksk -o $m-auto.ksk
done

printf 'set\ttake\tframes\tf1_l\tf1_r\n'
: >sim.counts
: >auto.counts
for m in $MOVES; do
	train=
	for n in $MOVES; do
		[ $n = $m ] || train="$train $n-take.ksk $n-truth.ksk"
	done
	# shellcheck disable=SC2086
	kcontact train $TRAIN_OPTS -s "$SEED" -o $m-heldout.ksm $train
	kcontact apply -m $m-heldout.ksm $m-take.ksk -o $m-pred.ksk
	contacts $m-truth.ksk >truth.01
	contacts $m-pred.ksk | paste -d' ' truth.01 - | counts | tee -a sim.counts |
	    row sim-heldout $m
	contacts $m-auto.ksk | paste -d' ' truth.01 - | counts >>auto.counts
done
awk '{ for (i = 1; i <= 7; i++) s[i] += $i } END { print s[1], s[2], s[3], s[4], s[5], s[6], s[7] }' \
    sim.counts | row sim-heldout pooled
awk '{ for (i = 1; i <= 7; i++) s[i] += $i } END { print s[1], s[2], s[3], s[4], s[5], s[6], s[7] }' \
    auto.counts | row klabel-a pooled

train=
for m in $MOVES; do
	train="$train $m-take.ksk $m-truth.ksk"
done
# shellcheck disable=SC2086
kcontact train $TRAIN_OPTS -s "$SEED" -o contact-sim.ksm $train
if [ -d "$SHARED_DATA/bandai_namco_motiondataset1" ] && [ -x /usr/bin/python3 ]; then
	for f in "$SHARED_DATA"/cmu_mocap_bvh11/131_01.bvh "$SHARED_DATA"/cmu_mocap_bvh11/131_02.bvh \
	    "$SHARED_DATA"/pfnn_locomotion/LocomotionFlat04_000.bvh \
	    "$SHARED_DATA"/assimp_test_bvh/Boxing_Toes.bvh; do
		b=$(basename "$f" .bvh)
		kimport "$f" -o real-$b-i.ksk 2>/dev/null
		klabel -a real-$b-i.ksk -o real-$b.ksk
		train="$train real-$b.ksk"
	done
fi
# shellcheck disable=SC2086
kcontact train $TRAIN_OPTS -s "$SEED" -o contact.ksm $train
if [ -d "$SHARED_DATA/bandai_namco_motiondataset1" ] && [ -x /usr/bin/python3 ]; then
	: >bvh.counts
	for f in "$SHARED_DATA"/bandai_namco_motiondataset1/*.bvh; do
		b=$(basename "$f" .bvh)
		kimport "$f" -o bvh-$b.ksk
		kcontact apply -m contact.ksm bvh-$b.ksk -o bvh-$b-pred.ksk
		/usr/bin/python3 "$HERE/../tests/kcontact-ref.py" "$f" 10 |
		    awk '{ print $2, $3 }' >ref.01
		contacts bvh-$b-pred.ksk | paste -d' ' ref.01 - | counts | tee -a bvh.counts |
		    row bvh-bandai "${b#dataset-1_}"
	done
	awk '{ for (i = 1; i <= 7; i++) s[i] += $i } END { print s[1], s[2], s[3], s[4], s[5], s[6], s[7] }' \
	    bvh.counts | row bvh-bandai pooled
	# the classifier of the simulated movements alone, for comparison
	: >bvh-sim.counts
	for f in "$SHARED_DATA"/bandai_namco_motiondataset1/*.bvh; do
		b=$(basename "$f" .bvh)
		kcontact apply -m contact-sim.ksm bvh-$b.ksk -o bvh-$b-sim.ksk
		/usr/bin/python3 "$HERE/../tests/kcontact-ref.py" "$f" 10 |
		    awk '{ print $2, $3 }' >ref.01
		contacts bvh-$b-sim.ksk | paste -d' ' ref.01 - | counts | tee -a bvh-sim.counts |
		    row bvh-bandai-simonly "${b#dataset-1_}"
	done
	awk '{ for (i = 1; i <= 7; i++) s[i] += $i } END { print s[1], s[2], s[3], s[4], s[5], s[6], s[7] }' \
	    bvh-sim.counts | row bvh-bandai-simonly pooled
fi
