#!/usr/bin/env python3
"""Compare caustic with Mitsuba 3 on the canonical Cornell scenes (shared/scenes/cornell.md).

Needs the references of make_reference.py (bench/peers/reference/NAME.exr). For each scene:

 (a) Mitsuba 3 (llvm_ad_rgb) renders at --mitsuba-spp (256): one warm-up render at 4 spp
     first (JIT compile / kernel cache), then the timed render (mi.render + eval only; scene
     loading excluded). RMSE vs the reference.
 (b) caustic renders at increasing spp:
        caustic render scenes/NAME.toml --integrator path --spp N -o out.exr --quiet
     timed as the wall time of the process (includes process start, scene build, BVH and EXR
     write; these are small next to the render). RMSE vs the reference.
 (c) equal-error time: caustic's time to reach Mitsuba's RMSE, interpolated log-log between
     the two spp levels that bracket it (extrapolated with RMSE ~ 1/sqrt(time) from the
     nearest level when none bracket it), and the ratio caustic_time / mitsuba_time.
 (d) per-channel image means of caustic at the highest spp vs the reference (must agree
     within 1 %), and the per-pixel RMSE of caustic vs Mitsuba at equal spp (256).

RMSE values are over all pixels and channels of linear radiance. "rmse" is raw; "rmse_corr"
subtracts the reference's own noise (its estimated per-pixel variance, reference/NAME.var.exr)
from the mean squared error.

    python3 bench/peers/compare.py                       # full comparison
    python3 bench/peers/compare.py --mitsuba-only        # only the Mitsuba side
    python3 bench/peers/compare.py --scene cornell-diffuse --caustic-spp 16,64,256,1024

Writes bench/peers/out/compare.json (and the images it rendered under bench/peers/out/).
"""

import argparse
import json
import math
import os
import re
import resource
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peerlib  # noqa: E402
from peerlib import np  # noqa: E402

OUT_DIR = os.path.join(peerlib.HERE, "out")
SCENES = ["cornell-diffuse", "cornell-spheres"]


def load_reference(name):
    exr, var_exr, js = peerlib.ref_paths(name)
    if not os.path.exists(exr):
        sys.exit(f"missing reference {exr}: run bench/peers/make_reference.py first")
    ref = peerlib.read_exr(exr)
    var = peerlib.read_exr(var_exr) if os.path.exists(var_exr) else np.zeros_like(ref)
    info = json.load(open(js)) if os.path.exists(js) else {}
    return ref, var, info


def errors(img, ref, var):
    d2 = np.mean((img - ref) ** 2)
    return {
        "rmse": float(math.sqrt(d2)),
        "rmse_corr": float(math.sqrt(max(d2 - float(var.mean()), 0.0))),
    }


