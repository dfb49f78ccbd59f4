#!/usr/bin/env python3
"""Equal-error efficiency, caustic against Mitsuba 3, measured side by side in one run.

For each scene, both renderers render the same image at the same spp with two seeds; the
per-pixel variance of one render is estimated from the two, mean((I_a - I_b)^2) / 2 over
pixels and channels, so no reference (and no reference noise) is needed. Efficiency is
1 / (variance x time); the table gives caustic's efficiency over Mitsuba's (above 1:
caustic reaches the same error sooner).

- caustic: `caustic render SCENE --integrator path --spp N --seed S -o X.exr --quiet`, timed
  as the whole process (parse, load, BVH, render, EXR write) and, separately, as the render
  alone (from its summary line, a run without --quiet).
- Mitsuba 3 llvm_ad_rgb: `mi.render` on a scene loaded beforehand (its load and BVH build are
  not timed), after a warm-up render at the same spp (JIT kernels cached). The sampler is a
  recorded choice: `--mitsuba-sampler ldsampler` (default; Mitsuba's low-discrepancy
  sampler, what a user after speed picks) and any others given.
- Runs alternate (caustic seed a, Mitsuba seed a, caustic seed b, ...) for `--rounds`
  rounds, so both see the same machine load; times are medians over rounds, the variance is
  the mean over rounds of each round's two-seed estimate.
- Image means: each renderer's per-channel mean over every render, and the difference in
  units of its standard error (from the same per-pixel variance).
- Error against a reference as well (`--reference-spp`, default 4096: caustic's own render
  at that count, seed 777, made once under bench/peers/out/ref/): the two-seed variance
  misses any error that does not change with the seed, which a sampler whose scrambling is
  not fully random per seed has (Mitsuba's ldsampler here: its image mean sits 0.3 % below
  both caustic's and Mitsuba's own independent sampler's, the same for every seed). The
  reference's own variance (caustic's variance x spp / reference spp) is subtracted. The
  check that the reference is right: Mitsuba's `independent` renders, whose seeds are
  independent, have a mean squared error against it equal to their two-seed variance.

    python3 bench/peers/efficiency.py                                  # every scene
    python3 bench/peers/efficiency.py --scene cornell-diffuse --spp 64 --rounds 3
    python3 bench/peers/efficiency.py --mitsuba-sampler ldsampler --mitsuba-sampler independent

Writes bench/peers/out/efficiency.json. Needs ../shared/models for the mesh scenes.
"""

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peerlib  # noqa: E402
from peerlib import np  # noqa: E402

OUT_DIR = os.path.join(peerlib.HERE, "out")
CORNELL = ["cornell-diffuse", "cornell-spheres"]
SUMMARY_RE = re.compile(r" spp: ([0-9.]+) s \(scene build ([0-9.]+) s\)")


def scenes(names, caustic_scenes_dir):
    """(name, caustic scene file, mitsuba dict factory) for each scene asked for."""
    import cornell_scenes
    import mesh_scenes

    out = []
    for name in names:
        if name in CORNELL:
            out.append((name, os.path.join(caustic_scenes_dir, f"{name}.toml"),
                        lambda spp, seed, s, n=name: cornell_scenes.scene_dict(n, spp, seed, sampler=s)))
        else:
            toml = mesh_scenes.caustic_toml(name, os.path.join(caustic_scenes_dir, "cornell-diffuse.toml"))
            out.append((name, toml,
                        lambda spp, seed, s, n=name: mesh_scenes.scene_dict(n, spp, seed, sampler=s)))
    return out


