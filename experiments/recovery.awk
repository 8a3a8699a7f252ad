# recovery.awk - one table of a movement's kmetric --recovery rows.
# Input lines: "FILE SIZE", one per push size; each FILE is a recovery
# table (header and one row).  Output: name, movement (MV), push_size and
# the table's other columns, the header once.
BEGIN { OFS = "\t" }
{
	f = $1; s = $2; n = 0
	while ((getline line < f) > 0) {
		split(line, c, "\t")
		rest = substr(line, length(c[1]) + 2)
		if (n++ == 0) {
			if (!h++)
				print "name", "movement", "push_size", rest
		} else
			print c[1], mv, s, rest
	}
	close(f)
}
