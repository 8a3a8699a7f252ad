# kplot: long-term metrics over epochs of log.tsv; the image goes to standard output
set terminal svg size 640,480 noenhanced font 'sans,12' background '#ffffff'
set encoding utf8
set grid
set xrange [2:]
set logscale y
$log << EOD
1 900 1000 1200
2 700 800 NaN
3 600 650 700
4 500 520 560
EOD
set title 'bme over epochs, by duration'
set xlabel 'epoch'
set ylabel 'bme (mm2)'
set key top right box opaque
plot $log using 1:2 with lines lw 2 title '5s', \
     $log using 1:3 with lines lw 2 title '10s', \
     $log using 1:4 with lines lw 2 title '20s'
