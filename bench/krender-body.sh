#!/bin/sh
# SPDX-License-Identifier: MIT
# bench/krender-body.sh - frames per second of krender at 960x320 with the
# three views (front, side, top), Y4M to /dev/null, for the shaded bodies
# (-b) beside the stick figure, on a 20 s simulated take at 30 fps.
#
#	bench/krender-body.sh [BUILDDIR]     (default: the source tree)
#	SECONDS_OF_TAKE=60 ROUNDS=5 bench/krender-body.sh
#
# krender draws on one thread (cairo's image backend); a second core only
# helps the encoder it feeds.  Each figure is the median of ROUNDS runs.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$top}" && pwd) || exit 1
PATH=$build/bin:$PATH
tmp=$(mktemp -d "${TMPDIR:-/tmp}/krender-bench.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT
cd "$tmp" || exit 1
secs=${SECONDS_OF_TAKE:-20}
rounds=${ROUNDS:-3}
kcap --sim lr-step --seconds "$secs" --seed 1 --truth truth.ksk -o v0.ksk -o v1.ksk || exit 1
frames=$(kinfo truth.ksk | awk '/^frames:/ { print $2 }')

# median of the wall times of ROUNDS runs of krender "$@"
run() {
	i=0
	while [ "$i" -lt "$rounds" ]; do
		s=$(date +%s.%N)
		krender "$@" -s 960x320 -T y4m -o /dev/null truth.ksk || exit 1
		e=$(date +%s.%N)
		echo "$s $e" | awk '{ print $2 - $1 }'
		i=$((i + 1))
	done | sort -n | awk '{ t[NR] = $1 } END { print t[int((NR + 1) / 2)] }'
}

printf 'style\tframes\tseconds\tfps\n'
for style in stick body; do
	if [ "$style" = body ]; then t=$(run -b); else t=$(run); fi
	printf '%s\t%s\t%s\t%s\n' "$style" "$frames" "$t" \
	    "$(echo "$frames $t" | awk '{ printf "%.1f", $1 / $2 }')"
done
