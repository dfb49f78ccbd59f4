"""The mesh scenes of the efficiency table: the cornell-diffuse box with a mesh in place of
its two spheres, for caustic (a TOML file) and for Mitsuba 3 (a dict), from one set of
numbers.

- `bunny`: the Stanford bunny of shared/models (69,451 triangles, positions only), white
  and Lambertian, flat-shaded in both renderers (caustic shades a mesh without normals
  flat; Mitsuba's `obj` is given `face_normals`, otherwise it would compute smooth ones).
- `bunny-1m`, `bunny-4m`: the same bunny cut by midpoint subdivision (each triangle into
  four, in its own plane: the surface and the image stay the same) 2 and 3 times: 1.11M and
  4.4M triangles. Written once under bench/peers/out/ (git-ignored): the mesh is others'
  data and is never copied into the project.

The bunny is scaled by 8 and moved so that it stands on the floor at the box's centre:
the same `scale` and `translate` in both files (caustic: scale, then translate; Mitsuba:
to_world = translate * scale).
"""

import os

import cornell_scenes

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
OUT = os.path.join(REPO, "bench", "peers", "out")
SCALE = 8.0
TRANSLATE = (0.135, -0.264, 0.012)
LEVELS = {"bunny": 0, "bunny-1m": 2, "bunny-4m": 3}
MESH_SCENES = tuple(LEVELS)


def _bunny_source():
    for c in (os.environ.get("CAUSTIC_BUNNY", ""),
              os.path.join(REPO, "..", "shared", "models", "stanford-bunny", "stanford-bunny.obj")):
        if c and os.path.exists(c):
            return os.path.abspath(c)
    raise FileNotFoundError("the Stanford bunny (../shared/models/stanford-bunny) is needed "
                            "for the mesh scenes; set CAUSTIC_BUNNY to its OBJ")


def _read_obj(path):
    import numpy as np

    verts, faces = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(t.split("/")[0]) for t in line.split()[1:]]
                for k in range(1, len(idx) - 1):  # fan
                    faces.append([idx[0], idx[k], idx[k + 1]])
    return np.array(verts, np.float64), np.array(faces, np.int64) - 1


def _subdivide(v, f):
    """Midpoint subdivision, each edge's midpoint shared by its two triangles."""
    import numpy as np

    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    mids = (v[uniq[:, 0]] + v[uniq[:, 1]]) * 0.5
    m = inv.reshape(3, -1).T + len(v)  # midpoints of edges 01, 12, 20
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
    nf = np.concatenate([np.stack([a, m01, m20], 1), np.stack([m01, b, m12], 1),
                         np.stack([m20, m12, c], 1), np.stack([m01, m12, m20], 1)])
    return np.concatenate([v, mids]), nf


def mesh_path(name):
    """The OBJ of a mesh scene (the bunny itself, or its subdivision, written on first use)."""
    src = _bunny_source()
    level = LEVELS[name]
    if level == 0:
        return src
    path = os.path.join(OUT, f"{name}.obj")
    if os.path.exists(path):
        return path
    v, f = _read_obj(src)
    for _ in range(level):
        v, f = _subdivide(v, f)
    os.makedirs(OUT, exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as out:
        out.write(f"# {os.path.basename(src)} cut {level} times by midpoint subdivision: "
                  f"{len(f)} triangles\n")
        out.write("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in v))
        out.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    os.replace(tmp, path)
    return path


def caustic_toml(name, base_toml):
    """caustic's scene: `base_toml` (scenes/cornell-diffuse.toml) without its spheres, with
    the mesh. Returns the path of the file written under bench/peers/out/."""
    text = open(base_toml).read()
    cut = text.index('# "Spheres"')
    mesh = mesh_path(name)
    text = text[:cut] + (
        "[[objects]]\n"
        f'name = "{name}"\n'
        'type = "mesh"\n'
        f'file = "{mesh}"\n'
        f"scale = {SCALE}\n"
        f"translate = [{TRANSLATE[0]}, {TRANSLATE[1]}, {TRANSLATE[2]}]\n"
        'material = "white"\n')
    os.makedirs(OUT, exist_ok=True)
    path = os.path.join(OUT, f"{name}.toml")
    with open(path, "w") as f:
        f.write(text)
    return path


def scene_dict(name, spp=64, seed=0, sampler="ldsampler"):
    """Mitsuba's scene: cornell-diffuse's dict without its spheres, with the mesh."""
    import mitsuba as mi

    d = cornell_scenes.scene_dict("cornell-diffuse", spp=spp, seed=seed, sampler=sampler)
    for s in cornell_scenes.SPHERES:
        del d[s]
    T = mi.ScalarTransform4f
    d[name] = {"type": "obj", "filename": mesh_path(name), "face_normals": True,
               "to_world": T().translate(list(TRANSLATE)) @ T().scale(SCALE),
               "bsdf": cornell_scenes._bsdf("white")}
    return d
