"""Shared helpers for the Mitsuba 3 peer comparison (bench/peers/). Not part of cargo test/CI."""

import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
REF_DIR = os.path.join(HERE, "reference")
sys.path.insert(0, os.path.join(HERE, "mitsuba"))

# Dr.Jit's LLVM backend needs LLVM >= 16 here: Debian bookworm's default libLLVM-15 aborts with
# "LLVM ERROR: Cannot select ... fminimum" when compiling Mitsuba's kernels.
_LLVM19 = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
if "DRJIT_LIBLLVM_PATH" not in os.environ and os.path.exists(_LLVM19):
    os.environ["DRJIT_LIBLLVM_PATH"] = _LLVM19

import numpy as np  # noqa: E402

_mi = None


def mitsuba(variant="llvm_ad_rgb"):
    """Import mitsuba and set the variant (once)."""
    global _mi
    import mitsuba as mi

    if _mi is None or mi.variant() != variant:
        mi.set_variant(variant)
    _mi = mi
    return mi


def read_exr(path):
    """Read an EXR (or any format Mitsuba's Bitmap reads) as float64 HxWx3 linear RGB."""
    mi = _mi or mitsuba("scalar_rgb")
    bmp = mi.Bitmap(path)
    bmp = bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False)
    return np.array(bmp, dtype=np.float64)


def write_exr(path, img):
    mi = _mi or mitsuba("scalar_rgb")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp.exr"
    mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32)).write(tmp)
    os.replace(tmp, path)


def load_scene(name, spp, sampler="independent"):
    mi = _mi or mitsuba()
    import cornell_scenes

    return mi.load_dict(cornell_scenes.scene_dict(name, spp=spp, sampler=sampler))


def render(scene, spp, seed, cpu=False):
    """Render one pass; returns (HxWx3 float64 image, wall seconds). Synchronous (forces eval).
    With cpu=True returns (image, wall seconds, CPU seconds of this process, all threads)."""
    mi = _mi
    import drjit as dr

    t0 = time.perf_counter()
    c0 = time.process_time()
    img = mi.render(scene, seed=seed, spp=spp)
    dr.eval(img)
    dr.sync_thread()
    a = np.array(img, dtype=np.float64)
    wall, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    return (a, wall, cpu_s) if cpu else (a, wall)


def channel_means(img):
    return [float(x) for x in img.reshape(-1, 3).mean(axis=0)]


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2)))


def ref_paths(name):
    return (os.path.join(REF_DIR, f"{name}.exr"),
            os.path.join(REF_DIR, f"{name}.var.exr"),
            os.path.join(REF_DIR, f"{name}.json"))
