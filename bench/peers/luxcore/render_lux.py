"""Render a caustic scene file with LuxCoreRender (pyluxcore) and write its raw film.

    python3 bench/peers/luxcore/render_lux.py SCENE.toml -o OUT.pfm [--png OUT.png]
        [--engine BIDIRVMCPU|PATHCPU|BIDIRCPU] (--seconds T | --passes N) [--threads 2]
        [--seed S] [--sampler SOBOL|RANDOM] [--vm key=value ...] [--json OUT.json]

The image is LuxCore's RGB film output (the sum of its per-pixel normalised and per-screen
normalised radiance, i.e. camera paths and light-tracing splats, no image pipeline: linear
float). --seconds stops the session once LuxCore's own render time reaches T (checked
every 20 ms); the times recorded are that render time, the wall time from Start to Stop,
and the scene setup (mesh definition, parse, session creation incl. the BVH) separately.
Not part of cargo test/CI; see bench/luxcore.md.
"""

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import imgio  # noqa: E402
import lux_scene  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--png")
    ap.add_argument("--engine", default="BIDIRVMCPU")
    ap.add_argument("--seconds", type=float)
    ap.add_argument("--passes", type=int)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sampler", default="SOBOL")
    ap.add_argument("--max-depth", type=int, default=64)
    ap.add_argument("--vm", action="append", default=[], help="bidirvm.KEY=VALUE")
    ap.add_argument("--bucket-size", type=int, default=1)
    ap.add_argument("--row-shift", type=float, default=1.0, help="see lux_scene.build_scene")
    ap.add_argument("--set", action="append", default=[], help="any LuxCore property KEY=VALUE (last word)")
    ap.add_argument("--json")
    ap.add_argument("--log", action="store_true", help="show LuxCore's log")
    a = ap.parse_args()
    if (a.seconds is None) == (a.passes is None):
        ap.error("give exactly one of --seconds and --passes")

    import pyluxcore

    pyluxcore.Init((lambda msg: print(msg, file=sys.stderr)) if a.log else (lambda msg: None))
    t0 = time.perf_counter()
    c0 = time.process_time()
    desc = lux_scene.load(a.scene)
    scene = lux_scene.build_scene(pyluxcore, desc, row_shift=a.row_shift)
    vm = dict(kv.split("=", 1) for kv in a.vm)
    props = lux_scene.config_props(pyluxcore, desc, a.engine, a.threads, a.seed,
                                   passes=a.passes, sampler=a.sampler, max_depth=a.max_depth, vm=vm,
                                   bucket_size=a.bucket_size)
    if a.set:
        props.Set(pyluxcore.Properties().SetFromString("\n".join(kv.replace("=", " = ", 1) for kv in a.set)))
    config = pyluxcore.RenderConfig(props, scene)
    session = pyluxcore.RenderSession(config)
    t_setup = time.perf_counter() - t0

    t1 = time.perf_counter()
    c1 = time.process_time()
    session.Start()
    stats = None
    while True:
        time.sleep(0.02)
        session.UpdateStats()
        stats = session.GetStats()
        rtime = stats.Get("stats.renderengine.time").GetFloat()
        if a.seconds is not None and rtime >= a.seconds:
            break
        if a.passes is not None and session.HasDone():
            break
    session.Stop()
    t_render = time.perf_counter() - t1
    cpu_render = time.process_time() - c1
    session.UpdateStats()
    stats = session.GetStats()

    film = session.GetFilm()
    w, h = film.GetWidth(), film.GetHeight()
    buf = np.zeros((h, w, 3), dtype=np.float32)
    film.GetOutputFloat(pyluxcore.FilmOutputType.RGB, buf)
    # LuxCore's film row 0 is the bottom of the image.
    img = buf[::-1].astype(np.float64)
    imgio.write_pfm(a.output, img)
    if a.png:
        imgio.write_png(a.png, img)

    def stat(k, kind="GetFloat"):
        try:
            return getattr(stats.Get(k), kind)()
        except Exception:
            return None

    info = {
        "engine": a.engine,
        "scene": a.scene,
        "seed": a.seed,
        "threads": a.threads,
        "sampler": a.sampler,
        "vm": vm,
        "set": a.set,
        "bucket_size": a.bucket_size,
        "row_shift": a.row_shift,
        "luxcore_version": pyluxcore.Version(),
        "setup_s": t_setup,
        "render_wall_s": t_render,
        "render_cpu_s": cpu_render,
        "luxcore_time_s": stat("stats.renderengine.time"),
        "pass": stat("stats.renderengine.pass", "GetInt"),
        "total_samplecount": stat("stats.renderengine.total.samplecount"),
        "means": imgio.channel_means(img),
        "total_cpu_s": time.process_time() - c0,
    }
    if a.json:
        with open(a.json, "w") as f:
            json.dump(info, f, indent=1)
    print(json.dumps(info), flush=True)
    sys.stderr.flush()
    # pyluxcore 2.11.2 can crash (SIGSEGV) tearing its objects down at interpreter exit, after
    # everything is written; leave without running those destructors.
    os._exit(0)


if __name__ == "__main__":
    main()
