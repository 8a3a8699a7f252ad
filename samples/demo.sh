#!/bin/sh
# make demo: write a sample stream and inspect it.
set -eu
top=$(cd "$(dirname "$0")/.." && pwd)
out=${DEMO_DIR:-demo}
mkdir -p "$out"
PATH=$PWD/tools:$PATH
kpack -o "$out/tiny.ksk" "$top/samples/tiny.tsv"
kinfo "$out/tiny.ksk"
echo "demo: wrote $out/tiny.ksk"
