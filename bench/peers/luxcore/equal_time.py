"""Equal-time error: LuxCoreRender's BIDIRVMCPU (and PATHCPU) against caustic's vcm, path
and sppm on one scene, over the whole image and in the caustic region, against the
reference of make_reference.py. Not part of cargo test/CI; figures in bench/luxcore.md.

    python3 bench/peers/luxcore/equal_time.py [--scene scenes/cornell-spheres.toml]
        [--times 2,5,10,20] [--methods lux-bidirvm,caustic-vcm,caustic-path] [--rounds 1]
        [--out bench/peers/out/luxcore/equal-time.jsonl] [--summary-only]

Each round runs every (time, method) pair once, methods alternating within each time (in
reverse order on odd rounds), on 2 threads; every run is one JSON line (appended, so runs
accumulate), with the load average before and after it, and its image is kept under
out/luxcore/runs/ (errors are computed from the images, so a new reference re-scores old
runs). Two rounds give each budget two independent renders, whose difference measures
each method's noise alone (relmse_noise, region_rmse_noise: LuxCore's BiDir bias, see
bench/luxcore.md, cancels there). Errors, each
less the reference's own noise (the reference and the renders are independent, so their
squared errors add): relMSE = mean((a - r)^2 / (r^2 + 0.01)) (docs/compare.md), RMSE, and
the caustic region's RMSE (x 160..216, y 226..252, channels averaged, as
crates/caustic-core/examples/caustic_region.rs). Times: each render's own render time
(caustic: its summary line; LuxCore: Start to Stop, after the scene is built) and the CPU
seconds of the child process (all threads).

The summary interpolates each caustic method's error-vs-time curve (log-log; beyond its
ends error ~ t^-1/2, marked ~) at every LuxCore point: the time caustic needs for the
error LuxCore reached, and the ratio.
"""

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, HERE)
import imgio  # noqa: E402

OUT = os.path.join(REPO, "bench", "peers", "out", "luxcore")
REGION_X = (160, 216)
REGION_Y = (226, 252)

CAUSTIC_INTEGRATOR = {"caustic-vcm": "vcm", "caustic-path": "path", "caustic-sppm": "sppm",
                      "caustic-bdpt": "bdpt"}
LUX_ENGINE = {"lux-bidirvm": "BIDIRVMCPU", "lux-bidirvm-matched": "BIDIRVMCPU",
              "lux-bidirvm-norr": "BIDIRVMCPU", "lux-path": "PATHCPU",
              "lux-bidir": "BIDIRCPU"}
# lux-bidirvm-matched: caustic vcm's merging settings in LuxCore's terms: initial radius
# 0.0173 (1/200 of the box diagonal) = 0.01 x the scene's bounding-sphere radius sqrt(3),
# alpha 2/3, and 65536 light paths an iteration (one per pixel; LuxCore's count is per
# render thread, 2 threads).
LUX_EXTRA = {"lux-bidirvm-matched": ["--vm", "startradius.scale=0.01", "--vm", "alpha=0.6667",
                                     "--vm", "lightpath.count=32768"],
              # No Russian roulette (depth 16): LuxCore's bidirectional engines are biased
              # with it (bench/luxcore.md) and agree with its path tracer without it.
              "lux-bidirvm-norr": ["--max-depth", "16", "--set", "path.russianroulette.depth=16"]}
# The sampler LuxCore's bidirectional engines run with here (bench/luxcore.md: SOBOL did not
# finish one BIDIRVMCPU iteration of 16384 light paths in 15 s).
LUX_SAMPLER = {"BIDIRVMCPU": "RANDOM", "BIDIRCPU": "RANDOM", "PATHCPU": "SOBOL"}


