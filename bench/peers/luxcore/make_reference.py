"""The caustic path-traced reference of a scene for bench/peers/luxcore: K independent
renders (seeds 1000, 1001, ...) of N spp each, their mean, and the variance of that mean
per pixel from the spread between the renders (so the reference's own noise can be taken
out of every error).

    nice -n 10 python3 bench/peers/luxcore/make_reference.py [--scene scenes/cornell-spheres.toml]
        [--spp 2048] [--seeds 4] [--caustic target/release/caustic]

Writes bench/peers/out/luxcore/ref/NAME-path-SPP-SEED.pfm (resumable: existing renders are
kept), NAME.ref.pfm (mean) and NAME.ref-var.pfm (variance of the mean). Renders written as
.exr by an earlier version are read too (through Mitsuba's Bitmap, in a child process).
"""

import argparse
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, HERE)
import imgio  # noqa: E402

REF = os.path.join(REPO, "bench", "peers", "out", "luxcore", "ref")


def read_any(path):
    if path.endswith(".pfm"):
        return imgio.read_pfm(path)
    # EXR: convert to PFM with Mitsuba in a child process (keeps Mitsuba out of this one).
    pfm = path[:-4] + ".pfm"
    if not os.path.exists(pfm):
        code = ("import sys; sys.path.insert(0, %r); import peerlib, imgio; "
                "imgio.write_pfm(%r, peerlib.read_exr(%r))") % (os.path.dirname(HERE), pfm, path)
        subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, %r); " % HERE + code], check=True)
    return imgio.read_pfm(pfm)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=os.path.join(REPO, "scenes", "cornell-spheres.toml"))
    ap.add_argument("--spp", type=int, default=2048)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--caustic", default=os.path.join(REPO, "target", "release", "caustic"))
    a = ap.parse_args()
    name = os.path.splitext(os.path.basename(a.scene))[0]
    os.makedirs(REF, exist_ok=True)
    imgs = []
    for k in range(a.seeds):
        seed = 1000 + k
        base = os.path.join(REF, f"{name}-path-{a.spp}-{seed}")
        path = next((base + e for e in (".pfm", ".exr") if os.path.exists(base + e)), None)
        if path is None:
            t0 = time.perf_counter()
            subprocess.run([a.caustic, "render", a.scene, "--integrator", "path", "--spp", str(a.spp),
                            "--seed", str(seed), "--threads", "2", "--quiet", "-o", base + ".tmp.pfm"],
                           check=True)
            os.replace(base + ".tmp.pfm", base + ".pfm")
            path = base + ".pfm"
            print(f"seed {seed}: {time.perf_counter() - t0:.1f} s; {os.getloadavg()}", flush=True)
        imgs.append(read_any(path))
    stack = np.stack(imgs)
    mean = stack.mean(axis=0)
    var_of_mean = stack.var(axis=0, ddof=1) / len(imgs)
    imgio.write_pfm(os.path.join(REF, f"{name}.ref.pfm"), mean)
    imgio.write_pfm(os.path.join(REF, f"{name}.ref-var.pfm"), var_of_mean)
    imgio.write_png(os.path.join(REF, f"{name}.ref.png"), mean)
    print(f"{name}: {len(imgs)} x {a.spp} spp, means {imgio.channel_means(mean)}, "
          f"noise rms {np.sqrt(var_of_mean.mean()):.5f}")


if __name__ == "__main__":
    main()
