#!/usr/bin/env python3
"""Writes OpenVDB files to check caustic's .vdb reader against the real library
(Debian's `python3-openvdb`, the OpenVDB library's own Python binding:
`apt-get install -y python3-openvdb`, then `/usr/bin/python3 scripts/make_vdb.py [OUT]`,
default OUT = target/vdb). Every value is exact in binary, so a reader must give back
exactly what is written here; crates/caustic-core/tests/vdb.rs checks the same facts on
bytes it builds itself, so the tests do not need this script.

Files:
- sphere.vdb: "density", a solid ball of density 1 (voxels with (i-12)^2 + (j-12)^2 +
  (k-12)^2 <= 8^2, active), voxel size 1, no translation; nothing else active.
- ramp.vdb: "density" = 0.25 i + j + 4 k + 8 on the box i in [-3, 20], j in [0, 9],
  k in [0, 4] (negative indices: root children on both sides of the origin; crosses leaf
  and 128-voxel internal node boundaries at i = 0).
- transformed.vdb: the ramp from i = 0 with voxel size 0.25 and translation (1, 2, 3).
- tiles.vdb: "density" 2 on [0, 15]^3 by fill() (active tiles of 8^3 in an internal node,
  no leaves) plus one leaf voxel of 3 at (20, 0, 0).
- multi.vdb: grids "temperature" (the ramp from i = 0), "density" (the ball) and "v" (a
  vector grid).
- half.vdb: the ramp from i = 0 saved as half floats (its values are exact in half
  precision).
- plume.vdb: a smoke plume (Gaussian puffs times a hash noise, the plume of
  scripts/make_smoke_vol.py at 2.5x the resolution, 40 x 60 x 40, densities in steps of 1/32),
  voxel size 1/40, in the
  box of scenes/smoke-box.toml; scenes/smoke-vdb.toml renders it.
"""

import math
import os
import sys

import numpy as np
import pyopenvdb as vdb


def ramp_value(i, j, k):
    return 0.25 * i + j + 4 * k + 8


def ramp(name="density", i0=-3):
    g = vdb.FloatGrid()
    g.name = name
    acc = g.getAccessor()
    for i in range(i0, 21):
        for j in range(0, 10):
            for k in range(0, 5):
                acc.setValueOn((i, j, k), ramp_value(i, j, k))
    return g


def sphere(name="density", r=8, c=12):
    g = vdb.FloatGrid()
    g.name = name
    acc = g.getAccessor()
    for i in range(-r, r + 1):
        for j in range(-r, r + 1):
            for k in range(-r, r + 1):
                if i * i + j * j + k * k <= r * r:
                    acc.setValueOn((c + i, c + j, c + k), 1.0)
    g.gridClass = vdb.GridClass.FOG_VOLUME
    return g


def noise(i, j, k):
    """A hash of the voxel in [0, 1) (as scripts/make_smoke_vol.py)."""
    h = (i * 73856093) ^ (j * 19349663) ^ (k * 83492791)
    h = (h ^ (h >> 13)) * 1274126177 & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFF) / 65536.0


def plume():
    nx, ny, nz = 40, 60, 40
    puffs = [
        (0.5, 0.12, 0.5, 0.18, 1.0),
        (0.55, 0.35, 0.45, 0.20, 0.9),
        (0.42, 0.58, 0.55, 0.22, 0.8),
        (0.58, 0.80, 0.50, 0.20, 0.6),
    ]
    a = np.zeros((nx, ny, nz), dtype=np.float32)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                x, y, z = (i + 0.5) / nx, (j + 0.5) / ny, (k + 0.5) / nz
                d = 0.0
                for cx, cy, cz, r, peak in puffs:
                    dist2 = (x - cx) ** 2 + ((y - cy) * 1.5) ** 2 + (z - cz) ** 2
                    d += peak * math.exp(-dist2 / (2 * r * r))
                d = min(d, 1.5) * (0.6 + 0.8 * noise(i // 2, j // 2, k // 2))
                # Multiples of 1/32 (the file compresses to a third); thin wisps fade to
                # nothing: inactive, so the active box hugs the smoke.
                d = round(d * 32) / 32
                a[i, j, k] = d if d > 0.02 else 0.0
    g = vdb.FloatGrid()
    g.name = "density"
    g.copyFromArray(a, ijk=(0, 0, 0), tolerance=0.0)
    # Voxel centres at (i + 1/2) / 40 over [-0.5, 0.5] x [0.002, 1.502] x [-0.5, 0.5]: the
    # box of scenes/smoke-box.toml, lifted off the floor (coplanar faces would fight).
    h = 1.0 / nx
    m = [[h, 0, 0, 0], [0, h, 0, 0], [0, 0, h, 0], [-0.5 + h / 2, 0.002 + h / 2, -0.5 + h / 2, 1]]
    g.transform = vdb.createLinearTransform(m)
    g.gridClass = vdb.GridClass.FOG_VOLUME
    return g


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join("target", "vdb")
    os.makedirs(out, exist_ok=True)
    vdb.write(os.path.join(out, "sphere.vdb"), [sphere()])
    vdb.write(os.path.join(out, "ramp.vdb"), [ramp()])

    t = ramp(i0=0)
    m = np.array(
        [[0.25, 0, 0, 0], [0, 0.25, 0, 0], [0, 0, 0.25, 0], [1, 2, 3, 1]], dtype=float
    )
    t.transform = vdb.createLinearTransform(m.tolist())
    vdb.write(os.path.join(out, "transformed.vdb"), [t])

    tiles = vdb.FloatGrid()
    tiles.name = "density"
    tiles.fill((0, 0, 0), (15, 15, 15), 2.0, True)
    tiles.getAccessor().setValueOn((20, 0, 0), 3.0)
    vdb.write(os.path.join(out, "tiles.vdb"), [tiles])

    v = vdb.Vec3SGrid()
    v.name = "v"
    v.getAccessor().setValueOn((1, 2, 3), (1.0, 2.0, 3.0))
    vdb.write(os.path.join(out, "multi.vdb"), [ramp("temperature", i0=0), sphere(), v])

    h = ramp(i0=0)
    h.saveFloatAsHalf = True
    vdb.write(os.path.join(out, "half.vdb"), [h])

    vdb.write(os.path.join(out, "plume.vdb"), [plume()])
    for f in sorted(os.listdir(out)):
        print(f"{os.path.join(out, f)}: {os.path.getsize(os.path.join(out, f))} bytes")


if __name__ == "__main__":
    main()
