# means.awk - a score table as Figures 10.1-10.3 draw it: one row per item
# (movement), one column of mean scores per question.  A wide table (key,
# then score columns) passes through; a long one (columns item, question,
# rater and score, one row per rating, as kcorr(1) reads) is averaged.
#
#   awk -f means.awk scores.tsv > means.tsv
BEGIN { FS = OFS = "\t" }
/^#/ || /^[ \t]*$/ { next }
!hdr {
	hdr = 1
	for (i = 1; i <= NF; i++) c[tolower($i)] = i
	long = ("item" in c) && ("question" in c) && ("score" in c)
	if (!long) print
	next
}
!long { print; next }
{
	it = $c["item"]; q = $c["question"]
	if (!(it in iseen)) { iseen[it] = 1; items[++ni] = it }
	if (!(q in qseen)) { qseen[q] = 1; qs[++nq] = q }
	sum[it, q] += $c["score"]; n[it, q]++
}
END {
	if (!long) exit
	printf "item"
	for (j = 1; j <= nq; j++) printf "\t%s", qs[j]
	printf "\n"
	for (i = 1; i <= ni; i++) {
		printf "%s", items[i]
		for (j = 1; j <= nq; j++)
			printf "\t%s", n[items[i], qs[j]] ? sum[items[i], qs[j]] / n[items[i], qs[j]] : "nan"
		printf "\n"
	}
}
