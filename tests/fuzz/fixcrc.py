#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# fixcrc.py FILE... - recompute the prologue and chunk CRCs of KSK streams
# in place.  The fuzzers run libksk without CRC checks (KSK_FUZZ_NO_CRC),
# so the inputs they find carry stale CRCs; fixed, they reach the same
# decoders when tests/fuzz.test replays them through the checked build.
import struct, sys, zlib

for path in sys.argv[1:]:
    b = bytearray(open(path, 'rb').read())
    if len(b) < 20 or not b.startswith(b'\x89KSK'):
        continue
    struct.pack_into('<I', b, 16, zlib.crc32(bytes(b[:16])))
    o = 20
    while o + 12 <= len(b):
        n = struct.unpack_from('<I', b, o + 4)[0]
        if o + 12 + n > len(b):
            break
        struct.pack_into('<I', b, o + 8 + n, zlib.crc32(bytes(b[o:o + 8 + n])))
        o += 12 + n
    open(path, 'wb').write(b)
