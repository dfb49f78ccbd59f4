"""caustic's volumetric path tracer against Mitsuba 3's `volpath` on scenes/fog-cornell.toml.

The scene is cornell-spheres filled with a homogeneous fog (sigma_a 0.01, sigma_s 0.09,
Henyey-Greenstein g = 0.3) that also fills the space outside the box, where the camera
stands. Mitsuba's translation: cornell_scenes.scene_dict("cornell-spheres") with a
`homogeneous` medium (sigma_t 0.1, albedo 0.9, `hg` phase g 0.3) attached to the sensor.
Shapes without `interior`/`exterior` media leave the medium a ray is in unchanged in both
renderers (pbrt-v4's and Mitsuba's rule), so the glass sphere is full of fog in both.

Both render the same image twice (two seeds each). Compared: the image mean per channel and
the means of 4 x 4 blocks, each with its standard error from the two seeds' per-pixel
variance, as z = (caustic - Mitsuba) / sqrt(se_c^2 + se_m^2).

    python3 bench/peers/media.py [--scene fog-cornell|fog-diffuse] [--spp 256]
        [--caustic target/release/caustic]

Writes out/SCENE.{caustic,mitsuba}.{a,b}.exr and out/media.SCENE.json.
"""

import argparse
import json
import os
import subprocess
import sys

import peerlib

OUT_DIR = os.path.join(peerlib.HERE, "out")
SCENES = {
    # name: (caustic's scene, the Cornell scene Mitsuba's translation starts from)
    "fog-cornell": (os.path.join(peerlib.REPO, "scenes", "fog-cornell.toml"), "cornell-spheres"),
    # cornell-diffuse in the same fog: no specular surfaces (written to out/ from
    # scenes/cornell-diffuse.toml).
    "fog-diffuse": (os.path.join(OUT_DIR, "fog-diffuse.toml"), "cornell-diffuse"),
    # cornell-diffuse without its spheres, a box of smoke from an 8 x 8 x 8 .vol grid in
    # the middle (coarse on purpose: a different voxel-centre convention would show).
    "smoke-grid": (os.path.join(OUT_DIR, "smoke-grid.toml"), "cornell-diffuse"),
}
# The smoke box and its coefficients at density 1 (sigma_t = SMOKE_SCALE, albedo SMOKE_ALBEDO).
SMOKE_BOX = ((-0.6, 0.2, -0.6), (0.6, 1.4, 0.6))
SMOKE_RES = 8
SMOKE_SCALE = 6.0
SMOKE_ALBEDO = 0.5
SMOKE_G = 0.4
SCENE_NAME = [None]
FOG = {"sigma_a": 0.01, "sigma_s": 0.09, "g": 0.3}
BLOCKS = 4


def write_fog_diffuse(path):
    """scenes/cornell-diffuse.toml with fog-cornell's fog filling all space."""
    with open(os.path.join(peerlib.REPO, "scenes", "cornell-diffuse.toml")) as f:
        text = f.read()
    text = text.replace("[render]\n", '[render]\nmedium = "fog"\n', 1)
    text += (f"\n[media.fog]\ntype = \"homogeneous\"\nsigma_a = {FOG['sigma_a']}\n"
             f"sigma_s = {FOG['sigma_s']}\ng = {FOG['g']}\n")
    with open(path, "w") as f:
        f.write(text)


def smoke_densities():
    """Densities in [0, 1.5], x fastest: a blob with voxel-to-voxel variation and an empty
    corner."""
    import numpy as np

    n = SMOKE_RES
    z, y, x = np.meshgrid(*(np.arange(n) + 0.5,) * 3, indexing="ij")
    r = np.sqrt((x - n / 2) ** 2 + (y - n / 2) ** 2 + (z - n / 2) ** 2) / (n / 2)
    wobble = 0.5 + 0.5 * np.sin(1.7 * x + 2.3 * y + 0.9 * z)
    d = np.clip(1.2 - r, 0, None) * (0.4 + wobble)
    d[(x < 3) & (y < 3)] = 0.0
    return d.astype(np.float32)  # [z][y][x]