def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_one(method, scene, seconds, seed, caustic, tmpdir, lux_args):
    out = os.path.join(tmpdir, f"{method}-{seconds:g}-{seed}.pfm")
    c0, t0 = child_cpu(), time.perf_counter()
    load0 = os.getloadavg()
    info = {}
    if method in CAUSTIC_INTEGRATOR:
        cmd = [caustic, "render", scene, "--integrator", CAUSTIC_INTEGRATOR[method], "--time-limit",
               f"{seconds:g}s", "--threads", "2", "--seed", str(seed), "-o", out]
        p = subprocess.run(cmd, capture_output=True, text=True, check=True)
        m = re.search(r"(\d+) spp: ([0-9.]+) s \(scene build ([0-9.]+) s\)", p.stdout + p.stderr)
        info = {"spp": int(m.group(1)), "render_s": float(m.group(2)), "build_s": float(m.group(3))}
    else:
        cmd = [sys.executable, os.path.join(HERE, "render_lux.py"), scene, "-o", out, "--engine",
               LUX_ENGINE[method], "--seconds", f"{seconds:g}", "--threads", "2", "--seed", str(seed)]
        cmd += ["--sampler", LUX_SAMPLER[LUX_ENGINE[method]]] + LUX_EXTRA.get(method, []) + lux_args
        p = subprocess.run(cmd, capture_output=True, text=True, check=True)
        d = json.loads(p.stdout.strip().splitlines()[-1])
        info = {"spp": d["total_samplecount"] / 65536.0, "render_s": d["render_wall_s"],
                "build_s": d["setup_s"], "luxcore_time_s": d["luxcore_time_s"], "pass": d["pass"],
                "sampler": d["sampler"], "vm": d["vm"], "bucket_size": d["bucket_size"]}
    info.update({"method": method, "target_s": seconds, "seed": seed, "cmd": " ".join(cmd),
                 "process_wall_s": time.perf_counter() - t0, "cpu_s": child_cpu() - c0,
                 "load_before": load0, "load_after": os.getloadavg(), "image": out})
    return info


def errors(img, ref, var):
    d2 = (img - ref) ** 2
    w = 1.0 / (ref**2 + imgio.REL_MSE_EPS)
    ys, xs = slice(*REGION_Y), slice(*REGION_X)
    reg = float(d2[ys, xs].mean() - var[ys, xs].mean())
    return {
        "relmse": float((d2 * w).mean() - (var * w).mean()),
        "relmse_raw": float((d2 * w).mean()),
        "rmse": float(np.sqrt(max(0.0, d2.mean() - var.mean()))),
        "region_rmse": float(np.sqrt(max(0.0, reg))),
        "region_rmse_raw": float(np.sqrt(d2[ys, xs].mean())),
        "means": imgio.channel_means(img),
        "region_mean": float(img[ys, xs].mean()),
    }


def noise_only(a, b, ref):
    """The noise part of the errors from two independent renders of one method and budget:
    E[(a - b)^2] / 2 is the variance of one, whatever the method's bias (it cancels)."""
    d2 = (a - b) ** 2 / 2
    w = 1.0 / (ref**2 + imgio.REL_MSE_EPS)
    ys, xs = slice(*REGION_Y), slice(*REGION_X)
    return {"relmse_noise": float((d2 * w).mean()), "region_rmse_noise": float(np.sqrt(d2[ys, xs].mean()))}


def interp_time(curve, err, squared=False):
    """Time at which `curve` [(t, e)] (t ascending) reaches `err`, log-log; (t, extrapolated).
    Beyond the ends: an RMSE falls as t^-1/2, a squared error (relMSE) as t^-1."""
    pts = sorted(curve)
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if min(e0, e1) <= err <= max(e0, e1) and e0 != e1:
            s = (np.log(err) - np.log(e0)) / (np.log(e1) - np.log(e0))
            return float(np.exp(np.log(t0) + s * (np.log(t1) - np.log(t0)))), False
    end = pts[-1] if err < pts[-1][1] else pts[0]
    return end[0] * (end[1] / err) ** (1 if squared else 2), True


def add_errors(rows, ref, var):
    """Errors of every run from its kept image, and the noise-only errors of each pair of
    runs of one method and budget (the first two)."""
    cache = {}
    for r in rows:
        if os.path.exists(r["image"]):
            cache[r["image"]] = imgio.read_pfm(r["image"])
            r.update(errors(cache[r["image"]], ref, var))
    groups = {}
    for r in rows:
        if r["image"] in cache and r["spp"] > 0:
            groups.setdefault((r["method"], r["target_s"]), []).append(r)
    for rs in groups.values():
        if len(rs) >= 2:
            nz = noise_only(cache[rs[0]["image"]], cache[rs[1]["image"]], ref)
            for r in rs:
                r.update(nz)


