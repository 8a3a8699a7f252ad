# kplot: metrics over epochs of log.tsv; the image goes to standard output
set terminal pngcairo size 800,600 noenhanced font 'sans,10' background '#ffffff'
set encoding utf8
set grid
$log << EOD
1 2.5 2.75
2 1.25 1.5
3 0.5 0.75
4 0.25 0.5
EOD
set title 'metrics over epochs'
set xlabel 'epoch'
set key top right box opaque
plot $log using 1:2 with lines lw 2 title 'loss', \
     $log using 1:3 with lines lw 2 title 'val_loss'