def write_smoke_grid(path):
    """The .vol file (Mitsuba's format: caustic's formats/vol.rs) and the scene around it."""
    import struct

    d = smoke_densities()
    lo, hi = SMOKE_BOX
    vol = os.path.join(OUT_DIR, "smoke.vol")
    with open(vol, "wb") as f:
        f.write(b"VOL" + bytes([3]) + struct.pack("<iiiii", 1, *(SMOKE_RES,) * 3, 1))
        f.write(struct.pack("<6f", *lo, *hi))
        f.write(d.tobytes())
    with open(os.path.join(peerlib.REPO, "scenes", "cornell-diffuse.toml")) as f:
        text = f.read()
    text = text[: text.index("# \"Spheres\"")]
    sigma_s = SMOKE_ALBEDO * SMOKE_SCALE
    text += (f"\n[media.smoke]\ntype = \"grid\"\ndensity = \"smoke.vol\"\n"
             f"sigma_a = {SMOKE_SCALE - sigma_s}\nsigma_s = {sigma_s}\ng = {SMOKE_G}\n"
             f"\n[materials.smoke-box]\ntype = \"boundary\"\nmedium = \"smoke\"\n")
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    faces = [
        ([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]], [0, 0, -1]),
        ([[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], [0, 0, 1]),
        ([[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]], [-1, 0, 0]),
        ([[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]], [1, 0, 0]),
        ([[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]], [0, -1, 0]),
        ([[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]], [0, 1, 0]),
    ]
    for i, (corners, facing) in enumerate(faces):
        text += (f"\n[[objects]]\nname = \"smoke {i}\"\ntype = \"quad\"\ncorners = {corners}\n"
                 f"facing = {facing}\nmaterial = \"smoke-box\"\n")
    with open(path, "w") as f:
        f.write(text)


def mitsuba_smoke(d):
    """The smoke box in Mitsuba: a `cube` with a `null` BSDF and a `heterogeneous` interior
    whose sigma_t is a `gridvolume` reading the same .vol file over the same box."""
    mi = peerlib.mitsuba()
    T = mi.ScalarTransform4f
    lo, hi = SMOKE_BOX
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    half = [(b - a) / 2 for a, b in zip(lo, hi)]
    size = [b - a for a, b in zip(lo, hi)]
    del d["sphereA"], d["sphereB"]
    d["smoke-medium"] = {
        "type": "heterogeneous",
        "sigma_t": {
            "type": "gridvolume",
            "filename": os.path.join(OUT_DIR, "smoke.vol"),
            "to_world": T().translate(list(lo)) @ T().scale(size),
        },
        "albedo": {"type": "constvolume", "value": SMOKE_ALBEDO},
        "scale": SMOKE_SCALE,
        "phase": {"type": "hg", "g": SMOKE_G},
    }
    d["smoke"] = {
        "type": "cube",
        "to_world": T().translate(centre) @ T().scale(half),
        "bsdf": {"type": "null"},
        "interior": {"type": "ref", "id": "smoke-medium"},
    }
    d["integrator"] = {"type": "volpath", "max_depth": -1, "rr_depth": 5}
    return d


def mitsuba_scene(base, spp, seed):
    mi = peerlib.mitsuba()
    import cornell_scenes

    d = cornell_scenes.scene_dict(base, spp=spp, seed=seed)
    if SCENE_NAME[0] == "smoke-grid":
        return mi.load_dict(mitsuba_smoke(d))
    sigma_t = FOG["sigma_a"] + FOG["sigma_s"]
    d["fog"] = {
        "type": "homogeneous",
        "sigma_t": sigma_t,
        "albedo": {"type": "rgb", "value": [FOG["sigma_s"] / sigma_t] * 3},
        "phase": {"type": "hg", "g": FOG["g"]},
    }
    d["integrator"] = {"type": "volpath", "max_depth": -1, "rr_depth": 5}
    d["sensor"]["medium"] = {"type": "ref", "id": "fog"}
    return mi.load_dict(d)


