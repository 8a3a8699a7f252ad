# table91.awk - one row of Table 9.1 for movement NAME: the last epoch's
# validation metrics from ktrain's log (first file) beside the long-term
# metrics over W seconds from kmetric --long (second file).
#
#   awk -v name=lr-step -v w=20 -f table91.awk train-log.tsv long.tsv
BEGIN { FS = OFS = "\t" }
FNR == 1 { file++; for (i = 1; i <= NF; i++) col[file, $i] = i; next }
file == 1 { for (k in col) { split(k, a, SUBSEP); if (a[1] == 1) last[a[2]] = $col[k] } }
file == 2 && $col[2, "window_s"] == w {
	for (k in col) { split(k, a, SUBSEP); if (a[1] == 2) lt[a[2]] = $col[k] }
	found = 1
}
END {
	if (!found) { print "table91.awk: no " w " s window in the long-term table" > "/dev/stderr"; exit 1 }
	print "name", "val_loss", "contact_acc", "fse_mm2", "lle_mm2", "tbe_mm2",
	    "fse_" w "s_mm2", "lle_" w "s_mm2", "tbe_" w "s_norm", "bme_" w "s_mm2", "coverage_" w "s"
	print name, last["val_loss"], last["contact_acc"], last["fse_mm2"], last["lle_mm2"],
	    last["tbe_mm2"], lt["fse_5hz_mm2"], lt["lle_mm2"], lt["tbe_norm"], lt["bme_mm2"], lt["coverage"]
}
