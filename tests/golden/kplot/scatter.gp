# kplot: scatter plot of metrics.tsv; the image goes to standard output
set terminal pngcairo size 800,600 noenhanced font 'sans,10' background '#ffffff'
set encoding utf8
set grid
$points << EOD
668 8.25 "LR PUNCH"
825 7.5 "LR STEP"
89 8 "LLRR STEP"
6708 6 "LLR PUNCH 1"
4858 5.65 "LLR PUNCH 2"
EOD
set title 'sim against BME: Pearson -0.92, Spearman -0.80, n = 5'
set xlabel 'BME'
set ylabel 'sim'
set key bottom left box opaque
set offsets graph 0.08, graph 0.08, graph 0.12, graph 0.12
plot $points using 1:2 with points pt 7 ps 1.5 lc rgb '#1f77b4' title 'items', \
     $points using 1:2:3 with labels offset char 0,1 notitle, \
     8.0509400323063023 + -0.00036923487690382659 * x with lines lw 2 lc rgb '#d62728' title 'y = 8.051 - 0.0003692 x'