def diagnostics(img, ref):
    """Hints for a systematic mismatch: mirrored image, pixel offsets, blocky bias."""
    out = {"rmse_vs_ref_flipped_lr": peerlib.rmse(img, ref[:, ::-1]),
           "rmse_vs_ref_flipped_ud": peerlib.rmse(img, ref[::-1, :])}
    best = None
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            a = img[max(dy, 0):img.shape[0] + min(dy, 0), max(dx, 0):img.shape[1] + min(dx, 0)]
            b = ref[max(-dy, 0):ref.shape[0] + min(-dy, 0), max(-dx, 0):ref.shape[1] + min(-dx, 0)]
            r = peerlib.rmse(a, b)
            if best is None or r < best[0]:
                best = (r, dx, dy)
    out["best_shift_px"] = {"dx": best[1], "dy": best[2], "rmse": best[0]}
    # 16x16-pixel block means: noise averages out, bias stays
    h, w = (ref.shape[0] // 16) * 16, (ref.shape[1] // 16) * 16
    bi = img[:h, :w].reshape(h // 16, 16, w // 16, 16, 3).mean(axis=(1, 3))
    br = ref[:h, :w].reshape(h // 16, 16, w // 16, 16, 3).mean(axis=(1, 3))
    rel = np.abs(bi - br) / np.maximum(br, 1e-3)
    iy, ix, ic = np.unravel_index(np.argmax(rel), rel.shape)
    out["block16_max_rel_diff"] = {"value": float(rel.max()), "block_row": int(iy),
                                   "block_col": int(ix), "channel": "RGB"[ic]}
    out["block16_rmse"] = peerlib.rmse(bi, br)
    return out


def mitsuba_side(name, spp, seed, ref, var, repeats, sampler):
    scene = peerlib.load_scene(name, spp, sampler)
    peerlib.render(scene, 4, seed + 12345)  # warm-up: JIT / kernel cache
    walls, cpus = [], []
    for _ in range(repeats):  # same seed each time: same image, best-of timing
        img, wall, cpu_s = peerlib.render(scene, spp, seed, cpu=True)
        walls.append(wall)
        cpus.append(cpu_s)
    peerlib.write_exr(os.path.join(OUT_DIR, f"{name}.mitsuba.{sampler}.{spp}spp.exr"), img)
    r = {"spp": spp, "seed": seed, "sampler": sampler, "seconds": min(walls), "cpu_seconds": min(cpus),
         "all_seconds": walls, "means": peerlib.channel_means(img)}
    r.update(errors(img, ref, var))
    return r, img


SUMMARY_RE = re.compile(r" spp: ([0-9.]+) s ")


def caustic_run(binary, scene_file, spp, out, threads, seed, use_summary):
    cmd = [binary, "render", scene_file, "--integrator", "path", "--spp", str(spp), "-o", out]
    if threads:
        cmd += ["--threads", str(threads)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    if not use_summary:
        cmd.append("--quiet")
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_s = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    secs = wall
    if use_summary:
        m = SUMMARY_RE.search(p.stderr)
        if m:
            secs = float(m.group(1))
    return cmd, secs, wall, cpu_s


def equal_error_time(levels, target):
    """levels: list of (spp, seconds, rmse), increasing spp. Time at which rmse == target."""
    pts = sorted(levels)
    for (s0, t0, e0), (s1, t1, e1) in zip(pts, pts[1:]):
        if (e0 - target) * (e1 - target) <= 0 and e0 != e1:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0))), "interpolated"
    # not bracketed: extrapolate from the nearest level with rmse ~ t^-1/2
    s, t, e = min(pts, key=lambda p: abs(math.log(p[2] / target)))
    return t * (e / target) ** 2, "extrapolated"


def fmt(v, p=4):
    return f"{v:.{p}g}" if isinstance(v, float) else str(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--caustic", default=os.path.join(peerlib.REPO, "target", "release", "caustic"))
    ap.add_argument("--scene", action="append", choices=SCENES)
    ap.add_argument("--scenes-dir", default=os.path.join(peerlib.REPO, "scenes"))
    ap.add_argument("--mitsuba-spp", type=int, default=256)
    ap.add_argument("--mitsuba-seed", type=int, default=0)
    ap.add_argument("--mitsuba-sampler", default="independent",
                    help="Mitsuba sampler plugin (independent, stratified, multijitter, ldsampler, ...)")
    ap.add_argument("--caustic-spp", default="16,36,64,144,256,576,1024",
                    help="comma-separated spp levels (must include --mitsuba-spp for the equal-spp RMSE)")
    ap.add_argument("--threads", type=int, default=None, help="caustic --threads (default: all cores)")
    ap.add_argument("--caustic-seed", type=int, default=None)
    ap.add_argument("--summary-time", action="store_true",
                    help="run caustic without --quiet and take the render time from its summary "
                         "line (excludes scene build and image write) instead of process wall time")
    ap.add_argument("--mitsuba-only", action="store_true")
    ap.add_argument("--repeats", type=int, default=1,
                    help="time the Mitsuba render this many times and keep the fastest")
    ap.add_argument("--json", default=os.path.join(OUT_DIR, "compare.json"))
    args = ap.parse_args()

    mi = peerlib.mitsuba("llvm_ad_rgb")
    import drjit as dr

    os.makedirs(OUT_DIR, exist_ok=True)
    levels = sorted({int(x) for x in args.caustic_spp.split(",") if x})
    results = {"mitsuba": f"{mi.__version__} llvm_ad_rgb (drjit {dr.__version__}, "
                          f"{dr.thread_count()} threads)",
               "caustic": None if args.mitsuba_only else os.path.abspath(args.caustic),
               "caustic_timing": "summary render time" if args.summary_time else "process wall time",
               "loadavg_start": os.getloadavg(),
               "scenes": {}}
    for name in args.scene or SCENES:
        ref, var, rinfo = load_reference(name)
        res = {"reference": {"spp": rinfo.get("spp"), "means": peerlib.channel_means(ref),
                             "noise_rmse": float(math.sqrt(var.mean()))}}
        m, mimg = mitsuba_side(name, args.mitsuba_spp, args.mitsuba_seed, ref, var, args.repeats,
                               args.mitsuba_sampler)
        res["mitsuba"] = m
        print(f"[{name}] mitsuba {m['sampler']} {m['spp']} spp: {m['seconds']:.2f} s, rmse {m['rmse']:.5f} "
              f"(corr {m['rmse_corr']:.5f}); reference {rinfo.get('spp')} spp, own noise rmse "
              f"{res['reference']['noise_rmse']:.5f}", flush=True)
        if not args.mitsuba_only:
            scene_file = os.path.join(args.scenes_dir, f"{name}.toml")
            runs = []
            imgs = {}
            for spp in levels:
                out = os.path.join(OUT_DIR, f"{name}.caustic.{spp}spp.exr")
                cmd, secs, wall, cpu_s = caustic_run(args.caustic, scene_file, spp, out, args.threads,
                                              args.caustic_seed, args.summary_time)
                img = peerlib.read_exr(out)
                if img.shape != ref.shape:
                    sys.exit(f"{out}: shape {img.shape} != reference {ref.shape}")
                imgs[spp] = img
                r = {"spp": spp, "seconds": secs, "wall": wall, "cpu_seconds": cpu_s,
                     "means": peerlib.channel_means(img)}
                r.update(errors(img, ref, var))
                runs.append(r)
                print(f"[{name}] caustic {spp} spp: {secs:.2f} s, rmse {r['rmse']:.5f} "
                      f"(corr {r['rmse_corr']:.5f})", flush=True)
            res["caustic_command"] = (" ".join(cmd).replace(f"--spp {levels[-1]}", "--spp N")
                                      .replace(f".{levels[-1]}spp.", ".Nspp."))
            res["caustic"] = runs
            t_eq, how = equal_error_time([(r["spp"], r["seconds"], r["rmse_corr"]) for r in runs],
                                         m["rmse_corr"])
            c_eq, _ = equal_error_time([(r["spp"], r["cpu_seconds"], r["rmse_corr"]) for r in runs],
                                       m["rmse_corr"])
            s_eq, _ = equal_error_time([(r["spp"], float(r["spp"]), r["rmse_corr"]) for r in runs],
                                       m["rmse_corr"])
            res["equal_error"] = {"target_rmse_corr": m["rmse_corr"], "caustic_seconds": t_eq,
                                  "how": how, "mitsuba_seconds": m["seconds"],
                                  "ratio_caustic_over_mitsuba": t_eq / m["seconds"],
                                  "caustic_cpu_seconds": c_eq, "mitsuba_cpu_seconds": m["cpu_seconds"],
                                  "cpu_ratio_caustic_over_mitsuba": c_eq / m["cpu_seconds"],
                                  "caustic_spp_equiv": s_eq}
            hi = runs[-1]
            rel = [(c - r) / r for c, r in zip(hi["means"], res["reference"]["means"])]
            res["means_check"] = {"caustic_spp": hi["spp"], "caustic": hi["means"],
                                  "reference": res["reference"]["means"], "rel_diff": rel,
                                  "ok_1pct": all(abs(x) < 0.01 for x in rel)}
            res["diagnostics_high_spp"] = diagnostics(imgs[hi["spp"]], ref)
            if args.mitsuba_spp in imgs:
                c = next(r for r in runs if r["spp"] == args.mitsuba_spp)
                res["equal_spp"] = {
                    "spp": args.mitsuba_spp,
                    "rmse_caustic_vs_mitsuba": peerlib.rmse(imgs[args.mitsuba_spp], mimg),
                    "expected_if_both_unbiased": float(math.sqrt(c["rmse_corr"] ** 2 + m["rmse_corr"] ** 2)),
                }
        results["scenes"][name] = res

    results["loadavg_end"] = os.getloadavg()
    with open(args.json, "w") as f:
        json.dump(results, f, indent=2)

    # table
    print()
    print(f"Mitsuba {results['mitsuba']}; caustic timing: {results['caustic_timing']}")
    for name, res in results["scenes"].items():
        m = res["mitsuba"]
        print(f"\n== {name}  (reference {res['reference']['spp']} spp, means "
              f"{', '.join(f'{x:.5f}' for x in res['reference']['means'])})")
        print(f"{'renderer':<10}{'spp':>6}{'time s':>9}{'cpu s':>9}{'rmse':>10}{'rmse_corr':>11}   means R G B")
        print(f"{'mitsuba':<10}{m['spp']:>6}{m['seconds']:>9.2f}{m['cpu_seconds']:>9.2f}{m['rmse']:>10.5f}{m['rmse_corr']:>11.5f}   "
              + " ".join(f"{x:.5f}" for x in m["means"]))
        for r in res.get("caustic") or []:
            print(f"{'caustic':<10}{r['spp']:>6}{r['seconds']:>9.2f}{r['cpu_seconds']:>9.2f}{r['rmse']:>10.5f}{r['rmse_corr']:>11.5f}   "
                  + " ".join(f"{x:.5f}" for x in r["means"]))
        if "equal_error" in res:
            e = res["equal_error"]
            print(f"equal-error time ({e['how']}): caustic {e['caustic_seconds']:.2f} s vs mitsuba "
                  f"{e['mitsuba_seconds']:.2f} s -> ratio caustic/mitsuba = {e['ratio_caustic_over_mitsuba']:.2f} "
                  f"(CPU-time ratio {e['cpu_ratio_caustic_over_mitsuba']:.2f}; caustic needs "
                  f"~{e['caustic_spp_equiv']:.0f} spp)")
            mc = res["means_check"]
            print(f"means caustic@{mc['caustic_spp']} vs reference: rel diff "
                  + ", ".join(f"{c}={x * 100:+.3f}%" for c, x in zip("RGB", mc["rel_diff"]))
                  + ("  OK (<1%)" if mc["ok_1pct"] else "  MISMATCH (>=1%)"))
            if "equal_spp" in res:
                q = res["equal_spp"]
                print(f"per-pixel rmse caustic vs mitsuba @ {q['spp']} spp: "
                      f"{q['rmse_caustic_vs_mitsuba']:.5f} (expected {q['expected_if_both_unbiased']:.5f} "
                      f"if both unbiased)")
            d = res["diagnostics_high_spp"]
            print(f"diagnostics: 16px-block max rel diff {d['block16_max_rel_diff']['value'] * 100:.2f}% "
                  f"(block r{d['block16_max_rel_diff']['block_row']} c{d['block16_max_rel_diff']['block_col']} "
                  f"{d['block16_max_rel_diff']['channel']}), best shift {d['best_shift_px']}")
    print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
