#!/usr/bin/env python3
"""pngdiff A.png B.png: pixels that differ and by how many 8-bit levels (RGB8 PNGs)."""
import sys, zlib, struct
def read(path):
    data = open(path, 'rb').read()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    pos, idat, w = 8, b'', None
    while pos < len(data):
        n, kind = struct.unpack('>I4s', data[pos:pos+8]); body = data[pos+8:pos+8+n]; pos += 12 + n
        if kind == b'IHDR':
            w, h, depth, ctype = struct.unpack('>IIBB', body[:10]); assert depth == 8 and ctype == 2
        elif kind == b'IDAT': idat += body
    raw, bpp, stride = zlib.decompress(idat), 3, w * 3
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(h):
        f, line = raw[i], bytearray(raw[i+1:i+1+stride]); i += 1 + stride
        for x in range(stride):
            a = line[x-bpp] if x >= bpp else 0; b = prev[x]; c = prev[x-bpp] if x >= bpp else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c; pa, pb, pc = abs(p-a), abs(p-b), abs(p-c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line)); prev = line
    return w, h, b''.join(rows)
(w1, h1, a), (w2, h2, b) = read(sys.argv[1]), read(sys.argv[2])
assert (w1, h1) == (w2, h2)
diff = [abs(x - y) for x, y in zip(a, b)]
px = sum(1 for i in range(0, len(diff), 3) if max(diff[i:i+3]) > 0)
print(f"{px} of {w1*h1} pixels differ; largest {max(diff)} levels; mean |d| {sum(diff)/len(diff):.4f}")
