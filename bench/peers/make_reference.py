#!/usr/bin/env python3
"""Render the Mitsuba 3 high-sample references for the canonical Cornell scenes.

Writes, for each scene, under bench/peers/reference/ (git-ignored):
  NAME.exr       mean of all passes (linear RGB, float32)
  NAME.var.exr   per-pixel variance of that mean, estimated from the spread between passes
  NAME.json      settings, per-channel image means, timings, noise estimates

Each pass renders --pass-spp samples per pixel with its own seed (seeds base+0, base+1, ...),
so memory stays bounded and the pass-to-pass spread estimates the reference's own noise.
An interrupted run resumes: finished passes are kept in reference/NAME.partial.npz.

    nice -n 10 python3 bench/peers/make_reference.py            # both scenes, 8192 spp
    python3 bench/peers/make_reference.py --scene cornell-diffuse --spp 1024
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peerlib  # noqa: E402
from peerlib import np  # noqa: E402

SEED_BASE = 1_000_000  # distinct from the seeds compare.py uses (0..)


def make(name, spp, pass_spp, variant, seed_base):
    mi = peerlib.mitsuba(variant)
    import drjit as dr

    npasses = (spp + pass_spp - 1) // pass_spp
    spp = npasses * pass_spp
    exr, var_exr, js = peerlib.ref_paths(name)
    os.makedirs(peerlib.REF_DIR, exist_ok=True)
    partial = os.path.join(peerlib.REF_DIR, f"{name}.partial.npz")
    scene = peerlib.load_scene(name, pass_spp)
    s1 = s2 = None
    pmeans = []  # per-pass channel means
    done = 0
    secs = 0.0
    if os.path.exists(partial):
        z = np.load(partial)
        if int(z["pass_spp"]) == pass_spp and int(z["seed_base"]) == seed_base and str(z["variant"]) == variant:
            s1, s2, done, secs = z["s1"], z["s2"], int(z["done"]), float(z["secs"])
            pmeans = [list(r) for r in z["pmeans"]]
            print(f"[{name}] resuming after {done} passes", flush=True)
    for p in range(done, npasses):
        img, dt = peerlib.render(scene, pass_spp, seed_base + p)
        secs += dt
        if s1 is None:
            s1 = np.zeros_like(img)
            s2 = np.zeros_like(img)
        s1 += img
        s2 += img * img
        pmeans.append(peerlib.channel_means(img))
        done = p + 1
        np.savez(partial + ".tmp.npz", s1=s1, s2=s2, pmeans=np.array(pmeans), done=done, secs=secs, pass_spp=pass_spp,
                 seed_base=seed_base, variant=variant)
        os.replace(partial + ".tmp.npz", partial)
        m = s1 / done
        print(f"[{name}] pass {done}/{npasses} ({pass_spp} spp, seed {seed_base + p}) {dt:.1f}s "
              f"mean so far {[round(x, 5) for x in peerlib.channel_means(m)]}", flush=True)
    n = npasses
    mean = s1 / n
    # unbiased sample variance of one pass, divided by n -> variance of the mean
    var_pass = np.maximum(s2 - n * mean * mean, 0.0) / max(n - 1, 1)
    var_mean = var_pass / n
    peerlib.write_exr(exr, mean)
    peerlib.write_exr(var_exr, var_mean)
    cm = peerlib.channel_means(mean)
    # standard error of each channel's image mean (pass means are independent)
    info = {
        "scene": name,
        "renderer": f"Mitsuba {mi.__version__} ({variant}), drjit {dr.__version__}",
        "spp": spp,
        "passes": n,
        "pass_spp": pass_spp,
        "seeds": [seed_base, seed_base + n - 1],
        "integrator": "path, max_depth -1, rr_depth 5",
        "sampler": "independent",
        "rfilter": "box",
        "render_seconds": round(secs, 2),
        "channel_means": cm,
        "channel_means_stderr": [float(x) for x in np.std(np.array(pmeans), axis=0, ddof=1) / np.sqrt(n)]
        if n > 1 else None,
        "rmse_noise_of_reference": float(np.sqrt(var_mean.mean())),
        "rmse_noise_one_pass": float(np.sqrt(var_pass.mean())),
        "nonfinite_pixels": int((~np.isfinite(mean)).any(axis=2).sum()),
        "llvm": os.environ.get("DRJIT_LIBLLVM_PATH", ""),
    }
    with open(js, "w") as f:
        json.dump(info, f, indent=2)
    os.remove(partial)
    print(json.dumps(info, indent=2), flush=True)
    return info


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", action="append", choices=["cornell-diffuse", "cornell-spheres"],
                    help="scene(s) to render (default: both)")
    ap.add_argument("--spp", type=int, default=8192)
    ap.add_argument("--pass-spp", type=int, default=256)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--seed-base", type=int, default=SEED_BASE)
    args = ap.parse_args()
    for name in args.scene or ["cornell-diffuse", "cornell-spheres"]:
        t0 = time.time()
        make(name, args.spp, args.pass_spp, args.variant, args.seed_base)
        print(f"[{name}] wall {time.time() - t0:.0f}s", flush=True)


if __name__ == "__main__":
    main()
