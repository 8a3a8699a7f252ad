# skel.awk - a NiTE skeleton stream as kdump text, for the kmetric tests.
#   awk -v n=FRAMES -v rate=HZ -v mode=MODE [-v d=MM] [-v seed=S] -f skel.awk
# MODE still: a standing pose, both feet in contact; slide: the same moved
# d mm along +X per frame (rigid); walk: arms swinging about the shoulders
# and legs lifting in turn about the hips (rigid bones, a planted foot does
# not move), a 2 s cycle whose arm amplitude grows slowly so that no two
# windows are alike; frozen: the first walk pose repeated; jitter: walk
# plus uniform noise of +-d mm on every coordinate.  Optional edit: joint
# ej (1-based), axis ea (1..3) of frame ef moved by ed mm; slide also by
# dy and dz mm along +Y and +Z per frame; grow: the head raised by grow mm
# in every frame but the first (the head-neck bone that much longer).
function joint(name, parent) { print "#joint\t" name "\t" parent }
# Park and Miller's minimal standard generator: the same numbers in every
# awk (exact in double precision), unlike rand().
function urand() { SEED = (SEED * 16807) % 2147483647; return SEED / 2147483647 }
function rot(cy, cz, y, z, a,   c, s) {
	c = cos(a); s = sin(a)
	RY = cy + (y - cy) * c - (z - cz) * s; RZ = cz + (y - cy) * s + (z - cz) * c
}
BEGIN {
	SEED = seed + 1
	print "#ksk\t1.0\tskeleton"; print "#space\t" (space == "" ? "world" : space)
	print "#rate\t" rate; print "#views\t1"; print "#fields\tlabels"
	joint("head", "neck"); joint("neck", "torso"); joint("l_shoulder", "neck")
	joint("r_shoulder", "neck"); joint("l_elbow", "l_shoulder"); joint("r_elbow", "r_shoulder")
	joint("l_hand", "l_elbow"); joint("r_hand", "r_elbow"); joint("torso", "-")
	joint("l_hip", "torso"); joint("r_hip", "torso"); joint("l_knee", "l_hip")
	joint("r_knee", "r_hip"); joint("l_foot", "l_knee"); joint("r_foot", "r_knee")
	split("0 0 180 -180 200 -200 210 -210 0 100 -100 100 -100 100 -100", X0, " ")
	split("600 400 380 380 100 100 -150 -150 0 -150 -150 -560 -560 -960 -970", Y0, " ")
	pi = atan2(0, -1)
	for (k = 0; k < n; k++) {
		for (j = 1; j <= 15; j++) { X[j] = X0[j]; Y[j] = Y0[j] + 1000; Z[j] = 2000 }
		cl = 1; cr = 1
		if (mode == "walk" || mode == "frozen" || mode == "jitter") {
			s = mode == "frozen" ? 0 : sin(pi * k / rate)
			amp = 0.5 + 0.2 * k / n
			for (j = 5; j <= 8; j++) {
				sh = (j % 2) ? 3 : 4; a = (j % 2 ? 1 : -1) * amp * s
				rot(Y[sh], Z[sh], Y[j], Z[j], a); Y[j] = RY; Z[j] = RZ
			}
			bl = s > 0 ? 0.4 * s : 0; br = s < 0 ? -0.4 * s : 0
			for (j = 12; j <= 15; j++) {
				hp = (j % 2) ? 11 : 10; b = (j % 2) ? br : bl
				rot(Y[hp], Z[hp], Y[j], Z[j], b); Y[j] = RY; Z[j] = RZ
			}
			cl = bl > 0 ? 0 : 1; cr = br > 0 ? 0 : 1
		}
		for (j = 1; j <= 15; j++) {
			if (mode == "slide") {
				X[j] += d * k; Y[j] += dy * k; Z[j] += dz * k
			}
			if (mode == "jitter") {
				X[j] += d * (2 * urand() - 1); Y[j] += d * (2 * urand() - 1)
				Z[j] += d * (2 * urand() - 1)
			}
		}
		if (k > 0 && grow > 0)
			Y[1] += grow	# the head, so the vertical head-neck bone
		if (k == ef && ej > 0) {
			if (ea == 1) X[ej] += ed; else if (ea == 2) Y[ej] += ed; else Z[ej] += ed
		}
		line = (k + first) "\t0\t" cl "\t" cr "\tnan"
		for (j = 1; j <= 15; j++)
			line = line sprintf("\t%.4f\t%.4f\t%.4f", X[j], Y[j], Z[j])
		print line
	}
}
