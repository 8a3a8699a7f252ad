# noise.awk - add uniform noise of +-d mm to every joint coordinate of a
# kdump text (for the kmetric tests):  awk -v d=MM -v seed=S -f noise.awk
function urand() { SEED = (SEED * 16807) % 2147483647; return SEED / 2147483647 }
BEGIN { FS = OFS = "\t"; SEED = seed + 1 }
/^#columns/ {
	for (i = 2; i <= NF; i++)
		if ($i ~ /^v[0-9]+\..*\.[xyz]$/)
			J[++n] = i - 1
	print; next
}
/^#/ { print; next }
{ for (k = 1; k <= n; k++) $J[k] = sprintf("%.4f", $J[k] + d * (2 * urand() - 1)); print }
