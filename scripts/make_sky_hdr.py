#!/usr/bin/env python3
"""Writes scenes/env/sky.hdr, the environment map of scenes/sky-spheres.toml: a procedural
clear sky (a blue zenith fading to a pale horizon, a warm glow around the sun), a sun disc
and a plain ground, as a 256 x 128 latitude-longitude Radiance RGBE image (flat
scanlines), the same bytes on every run. Pure Python: `python3 scripts/make_sky_hdr.py`.

The mapping is caustic's (and Mitsuba 3's `envmap`): texel (x, y) of a W x H map looks
along (sin(phi) sin(theta), cos(theta), -cos(phi) sin(theta)), phi = 2 pi (x + 1/2) / W,
theta = pi y / (H - 1): row 0 straight up (+y), the middle column along +z."""

import math
import os

W, H = 256, 128
# The sun: elevation and azimuth (from +z towards +x) in degrees, angular radius, radiance.
SUN_ELEVATION, SUN_AZIMUTH = 38.0, 35.0
SUN_RADIUS_DEG = 2.0
SUN_RADIANCE = (900.0, 800.0, 640.0)
ZENITH = (0.16, 0.32, 0.85)
HORIZON = (0.75, 0.82, 0.95)
GROUND = (0.22, 0.19, 0.15)
SUPER = 4  # supersamples per texel side, for the sun's edge


def direction(u, v):
    theta, phi = math.pi * v, 2.0 * math.pi * u
    st = math.sin(theta)
    return (math.sin(phi) * st, math.cos(theta), -math.cos(phi) * st)


def sun_direction():
    e, a = math.radians(SUN_ELEVATION), math.radians(SUN_AZIMUTH)
    return (math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a))


def sky(d, sun):
    cos_sun = sum(p * q for p, q in zip(d, sun))
    if cos_sun >= math.cos(math.radians(SUN_RADIUS_DEG)):
        return SUN_RADIANCE
    if d[1] < 0.0:
        # The ground, a little lighter towards the horizon.
        f = 1.0 + 0.3 * math.exp(8.0 * d[1])
        return tuple(g * f for g in GROUND)
    t = (1.0 - d[1]) ** 3
    base = [z * (1.0 - t) + h * t for z, h in zip(ZENITH, HORIZON)]
    angle = math.acos(max(-1.0, min(1.0, cos_sun)))
    glow = 1.2 * math.exp(-angle / 0.12) + 0.25 * math.exp(-angle / 0.6)
    return tuple(b + glow * c for b, c in zip(base, (1.0, 0.78, 0.5)))


def rgbe(rgb):
    m = max(rgb)
    if m < 1e-32:
        return bytes((0, 0, 0, 0))
    e = math.frexp(m)[1]
    scale = 256.0 / 2.0**e
    return bytes([min(255, int(c * scale)) for c in rgb] + [e + 128])


def main():
    sun = sun_direction()
    out = bytearray(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (H, W))
    for y in range(H):
        for x in range(W):
            acc = [0.0, 0.0, 0.0]
            for i in range(SUPER):
                for j in range(SUPER):
                    # Supersamples within the texel's footprint (rows sit at the poles' grid).
                    u = (x + (i + 0.5) / SUPER) / W
                    v = min(1.0, max(0.0, (y + (j + 0.5) / SUPER - 0.5) / (H - 1)))
                    c = sky(direction(u, v), sun)
                    acc = [a + b for a, b in zip(acc, c)]
            out += rgbe([a / SUPER**2 for a in acc])
    path = os.path.join(os.path.dirname(__file__), "..", "scenes", "env", "sky.hdr")
    with open(path, "wb") as f:
        f.write(out)
    print(f"wrote {os.path.normpath(path)}: {W} x {H}, {len(out)} bytes")


if __name__ == "__main__":
    main()
