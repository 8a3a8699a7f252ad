# SPDX-License-Identifier: MIT
# bench/lib.sh - what the benchmark scripts share; they source it after
# tests/kernels.sh (bench_kernels gives the "fast" kernel set).
#
#   bench_torch         torch=yes and py a python3 that imports torch, or
#                       torch=no
#   bench_cpu           the "cpu: MODEL, N cpus, load L" line
#   bench_fast          fast=the fast kernel set (exits 2 on a bad FAST),
#                       then the cpu line and the fast environment's
#   bench_nets          the nets of the rows: $NETS, else the five,
#                       'cell units dense-units' each, comma-separated
#   bench_env ENV FAST  the env(1) words of a row's environment, for
#                       set -- $(bench_env "$env" "$fast")
#   bench_net NET       c, H and D of NET, 'cell units dense-units'

bench_torch() {
	# Debian's python3-torch lives in /usr/bin/python3's path, which a
	# pyenv or venv python3 earlier in PATH does not see.
	torch=no
	for py in ${PYTHON:-} /usr/bin/python3 python3; do
		if "$py" -c 'import torch' 2>/dev/null; then torch=yes; break; fi
	done
}

bench_cpu() {
	echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cpus, load $(cut -d' ' -f1 /proc/loadavg)"
}

# The "fast" environment: the fastest kernel set this CPU executes, as
# ktrain's own kernel fix picks it (never AVX-512 kernels on a CPU
# without AVX-512), or FAST=SET, another one it executes: AVX2 kernels on
# an AVX-512 CPU stand for an AVX2-only one.
bench_fast() {
	fast=$(bench_kernels) || exit 2
	bench_cpu
	echo "fast environment: ${fast:-no} kernels; OPENBLAS_* unset in both"
}

bench_nets() {
	echo "${NETS:-lstm 1024 512,lstm 512 256,lstm 128 64,gru 512 256,rnn 512 256}"
}

# default: a fresh machine's environment, without the OPENBLAS_* variables
# some sites set (ktrain then picks OpenBLAS' fast kernels by itself,
# PyTorch runs what OpenBLAS picks); fast: both told to use the fastest
# set this CPU executes (FAST, from bench_kernels; none: only the unset).
bench_env() {
	if [ "$1" = fast ]; then
		echo env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE ${2:+OPENBLAS_CORETYPE=$2} OMP_WAIT_POLICY=passive
	else
		echo env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE
	fi
}

bench_net() {
	c=${1%% *}; _rest=${1#* }; H=${_rest% *}; D=${_rest#* }
}
