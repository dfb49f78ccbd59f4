"""Mitsuba 3 translations of the canonical caustic comparison scenes.

Source of truth: shared/scenes/cornell.md (and cornell.json), which caustic ships as
scenes/cornell-diffuse.toml and scenes/cornell-spheres.toml.

Usage (after mi.set_variant(...)):

    from cornell_scenes import scene_dict
    scene = mi.load_dict(scene_dict("cornell-spheres", spp=256, seed=0))

Translation decisions (see bench/peers/README.md for the reasoning):
- Each quad is a Mitsuba `rectangle` ([-1,1]^2 in z=0, normal +z) with a to_world matrix
  whose columns are (u, v, n, centre): u, v are the half-edge vectors and n = u x v is the
  unit normal that cornell.md says the quad faces (into the box).
- white/red/green: `twosided` `diffuse`.
- light: one-sided `rectangle` facing -y, `area` emitter radiance (17,12,4), BSDF explicitly
  black `diffuse` (otherwise Mitsuba gives emitters a default 0.5 grey diffuse BSDF).
  Mitsuba area emitters only emit on the side the shape normal points to.
- mirror: `conductor` material 'none' (eta=0, k=1 -> Fresnel reflectance exactly 1 at every
  angle, specular_reflectance 1).
- glass: `dielectric` int_ior 1.5, ext_ior 1.0 (smooth, exact Fresnel, no absorption).
- camera: `perspective`, fov 40, fov_axis 'x', lookat (0,1,3.4)->(0,1,0) up (0,1,0).
- film: `hdrfilm` 256x256, pixel_format rgb, component_format float32, `box` rfilter
  (radius 0.5 = one pixel wide; Mitsuba's default is a gaussian of radius 2).
- sampler: `independent` (which is also Mitsuba's default sampler).
- integrator: `path`, max_depth -1 (unbounded), rr_depth 5 (Mitsuba's default), no clamping.
"""

import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE_NAMES = ("cornell-diffuse", "cornell-spheres")


def _find_cornell_json():
    cands = [
        os.environ.get("CORNELL_JSON", ""),
        os.path.join(HERE, "..", "..", "..", "..", "shared", "scenes", "cornell.json"),
        "/work/shared/scenes/cornell.json",
    ]
    for c in cands:
        if c and os.path.exists(c):
            return os.path.abspath(c)
    return None


# Data copied from cornell.md (kept here so the peer scene does not depend on shared/
# being present); _check_against_json() compares it with cornell.json when available.
MATERIALS = {
    "white": (0.725, 0.725, 0.725),
    "red": (0.63, 0.065, 0.05),
    "green": (0.14, 0.45, 0.091),
}
# name: (centre, half-edge u, half-edge v, material); normal = u x v
QUADS = {
    "floor":   ((0, 0, 0),   (1, 0, 0), (0, 0, -1), "white"),  # u x v = +y
    "ceiling": ((0, 2, 0),   (1, 0, 0), (0, 0, 1),  "white"),  # -y
    "back":    ((0, 1, -1),  (1, 0, 0), (0, 1, 0),  "white"),  # +z
    "left":    ((-1, 1, 0),  (0, 1, 0), (0, 0, 1),  "red"),    # +x
    "right":   ((1, 1, 0),   (0, 0, 1), (0, 1, 0),  "green"),  # -x
}
LIGHT = ((0, 1.99, 0), (0.25, 0, 0), (0, 0, 0.25), (17.0, 12.0, 4.0))  # -y
SPHERES = {
    "sphereA": ((-0.45, 0.4, -0.3), 0.4),
    "sphereB": ((0.45, 0.4, 0.25), 0.4),
}
SPHERE_MATERIALS = {
    "cornell-diffuse": {"sphereA": "white", "sphereB": "white"},
    "cornell-spheres": {"sphereA": "mirror", "sphereB": "glass"},
}
CAMERA = dict(origin=(0, 1, 3.4), target=(0, 1, 0), up=(0, 1, 0), fov=40.0, width=256, height=256)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _norm(a):
    l = sum(x * x for x in a) ** 0.5
    return tuple(x / l for x in a)


