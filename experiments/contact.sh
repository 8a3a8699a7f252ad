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
#    The bvh-pfnn-heldout rows score a classifier trained without PFNN's
#    take (which walks, runs and turns) on it, against its full skeleton.
# 3. All of it again at 5 Hz, the rate of experiment.mk (SYNC_RATE): every
#    take ksmooth'd and cut to every k-th frame (k = rate / 5), the
#    classifiers trained on those with TRAIN_OPTS5, the references (the
#    truth, the full skeleton's contacts) taken at the frames kept.
#
# Prints one TSV table, set, take, frames, f1_l, f1_r (per foot, 2 TP /
# (2 TP + FP + FN)); "pooled" rows sum over the takes above them.  The
# bvh-bandai-simonly rows score a classifier of the simulated takes alone
# on the same optical takes.  Sets ending in -5hz are at 5 Hz.
# Variables: SECONDS_SIM (60), SEED (1), TRAIN_OPTS (kcontact train
# options), TRAIN_OPTS5 (at 5 Hz: --period-ms 200 --half 1).
set -e
OUT=${1:-contact}
SECONDS_SIM=${SECONDS_SIM:-60}
SEED=${SEED:-1}
TRAIN_OPTS=${TRAIN_OPTS:-}
TRAIN_OPTS5=${TRAIN_OPTS5:---period-ms 200 --half 1}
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
sum() {	# counts lines summed
	awk '{ for (i = 1; i <= 7; i++) s[i] += $i } END { print s[1], s[2], s[3], s[4], s[5], s[6], s[7] }'
}
to5() {	# IN OUT: every 1/5 s of a stream, the frames whose index is a multiple of rate / 5
	kdump "$1" | awk 'BEGIN { FS = OFS = "\t" } $1 == "#rate" { s = int($2 / 5 + 0.5); $2 = 5; print; next }
	    /^#/ { print; next } $1 % s == 0' | kpack -o "$2"
}
ref() {	# BVH MM_PER_UNIT STEP: the full skeleton's contacts, every STEP-th frame
	/usr/bin/python3 "$HERE/../tests/kcontact-ref.py" "$1" "$2" |
	    awk -v s="$3" '$1 % s == 0 { print $2, $3 }'
}

for m in $MOVES; do
	kcap --sim $m --views 1 --seconds "$SECONDS_SIM" --seed "$SEED" \
	    --truth $m-truth.ksk -o $m-v0.ksk
	kdump $m-truth.ksk | awk -f "$HERE/truth-labels.awk" >$m.labels
	klabel -l $m.labels $m-v0.ksk -o $m-l.ksk
	kfloor -w $m-l.ksk -o $m-take.ksk 2>/dev/null
	klabel -a $m-v0.ksk -o $m-auto.ksk
done

for m in $MOVES; do
	ksmooth $m-take.ksk -o $m-takes.ksk
	to5 $m-takes.ksk $m-take5.ksk
	to5 $m-truth.ksk $m-truth5.ksk
done
HAVE_BVH=
[ -d "$SHARED_DATA/bandai_namco_motiondataset1" ] && [ -x /usr/bin/python3 ] && HAVE_BVH=yes
MOCAP="cmu_mocap_bvh11/131_01.bvh cmu_mocap_bvh11/131_02.bvh pfnn_locomotion/LocomotionFlat04_000.bvh assimp_test_bvh/Boxing_Toes.bvh"
if [ -n "$HAVE_BVH" ]; then
	for f in $MOCAP; do
		b=$(basename "$f" .bvh)
		kimport "$SHARED_DATA/$f" -o real-$b-i.ksk 2>/dev/null
		klabel -a real-$b-i.ksk -o real-$b.ksk
		ksmooth real-$b.ksk -o real-$b-s.ksk
		to5 real-$b-s.ksk real-$b-5.ksk
	done
	for f in "$SHARED_DATA"/bandai_namco_motiondataset1/*.bvh; do
		b=$(basename "$f" .bvh)
		kimport "$f" -o bvh-$b.ksk
		ksmooth bvh-$b.ksk -o bvh-$b-s.ksk
		to5 bvh-$b-s.ksk bvh-$b-5.ksk
	done
fi

# score SET TAKE MODEL STREAM REF01 COUNTS: apply, count, print a row
score() {
	kcontact apply -m "$3" "$4" -o "$4.pred"
	contacts "$4.pred" | paste -d' ' "$5" - | counts | tee -a "$6" | row "$1" "$2"
}

printf 'set\ttake\tframes\tf1_l\tf1_r\n'
for r in "" 5; do
	if [ -z "$r" ]; then opts=$TRAIN_OPTS sfx=; else opts=$TRAIN_OPTS5 sfx=-5hz; fi
	: >sim.counts
	: >auto.counts
	for m in $MOVES; do
		train=
		for n in $MOVES; do
			[ $n = $m ] || train="$train $n-take$r.ksk $n-truth$r.ksk"
		done
		# shellcheck disable=SC2086
		kcontact train $opts -s "$SEED" -o $m-heldout$r.ksm $train
		contacts $m-truth$r.ksk >truth.01
		score sim-heldout$sfx $m $m-heldout$r.ksm $m-take$r.ksk truth.01 sim.counts
		if [ -z "$r" ]; then
			contacts $m-auto.ksk | paste -d' ' truth.01 - | counts >>auto.counts
		fi
	done
	sum <sim.counts | row sim-heldout$sfx pooled
	if [ -z "$r" ]; then
		sum <auto.counts | row klabel-a pooled
	fi

	sim=
	for m in $MOVES; do
		sim="$sim $m-take$r.ksk $m-truth$r.ksk"
	done
	# shellcheck disable=SC2086
	kcontact train $opts -s "$SEED" -o contact-sim$r.ksm $sim
	[ -n "$HAVE_BVH" ] || continue
	real=
	nopfnn=
	for f in $MOCAP; do
		b=$(basename "$f" .bvh)
		real="$real real-$b${r:+-5}.ksk"
		[ $b = LocomotionFlat04_000 ] || nopfnn="$nopfnn real-$b${r:+-5}.ksk"
	done
	# shellcheck disable=SC2086
	kcontact train $opts -s "$SEED" -o contact$r.ksm $sim $real
	# shellcheck disable=SC2086
	kcontact train $opts -s "$SEED" -o contact-nopfnn$r.ksm $sim $nopfnn
	if [ -z "$r" ]; then k=1; else k=6; fi
	for m in contact contact-sim; do
		set=bvh-bandai
		[ $m = contact-sim ] && set=bvh-bandai-simonly
		: >bvh.counts
		for f in "$SHARED_DATA"/bandai_namco_motiondataset1/*.bvh; do
			b=$(basename "$f" .bvh)
			ref "$f" 10 $k >ref.01
			score $set$sfx "${b#dataset-1_}" $m$r.ksm bvh-$b${r:+-5}.ksk ref.01 bvh.counts
		done
		sum <bvh.counts | row $set$sfx pooled
	done
	if [ -z "$r" ]; then
		k=1 p=real-LocomotionFlat04_000-i.ksk
	else
		k=24 p=real-LocomotionFlat04_000-5.ksk
	fi
	ref "$SHARED_DATA/pfnn_locomotion/LocomotionFlat04_000.bvh" 56.44444444444444 $k >ref.01
	score bvh-pfnn-heldout$sfx LocomotionFlat04_000 contact-nopfnn$r.ksm $p ref.01 /dev/null
done
