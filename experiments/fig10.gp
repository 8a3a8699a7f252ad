# fig10.gp - Figures 10.1-10.3: one question's mean score per movement,
# from a wide score table (key column, then one column per question).
#   gnuplot -e "in='scores.tsv'; col='sim'; title='...'; out='fig.png'" fig10.gp
set terminal pngcairo size 800,500
set output out
set datafile separator "\t"
set datafile commentschars "#"
set style data histograms
set style fill solid 0.6 border -1
set boxwidth 0.7
set yrange [0:10]
set ylabel "mean score (1-10)"
set title title
set key off
set xtics rotate by -20
plot in using col:xtic(1) title columnhead
