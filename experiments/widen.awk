# widen.awk - kmetric --long tables of one rollout per kept epoch (row key
# = the epoch) as one row per epoch with a column per metric and window,
# named as kplot -t long reads them: bme.5s, bme.20s, lle.5s, fse.5s,
# tbe.5s (the normalised energy), ...
#
#   awk -f widen.awk epochs-long.tsv > epochs-wide.tsv
BEGIN { FS = OFS = "\t"; split("bme lle fse tbe", pre, " ") }
NR == 1 {
	for (i = 1; i <= NF; i++) {
		if ($i == "window_s") cw = i
		else if ($i == "bme_mm2") c["bme"] = i
		else if ($i == "lle_mm2") c["lle"] = i
		else if ($i ~ /^fse_[0-9p]+hz_mm2$/ && !("fse" in c)) c["fse"] = i
		else if ($i == "tbe_norm") c["tbe"] = i
	}
	next
}
{
	if (!($1 in seen)) { seen[$1] = 1; order[++ne] = $1 }
	if (!($cw in wseen)) { wseen[$cw] = 1; win[++nw] = $cw }
	for (p in c) v[$1, p, $cw] = $c[p]
}
END {
	printf "epoch"
	for (k = 1; k <= 4; k++) for (j = 1; j <= nw; j++) printf "\t%s.%ss", pre[k], win[j]
	printf "\n"
	for (e = 1; e <= ne; e++) {
		printf "%s", order[e]
		for (k = 1; k <= 4; k++) for (j = 1; j <= nw; j++)
			printf "\t%s", ((order[e], pre[k], win[j]) in v) ? v[order[e], pre[k], win[j]] : "nan"
		printf "\n"
	}
}
