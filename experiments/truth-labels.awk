# truth-labels.awk - the true foot contacts of a simulated take as a
# klabel(1) label file: kdump TRUTH.ksk | awk -f truth-labels.awk
# (TRUTH.ksk from kcap --sim --truth; columns 1 index, 5 and 6 the left
# and right contact).  klabel -l then puts them on the sensor streams, as
# a person labelling the take frame by frame would (thesis 6.3).
/^#/ { next }
{
	for (f = 0; f < 2; f++) {
		c = $(5 + f)
		if (c == 1 && !on[f]) { on[f] = 1; start[f] = $1 }
		if (c != 1 && on[f]) { on[f] = 0; r[f] = r[f] " " start[f] "-" last }
	}
	if (first == "")
		first = $1
	last = $1
}
END {
	for (f = 0; f < 2; f++)
		if (on[f])
			r[f] = r[f] " " start[f] "-" last
	print "frames " first "-" last
	print "left" r[0]
	print "right" r[1]
}