def quad_normal(u, v):
    return _norm(_cross(u, v))


def _quad_matrix(c, u, v):
    n = quad_normal(u, v)
    return [
        [u[0], v[0], n[0], c[0]],
        [u[1], v[1], n[1], c[1]],
        [u[2], v[2], n[2], c[2]],
        [0, 0, 0, 1],
    ]


def _check_against_json():
    path = _find_cornell_json()
    if path is None:
        return
    with open(path) as f:
        d = json.load(f)
    for k, v in MATERIALS.items():
        assert tuple(d["materials"][k]["albedo"]) == v, k
    for name, (c, u, v, mat) in list(QUADS.items()) + [("light", LIGHT[:3] + ("light",))]:
        q = d["quads"][name]
        n = quad_normal(u, v)
        assert tuple(float(x) for x in q["normal"]) == tuple(float(x) for x in n), (name, n)
        assert q["material"] == mat, name
        corners = {tuple(round(x, 6) for x in p) for p in q["vertices"]}
        mine = {
            tuple(round(c[i] + su * u[i] + sv * v[i], 6) for i in range(3))
            for su in (-1, 1) for sv in (-1, 1)
        }
        assert corners == mine, (name, corners, mine)
    assert tuple(d["light"]["radiance"]) == LIGHT[3]
    for k, (c, r) in SPHERES.items():
        assert tuple(d["spheres"][k]["center"]) == c and d["spheres"][k]["radius"] == r, k
    for s in SCENE_NAMES:
        assert d["scenes"][s] == SPHERE_MATERIALS[s], s
    cam = d["camera"]
    assert tuple(cam["origin"]) == CAMERA["origin"] and tuple(cam["target"]) == CAMERA["target"]
    assert tuple(cam["up"]) == CAMERA["up"] and cam["fov_deg_horizontal"] == CAMERA["fov"]
    assert cam["width"] == CAMERA["width"] and cam["height"] == CAMERA["height"]
    assert d["materials"]["glass"]["ior"] == 1.5 and d["materials"]["glass"]["outside_ior"] == 1.0


def _bsdf(mat):
    if mat in MATERIALS:
        return {"type": "twosided",
                "material": {"type": "diffuse",
                             "reflectance": {"type": "rgb", "value": list(MATERIALS[mat])}}}
    if mat == "mirror":
        return {"type": "conductor", "material": "none"}
    if mat == "glass":
        return {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}
    raise ValueError(mat)


def scene_dict(name, spp=256, seed=0, max_depth=-1, rr_depth=5, sampler="independent"):
    import mitsuba as mi

    if name not in SCENE_NAMES:
        raise ValueError(f"unknown scene {name!r}; expected one of {SCENE_NAMES}")
    _check_against_json()
    T = mi.ScalarTransform4f
    cam = CAMERA
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth, "rr_depth": rr_depth},
        "sensor": {
            "type": "perspective",
            "fov": cam["fov"],
            "fov_axis": "x",
            "to_world": T().look_at(origin=list(cam["origin"]), target=list(cam["target"]),
                                    up=list(cam["up"])),
            "sampler": {"type": sampler, "sample_count": spp, "seed": seed},
            "film": {
                "type": "hdrfilm",
                "width": cam["width"],
                "height": cam["height"],
                "pixel_format": "rgb",
                "component_format": "float32",
                "rfilter": {"type": "box"},
            },
        },
    }
    for qname, (c, u, v, mat) in QUADS.items():
        d[qname] = {"type": "rectangle", "to_world": T(_quad_matrix(c, u, v)), "bsdf": _bsdf(mat)}
    c, u, v, radiance = LIGHT
    d["light"] = {
        "type": "rectangle",
        "to_world": T(_quad_matrix(c, u, v)),
        "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}},
        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": list(radiance)}},
    }
    for sname, (c, r) in SPHERES.items():
        d[sname] = {"type": "sphere", "center": list(c), "radius": r,
                    "bsdf": _bsdf(SPHERE_MATERIALS[name][sname])}
    return d
