# fig10-survey.gp - Figures 10.1-10.3 of the thesis from a ksurvey export: the
# distribution of one question's scores per item, a box (quartiles,
# median, whiskers to 1.5 IQR, ratings beyond them as dots) per item.
#
#   gnuplot -e "in='scores.tsv'; q='sim'; out='fig10-1.png'; label='...'" fig10-survey.gp
#
# IN is `ksurvey export` (columns item, question, rater, score); the items
# are sorted by key, as the export is.
if (!exists("label")) label = q
set terminal pngcairo size 1200,600 font ",10"
set output out
set title label
set datafile separator "\t"
set style data boxplot
set style boxplot outliers pointtype 7 sorted
set pointsize 0.5
set style fill solid 0.3 border -1
set boxwidth 0.5
set ylabel "score"
set yrange [0.5:10.5]
set ytics 1
set xtics rotate by -45 nomirror
set grid ytics
unset key
# Only the question's rows, header and comments dropped.
data = sprintf("< awk -F '\t' -v q='%s' '$2 == q' '%s'", q, in)
plot data using (1):4:(0.5):1 lc rgb "#3060c0"
