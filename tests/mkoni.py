#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""mkoni.py - write a small OpenNI2 .oni recording of one depth stream.

OpenNI2's own recorder (oniCreateRecorder) can record from the only device
a test can create, the Dummy device, but OniFile will not play the result:
Dummy's depth stream has no cropping property, so the recording lacks the
"xnCropping" record, and OniFile's PlayerStream drops every frame when
that property is missing (OpenNI2 Source/Drivers/OniFile/PlayerStream.cpp,
OnNewDataCallback).  So this script writes the records OniFile reads, in
the order and layout of a Dummy recording made with OpenNI2 2.2's
recorder, plus the xnCropping property, with the uncompressed codec:

  file header   "NI10", version 1.0.1.0, max timestamp, max node id
  record        u32 magic "NIR\\0", type, node id, fields size, payload
                size, u64 undo position; then fields, then payload
  13 node added   name "Depth", node type 2 (depth), codec "NONE",
                  frames, min and max timestamp, seek table position
  3  int props    oniRequiredFrameSize, xnIsGenerating, xnDeviceMaxDepth,
                  xnSupportedMapOutputModesCount, xnPixelFormat (16-bit
                  grey), oniPixelFormat (100, depth in mm)
  6  general      xnSupportedMapOutputModes, xnMapOutputMode (x, y, fps),
                  xnSupportedPixelFormats, xnCropping (disabled)
  9  state ready, 8 data begin, 10 new data per frame (timestamp, frame
                  number; the raw 16-bit depth as payload; undo = the
                  previous frame's record), 7 node removed, 14 seek table
                  (a zero entry, then timestamp, configuration 0 and
                  position per frame), 11 end

Each frame's depth is constant: 1000 + its number, so a reader can tell
frames apart.  Frames are 1/FPS apart from timestamp 0 (OniFile rebases
to the start anyway).  All little-endian, as on x86-64.

usage: mkoni.py OUT.oni FRAMES [WIDTH HEIGHT [FPS]]
"""
import struct
import sys

MAGIC = 0x0052494e              # "NIR\0"


def record(rtype, node, fields, payload=b"", undo=0):
    return struct.pack("<IIIIIQ", MAGIC, rtype, node, 28 + len(fields),
                       len(payload), undo) + fields + payload


def cstr(s):
    b = s.encode() + b"\0"
    return struct.pack("<I", len(b)) + b


def int_prop(name, value):
    return record(3, 1, cstr(name) + struct.pack("<IQ", 8, value))


def gen_prop(name, data):
    return record(6, 1, cstr(name) + struct.pack("<I", len(data)) + data)


def main():
    if len(sys.argv) not in (3, 5, 6):
        sys.exit(__doc__.strip().splitlines()[-1])
    out, frames = sys.argv[1], int(sys.argv[2])
    w, h = (int(sys.argv[3]), int(sys.argv[4])) if len(sys.argv) >= 5 else (16, 12)
    fps = int(sys.argv[5]) if len(sys.argv) == 6 else 30
    if not (1 <= frames <= 100000 and 1 <= w <= 640 and 1 <= h <= 480 and 1 <= fps <= 120):
        sys.exit("mkoni.py: frames 1..100000, size up to 640x480, fps 1..120")
    step = 1000000 // fps
    maxts = (frames - 1) * step
    size = w * h * 2

    def node_added(seek_pos):
        return record(13, 1, cstr("Depth") + struct.pack(
            "<I4sIQQQ", 2, b"NONE", frames, 0, maxts, seek_pos))

    head = struct.pack("<4sBBHIQI", b"NI10", 1, 0, 1, 0, 0xffffffffffffffff, 1)
    body = bytearray()
    body += node_added(0)       # rewritten below, same size
    body += int_prop("oniRequiredFrameSize", size)
    body += int_prop("xnIsGenerating", 1)
    body += int_prop("xnDeviceMaxDepth", 10000)
    body += int_prop("xnSupportedMapOutputModesCount", 1)
    mode = struct.pack("<III", w, h, fps)
    body += gen_prop("xnSupportedMapOutputModes", mode)
    body += gen_prop("xnMapOutputMode", mode)
    body += gen_prop("xnSupportedPixelFormats", struct.pack("<I", 8))
    body += int_prop("xnPixelFormat", 4)
    body += int_prop("oniPixelFormat", 100)
    body += gen_prop("xnCropping", struct.pack("<iHHHH", 0, 0, 0, w, h))
    body += record(9, 1, b"")
    body += record(8, 1, struct.pack("<IQ", 0xffffffff, 0xffffffffffffffff))
    pos = []
    prev = 0
    for k in range(frames):
        p = len(head) + len(body)
        pos.append(p)
        depth = struct.pack("<H", 1000 + k % 60000) * (w * h)
        body += record(10, 1, struct.pack("<QI", k * step, k + 1), depth, prev)
        prev = p
    body += record(7, 1, b"", undo=len(head))
    seek_pos = len(head) + len(body)
    table = struct.pack("<QIQ", 0, 0, 0) + b"".join(
        struct.pack("<QIQ", k * step, 0, p) for k, p in enumerate(pos))
    body += record(14, 1, b"", table)
    body += record(11, 0, b"")
    na = node_added(seek_pos)
    body[0:len(na)] = na
    with open(out, "wb") as f:
        f.write(head + bytes(body))


main()
