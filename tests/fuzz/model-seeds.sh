#!/bin/sh
# SPDX-License-Identifier: MIT
# model-seeds.sh [BINDIR [OUTDIR]] - makes the small ktrain seeds of
# tests/fuzz/corpus/model (seed-CELL-ACT-LxD.ksm and the two .ckpt
# checkpoints with Adam's moments): one tiny net of each cell type, with
# and without dropout, from a 48-frame feature stream of samples/
# features.tsv's four channels.  The ktrain commands are those recorded in
# the seeds' own "history" metadata (kdump FILE | grep history); the
# feature stream they were trained on was not kept, so the weights differ
# from the committed files', not the shapes or configurations.
#   tests/fuzz/model-seeds.sh bin /tmp/seeds
#   cp /tmp/seeds/seed-* tests/fuzz/corpus/model/
set -e
bin=${1:-bin}
out=${2:-model-seeds}
case $bin in /*) ;; *) bin=$(pwd)/$bin ;; esac
mkdir -p "$out"
cd "$out"

# 48 frames at 5 Hz in one segment: a head height swinging by 10 mm, its
# velocity, a turning root and a foot contact every other second.
awk 'BEGIN {
	print "#ksk\t1.0\tfeature"; print "#space\tcamera"; print "#rate\t5"
	print "#views\t1"; print "#fields\tnone"
	print "#channel\tpos.head.y\tmm"; print "#channel\tvel.head.y\tmm/ms"
	print "#channel\troot.yaw\trad"; print "#channel\tcontact.l\t1"
	print "#columns\tindex\tsegment\ttime_us\tpos.head.y\tvel.head.y\troot.yaw\tcontact.l"
	for (i = 0; i < 48; i++) {
		y = 500 + 10 * sin(i * 0.7)
		v = 10 * 0.7 * cos(i * 0.7) / 200
		printf "%d\t0\t%d\t%.4f\t%.6f\t%.4f\t%d\n", i, i * 200000, y, v,
		    -3 + i * 0.125, int(i / 5) % 2
	}
}' >f.tsv
"$bin/kpack" -o f.ksf f.tsv

"$bin/ktrain" --cell gru --activation tanh --layers 2 --dense-layers 1 --units 3 --dense-units 3 --steps 3 -e 2 --dropout 0 --recurrent-dropout 0 -j 1 -b 8 --checkpoint gru.ckpt -o gru.ksm f.ksf
"$bin/ktrain" --cell lstm --activation tanh --layers 1 --dense-layers 2 --dropout 0.3 --recurrent-dropout 0.2 --units 2 --dense-units 2 --steps 2 -e 1 -j 1 --checkpoint lstm1.ckpt -o lstm1.ksm f.ksf
"$bin/ktrain" --cell lstm --activation relu --layers 2 --dense-layers 2 --units 3 --dense-units 3 --steps 3 -e 2 --dropout 0 --recurrent-dropout 0 -j 1 -b 8 -o lstm.ksm f.ksf
"$bin/ktrain" --cell rnn --activation tanh --layers 1 --dense-layers 1 --units 3 --dense-units 3 --steps 3 -e 2 --dropout 0 --recurrent-dropout 0 -j 1 -b 8 -o rnn.ksm f.ksf

mv gru.ckpt seed-gru-tanh-2x1.ckpt
mv gru.ksm seed-gru-tanh-2x1.ksm
mv lstm1.ckpt seed-lstm-drop-1x2.ckpt
mv lstm1.ksm seed-lstm-drop-1x2.ksm
mv lstm.ksm seed-lstm-relu-2x2.ksm
mv rnn.ksm seed-rnn-tanh-1x1.ksm
rm -f f.tsv f.ksf
