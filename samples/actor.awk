# SPDX-License-Identifier: MIT
# actor.awk - a synthetic actor seen by two sensors, as kpack text: the
# test input of kalign and kfloor (no simulator needed).
#
#   awk -v MODE=two -v N=40 -f actor.awk | kpack -o two.ksk
#
# The actor (15 NiTE joints, foot joints 50 mm above the floor) punches,
# lifts the feet in turn, yaws +-17 degrees and travels over the floor.
# Sensor 0 stands at x = -300, sensor 1 at x = +300, both 1100 mm high on
# the floor y = 0 of the world, aimed at the actor 2300 mm away; their
# poses are in the metadata sensor.N.pose (camera -> world).
# Variables:
#   MODE     two (the two-view stream), one (view 0 alone) or truth (the
#            world skeleton without noise or faults)
#   N        frames (40), at 5 Hz
#   SEED     noise seed (1)
#   NOISE    joint noise in mm (15; 1.7 times that along depth)
#   YAW1     sensor 1's yaw in degrees (-7.43, aimed inward)
#   TRAVEL   plane (x and z), line (x only) or none
#   FOLD     frames (comma list) where view 1 folds the left leg to the hip
#   MISLABEL frames where both feet are labelled in contact
#   LABELS   0: contacts unknown
#   FLOOR    0: no floor plane from the sensor (confidence 0)
function rnd() { S = (16807 * S) % 2147483647; return S / 2147483647 }
function gauss() { return (rnd() + rnd() + rnd() + rnd() - 2) * 1.7320508 }
function qset(q, w, x, y, z) { q[0] = w; q[1] = x; q[2] = y; q[3] = z }
function qmul(r, a, b,   w, x, y, z) {
	w = a[0]*b[0] - a[1]*b[1] - a[2]*b[2] - a[3]*b[3]
	x = a[0]*b[1] + a[1]*b[0] + a[2]*b[3] - a[3]*b[2]
	y = a[0]*b[2] - a[1]*b[3] + a[2]*b[0] + a[3]*b[1]
	z = a[0]*b[3] + a[1]*b[2] - a[2]*b[1] + a[3]*b[0]
	qset(r, w, x, y, z)
}
function qaxis(q, ax, ay, az, deg,   h, s) {
	h = deg * 3.14159265358979 / 360; s = sin(h); qset(q, cos(h), ax*s, ay*s, az*s)
}
# V = rotation of (x, y, z) by Q (CONJ nonzero: by Q*)
function qrot(q, x, y, z, conj,   w, a, b, c, tx, ty, tz) {
	w = q[0]; a = q[1]; b = q[2]; c = q[3]
	if (conj) { a = -a; b = -b; c = -c }
	tx = 2 * (b*z - c*y); ty = 2 * (c*x - a*z); tz = 2 * (a*y - b*x)
	V[0] = x + w*tx + (b*tz - c*ty)
	V[1] = y + w*ty + (c*tx - a*tz)
	V[2] = z + w*tz + (a*ty - b*tx)
}
function pose(i,   s) {
	return sprintf("%.9f %.9f %.9f %.9f %.3f %.3f %.3f", i ? Q1[0] : Q0[0], i ? Q1[1] : Q0[1],
	    i ? Q1[2] : Q0[2], i ? Q1[3] : Q0[3], T[i,0], T[i,1], T[i,2])
}
BEGIN {
	OFS = "\t"; S = SEED ? SEED : 1
	if (N == "") N = 40; if (MODE == "") MODE = "two"; if (YAW1 == "") YAW1 = -7.43
	if (TRAVEL == "") TRAVEL = "plane"; if (NOISE == "") NOISE = 15
	split(FOLD, fl, ","); for (k in fl) fold[fl[k]] = 1
	split(MISLABEL, fl, ","); for (k in fl) mislabel[fl[k]] = 1
	if (LABELS == "") LABELS = 1; if (FLOOR == "") FLOOR = 1
	split("head neck l_shoulder r_shoulder l_elbow r_elbow l_hand r_hand torso l_hip r_hip l_knee r_knee l_foot r_foot", name, " ")
	split("neck torso neck neck l_shoulder r_shoulder l_elbow r_elbow - torso torso l_hip r_hip l_knee r_knee", par, " ")
	split("0 450 0 0 300 0 -180 280 0 180 280 0 -200 20 30 200 20 30 -220 -200 80 220 -200 80 0 0 0 -100 -200 0 100 -200 0 -110 -650 20 110 -650 20 -120 -1050 0 120 -1050 0", bp, " ")
	# sensor 0 at x = -300, sensor 1 at x = +300, both 1100 mm high
	qaxis(a, 0, 1, 0, 7.43); qaxis(b, 1, 0, 0, 5); qmul(Q0, a, b)
	qaxis(a, 0, 1, 0, YAW1); qaxis(b, 1, 0, 0, 8); qmul(c, a, b); qaxis(b, 0, 0, 1, 2); qmul(Q1, c, b)
	T[0,0] = -300; T[0,1] = 1100; T[0,2] = 0; T[1,0] = 300; T[1,1] = 1100; T[1,2] = 0
	nv = MODE == "two" ? 2 : 1
	print "#ksk", "1.0", "skeleton"; print "#space", MODE == "truth" ? "world" : "camera"; print "#rate", "5"
	print "#views", nv; print "#fields", "time,state,conf,floor,labels"
	for (j = 1; j <= 15; j++) print "#joint", name[j], par[j]
	print "#meta", "sensor.0.pose", pose(0); print "#meta", "sensor.1.pose", pose(1)
	for (k = 0; k < N; k++) {
		t = k / 5; ph = 2.2 * t
		rx = TRAVEL == "none" ? 0 : 400 * sin(0.5 * t)
		rz = 2300 + (TRAVEL == "plane" ? 300 * sin(0.37 * t + 1) : 0)
		yaw = 17 * sin(0.6 * t)
		liftl = 150 * sin(ph); liftr = -liftl
		if (liftl < 0) liftl = 0; if (liftr < 0) liftr = 0
		cl = liftl > 0 ? 0 : 1; cr = liftr > 0 ? 0 : 1
		if (k in mislabel) cl = cr = 1
		if (!LABELS) cl = cr = -1
		line = k "\t0\t" (k * 200000) "\t" (k * 200000 + 1000) "\t" cl "\t" cr "\tnan"
		qaxis(qy, 0, 1, 0, yaw)
		for (j = 1; j <= 15; j++) {
			x = bp[3*j-2]; y = bp[3*j-1]; z = bp[3*j]
			if (name[j] == "l_hand") z -= 250 * sin(ph)
			if (name[j] == "r_hand") z += 250 * sin(ph)
			if (name[j] == "l_elbow") z -= 100 * sin(ph)
			if (name[j] == "r_elbow") z += 100 * sin(ph)
			if (name[j] == "l_foot") y += liftl
			if (name[j] == "r_foot") y += liftr
			if (name[j] == "l_knee") { y += liftl / 2; z -= liftl / 2 }
			if (name[j] == "r_knee") { y += liftr / 2; z -= liftr / 2 }
			qrot(qy, x, y, z, 0)
			W[j,0] = V[0] + rx; W[j,1] = V[1] + 1100; W[j,2] = -V[2] + rz
		}
		for (v = 0; v < nv; v++) {
			cam = MODE == "two" ? v : 0
			line = line "\t2\t1"
			for (j = 1; j <= 15; j++) {
				wx = W[j,0]; wy = W[j,1]; wz = W[j,2]
				if (MODE == "two" && v == 1 && (k in fold) && (name[j] == "l_foot" || name[j] == "l_knee")) {
					wx = W[10,0] + 40; wy = W[10,1] - 60; wz = W[10,2] - 80
				}
				if (MODE == "truth") { V[0] = wx; V[1] = wy; V[2] = wz }
				else if (cam) qrot(Q1, wx - T[1,0], wy - T[1,1], wz - T[1,2], 1)
				else qrot(Q0, wx - T[0,0], wy - T[0,1], wz - T[0,2], 1)
				if (MODE != "truth") { V[0] += NOISE * gauss(); V[1] += NOISE * gauss(); V[2] += 1.7 * NOISE * gauss() }
				line = line sprintf("\t%.3f\t%.3f\t%.3f", V[0], V[1], V[2])
			}
			for (j = 1; j <= 15; j++) line = line sprintf("\t%.3f", 0.6 + 0.4 * rnd())
			line = line "\t0.8"
			# the sensor's floor: the true plane with its normal tipped by about 1.5 degrees
			if (cam) qrot(Q1, 0, 1, 0, 1); else qrot(Q0, 0, 1, 0, 1)
			nx = V[0] + 0.02; ny = V[1]; nz = V[2] + 0.015
			nn = sqrt(nx*nx + ny*ny + nz*nz)
			line = line sprintf("\t%.6f\t%.6f\t%.6f\t%.3f\t%s", nx/nn, ny/nn, nz/nn, T[cam,1] + 12, FLOOR ? "0.7" : "0")
		}
		print line
	}
}
