# kplot: metrics over epochs of kl.tsv; the image goes to standard output
set terminal pngcairo size 800,600 noenhanced font 'sans,10' background '#ffffff'
set encoding utf8
set grid
$log1 << EOD
100 10
200 8
300 6
EOD
$log2 << EOD
100 30
200 20
300 12
EOD
set title 'metrics over epochs'
set xlabel 'epoch'
set ylabel 'bme_mm2'
set key top right box opaque
plot $log1 using 1:2 with lines lw 2 title 'window_s 5', \
     $log2 using 1:2 with lines lw 2 title 'window_s 20'
