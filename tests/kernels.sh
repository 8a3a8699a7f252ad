# SPDX-License-Identifier: MIT
# kernels.sh - OpenBLAS' kernel sets and what each needs of the CPU, for
# the tests (through tests/lib.sh) and the bench scripts, so that neither
# ever hands a CPU kernels it cannot execute.  Sourced; defines
#   kernel_sets    one line a set: NAME, a tab, and why this CPU cannot
#                  run it (empty when it can)
#   fast_kernels   the set tools/lib/blas.c's kernel fix asks for on this
#                  CPU (SkylakeX with AVX-512; Zen on AMD, Haswell on
#                  others, with AVX2), or nothing
#   bench_kernels  $FAST if set and this CPU executes it (else a message
#                  and status 1), otherwise fast_kernels
kernel_sets() {
	# What each set's code needs of the CPU, as OpenBLAS' own dynamic.c
	# checks it; a set is never run on a CPU that lacks one of these.
	_flags=" $(sed -n 's/^flags[[:space:]]*: //p' /proc/cpuinfo 2>/dev/null | head -n 1) "
	_ks_need() {
		_name=$1; shift; _miss=
		for _f; do case $_flags in *" $_f "*) ;; *) _miss="$_miss $_f" ;; esac; done
		printf '%s\t%s\n' "$_name" "${_miss:+this cpu lacks$_miss}"
	}
	_ks_need Prescott pni
	_ks_need Haswell avx2 fma
	_ks_need Zen avx2 fma
	_ks_need SkylakeX avx512f avx512cd avx512bw avx512dq avx512vl
	_ks_need Cooperlake avx512f avx512cd avx512bw avx512dq avx512vl avx512_bf16
	_ks_need SapphireRapids avx512f avx512cd avx512bw avx512dq avx512vl avx512_bf16 avx512_fp16 amx_tile amx_bf16
}
fast_kernels() {
	_amd=0
	grep -q '^vendor_id[[:space:]]*: AuthenticAMD' /proc/cpuinfo 2>/dev/null && _amd=1
	kernel_sets | awk -F'\t' -v amd=$_amd '$2 == "" { ok[$1] = 1 } END {
		if (ok["SkylakeX"]) print "SkylakeX"
		else if (ok["Haswell"]) print amd ? "Zen" : "Haswell" }'
}
bench_kernels() {
	[ -n "${FAST-}" ] || { fast_kernels; return 0; }
	_why=$(kernel_sets | awk -F'\t' -v k="$FAST" '$1 == k { print ($2 == "" ? "ok" : $2) }')
	[ "$_why" = ok ] || { echo "FAST=$FAST: ${_why:-no such kernel set}" >&2; return 1; }
	echo "$FAST"
}
