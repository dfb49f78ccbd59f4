#!/usr/bin/env python3
"""Writes scenes/textures/bricks-normal.png: a tangent-space normal map of a brick wall
(4 courses of 2 bricks, each course offset by half a brick, bevelled edges, mortar
grooves), 256 x 256, red along +u, green towards the image's top, blue out of the wall
(the glTF convention caustic reads). Pure Python (zlib), no dependencies:

    python3 scripts/brick-normal-map.py [OUT.png]
"""
import math
import struct
import sys
import zlib

SIZE = 256
COURSES, BRICKS = 4, 2
MORTAR = 5.0  # half the joint's width, texels
BEVEL = 9.0  # width of the rounded edge, texels
DEPTH = 6.0  # height of a brick above the mortar, texels


def height(x, y):
    """Height of the wall at texel (x, y), wrapping (the tile repeats)."""
    course_h = SIZE / COURSES
    brick_w = SIZE / BRICKS
    row = math.floor(y / course_h)
    shift = brick_w / 2 if row % 2 else 0.0
    fy = y - row * course_h
    fx = (x + shift) % brick_w
    # Distance to the nearest joint, less the mortar's half width.
    d = min(fx, brick_w - fx, fy, course_h - fy) - MORTAR
    if d <= 0:
        return 0.0
    t = min(d / BEVEL, 1.0)
    return DEPTH * math.sin(t * math.pi / 2)  # a rounded edge


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "scenes/textures/bricks-normal.png"
    rows = []
    for j in range(SIZE):
        row = bytearray([0])  # filter type: none
        for i in range(SIZE):
            x, y = i + 0.5, j + 0.5
            dhdx = (height(x + 0.5, y) - height(x - 0.5, y)) / 1.0
            dhdy = (height(x, y + 0.5) - height(x, y - 0.5)) / 1.0
            # Image y grows downwards; the map's green points up (towards decreasing y).
            n = (-dhdx, dhdy, 1.0)
            length = math.sqrt(sum(c * c for c in n))
            row += bytes(round((c / length * 0.5 + 0.5) * 255) for c in n)
        rows.append(bytes(row))
    raw = zlib.compress(b"".join(rows), 9)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", SIZE, SIZE, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", raw) + chunk(b"IEND", b"")
    with open(out, "wb") as f:
        f.write(png)
    print(f"{out}: {len(png)} bytes")


if __name__ == "__main__":
    main()