def summary(rows, key_time="render_s"):
    by = {}
    lines = []
    for r in rows:
        if "relmse" in r and r["spp"] == 0:
            lines.append(f"  (left out: {r['method']} T={r['target_s']:g} seed {r['seed']}: no pass finished in "
                         f"{r[key_time]:.2f} s)")
        elif "relmse" in r:
            by.setdefault(r["method"], {}).setdefault(r["target_s"], []).append(r)
    for metric in ("relmse", "region_rmse", "relmse_noise", "region_rmse_noise"):
        lines.append(f"\n{metric} (time = {key_time}; per target time: median over runs)")
        curves = {}
        for m, d in sorted(by.items()):
            pts = []
            for t, rs in sorted(d.items()):
                if metric not in rs[0]:
                    continue
                tt = float(np.median([r[key_time] for r in rs]))
                ee = float(np.median([max(r[metric], 1e-12) for r in rs]))
                pts.append((tt, ee))
                means = np.median([r["means"] for r in rs], axis=0)
                lines.append(f"  {m:20s} T={t:5g}: {len(rs)} run(s), time {tt:7.2f} s, spp {np.median([r['spp'] for r in rs]):8.2f}, "
                             f"{metric} {ee:.5g}, cpu {np.median([r['cpu_s'] for r in rs]):6.1f} s, "
                             f"load {np.median([r['load_before'][0] for r in rs]):.1f}, means {np.round(means, 4).tolist()}")
            if pts:
                curves[m] = pts
        # relMSE is a squared error: at equal error its time ratio is read on relMSE itself
        for lux in [m for m in curves if m.startswith("lux-")]:
            for c in [m for m in curves if m.startswith("caustic-")]:
                for t, e in curves[lux]:
                    tc, ext = interp_time(curves[c], e, squared=metric.startswith("relmse"))
                    lines.append(f"  {lux} at {t:6.2f} s reaches {e:.4g}; {c} needs {'~' if ext else ''}{tc:.2f} s: "
                                 f"ratio {t / tc:.2f}x")
        # Against the path tracer: at each of its points (time T, error e), the time every
        # other method needs for e, and T over that (bench/caustic-region.md's T/10 claim).
        if "caustic-path" in curves:
            for c in [m for m in curves if m != "caustic-path"]:
                for t, e in curves["caustic-path"]:
                    tc, ext = interp_time(curves[c], e, squared=metric.startswith("relmse"))
                    lines.append(f"  caustic-path at {t:6.2f} s reaches {e:.4g}; {c} needs {'~' if ext else ''}{tc:.2f} s: "
                                 f"T/{t / tc:.1f}")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=os.path.join(REPO, "scenes", "cornell-spheres.toml"))
    ap.add_argument("--times", default="2,5,10,20")
    ap.add_argument("--methods", default="lux-bidirvm,caustic-vcm,caustic-path")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--caustic", default=os.path.join(REPO, "target", "release", "caustic"))
    ap.add_argument("--out")
    ap.add_argument("--lux-arg", action="append", default=[], help="passed to render_lux.py")
    ap.add_argument("--summary-only", action="store_true")
    ap.add_argument("--time-key", default="render_s", choices=["render_s", "cpu_s", "process_wall_s"],
                    help="the time the summary's curves and ratios use")
    a = ap.parse_args()
    name = os.path.splitext(os.path.basename(a.scene))[0]
    out = a.out or os.path.join(OUT, f"equal-time-{name}.jsonl")
    ref_path = os.path.join(OUT, "ref", f"{name}.ref.pfm")
    ref = var = None
    if os.path.exists(ref_path):
        ref = imgio.read_pfm(ref_path)
        var = imgio.read_pfm(os.path.join(OUT, "ref", f"{name}.ref-var.pfm"))
    rows = []
    if os.path.exists(out):
        rows = [json.loads(line) for line in open(out) if line.strip()]
    if not a.summary_only:
        tmp = os.path.join(OUT, "runs", name)
        os.makedirs(tmp, exist_ok=True)
        times = [float(x) for x in a.times.split(",")]
        methods = a.methods.split(",")
        for rnd in range(a.rounds):
            for t in times:
                order = methods if rnd % 2 == 0 else methods[::-1]
                for m in order:
                    seed = 1 + len(rows)
                    r = run_one(m, a.scene, t, seed, a.caustic, tmp, a.lux_arg)
                    cstate = r["image"][:-4] + ".cstate"
                    if os.path.exists(cstate):
                        os.remove(cstate)
                    rows.append(r)
                    with open(out, "a") as f:
                        f.write(json.dumps(r) + "\n")
                    e = errors(imgio.read_pfm(r["image"]), ref, var) if ref is not None else {}
                    print(f"{m:20s} T={t:4g}: {r['render_s']:6.2f} s ({r['cpu_s']:5.1f} cpu), spp {r['spp']:.1f}, "
                          f"relMSE {e.get('relmse', float('nan')):.5f}, region {e.get('region_rmse', float('nan')):.4f}, "
                          f"load {r['load_before'][0]:.1f}->{r['load_after'][0]:.1f}", flush=True)
    if ref is None:
        print("no reference yet (make_reference.py): errors not computed")
        return
    add_errors(rows, ref, var)
    print(summary(rows, a.time_key))


if __name__ == "__main__":
    main()
