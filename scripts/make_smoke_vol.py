#!/usr/bin/env python3
"""Writes scenes/media/smoke.vol, the density grid of scenes/smoke-box.toml: a rising plume
of smoke in a 16 x 24 x 16 grid (Mitsuba's .vol format, see docs/scene-format.md), made
from a few Gaussian puffs and a deterministic hash noise, so the file is the same on every
run. Pure Python: `python3 scripts/make_smoke_vol.py`."""

import math
import os
import struct

NX, NY, NZ = 16, 24, 16
# The bottom lies just above the floor (y = 0): coplanar faces would fight.
BOX = ((-0.5, 0.002, -0.5), (0.5, 1.5, 0.5))
# (x, y, z) centre in [0, 1]^3 of the box, radius, peak density
PUFFS = [
    (0.5, 0.12, 0.5, 0.18, 1.0),
    (0.55, 0.35, 0.45, 0.20, 0.9),
    (0.42, 0.58, 0.55, 0.22, 0.8),
    (0.58, 0.80, 0.50, 0.20, 0.6),
]


def noise(i, j, k):
    """A hash of the voxel in [0, 1)."""
    h = (i * 73856093) ^ (j * 19349663) ^ (k * 83492791)
    h = (h ^ (h >> 13)) * 1274126177 & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFF) / 65536.0


def density(i, j, k):
    x, y, z = (i + 0.5) / NX, (j + 0.5) / NY, (k + 0.5) / NZ
    d = 0.0
    for cx, cy, cz, r, peak in PUFFS:
        # The box is 1.5 tall: distances in box units, y scaled to match x and z.
        dist2 = (x - cx) ** 2 + ((y - cy) * 1.5) ** 2 + (z - cz) ** 2
        d += peak * math.exp(-dist2 / (2 * r * r))
    return min(d, 1.5) * (0.6 + 0.8 * noise(i, j, k))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(here, "..", "scenes", "media", "smoke.vol")
    values = [density(i, j, k) for k in range(NZ) for j in range(NY) for i in range(NX)]
    with open(out, "wb") as f:
        f.write(b"VOL" + bytes([3]) + struct.pack("<5i", 1, NX, NY, NZ, 1))
        f.write(struct.pack("<6f", *BOX[0], *BOX[1]))
        f.write(struct.pack(f"<{len(values)}f", *values))
    print(f"{out}: {NX} x {NY} x {NZ}, max {max(values):.3f}, mean {sum(values) / len(values):.3f}")


if __name__ == "__main__":
    main()
