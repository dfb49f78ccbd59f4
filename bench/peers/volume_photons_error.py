#!/usr/bin/env python3
"""Error of renders against a path-traced reference (bench/volume-photons.md).

usage: volume_photons_error.py REF.pfm REF_SPP FLOOR.pfm FLOOR_SPP IMAGE.pfm...

Relative RMSE (over the reference's mean) per pixel and of 4 x 4 block means, over the
image, over the image less the lamp (rows 25-37.5 %, columns 37.5-62.5 %: a tiny, very
bright emitter whose pixel edges are noisy at few samples per pixel) and over the caustic
cone (rows 55-85 %, columns 40-60 %), raw and with the
reference's own noise taken out: its variance is estimated from FLOOR.pfm, a path render
of the same estimator with FLOOR_SPP samples (E|p - r|^2 = var_p + var_r, var_r = var_p
FLOOR_SPP / REF_SPP), and subtracted from each image's mean squared error.
"""
import sys
import numpy as np


def pfm(path):
    with open(path, "rb") as f:
        f.readline()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        a = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return a[::-1].astype(np.float64)


def blocks(a, b=4):
    h, w, _ = a.shape
    a = a[: h // b * b, : w // b * b]
    return a.reshape(h // b, b, w // b, b, 3).mean(axis=(1, 3))


def main():
    ref, ref_spp = pfm(sys.argv[1]), float(sys.argv[2])
    floor_img, floor_spp = pfm(sys.argv[3]), float(sys.argv[4])
    h, w, _ = ref.shape
    regions = {
        "image": (slice(None), slice(None)),
        "image less the lamp": "mask",
        "cone": (slice(int(0.55 * h), int(0.85 * h)), slice(int(0.40 * w), int(0.60 * w))),
    }
    k = floor_spp / ref_spp
    for name, reg in regions.items():
        for blk in (False, True):
            def mse(img):
                if isinstance(reg, str):
                    keep = np.ones((h, w), bool)
                    keep[h // 4 : h * 3 // 8, w * 3 // 8 : w * 5 // 8] = False
                    x, r = img, ref
                    if blk:
                        x, r, keep = blocks(x), blocks(r), keep[::4, ::4]
                    return ((x - r)[keep] ** 2).mean(), r[keep].mean()
                x, r = img[reg], ref[reg]
                if blk:
                    x, r = blocks(x), blocks(r)
                return ((x - r) ** 2).mean(), r.mean()

            m, mu = mse(floor_img)
            floor2 = m * k / (1 + k)
            label = "4x4 blocks" if blk else "pixels"
            print(f"{name}, {label}: reference's own error {np.sqrt(floor2) / mu:.4f}")
            for path in sys.argv[5:]:
                img = pfm(path)
                m2, _ = mse(img)
                sel = (slice(None), slice(None)) if isinstance(reg, str) else reg
                mean = img[sel].mean() / ref[sel].mean() - 1
                print(
                    f"  {path:40s} mean {mean:+.4f}  rmse {np.sqrt(m2) / mu:.4f}"
                    f"  without the reference's {np.sqrt(max(m2 - floor2, 0)) / mu:.4f}"
                )


main()
