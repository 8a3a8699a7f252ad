# table91.awk - one row of Table 9.1 for movement NAME, every column
# computed by the study itself: the last epoch's validation loss from
# ktrain's log (first file); the direct metrics of the net's one-step
# predictions on the validation windows (ktrain --predict, then kmetric
# --truth: second file); the long-term metrics of its rollout over W
# seconds (kmetric --long: third file).
#
#   awk -v name=lr-step -v w=20 -f table91.awk train-log.tsv direct.tsv long.tsv
BEGIN { FS = OFS = "\t" }
FNR == 1 {
	file++
	for (i = 1; i <= NF; i++) {
		c = $i
		# the rate-tagged columns, whatever the rate: fse_5hz_mm2, tbe_5hz_mm2
		if (c ~ /^fse_[0-9p]+hz_mm2$/) c = "fse"
		else if (c ~ /^tbe_[0-9p]+hz_mm2$/) c = "tbe"
		col[file, c] = i
	}
	next
}
function get(f, c) { return (f, c) in col ? $col[f, c] : "nan" }
file == 1 { loss = get(1, "val_loss") }
file == 2 && !got2 {
	mse = get(2, "mse"); mae = get(2, "mae"); ca = get(2, "ca")
	fse = get(2, "fse"); lle = get(2, "lle_mm2"); tbe = get(2, "tbe"); got2 = 1
}
file == 3 && $col[3, "window_s"] == w {
	lfse = get(3, "fse"); llle = get(3, "lle_mm2"); lbme = get(3, "bme_mm2")
	ltbe = get(3, "tbe_norm"); ldead = get(3, "deadlock"); found = 1
}
END {
	if (!found) { print "table91.awk: no " w " s window in the long-term table" > "/dev/stderr"; exit 1 }
	if (!got2) { print "table91.awk: no direct metrics" > "/dev/stderr"; exit 1 }
	print "name", "val_loss", "val_mse", "val_mae", "ca", "fse_mm2", "lle_mm2", "tbe_mm2",
	    "fse_" w "s_mm2", "lle_" w "s_mm2", "bme_" w "s_mm2", "tbe_" w "s_norm", "deadlock_" w "s"
	print name, loss, mse, mae, ca, fse, lle, tbe, lfse, llle, lbme, ltbe, ldead
}
