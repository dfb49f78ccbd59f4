"""caustic scene file (TOML) -> LuxCoreRender scene and render configuration (pyluxcore).

Not part of cargo test/CI. Covers what the two canonical Cornell scenes use: a pinhole
camera, quads, spheres, and the diffuse / mirror / glass materials of docs/scene-format.md,
with a one- or two-sided emission. Anything else raises ValueError naming the key, so a
scene that converts is a scene that converts completely.

Translation (each line is a documented LuxCore behaviour, checked in bench/luxcore.md):
- camera: `perspective`, lookat orig/target/up, `fieldofview` = caustic's horizontal fov
  (LuxCore applies it to the shorter image side; the scenes are square, and a non-square
  image raises), and a screen window moved by one row (see `build_scene`).
- quad: two triangles with the winding whose normal is the quad's `facing` (LuxCore's
  triangle lights emit on the side of the geometric normal only).
- sphere: LuxCore has no analytic sphere; a UV sphere mesh (default 512 x 256 segments,
  vertices on the sphere, per-vertex normals exactly radial). Its triangles' centroids lie
  at most 3.3e-5 r (mean 2.5e-5 r) inside the sphere.
- diffuse -> `matte` (kd = albedo; reflects on both sides, like caustic's diffuse);
  mirror -> `mirror` (kr = reflectance); glass -> `glass` (kr = kt = 1, interiorior = ior,
  exteriorior = 1, no dispersion: exact unpolarized Fresnel, no absorption).
- emission: `emission` = caustic's radiance, `emission.gain` 1, `emission.power` 0 and
  `emission.efficency` 0 (no power normalisation: the emitted radiance is the colour times
  the gain), `emission.theta` 90, `emission.twosided` = caustic's `two_sided`.
"""

import math
import tomllib

import numpy as np


def _vec(v, n=3):
    if not isinstance(v, list) or len(v) != n:
        raise ValueError(f"expected a list of {n} numbers, got {v!r}")
    return [float(x) for x in v]


def _fmt(v):
    return " ".join(repr(float(x)) for x in v)


def quad_triangles(corners, facing):
    """The quad's 4 corners as 2 triangles whose geometric normal points along `facing`."""
    c = np.array([_vec(p) for p in corners], dtype=np.float64)
    n = np.cross(c[1] - c[0], c[2] - c[0])
    if np.dot(n, np.array(_vec(facing))) < 0:
        c = c[::-1].copy()
    return c, [(0, 1, 2), (0, 2, 3)]


