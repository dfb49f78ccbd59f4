"""caustic's Mitsuba 3 XML import against Mitsuba 3 itself: the same .xml file rendered by
both, image means per channel compared (goal: within 1 %). Not part of cargo test/CI.

    nice -n 19 python3 bench/peers/mitsuba_xml.py [--spp 256] [--scene bench/peers/mitsuba/xml/cornell-spheres.xml]

Mitsuba renders the file with `mi.load_file` (llvm_ad_rgb, else scalar_rgb); caustic with
`caustic render FILE` (target/release/caustic, built if missing). Both write EXR; PNGs for a
side-by-side look go to /tmp/mitsuba_xml_{mitsuba,caustic}.png. Exit status 1 when a channel
mean differs by more than --tolerance (default 1 %) -- a test that can fail.
"""

import argparse
import json
import os
import subprocess
import sys
import time

from peerlib import HERE, REPO, channel_means, mitsuba, read_exr

OUT = os.path.join(HERE, "out")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=os.path.join(HERE, "mitsuba", "xml", "cornell-spheres.xml"))
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--tolerance", type=float, default=0.01)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--define", action="append", default=[], help="NAME=VALUE, passed to both")
    args = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    name = os.path.splitext(os.path.basename(args.scene))[0]
    tag = name + "".join("-" + d.replace("=", "_") for d in args.define)
    defines = dict(d.split("=", 1) for d in args.define)

    try:
        mi = mitsuba(args.variant)
    except Exception:
        mi = mitsuba("scalar_rgb")
    t0 = time.perf_counter()
    scene = mi.load_file(args.scene, spp=args.spp, **defines)
    img = mi.render(scene, spp=args.spp, seed=0)
    m_path = os.path.join(OUT, f"{tag}.mitsuba.exr")
    mi.Bitmap(img).write(m_path)
    m_time = time.perf_counter() - t0

    exe = os.path.join(REPO, "target", "release", "caustic")
    if not os.path.exists(exe):
        subprocess.run(["cargo", "build", "--release", "-p", "caustic"], cwd=REPO, check=True)
    scene_path = args.scene
    if defines:
        # caustic has no -D: write a copy with the defaults replaced.
        import re

        text = open(args.scene).read()
        for k, v in defines.items():
            text = re.sub(rf'(<default name="{k}" value=")[^"]*(")', rf"\g<1>{v}\g<2>", text)
        scene_path = os.path.join(os.path.dirname(args.scene), f".{tag}.xml")
        open(scene_path, "w").write(text)
    c_path = os.path.join(OUT, f"{tag}.caustic.exr")
    t0 = time.perf_counter()
    r = subprocess.run([exe, "render", scene_path, "--spp", str(args.spp), "-o", c_path,
                        "-o", "/tmp/mitsuba_xml_caustic.png"],
                       capture_output=True, text=True)
    c_time = time.perf_counter() - t0
    if scene_path != args.scene:
        os.remove(scene_path)
    if r.returncode != 0:
        print(r.stderr, file=sys.stderr)
        sys.exit(r.returncode)
    warnings = [l for l in r.stderr.splitlines() if l.startswith("warning")]

    mitsuba_img, caustic_img = read_exr(m_path), read_exr(c_path)
    mi.util.write_bitmap("/tmp/mitsuba_xml_mitsuba.png", mitsuba_img.astype("float32"))
    mm, cm = channel_means(mitsuba_img), channel_means(caustic_img)
    rel = [(c - m) / m if m else 0.0 for c, m in zip(cm, mm)]
    ok = all(abs(x) <= args.tolerance for x in rel)
    result = {
        "scene": os.path.relpath(args.scene, REPO), "defines": defines, "spp": args.spp,
        "variant": mi.variant(), "mitsuba_mean": mm, "caustic_mean": cm, "relative": rel,
        "mitsuba_s": m_time, "caustic_s": c_time, "caustic_warnings": warnings, "pass": ok,
    }
    with open(os.path.join(OUT, f"mitsuba_xml-{tag}.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(f"{tag} at {args.spp} spp ({mi.variant()}):")
    for ch, m, c, x in zip("RGB", mm, cm, rel):
        print(f"  {ch}: mitsuba {m:.5f}  caustic {c:.5f}  {100 * x:+.2f} %")
    for w in warnings:
        print("  " + w)
    print("PASS" if ok else f"FAIL (tolerance {100 * args.tolerance:.1f} %)")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
