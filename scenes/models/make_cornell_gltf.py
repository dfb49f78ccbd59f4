#!/usr/bin/env python3
"""Writes cornell-box.gltf: a glTF 2.0 sample authored for caustic's importer.

A Cornell box (white, red and green walls), an emissive ceiling panel
(KHR_materials_emissive_strength), a chequered floor (an embedded PNG base-colour texture),
a rough metal sphere (metallic-roughness), a glass sphere (KHR_materials_transmission and
KHR_materials_ior) and a perspective camera. Buffers and the image are data URIs, so the
file stands alone. Run: python3 make_cornell_gltf.py
"""
import base64, json, math, struct, zlib

def png_checker(n=8, size=64):
    rows = []
    for y in range(size):
        row = bytearray([0])
        for x in range(size):
            c = 230 if ((x * n // size) + (y * n // size)) % 2 == 0 else 60
            row += bytes([c, c, c])
        rows.append(bytes(row))
    raw = zlib.compress(b"".join(rows))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", raw) + chunk(b"IEND", b""))

buf = bytearray()
views, accessors, meshes = [], [], []

def add(data, fmt, count, comp, typ, target, minmax=None):
    while len(buf) % 4:
        buf.append(0)
    off = len(buf)
    buf.extend(struct.pack("<" + fmt * (len(data)), *data))
    views.append({"buffer": 0, "byteOffset": off, "byteLength": len(buf) - off, "target": target})
    acc = {"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": typ}
    if minmax:
        acc["min"], acc["max"] = minmax
    accessors.append(acc)
    return len(accessors) - 1

def mesh(name, positions, normals, uvs, indices, material):
    flat = [c for p in positions for c in p]
    lo = [min(p[i] for p in positions) for i in range(3)]
    hi = [max(p[i] for p in positions) for i in range(3)]
    attrs = {"POSITION": add(flat, "f", len(positions), 5126, "VEC3", 34962, (lo, hi)),
             "NORMAL": add([c for n in normals for c in n], "f", len(normals), 5126, "VEC3", 34962)}
    if uvs:
        attrs["TEXCOORD_0"] = add([c for t in uvs for c in t], "f", len(uvs), 5126, "VEC2", 34962)
    idx = add(indices, "I", len(indices), 5125, "SCALAR", 34963)
    meshes.append({"name": name, "primitives": [{"attributes": attrs, "indices": idx, "material": material}]})
    return len(meshes) - 1

def quad(name, corners, normal, material, uv=False):
    uvs = [(0, 0), (4, 0), (4, 4), (0, 4)] if uv else None
    return mesh(name, corners, [normal] * 4, uvs, [0, 1, 2, 0, 2, 3], material)

def sphere(name, material, rings=24, segs=48):
    pos, nor, idx = [], [], []
    for r in range(rings + 1):
        th = math.pi * r / rings
        for s in range(segs + 1):
            ph = 2 * math.pi * s / segs
            p = (math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph))
            pos.append(p); nor.append(p)
    for r in range(rings):
        for s in range(segs):
            a = r * (segs + 1) + s; b = a + segs + 1
            if r > 0: idx += [a, a + 1, b]
            if r < rings - 1: idx += [a + 1, b + 1, b]
    return mesh(name, pos, nor, None, idx, material)

materials = [
    {"name": "white", "pbrMetallicRoughness": {"baseColorFactor": [0.725, 0.725, 0.725, 1], "metallicFactor": 0, "roughnessFactor": 1}},
    {"name": "red", "pbrMetallicRoughness": {"baseColorFactor": [0.63, 0.065, 0.05, 1], "metallicFactor": 0, "roughnessFactor": 1}},
    {"name": "green", "pbrMetallicRoughness": {"baseColorFactor": [0.14, 0.45, 0.091, 1], "metallicFactor": 0, "roughnessFactor": 1}},
    {"name": "lamp", "emissiveFactor": [1, 0.706, 0.235], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 17}},
     "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0, "roughnessFactor": 1}},
    {"name": "chequer", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0, "roughnessFactor": 1}},
    {"name": "metal", "pbrMetallicRoughness": {"baseColorFactor": [0.95, 0.8, 0.55, 1], "metallicFactor": 1, "roughnessFactor": 0.3}},
    {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 0},
     "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.5}}},
]
quad("floor", [(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)], (0, 1, 0), 4, uv=True)
quad("ceiling", [(-1, 2, -1), (1, 2, -1), (1, 2, 1), (-1, 2, 1)], (0, -1, 0), 0)
quad("back", [(-1, 0, -1), (1, 0, -1), (1, 2, -1), (-1, 2, -1)], (0, 0, 1), 0)
quad("left", [(-1, 0, -1), (-1, 2, -1), (-1, 2, 1), (-1, 0, 1)], (1, 0, 0), 1)
quad("right", [(1, 0, -1), (1, 0, 1), (1, 2, 1), (1, 2, -1)], (-1, 0, 0), 2)
quad("lamp", [(-0.25, 1.99, -0.25), (0.25, 1.99, -0.25), (0.25, 1.99, 0.25), (-0.25, 1.99, 0.25)], (0, -1, 0), 3)
sphere("metal sphere", 5)
sphere("glass sphere", 6)

nodes = [{"name": m["name"], "mesh": i} for i, m in enumerate(meshes[:6])]
nodes.append({"name": "metal sphere", "mesh": 6, "translation": [-0.45, 0.4, -0.3], "scale": [0.4, 0.4, 0.4]})
nodes.append({"name": "glass sphere", "mesh": 7, "translation": [0.45, 0.4, 0.25], "scale": [0.4, 0.4, 0.4]})
# The camera looks down its -z: at (0, 1, 3.4) it sees the box through its open front.
yfov = 2 * math.atan(math.tan(math.radians(20)))  # square image: vertical = horizontal 40 deg
nodes.append({"name": "camera", "camera": 0, "translation": [0, 1, 3.4]})
doc = {
    "asset": {"version": "2.0", "generator": "caustic scenes/models/make_cornell_gltf.py"},
    "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"],
    "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes, "meshes": meshes,
    "materials": materials,
    "cameras": [{"type": "perspective", "perspective": {"yfov": yfov, "aspectRatio": 1.0, "znear": 0.01}}],
    "textures": [{"source": 0, "sampler": 0}],
    "samplers": [{"magFilter": 9729, "minFilter": 9729, "wrapS": 10497, "wrapT": 10497}],
    "images": [{"uri": "data:image/png;base64," + base64.b64encode(png_checker()).decode()}],
    "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buf)).decode()}],
    "bufferViews": views, "accessors": accessors,
}
with open("cornell-box.gltf", "w") as f:
    json.dump(doc, f, indent=1)
print("wrote cornell-box.gltf:", len(buf), "bytes of buffers")