def uv_sphere(center, radius, n_phi=512, n_theta=256):
    """Vertices, outward normals and triangles (outward winding) of a UV sphere."""
    center = np.array(center, dtype=np.float64)
    verts, normals = [], []
    for i in range(n_theta + 1):
        theta = math.pi * i / n_theta
        for j in range(n_phi):
            phi = 2 * math.pi * j / n_phi
            d = (math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi))
            normals.append(d)
            verts.append(tuple(center + radius * np.array(d)))
    tris = []
    for i in range(n_theta):
        for j in range(n_phi):
            a = i * n_phi + j
            b = i * n_phi + (j + 1) % n_phi
            c = (i + 1) * n_phi + j
            d = (i + 1) * n_phi + (j + 1) % n_phi
            # The poles' rows collapse to a point: skip the degenerate triangle there.
            if i != 0:
                tris.append((a, b, c))
            if i != n_theta - 1:
                tris.append((b, d, c))
    # Wind outwards (LuxCore's geometric normal is the winding's): test one triangle.
    v = np.array(verts)
    t0 = tris[len(tris) // 2]
    n = np.cross(v[t0[1]] - v[t0[0]], v[t0[2]] - v[t0[0]])
    if np.dot(n, v[t0[0]] - center) < 0:
        tris = [(a, c, b) for (a, b, c) in tris]
    return verts, normals, tris


def material_props(name, m):
    p = f"scene.materials.{name}"
    kind = m.get("type")
    out = []
    known = {"type"}
    if kind == "diffuse":
        out += [f'{p}.type = "matte"', f"{p}.kd = {_fmt(_vec(m.get('albedo', [0.5] * 3)))}"]
        known |= {"albedo", "emission", "two_sided"}
        if "emission" in m:
            e = _vec(m["emission"])
            out += [
                f"{p}.emission = {_fmt(e)}",
                f"{p}.emission.gain = 1 1 1",
                f"{p}.emission.power = 0",
                f"{p}.emission.efficency = 0",
                f"{p}.emission.normalizebycolor = 0",
                f"{p}.emission.theta = 90",
                f"{p}.emission.twosided = {1 if m.get('two_sided', False) else 0}",
            ]
    elif kind == "mirror":
        out += [f'{p}.type = "mirror"', f"{p}.kr = {_fmt(_vec(m.get('reflectance', [1] * 3)))}"]
        known |= {"reflectance"}
    elif kind == "glass":
        out += [
            f'{p}.type = "glass"',
            f"{p}.kr = 1 1 1",
            f"{p}.kt = 1 1 1",
            f"{p}.interiorior = {float(m.get('ior', 1.5))!r}",
            f"{p}.exteriorior = 1.0",
            f"{p}.cauchyb = 0",
        ]
        known |= {"ior"}
    else:
        raise ValueError(f"materials.{name}: type {kind!r} is not translated")
    extra = set(m) - known
    if extra:
        raise ValueError(f"materials.{name}: keys {sorted(extra)} are not translated")
    return out


def load(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def build_scene(pyluxcore, desc, sphere_segments=(512, 256), row_shift=1.0):
    """A pyluxcore.Scene with the camera, meshes, materials and objects of `desc`.

    `row_shift`: image rows by which LuxCore's picture is moved up, through the camera's
    screen window. With LuxCore's default window ([-1, 1]^2 for a square film) its image
    is exactly one row lower than caustic's (and Mitsuba's) pinhole image of the same
    camera (measured on the light's edges, bench/luxcore.md); 1 undoes that."""
    cam = desc["camera"]
    if cam.get("width", 256) != cam.get("height", 256):
        raise ValueError("camera: only square images are translated (LuxCore's fov is on the short side)")
    scene = pyluxcore.Scene()
    d = 2.0 * row_shift / int(cam.get("height", 256))
    lines = [
        'scene.camera.type = "perspective"',
        f"scene.camera.lookat.orig = {_fmt(_vec(cam['eye']))}",
        f"scene.camera.lookat.target = {_fmt(_vec(cam['look_at']))}",
        f"scene.camera.up = {_fmt(_vec(cam.get('up', [0, 1, 0])))}",
        f"scene.camera.fieldofview = {float(cam['fov'])!r}",
        f"scene.camera.screenwindow = -1 1 {-1 - d!r} {1 - d!r}",
    ]
    for name, m in desc.get("materials", {}).items():
        lines += material_props(name, m)
    for i, o in enumerate(desc.get("objects", [])):
        name = o.get("name", f"object{i}").replace(".", "_")
        mesh = f"{name}_mesh"
        if o["type"] == "quad":
            c, tris = quad_triangles(o["corners"], o["facing"])
            scene.DefineMesh(mesh, [tuple(p) for p in c], tris, None, None, None, None)
        elif o["type"] == "sphere":
            v, n, t = uv_sphere(_vec(o["center"]), float(o["radius"]), *sphere_segments)
            scene.DefineMesh(mesh, v, t, n, None, None, None)
        else:
            raise ValueError(f"objects[{i}]: type {o['type']!r} is not translated")
        lines += [f'scene.objects.{name}.shape = "{mesh}"', f'scene.objects.{name}.material = "{o["material"]}"']
    scene.Parse(pyluxcore.Properties().SetFromString("\n".join(lines)))
    return scene


def config_props(pyluxcore, desc, engine, threads, seed, passes=None, seconds=None,
                 sampler="SOBOL", max_depth=64, vm=None, bucket_size=1):
    """Render configuration: engine, film (box/none filter, raw output), depths, seed.

    `max_depth`: LuxCore has no unbounded depth; 64 bounces with Russian roulette from
    caustic's `rr_start` is the nearest (the light carried by paths beyond 64 bounces is
    below 0.725^64 ~ 1e-9 of the light). `vm`: optional dict of bidirvm.* overrides.

    `bucket_size`: pixels a LuxCore sampler takes from the film at a time (default 16). The
    bidirectional engines keep one sampler per light path of an iteration (16384 by
    default, per thread), each walking its own bucket one pixel per iteration, so with 16
    the first 16 iterations sample only the first k/16 of every bucket's pixels (measured:
    image mean at 35 % of the reference after 3 iterations). With 1 every camera sample
    takes the next pixel, and each iteration covers the image in order."""
    cam = desc["camera"]
    rr = int(desc.get("path", {}).get("rr_start", 3))
    lines = [
        f'renderengine.type = "{engine}"',
        f"renderengine.seed = {int(seed)}",
        f"native.threads.count = {int(threads)}",
        f"film.width = {int(cam.get('width', 256))}",
        f"film.height = {int(cam.get('height', 256))}",
        'film.filter.type = "NONE"',
        'film.imagepipelines.0.0.type = "NOP"',
        f'sampler.type = "{sampler}"',
        "sampler.sobol.adaptive.strength = 0",
        "sampler.random.adaptive.strength = 0",
        f"sampler.sobol.bucketsize = {int(bucket_size)}",
        f"sampler.random.bucketsize = {int(bucket_size)}",
        # PATHCPU
        f"path.pathdepth.total = {max_depth}",
        f"path.pathdepth.diffuse = {max_depth}",
        f"path.pathdepth.glossy = {max_depth}",
        f"path.pathdepth.specular = {max_depth}",
        f"path.russianroulette.depth = {rr}",
        "path.clamping.variance.maxvalue = 0",
        "path.forceblackbackground.enable = 0",
        # BIDIRCPU / BIDIRVMCPU
        f"path.maxdepth = {max_depth}",
        f"light.maxdepth = {max_depth}",
    ]
    if passes is not None:
        lines.append(f"batch.haltspp = {int(passes)}")
    if seconds is not None:
        lines.append(f"batch.halttime = {float(seconds)!r}")
    for k, v in (vm or {}).items():
        lines.append(f"bidirvm.{k} = {v}")
    return pyluxcore.Properties().SetFromString("\n".join(lines))
