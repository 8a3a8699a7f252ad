#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Reference foot contacts of a BVH take, from its full optical skeleton.

usage: kcontact-ref.py BVH MM_PER_UNIT

Independent of kskel (its own BVH reader and forward kinematics, numpy):
prints one line per frame, "frame left right" with 1 for contact.  A foot
is in contact when its ankle or its toe joint is both low and slow:

  low   within 40 mm of that joint's own standing level, the 2nd
        percentile of its height over the take (where the joint sits
        when the foot is flat on the floor: ankles and toes differ)
  slow  horizontal speed below 0.4 m/s towards the frame before or the
        frame after (at least one frame, 33 ms or less, away), so that a
        foot is slow from the frame it lands on to the frame it leaves
        from: a central difference would add the flight before a
        touchdown to the frame of the touchdown (the Bandai run's right
        foot, at its lowest from frame 9 on and 0.29 m/s to frame 10,
        had 0.51 m/s over frames 8 to 10)

then a median filter over the frames within 67 ms each side removes
one-frame flickers.  These are the usual height-and-speed rules of
motion-capture tools (AI4Animation, Motion-Matching), fixed here before
the classifier was measured against them.
"""
import sys

import numpy as np

FEET = {
    "l": (("foot_l", "leftfoot", "leftankle"), ("toes_l", "lefttoe", "lefttoebase", "lefttoes")),
    "r": (("foot_r", "rightfoot", "rightankle"), ("toes_r", "righttoe", "righttoebase", "righttoes")),
}


def rot(axis, deg):
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    n = len(a)
    m = np.zeros((n, 3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    m[:, i, i] = 1
    m[:, j, j] = c
    m[:, k, k] = c
    m[:, j, k] = -s
    m[:, k, j] = s
    return m


def read_bvh(path):
    tok = open(path, encoding="latin-1").read().split()
    joints = []  # name, parent, offset, channels
    stack, i = [], 0
    while tok[i] != "MOTION":
        t = tok[i]
        if t in ("ROOT", "JOINT"):
            joints.append([tok[i + 1], stack[-1] if stack else -1, None, []])
            cur = len(joints) - 1
            i += 2
        elif t == "End":
            joints.append([None, stack[-1], None, []])
            cur = len(joints) - 1
            i += 2
        elif t == "{":
            stack.append(cur)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[cur][2] = np.array([float(x) for x in tok[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tok[i + 1])
            joints[cur][3] = tok[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    i += 1
    assert tok[i] == "Frames:"
    i += 2
    assert tok[i] == "Frame" and tok[i + 1] == "Time:"
    dt = float(tok[i + 2])
    i += 3
    nch = sum(len(j[3]) for j in joints)
    vals = np.array([float(x) for x in tok[i:]])
    nf = len(vals) // nch
    return joints, dt, vals[:nf * nch].reshape(nf, nch)


def forward(joints, data):
    nf = data.shape[0]
    R, P = [], []
    col = 0
    for name, parent, off, ch in joints:
        local_r = np.tile(np.eye(3), (nf, 1, 1))
        local_t = np.tile(off, (nf, 1))
        pos = {}
        for c in ch:
            v = data[:, col]
            col += 1
            if c.endswith("position"):
                pos[c[0]] = v
            else:
                local_r = local_r @ rot(c[0], v)
        if pos:  # position channels replace the offset
            local_t = np.stack([pos.get(a, local_t[:, "XYZ".index(a)]) for a in "XYZ"], 1)
        if parent < 0:
            R.append(local_r)
            P.append(local_t)
        else:
            R.append(R[parent] @ local_r)
            P.append(P[parent] + np.einsum("nij,nj->ni", R[parent], local_t))
    return np.stack(P, 1)


def main():
    path, scale = sys.argv[1], float(sys.argv[2])
    joints, dt, data = read_bvh(path)
    pos = forward(joints, data) * scale
    names = [(j[0] or "").lower() for j in joints]
    nf = pos.shape[0]
    span = max(1, int(round(0.0333 / dt)))
    med = max(1, int(round(0.0667 / dt)))
    out = []
    for side in "lr":
        down = np.zeros(nf, bool)
        for cands in FEET[side]:
            ji = next(names.index(c) for c in cands if c in names)
            p = pos[:, ji]
            h = p[:, 1]
            low = h < np.percentile(h, 2) + 40
            k = np.arange(nf)
            speed = np.full(nf, np.inf)
            for a, b in ((np.clip(k - span, 0, nf - 1), k), (k, np.clip(k + span, 0, nf - 1))):
                d = np.hypot(p[b, 0] - p[a, 0], p[b, 2] - p[a, 2])
                v = np.where(b > a, d / np.maximum((b - a) * dt, dt) / 1000, np.inf)  # m/s
                speed = np.minimum(speed, v)
            down |= low & (speed < 0.4)
        f = np.array([np.median(down[max(0, k - med):k + med + 1]) >= 0.5 for k in range(nf)])
        out.append(f.astype(int))
    for k in range(nf):
        print(k, out[0][k], out[1][k])


main()