def caustic_render(binary, scene_file, spp, seed, out, threads):
    """Process wall time, render time (summary line), image."""
    cmd = [binary, "render", scene_file, "--integrator", "path", "--spp", str(spp),
           "--seed", str(seed), "-o", out]
    if threads:
        cmd += ["--threads", str(threads)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    m = SUMMARY_RE.search(p.stderr)
    render = float(m.group(1)) if m else float("nan")
    return wall, render, peerlib.read_exr(out), " ".join(cmd)


def mitsuba_render(mi, make, spp, seed, sampler, cache):
    """Render time (scene loaded beforehand, kernels warm) and image."""
    key = (spp, sampler)
    if key not in cache:
        t0 = time.perf_counter()
        scene = mi.load_dict(make(spp, 0, sampler))
        load = time.perf_counter() - t0
        peerlib.render(scene, spp, 987654)  # warm-up: JIT compile at this spp
        cache[key] = (scene, load)
    scene, _ = cache[key]
    img, wall = peerlib.render(scene, spp, seed)
    return wall, img


def two_seed_variance(a, b):
    """Per-pixel variance of one render, from two independent renders of the same image."""
    return float(np.mean((a - b) ** 2) / 2.0)


def reference(binary, name, toml, spp):
    # The subdivided bunnies have the bunny's surface (flat shading, the same planes): its
    # image, so its reference.
    name = "bunny" if name.startswith("bunny") else name
    path = os.path.join(OUT_DIR, "ref", f"{name}.{spp}spp.exr")
    if not os.path.exists(path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        print(f"[{name}] rendering the reference, {spp} spp", flush=True)
        caustic_render(binary, toml, spp, 777, path, None)
    return peerlib.read_exr(path)


def summarize(times, imgs_a, imgs_b, ref=None):
    var = statistics.fmean(two_seed_variance(a, b) for a, b in zip(imgs_a, imgs_b))
    allimg = np.stack(imgs_a + imgs_b)
    means = allimg.reshape(len(allimg), -1, 3).mean(axis=(0, 1))
    npix = allimg.shape[1] * allimg.shape[2]
    # standard error of a channel mean over all renders: pixels are independent
    se = math.sqrt(var / (npix * len(allimg)))
    out = {"variance": var, "means": [float(x) for x in means], "mean_se": se,
           "seconds_median": statistics.median(times), "seconds_all": times}
    if ref is not None:
        out["mse_vs_reference"] = statistics.fmean(float(np.mean((x - ref) ** 2)) for x in imgs_a + imgs_b)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--caustic", default=os.path.join(peerlib.REPO, "target", "release", "caustic"))
    ap.add_argument("--scene", action="append",
                    help="cornell-diffuse, cornell-spheres, bunny, bunny-1m, bunny-4m (default: all but bunny-4m)")
    ap.add_argument("--scenes-dir", default=os.path.join(peerlib.REPO, "scenes"))
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seeds", default="1,2", help="the two seeds of a round (later rounds add 100)")
    ap.add_argument("--mitsuba-sampler", action="append",
                    help="Mitsuba sampler plugin(s); default ldsampler")
    ap.add_argument("--threads", type=int, default=None, help="caustic --threads (default: all cores)")
    ap.add_argument("--reference-spp", type=int, default=4096, help="0: no reference")
    ap.add_argument("--json", default=os.path.join(OUT_DIR, "efficiency.json"))
    args = ap.parse_args()

    mi = peerlib.mitsuba("llvm_ad_rgb")
    import drjit as dr

    samplers = args.mitsuba_sampler or ["ldsampler"]
    names = args.scene or CORNELL + ["bunny", "bunny-1m"]
    seed_a, seed_b = (int(x) for x in args.seeds.split(","))
    os.makedirs(OUT_DIR, exist_ok=True)
    results = {"mitsuba": f"{mi.__version__} llvm_ad_rgb (drjit {dr.__version__}, {dr.thread_count()} threads)",
               "caustic": os.path.abspath(args.caustic), "spp": args.spp, "rounds": args.rounds,
               "loadavg_start": os.getloadavg(), "scenes": {}}
    for name, toml, make in scenes(names, args.scenes_dir):
        ref = reference(args.caustic, name, toml, args.reference_spp) if args.reference_spp else None
        cache = {}
        c = {"wall": [], "render": [], "a": [], "b": []}
        m = {s: {"wall": [], "a": [], "b": []} for s in samplers}
        for r in range(args.rounds):
            for which, seed in (("a", seed_a + 100 * r), ("b", seed_b + 100 * r)):
                out = os.path.join(OUT_DIR, f"{name}.caustic.{which}.exr")
                wall, render, img, cmd = caustic_render(args.caustic, toml, args.spp, seed, out, args.threads)
                c["wall"].append(wall)
                c["render"].append(render)
                c[which].append(img)
                for s in samplers:
                    t, mimg = mitsuba_render(mi, make, args.spp, seed, s, cache)
                    m[s]["wall"].append(t)
                    m[s][which].append(mimg)
            print(f"[{name}] round {r + 1}: caustic {c['wall'][-2]:.2f}/{c['wall'][-1]:.2f} s, "
                  + ", ".join(f"mitsuba {s} {m[s]['wall'][-2]:.2f}/{m[s]['wall'][-1]:.2f} s" for s in samplers),
                  flush=True)
        cs = summarize(c["wall"], c["a"], c["b"], ref)
        # the reference's own per-pixel variance, subtracted from every MSE below
        ref_var = cs["variance"] * args.spp / args.reference_spp if ref is not None else 0.0
        cs["reference_variance"] = ref_var
        if ref is not None:
            cs["error"] = cs["mse_vs_reference"] - ref_var
        cs["render_seconds_median"] = statistics.median(c["render"])
        cs["command"] = cmd
        res = {"caustic": cs, "mitsuba": {}}
        for s in samplers:
            ms = summarize(m[s]["wall"], m[s]["a"], m[s]["b"], ref)
            ms["load_seconds"] = cache[(args.spp, s)][1]
            eff = (ms["variance"] * ms["seconds_median"]) / (cs["variance"] * cs["seconds_median"])
            eff_render = (ms["variance"] * ms["seconds_median"]) / (cs["variance"] * cs["render_seconds_median"])
            dmeans = [(a - b) / math.hypot(cs["mean_se"], ms["mean_se"]) for a, b in zip(cs["means"], ms["means"])]
            rel = [(a - b) / b for a, b in zip(cs["means"], ms["means"])]
            if ref is not None:
                ms["error"] = ms["mse_vs_reference"] - ref_var
                ms["efficiency_by_reference_error"] = ((ms["error"] * ms["seconds_median"])
                                                       / (cs["error"] * cs["seconds_median"]))
            ms.update({"efficiency_caustic_over_mitsuba": eff,
                       "efficiency_caustic_render_only_over_mitsuba": eff_render,
                       "means_diff_in_se": dmeans, "means_rel_diff": rel})
            res["mitsuba"][s] = ms
        results["scenes"][name] = res

    results["loadavg_end"] = os.getloadavg()
    with open(args.json, "w") as f:
        json.dump(results, f, indent=2)

    print(f"\nMitsuba {results['mitsuba']}; {args.spp} spp, {args.rounds} rounds of two seeds; "
          f"caustic {results['caustic']}")
    print(f"{'scene':<16}{'sampler':<12}{'c s':>7}{'c rend':>7}{'m s':>7}{'c var':>10}{'m var':>10}"
          f"{'c Msps':>8}{'m Msps':>8}{'eff c/m':>9}{'(render)':>9}{'c err':>10}{'m err':>10}{'eff ref':>8}"
          "   means c-m (SE)")
    for name, res in results["scenes"].items():
        cs = res["caustic"]
        img = peerlib.read_exr(os.path.join(OUT_DIR, f"{name}.caustic.a.exr"))
        npix = img.shape[0] * img.shape[1]
        for s, ms in res["mitsuba"].items():
            print(f"{name:<16}{s:<12}{cs['seconds_median']:>7.2f}{cs['render_seconds_median']:>7.2f}"
                  f"{ms['seconds_median']:>7.2f}{cs['variance']:>10.3e}{ms['variance']:>10.3e}"
                  f"{npix * args.spp / cs['seconds_median'] / 1e6:>8.2f}{npix * args.spp / ms['seconds_median'] / 1e6:>8.2f}"
                  f"{ms['efficiency_caustic_over_mitsuba']:>9.2f}{ms['efficiency_caustic_render_only_over_mitsuba']:>9.2f}"
                  f"{cs.get('error', float('nan')):>10.3e}{ms.get('error', float('nan')):>10.3e}"
                  f"{ms.get('efficiency_by_reference_error', float('nan')):>8.2f}   "
                  + " ".join(f"{x:+.1f}" for x in ms["means_diff_in_se"])
                  + "  (" + " ".join(f"{x * 100:+.3f}%" for x in ms["means_rel_diff"]) + ")")
    print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
