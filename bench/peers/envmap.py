"""caustic's environment map against Mitsuba 3's `envmap` on scenes/sky-spheres.toml.

The scene's glossy (Phong) sphere has no Mitsuba counterpart, so both render a copy with a
perfect mirror in its place (out/sky-mirror.toml): a diffuse floor, a smooth glass sphere, a
mirror sphere and a diffuse sphere, lit only by scenes/env/sky.hdr (a procedural sky with
a sun; scripts/make_sky_hdr.py). Mitsuba's translation: `envmap` with the same file (and
`to_world` the scene's `rotate_y`), `rectangle` floor, `sphere`s, `diffuse`, `dielectric`
(int_ior 1.5), `conductor` 'none', `path` with max_depth -1 and rr_depth 5, `independent`
sampler, `box` filter, fov 42 on x.

Both render the image twice (two seeds). Compared: the image mean per channel and the
means of 8 x 8 pixel blocks, each with its standard error from the two seeds' per-pixel
variance, as z = (caustic - Mitsuba) / sqrt(se_c^2 + se_m^2). A map turned or mirrored
the wrong way would move the sun's shadows and the reflections: the blocks would show it.

    python3 bench/peers/envmap.py [--spp 256] [--width 240] [--caustic target/release/caustic]

Writes out/sky-mirror.{caustic,mitsuba}.{a,b}.exr and out/envmap.json.
"""

import argparse
import json
import os
import subprocess

import peerlib

OUT_DIR = os.path.join(peerlib.HERE, "out")
SCENE = os.path.join(peerlib.REPO, "scenes", "sky-spheres.toml")
SKY = os.path.join(peerlib.REPO, "scenes", "env", "sky.hdr")
BLOCK = 8
# From scenes/sky-spheres.toml (checked against the file below).
EYE, TARGET, FOV = (0, 1.7, 7.4), (0, 0.55, 0), 42.0
SPHERES = {"glass": ((-1.45, 0.7, 0.3), 0.7), "metal": ((0, 0.7, -0.6), 0.7),
           "clay": ((1.45, 0.7, 0.3), 0.7)}
FLOOR_HALF = 80.0


def mirror_scene(path):
    with open(SCENE) as f:
        text = f.read()
    assert 'file = "env/sky.hdr"' in text and "rotate_y = 0" in text, "scene changed"
    assert "fov = 42" in text and "eye = [0, 1.7, 7.4]" in text, "scene changed"
    text = text.replace('file = "env/sky.hdr"', f'file = "{SKY}"')
    old = '[materials.metal]\ntype = "glossy"\nreflectance = 0.9\nexponent = 300\n'
    assert old in text, "scene changed"
    text = text.replace(old, '[materials.metal]\ntype = "mirror"\n')
    with open(path, "w") as f:
        f.write(text)


def mitsuba_dict(width, height, spp):
    mi = peerlib.mitsuba()
    T = mi.ScalarTransform4f
    diffuse = lambda rgb: {"type": "diffuse", "reflectance": {"type": "rgb", "value": rgb}}
    bsdfs = {"glass": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0},
             "metal": {"type": "conductor", "material": "none"},
             "clay": diffuse([0.75, 0.3, 0.2])}
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": -1, "rr_depth": 5},
        "sensor": {
            "type": "perspective", "fov": FOV, "fov_axis": "x",
            "to_world": T().look_at(origin=list(EYE), target=list(TARGET), up=[0, 1, 0]),
            "sampler": {"type": "independent", "sample_count": spp},
            "film": {"type": "hdrfilm", "width": width, "height": height,
                     "pixel_format": "rgb", "component_format": "float32",
                     "rfilter": {"type": "box"}},
        },
        "sky": {"type": "envmap", "filename": SKY, "scale": 1.0},
        "floor": {"type": "rectangle",
                  "to_world": T().rotate([1, 0, 0], -90).scale(FLOOR_HALF),
                  "bsdf": diffuse([0.55, 0.55, 0.52])},
    }
    for name, (c, r) in SPHERES.items():
        d[name] = {"type": "sphere", "center": list(c), "radius": r, "bsdf": bsdfs[name]}
    return mi.load_dict(d)


def block_stats(a, b):
    """Per-block mean of two renders and its standard error from their per-pixel spread."""
    import numpy as np
    h, w, _ = a.shape
    hb, wb = h // BLOCK, w // BLOCK
    mean = (a + b) / 2
    # Two samples per pixel: the variance of their mean is (a - b)^2 / 4.
    var = (a - b) ** 2 / 4
    cut = lambda x: x[: hb * BLOCK, : wb * BLOCK].reshape(hb, BLOCK, wb, BLOCK, 3)
    m = cut(mean).mean(axis=(1, 3))
    se = np.sqrt(cut(var).sum(axis=(1, 3))) / (BLOCK * BLOCK)
    img_m = mean.reshape(-1, 3).mean(axis=0)
    img_se = np.sqrt(var.reshape(-1, 3).sum(axis=0)) / (h * w)
    return m, se, img_m, img_se


def main():
    import numpy as np
    ap = argparse.ArgumentParser()
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--width", type=int, default=240)
    ap.add_argument("--caustic", default=os.path.join(peerlib.REPO, "target", "release", "caustic"))
    args = ap.parse_args()
    width, height = args.width, args.width * 9 // 16
    os.makedirs(OUT_DIR, exist_ok=True)
    toml = os.path.join(OUT_DIR, "sky-mirror.toml")
    mirror_scene(toml)
    c_imgs, m_imgs = [], []
    for k, seed in enumerate((1, 2)):
        out = os.path.join(OUT_DIR, f"sky-mirror.caustic.{'ab'[k]}.exr")
        subprocess.run([args.caustic, "render", toml, "--integrator", "path", "--spp",
                        str(args.spp), "--seed", str(seed), "--width", str(width),
                        "--height", str(height), "--quiet", "-o", out], check=True)
        c_imgs.append(peerlib.read_exr(out))
    scene = mitsuba_dict(width, height, args.spp)
    for k, seed in enumerate((1, 2)):
        img, wall = peerlib.render(scene, args.spp, seed)
        out = os.path.join(OUT_DIR, f"sky-mirror.mitsuba.{'ab'[k]}.exr")
        peerlib.write_exr(out, img)
        m_imgs.append(img)
    cm, cse, cim, cise = block_stats(*c_imgs)
    mm, mse, mim, mise = block_stats(*m_imgs)
    z = (cm - mm) / np.sqrt(cse**2 + mse**2 + 1e-30)
    rel = cim / mim - 1
    zi = (cim - mim) / np.sqrt(cise**2 + mise**2)
    result = {
        "spp": args.spp, "width": width, "height": height,
        "caustic_mean": cim.tolist(), "caustic_mean_se": cise.tolist(),
        "mitsuba_mean": mim.tolist(), "mitsuba_mean_se": mise.tolist(),
        "mean_rel_diff": rel.tolist(), "mean_z": zi.tolist(),
        "blocks": int(z.size // 3), "block_z_max_abs": float(np.abs(z).max()),
        "block_z_rms": float(np.sqrt(np.mean(z**2))),
        "blocks_over_4_sigma": int((np.abs(z) > 4).sum()),
    }
    with open(os.path.join(OUT_DIR, "envmap.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
