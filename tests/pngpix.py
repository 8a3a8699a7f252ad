# SPDX-License-Identifier: MIT
# pngpix.py - an independent PNG reader for the picture tests (zlib and
# the PNG filters by hand, every chunk's CRC checked), and the measures
# they compare:
#
#   pngpix.py size FILE                 "W H"
#   pngpix.py diff GOLDEN FILE TOL      "NBAD MEANABS": pixels with a channel
#                                       more than TOL apart, mean |difference|
#                                       per channel (sizes must match)
#   pngpix.py count FILE CLASS P N      pixels of CLASS in panel P of N
#                                       (equal widths, from the left)
#   pngpix.py centre FILE CLASS P N     mean x of those pixels, in pixels
#
# CLASS: blue (the first stream), body (any of its shades), light (its right side, drawn lighter),
# orange (the second stream), red (contact discs), shadow (mid grey).
import struct
import sys
import zlib


def decode(path):
    d = open(path, "rb").read()
    assert d[:8] == b"\x89PNG\r\n\x1a\n", "signature"
    i, idat, ihdr = 8, b"", None
    while i < len(d):
        n, = struct.unpack(">I", d[i:i + 4])
        t = d[i + 4:i + 8]
        body = d[i + 8:i + 8 + n]
        crc, = struct.unpack(">I", d[i + 8 + n:i + 12 + n])
        assert zlib.crc32(t + body) & 0xffffffff == crc, "crc of %r" % t
        if t == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        if t == b"IDAT":
            idat += body
        i += 12 + n
        if t == b"IEND":
            break
    w, h, depth, ctype = ihdr[:4]
    assert depth == 8 and ctype in (2, 6)
    bpp = 3 if ctype == 2 else 4
    raw = zlib.decompress(idat)
    stride = w * bpp
    assert len(raw) == h * (stride + 1), "image size"
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
            else:
                assert f == 0, "filter"
        rows.append([tuple(line[x * bpp:x * bpp + 3]) for x in range(w)])
        prev = line
    return w, h, rows


def is_class(name, px):
    r, g, b = px
    if name == "blue":
        return b > r + 80 and b > g + 40 and r < 90
    if name == "body":
        return b > r + 30 and b > g + 20
    if name == "light":
        return b > r + 40 and r >= 90 and b > 150
    if name == "orange":
        return r > b + 120 and g > b + 40
    if name == "red":
        return r > 180 and g < 60 and b < 60
    if name == "shadow":
        return max(r, g, b) - min(r, g, b) < 14 and 110 <= r <= 185
    raise SystemExit("unknown class " + name)


def pixels(path, name, panel, npanels):
    w, h, rows = decode(path)
    x0, x1 = w * panel // npanels, w * (panel + 1) // npanels
    for y in range(h):
        for x in range(x0, x1):
            if is_class(name, rows[y][x]):
                yield x, y


cmd = sys.argv[1]
if cmd == "size":
    w, h, _ = decode(sys.argv[2])
    print(w, h)
elif cmd == "diff":
    wa, ha, a = decode(sys.argv[2])
    wb, hb, b = decode(sys.argv[3])
    tol = int(sys.argv[4])
    if (wa, ha) != (wb, hb):
        print("size %dx%d, golden %dx%d" % (wb, hb, wa, ha))
        sys.exit(0)
    bad, tot = 0, 0
    for y in range(ha):
        for x in range(wa):
            d = [abs(a[y][x][k] - b[y][x][k]) for k in range(3)]
            tot += sum(d)
            bad += max(d) > tol
    print(bad, "%.3f" % (tot / (3.0 * wa * ha)))
elif cmd in ("count", "centre"):
    pts = list(pixels(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])))
    if cmd == "count":
        print(len(pts))
    else:
        print("%.2f" % (sum(p[0] for p in pts) / len(pts)) if pts else "nan")
else:
    raise SystemExit("usage: pngpix.py size|diff|count|centre ...")