def caustic_render(binary, scene, spp, seed, out):
    cmd = [binary, "render", scene, "--spp", str(spp), "--seed", str(seed), "-o", out, "--quiet"]
    subprocess.run(cmd, check=True)
    return peerlib.read_exr(out)


def stats(a, b):
    """Mean of the two renders and the standard error of that mean, whole image and per
    block, per channel (pixels independent: the variance of a mean over n pixels is the mean
    per-pixel variance over n)."""
    import numpy as np

    mean = (a + b) / 2
    var_pixel = (a - b) ** 2 / 2 / 2  # variance of one pixel of the two-render mean
    h, w, _ = a.shape
    out = {"image": (mean.reshape(-1, 3).mean(0), np.sqrt(var_pixel.reshape(-1, 3).mean(0) / (h * w)))}
    bh, bw = h // BLOCKS, w // BLOCKS
    for by in range(BLOCKS):
        for bx in range(BLOCKS):
            sl = (slice(by * bh, (by + 1) * bh), slice(bx * bw, (bx + 1) * bw))
            m = mean[sl].reshape(-1, 3).mean(0)
            se = np.sqrt(var_pixel[sl].reshape(-1, 3).mean(0) / (bh * bw))
            out[f"block {by},{bx}"] = (m, se)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--scene", choices=sorted(SCENES), default="fog-cornell")
    ap.add_argument("--caustic", default=os.path.join(peerlib.REPO, "target", "release", "caustic"))
    args = ap.parse_args()
    os.makedirs(OUT_DIR, exist_ok=True)
    scene, base = SCENES[args.scene]
    SCENE_NAME[0] = args.scene
    if args.scene == "fog-diffuse":
        write_fog_diffuse(scene)
    if args.scene == "smoke-grid":
        write_smoke_grid(scene)

    renders = {}
    for who in ("caustic", "mitsuba"):
        imgs = []
        for tag, seed in (("a", 1), ("b", 2)):
            path = os.path.join(OUT_DIR, f"{args.scene}.{who}.{tag}.exr")
            if who == "caustic":
                img = caustic_render(args.caustic, scene, args.spp, seed, path)
            else:
                img, _ = peerlib.render(mitsuba_scene(base, args.spp, seed), args.spp, seed)
                peerlib.write_exr(path, img)
            imgs.append(img)
        renders[who] = stats(*imgs)

    import numpy as np

    result = {"scene": args.scene, "spp": args.spp, "regions": {}}
    worst = 0.0
    print(f"{args.scene}, {args.spp} spp x 2 seeds each: region, channel, caustic, Mitsuba, z")
    for region in renders["caustic"]:
        (mc, sc), (mm, sm) = renders["caustic"][region], renders["mitsuba"][region]
        z = (mc - mm) / np.sqrt(sc**2 + sm**2)
        rel = (mc - mm) / mm
        worst = max(worst, float(np.abs(z).max()))
        result["regions"][region] = {
            "caustic": mc.tolist(), "caustic_se": sc.tolist(),
            "mitsuba": mm.tolist(), "mitsuba_se": sm.tolist(),
            "z": z.tolist(), "relative": rel.tolist(),
        }
        if region == "image":
            for ch, name in enumerate("RGB"):
                print(f"  image {name}: {mc[ch]:.5f} +- {sc[ch]:.5f}  {mm[ch]:.5f} +- {sm[ch]:.5f}"
                      f"  ({100 * rel[ch]:+.2f} %, z {z[ch]:+.2f})")
    zs = np.array([r["z"] for r in result["regions"].values()]).ravel()
    print(f"  {len(zs)} region-channel z values: max |z| {worst:.2f}, "
          f"{int((np.abs(zs) > 3).sum())} beyond 3, rms {float(np.sqrt((zs**2).mean())):.2f}")
    with open(os.path.join(OUT_DIR, f"media.{args.scene}.json"), "w") as f:
        json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
