#!/usr/bin/env python3
"""Writes the fuzzers' seed corpora (fuzz/corpus/<target>/): small valid and
near-valid inputs of each format. Standard library only; run from anywhere."""
import os
import struct
import zlib

here = os.path.dirname(os.path.abspath(__file__))


def put(target, name, data):
    d = os.path.join(here, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def grid(rows, cols):
    return [[(5.0 + r + 0.5 * c) if (r * 7 + c * 3) % 5 == 0 else 0.0 for c in range(cols)]
            for r in range(rows)]


def pfm(m, little=True):
    rows, cols = len(m), len(m[0])
    head = "Pf\n%d %d\n%s\n" % (cols, rows, "-1" if little else "1")
    fmt = "<f" if little else ">f"
    body = b"".join(struct.pack(fmt, v) for row in reversed(m) for v in row)
    return head.encode() + body


def npy(m, little=True, third=False):
    rows, cols = len(m), len(m[0])
    shape = "(%d, %d, 1)" % (rows, cols) if third else "(%d, %d)" % (rows, cols)
    header = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (
        "<f4" if little else ">f4", shape)
    header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    fmt = "<f" if little else ">f"
    body = b"".join(struct.pack(fmt, v) for row in m for v in row)
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + body


def png(rows, cols, depth, channels, pixel):
    color = {1: 0, 3: 2, 4: 6}[channels]
    raw = b""
    for r in range(rows):
        raw += b"\x00"
        for c in range(cols):
            for ch in range(channels):
                v = pixel(r, c, ch)
                raw += struct.pack(">H", v) if depth == 16 else bytes([v & 0xff])
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    ihdr = struct.pack(">IIBBBBB", cols, rows, depth, color, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) +
            chunk(b"IEND", b""))


for name, m in [("tiny", grid(2, 3)), ("small", grid(9, 11)), ("one", [[4.5]])]:
    put("fuzz_pfm", name + "-le.pfm", pfm(m))
    put("fuzz_pfm", name + "-be.pfm", pfm(m, False))
    put("fuzz_npy", name + "-le.npy", npy(m))
    put("fuzz_npy", name + "-be3.npy", npy(m, False, True))
    lines = ["# vhx hints rows=%d cols=%d" % (len(m), len(m[0])), "row,col,disparity"]
    lines += ["%d,%d,%g" % (r, c, v) for r, row in enumerate(m) for c, v in enumerate(row) if v > 0]
    put("fuzz_csv", name + ".csv", "\n".join(lines) + "\n")
    put("fuzz_csv", name + "-nosize.csv", "\r\n".join(lines[2:]) + "\r\n")
put("fuzz_pfm", "nan.pfm", b"Pf\n2 1\n-1.0\n" + struct.pack("<ff", float("nan"), -3.0))
put("fuzz_npy", "v2.npy", b"\x93NUMPY\x02\x00" + struct.pack("<I", 118) +
    ("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2), }".ljust(117) + "\n").encode() +
    struct.pack("<ff", 1.0, 2.0))
put("fuzz_png16", "kitti-4x6.png", png(4, 6, 16, 1, lambda r, c, ch: (r * 6 + c) * 256 * 3))
put("fuzz_png16", "zeros-2x2.png", png(2, 2, 16, 1, lambda r, c, ch: 0))
put("fuzz_png16", "eight-bit.png", png(3, 3, 8, 1, lambda r, c, ch: r * 40 + c))
put("fuzz_image", "rgb-5x4.png", png(5, 4, 8, 3, lambda r, c, ch: (r * 50 + c * 30 + ch * 70) % 256))
put("fuzz_image", "rgba-3x3.png", png(3, 3, 8, 4, lambda r, c, ch: 255 if ch == 3 else r * 80))
put("fuzz_image", "grey16-2x3.png", png(2, 3, 16, 1, lambda r, c, ch: r * 1000 + c))
put("fuzz_image", "p6.ppm", b"P6\n3 2\n255\n" + bytes(range(18)))
put("fuzz_image", "p5.pgm", b"P5\n# comment\n4 2\n65535\n" + bytes(range(16)))
put("fuzz_scenes", "two.tsv",
    "# scene\tleft\tright\tgt\tgt_encoding\tnonocc_mask\n"
    "a/teddy\ta/im2.png\ta/im6.png\ta/disp2.png\tpng:4\ta/nonocc.png\n"
    "b/kitti\tb/l.png\tb/r.png\tb/d.png\tpng:256\t-\n")
put("fuzz_scenes", "pfm.tsv", "s\tl.png\tr.png\tgt.pfm\tpfm\n\ns2\t/abs/l.png\tr.png\tgt.npy\tnpy\n")
put("fuzz_args", "expand", "--hints\nh.csv\n--out\no.pfm\n--radius\n20\n--tiles\n8,16")
put("fuzz_args", "flags", "--json\n--density\n5%\n--count\n560\n--in\na\n--in\nb\n--backend\ncuda")
put("fuzz_args", "bad", "--radius\nnan\n--tiles\n8,,x\n--help")


def expand_seed(rows, cols, frames, pad, cells, image=0, gsel=1, radius=7, lsel=2, tiles=(7, 15)):
    """fuzz_expand's input (see its decoder): shape, then hint cells (a byte,
    and a value byte for 200..235), image, colour seed, graph and linear
    options."""
    out = bytearray([2, rows - 1, cols - 1, frames - 1, pad])
    for v in cells:
        out += bytes([0]) if v == 0 else bytes([200, v])
    out += bytes([image]) + struct.pack("<I", 12345) + bytes([gsel, radius, lsel]) + bytes(tiles)
    return bytes(out)


# The spec's worked example: H(2,5) = 10 and H(2,9) = 14 on a 5 x 12 map, R = 8.
cells = [0] * 60
cells[2 * 12 + 5], cells[2 * 12 + 9] = 19, 27
put("fuzz_expand", "spec-example", expand_seed(5, 12, 1, 0, cells))
# Denser stacks with padding, a colour image and 2D order; grey and no gate.
for name, (rows, cols, frames, pad, image, gsel) in {
        "colour-stack": (16, 20, 3, 1, 2, 33), "grey": (12, 9, 2, 2, 1, 16)}.items():
    cells = [((r * 7 + c * 3 + f) % 5 == 0) * (1 + (r * 13 + c * 5) % 60)
             for f in range(frames) for r in range(rows) for c in range(cols)]
    put("fuzz_expand", name, expand_seed(rows, cols, frames, pad, cells, image, gsel, 9, 6, (4, 8)))
