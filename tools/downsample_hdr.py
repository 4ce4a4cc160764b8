#!/usr/bin/env python3
"""Area-average a Radiance .hdr (RLE) latitude-longitude map by an integer factor and write
it as a little-endian PFM, standard library only. Used for scenes/assets/esplanade-64x32.pfm:

    python3 tools/downsample_hdr.py ../shared/scenes/hdri-royal-esplanade-1k/royal_esplanade_1k.hdr \
        16 scenes/assets/esplanade-64x32.pfm

(Royal Esplanade by Poly Haven, CC0.) Each output pixel is the plain mean of its factor x
factor input pixels, so the map's total power is kept.
"""
import struct
import sys


def read_hdr(path):
    data = open(path, "rb").read()
    pos = 0
    w = h = None
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("ascii", "replace")
        pos = end + 1
        if line.startswith("-Y "):
            parts = line.split()
            h, w = int(parts[1]), int(parts[3])
            break
    rows = []
    for _ in range(h):
        if data[pos] != 2 or data[pos + 1] != 2:
            raise SystemExit("only new-style RLE scanlines are supported")
        pos += 4
        chans = []
        for _c in range(4):
            out = bytearray()
            while len(out) < w:
                n = data[pos]
                pos += 1
                if n > 128:
                    out += bytes([data[pos]]) * (n - 128)
                    pos += 1
                else:
                    out += data[pos:pos + n]
                    pos += n
            chans.append(out)
        row = []
        for x in range(w):
            e = chans[3][x]
            s = 0.0 if e == 0 else 2.0 ** (e - 136)
            row.append(((chans[0][x] + 0.5) * s if e else 0.0, (chans[1][x] + 0.5) * s if e else 0.0,
                        (chans[2][x] + 0.5) * s if e else 0.0))
        rows.append(row)
    return w, h, rows


def main():
    src, k, dst = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    w, h, rows = read_hdr(src)
    ow, oh = w // k, h // k
    out = []
    for oy in range(oh):
        for ox in range(ow):
            acc = [0.0, 0.0, 0.0]
            for y in range(oy * k, oy * k + k):
                for x in range(ox * k, ox * k + k):
                    p = rows[y][x]
                    for c in range(3):
                        acc[c] += p[c]
            out.append([a / (k * k) for a in acc])
    with open(dst, "wb") as f:
        f.write(b"PF\n%d %d\n-1.0\n" % (ow, oh))
        # PFM rows run bottom to top.
        for oy in reversed(range(oh)):
            for ox in range(ow):
                f.write(struct.pack("<3f", *out[oy * ow + ox]))


if __name__ == "__main__":
    main()
