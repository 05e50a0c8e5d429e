#!/usr/bin/env python3
"""Writes the small glTF 2.0 files of this folder, one per kind of file that
illume's loader must read, repair or refuse (issue 17, "The files people
have"). Standard library only; every file is tiny, with its buffers as base64
data URIs. Run from anywhere: `python3 tests/assets/wild/gltf/make.py`.

Each file's expected values (positions in world space, materials, warnings)
are written by hand in tests/integration/wild_gltf.rs from the glTF 2.0
specification's rules, not from illume's output.
"""

import base64
import json
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))

F32, U8, U16, I8, I16 = 5126, 5121, 5123, 5120, 5122


class Gltf:
    """One file being built: a single buffer, its views and accessors."""

    def __init__(self):
        self.bin = bytearray()
        self.views = []
        self.accessors = []
        self.doc = {"asset": {"version": "2.0", "generator": "illume make.py"}}

    def view(self, data, stride=None):
        while len(self.bin) % 4:
            self.bin.append(0)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride:
            v["byteStride"] = stride
        self.bin.extend(data)
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, kind, component, count, view=None, **more):
        a = {"componentType": component, "count": count, "type": kind}
        if view is not None:
            a["bufferView"] = view
        a.update(more)
        self.accessors.append(a)
        return len(self.accessors) - 1

    def floats(self, kind, rows, **more):
        """A float accessor of `rows` (tuples), with its own view."""
        data = b"".join(struct.pack("<%df" % len(r), *r) for r in rows)
        n = len(rows[0])
        mins = [min(r[i] for r in rows) for i in range(n)]
        maxs = [max(r[i] for r in rows) for i in range(n)]
        extra = {"min": mins, "max": maxs} if kind == "VEC3" else {}
        extra.update(more)
        return self.accessor(kind, F32, len(rows), self.view(data), **extra)

    def indices(self, items):
        data = struct.pack("<%dH" % len(items), *items)
        return self.accessor("SCALAR", U16, len(items), self.view(data))

    def done(self):
        d = dict(self.doc)
        if self.bin:
            uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode()
            d.setdefault("buffers", []).insert(0, {"byteLength": len(self.bin), "uri": uri})
            d["bufferViews"] = self.views
        if self.accessors:
            d["accessors"] = self.accessors
        return d


def write(name, doc, floats_for_ints=False):
    text = json.dumps(doc, indent=1)
    if floats_for_ints:
        text = json.dumps(as_floats(doc), indent=1)
    with open(os.path.join(HERE, name), "w") as f:
        f.write(text + "\n")


def as_floats(value):
    """Every integer written with a fraction: 3 → 3.0 (valid JSON numbers)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return float(value)
    if isinstance(value, list):
        return [as_floats(v) for v in value]
    if isinstance(value, dict):
        return {k: as_floats(v) for k, v in value.items()}
    return value


TRIANGLE = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
QUAD = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]


def scene(g, nodes, meshes, materials=None):
    g.doc["scene"] = 0
    g.doc["scenes"] = [{"nodes": [i for i, n in enumerate(nodes) if not n.pop("_child", False)]}]
    g.doc["nodes"] = nodes
    g.doc["meshes"] = meshes
    if materials:
        g.doc["materials"] = materials


def triangle_file():
    g = Gltf()
    p = g.floats("VEC3", TRIANGLE)
    scene(g, [{"mesh": 0}], [{"primitives": [{"attributes": {"POSITION": p}, "material": 0}]}],
          [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1], "metallicFactor": 0, "roughnessFactor": 1}}])
    return g


def sparse():
    """Accessors without a bufferView (zeros) and sparse accessors, with and
    without a bufferView under them."""
    g = Gltf()
    idx = g.view(struct.pack("<3B", 1, 2, 3))
    vals = g.view(struct.pack("<9f", 1, 0, 0, 1, 1, 0, 0, 1, 0))
    # All zeros, then elements 1, 2, 3 substituted: the unit quad.
    p0 = g.accessor("VEC3", F32, 4, min=[0, 0, 0], max=[1, 1, 0], sparse={
        "count": 3, "indices": {"bufferView": idx, "componentType": U8},
        "values": {"bufferView": vals}})
    tris = g.indices([0, 1, 2, 0, 2, 3])
    # The unit quad from a view, its element 2 replaced by (1, 1, 0.5).
    base = g.view(b"".join(struct.pack("<3f", *v) for v in QUAD))
    idx2 = g.view(struct.pack("<H", 2))
    vals2 = g.view(struct.pack("<3f", 1, 1, 0.5))
    p1 = g.accessor("VEC3", F32, 4, base, min=[0, 0, 0], max=[1, 1, 0.5], sparse={
        "count": 1, "indices": {"bufferView": idx2, "componentType": U16},
        "values": {"bufferView": vals2}})
    # A morph target that is all zeros (no bufferView, no sparse), at weight 1.
    zeros = g.accessor("VEC3", F32, 4)
    scene(g, [{"mesh": 0}, {"mesh": 1, "translation": [2, 0, 0]}], [
        {"primitives": [{"attributes": {"POSITION": p0}, "indices": tris}]},
        {"primitives": [{"attributes": {"POSITION": p1}, "indices": tris, "targets": [{"POSITION": zeros}]}],
         "weights": [1]},
    ])
    write("sparse.gltf", g.done())


def float_integers():
    """Every integer written as 1.0: count, componentType, indices, mode, scene."""
    g = triangle_file()
    g.doc["meshes"][0]["primitives"][0]["mode"] = 4
    write("float-integers.gltf", g.done(), floats_for_ints=True)


def extras():
    """`extras` of every JSON type, and custom properties, in unexpected places."""
    g = triangle_file()
    d = g.done()
    d["extras"] = "a string at the root"
    d["asset"]["extras"] = 42
    d["nodes"][0]["extras"] = [1, 2, 3]
    d["nodes"][0]["userData"] = {"blender": True}
    d["meshes"][0]["extras"] = 5.5
    d["meshes"][0]["primitives"][0]["extras"] = None
    d["accessors"][0]["extras"] = True
    d["accessors"][0]["myCustomProperty"] = {"nested": [1.5]}
    d["bufferViews"][0]["_comment"] = "custom"
    d["materials"][0]["extras"] = "x"
    d["scenes"][0]["extras"] = {"note": "an object, the usual kind"}
    write("extras.gltf", d)


def animation_pointer():
    """An animation channel with no target.node (KHR_animation_pointer)."""
    g = triangle_file()
    times = g.accessor("SCALAR", F32, 2, g.view(struct.pack("<2f", 0, 1)), min=[0], max=[1])
    values = g.accessor("VEC3", F32, 2, g.view(struct.pack("<6f", 0, 0, 0, 0, 1, 0)))
    g.doc["extensionsUsed"] = ["KHR_animation_pointer"]
    g.doc["animations"] = [{
        "channels": [{"sampler": 0, "target": {"path": "pointer", "extensions": {
            "KHR_animation_pointer": {"pointer": "/nodes/0/translation"}}}}],
        "samplers": [{"input": times, "output": values, "interpolation": "LINEAR"}],
    }]
    write("animation-pointer.gltf", g.done())


def texture_webp():
    """A texture whose image only EXT_texture_webp supplies (no `source`)."""
    g = triangle_file()
    g.doc["extensionsUsed"] = ["EXT_texture_webp"]
    g.doc["extensionsRequired"] = ["EXT_texture_webp"]
    g.doc["images"] = [{"uri": "missing.webp"}]
    g.doc["textures"] = [{"extensions": {"EXT_texture_webp": {"source": 0}}}]
    g.doc["materials"][0]["pbrMetallicRoughness"] = {
        "baseColorFactor": [0, 1, 0, 1], "metallicFactor": 0, "baseColorTexture": {"index": 0}}
    p = g.floats("VEC2", [(0, 0), (1, 0), (0, 1)])
    g.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = p
    write("texture-webp.gltf", g.done())


def unknown_used():
    """An extension illume does not know, listed only in extensionsUsed."""
    g = triangle_file()
    g.doc["extensionsUsed"] = ["EXT_made_up_extension"]
    g.doc["nodes"][0]["extensions"] = {"EXT_made_up_extension": {"anything": 1}}
    write("unknown-used.gltf", g.done())


def unknown_required():
    """An extension illume does not implement, in extensionsRequired."""
    g = triangle_file()
    g.doc["extensionsUsed"] = ["EXT_imaginary_geometry"]
    g.doc["extensionsRequired"] = ["EXT_imaginary_geometry"]
    write("unknown-required.gltf", g.done())


def quantized():
    """KHR_mesh_quantization as gltfpack writes it: normalized SHORT positions
    (stride 8) under a node that scales them back, BYTE normals (stride 4);
    and plain UNSIGNED_BYTE positions, SHORT normalized normals."""
    g = Gltf()
    g.doc["extensionsUsed"] = ["KHR_mesh_quantization"]
    g.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    pos = [(0, 0, 0), (32767, 0, 0), (0, 32767, 0), (16384, -32768, 0)]
    data = b"".join(struct.pack("<3hxx", *p) for p in pos)
    p0 = g.accessor("VEC3", I16, 4, g.view(data, 8), normalized=True,
                    min=[0, -32768, 0], max=[32767, 32767, 0])
    n0 = g.accessor("VEC3", I8, 4, g.view(struct.pack("<3bx", 0, 0, 127) * 4, 4), normalized=True)
    t0 = g.indices([0, 1, 2, 0, 3, 1])
    data = b"".join(struct.pack("<3Bx", *p) for p in [(0, 0, 0), (3, 0, 0), (0, 3, 0)])
    p1 = g.accessor("VEC3", U8, 3, g.view(data, 4), min=[0, 0, 0], max=[3, 3, 0])
    n1 = g.accessor("VEC3", I16, 3, g.view(struct.pack("<3hxx", 0, 0, 32767) * 3, 8), normalized=True)
    scene(g, [{"mesh": 0, "scale": [2, 2, 2], "translation": [0, 0, -1]},
              {"mesh": 1, "translation": [5, 0, 0]}], [
        {"primitives": [{"attributes": {"POSITION": p0, "NORMAL": n0}, "indices": t0}]},
        {"primitives": [{"attributes": {"POSITION": p1, "NORMAL": n1}}]},
    ])
    write("quantized.gltf", g.done())


def png_2x2():
    """A 2×2 RGB PNG: red, green / blue, white."""
    rows = [bytes([0, 255, 0, 0, 0, 255, 0]), bytes([0, 0, 0, 255, 255, 255, 255])]
    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b""))


def texture_transform():
    """KHR_texture_transform with offset, rotation, scale and a texCoord
    override onto TEXCOORD_1, which is UNSIGNED_SHORT (KHR_mesh_quantization)."""
    g = Gltf()
    g.doc["extensionsUsed"] = ["KHR_texture_transform", "KHR_mesh_quantization"]
    p = g.floats("VEC3", QUAD)
    decoy = g.floats("VEC2", [(0.5, 0.5)] * 4)
    uv1 = g.accessor("VEC2", U16, 4, g.view(struct.pack("<8H", 0, 0, 4, 0, 4, 4, 0, 4)))
    tris = g.indices([0, 1, 2, 0, 2, 3])
    g.doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(png_2x2()).decode()}]
    g.doc["samplers"] = [{"wrapS": 33071, "wrapT": 33648}]
    g.doc["textures"] = [{"source": 0, "sampler": 0}]
    transform = {"offset": [0, 1], "rotation": math.pi / 2, "scale": [0.25, 0.25], "texCoord": 1}
    scene(g, [{"mesh": 0}], [{"primitives": [{
        "attributes": {"POSITION": p, "TEXCOORD_0": decoy, "TEXCOORD_1": uv1},
        "indices": tris, "material": 0}]}],
        [{"pbrMetallicRoughness": {"metallicFactor": 0, "baseColorTexture": {
            "index": 0, "texCoord": 0, "extensions": {"KHR_texture_transform": transform}}}}])
    write("texture-transform.gltf", g.done())


# meshoptimizer's encoding (bitstream version 0, as EXT_meshopt_compression
# requires) of QUAD as 4 × 12-byte float positions and of the triangles
# (0 1 2)(0 2 3) as 16-bit indices: made once with the `meshopt` crate 0.7
# (`encode_vertex_buffer_level(&QUAD, 2, Some(0))`, `encode_index_buffer`),
# by the ignored test `print_meshopt_payload` in tests/integration/wild_gltf.rs.
MESHOPT_VERTICES = "a000000133000000ffff01330000007e7d0000010c000000ff010c0000007e000000000000000000000000000000000000000000000000000000000000000000000000"
MESHOPT_INDICES = "e1f000007687566778a9866589689801690000"


def meshopt():
    """EXT_meshopt_compression, required, with a fallback buffer of no data."""
    v = bytes.fromhex(MESHOPT_VERTICES)
    i = bytes.fromhex(MESHOPT_INDICES)
    packed = v + b"\0" * (-len(v) % 4) + i
    doc = {
        "asset": {"version": "2.0"},
        "extensionsUsed": ["EXT_meshopt_compression"],
        "extensionsRequired": ["EXT_meshopt_compression"],
        "buffers": [
            {"byteLength": len(packed),
             "uri": "data:application/octet-stream;base64," + base64.b64encode(packed).decode()},
            {"byteLength": 60, "extensions": {"EXT_meshopt_compression": {"fallback": True}}},
        ],
        "bufferViews": [
            {"buffer": 1, "byteOffset": 0, "byteLength": 48, "byteStride": 12, "target": 34962,
             "extensions": {"EXT_meshopt_compression": {
                 "buffer": 0, "byteOffset": 0, "byteLength": len(v), "byteStride": 12,
                 "count": 4, "mode": "ATTRIBUTES"}}},
            {"buffer": 1, "byteOffset": 48, "byteLength": 12, "target": 34963,
             "extensions": {"EXT_meshopt_compression": {
                 "buffer": 0, "byteOffset": len(v) + (-len(v) % 4), "byteLength": len(i),
                 "byteStride": 2, "count": 6, "mode": "TRIANGLES"}}},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": F32, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": U16, "count": 6, "type": "SCALAR"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    write("meshopt.gltf", doc)


def draco():
    """KHR_draco_mesh_compression, required: the accessors have no data."""
    g = Gltf()
    dv = g.view(b"DRACO\x02\x02\x01\x01\x00" + b"\0" * 6)
    p = g.accessor("VEC3", F32, 3, min=[0, 0, 0], max=[1, 1, 0])
    g.doc["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    g.doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    scene(g, [{"mesh": 0}], [{"primitives": [{"attributes": {"POSITION": p}, "extensions": {
        "KHR_draco_mesh_compression": {"bufferView": dv, "attributes": {"POSITION": 0}}}}]}])
    write("draco.gltf", g.done())


def draco_fallback():
    """KHR_draco_mesh_compression only used: the accessors hold the
    uncompressed fallback, which is what is read."""
    g = Gltf()
    dv = g.view(b"DRACO\x02\x02\x01\x01\x00" + b"\0" * 6)
    p = g.floats("VEC3", TRIANGLE)
    g.doc["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    scene(g, [{"mesh": 0}], [{"primitives": [{"attributes": {"POSITION": p}, "extensions": {
        "KHR_draco_mesh_compression": {"bufferView": dv, "attributes": {"POSITION": 0}}}}]}])
    write("draco-fallback.gltf", g.done())


def skin():
    """A skinned quad: joint B (a child of A, one up) is turned 90° about z
    from its bind pose; the mesh's node has a translation that the
    specification says to ignore."""
    g = Gltf()
    p = g.floats("VEC3", [(0, 0, 0), (1, 0, 0), (0, 2, 0), (1, 2, 0)])
    joints = g.accessor("VEC4", U8, 4, g.view(bytes([0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0])))
    weights = g.floats("VEC4", [(1, 0, 0, 0), (1, 0, 0, 0), (1, 0, 0, 0), (0.5, 0.5, 0, 0)])
    ibm = g.accessor("MAT4", F32, 2, g.view(struct.pack(
        "<32f", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
        1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1)))
    tris = g.indices([0, 1, 3, 0, 3, 2])
    s = math.sqrt(0.5)
    scene(g, [
        {"mesh": 0, "skin": 0, "translation": [100, 0, 0]},
        {"name": "A", "children": [2]},
        {"name": "B", "translation": [0, 1, 0], "rotation": [0, 0, s, s], "_child": True},
    ], [{"primitives": [{"attributes": {"POSITION": p, "JOINTS_0": joints, "WEIGHTS_0": weights},
                         "indices": tris}]}])
    g.doc["skins"] = [{"joints": [1, 2], "inverseBindMatrices": ibm, "skeleton": 1}]
    write("skin.gltf", g.done())


def morph():
    """Two morph targets (one dense, one sparse without a view) at the mesh's
    default weights, and at a second node's own weights."""
    g = Gltf()
    p = g.floats("VEC3", TRIANGLE)
    up = g.floats("VEC3", [(0, 0, 1)] * 3)
    idx = g.view(struct.pack("<B", 1))
    vals = g.view(struct.pack("<3f", 1, 0, 0))
    right = g.accessor("VEC3", F32, 3, sparse={
        "count": 1, "indices": {"bufferView": idx, "componentType": U8}, "values": {"bufferView": vals}})
    scene(g, [{"mesh": 0}, {"mesh": 0, "translation": [0, 0, -3], "weights": [0, 0.5]}], [
        {"primitives": [{"attributes": {"POSITION": p}, "targets": [{"POSITION": up}, {"POSITION": right}]}],
         "weights": [0.5, 1]}])
    write("morph.gltf", g.done())


def instancing():
    """EXT_mesh_gpu_instancing: two instances of a triangle, the second scaled
    2, turned 90° about z (a normalized SHORT quaternion, KHR_mesh_quantization)
    and moved 2 along x; the node then moves both to z = −1."""
    g = triangle_file()
    t = g.floats("VEC3", [(0, 0, 0), (2, 0, 0)])
    q = round(math.sqrt(0.5) * 32767)
    r = g.accessor("VEC4", I16, 2, g.view(struct.pack("<8h", 0, 0, 0, 32767, 0, 0, q, q)), normalized=True)
    s = g.floats("VEC3", [(1, 1, 1), (2, 2, 2)])
    g.doc["extensionsUsed"] = ["EXT_mesh_gpu_instancing", "KHR_mesh_quantization"]
    g.doc["extensionsRequired"] = ["EXT_mesh_gpu_instancing"]
    g.doc["nodes"][0]["translation"] = [0, 0, -1]
    g.doc["nodes"][0]["extensions"] = {"EXT_mesh_gpu_instancing": {
        "attributes": {"TRANSLATION": t, "ROTATION": r, "SCALE": s}}}
    write("instancing.gltf", g.done())


def points_lines():
    """Points, lines, a primitive without POSITION, and one triangle."""
    g = Gltf()
    p = g.floats("VEC3", TRIANGLE)
    scene(g, [{"mesh": 0}], [{"primitives": [
        {"attributes": {"POSITION": p}, "mode": 0},
        {"attributes": {"POSITION": p}, "mode": 1},
        {"attributes": {"POSITION": p}, "mode": 4},
        {"attributes": {"_CUSTOM": p}},
    ]}])
    write("points-lines.gltf", g.done())


def lines_only():
    """Nothing but a line strip: a file with no faces."""
    g = Gltf()
    p = g.floats("VEC3", TRIANGLE)
    scene(g, [{"mesh": 0}], [{"primitives": [{"attributes": {"POSITION": p}, "mode": 3}]}])
    write("lines-only.gltf", g.done())


if __name__ == "__main__":
    sparse()
    float_integers()
    extras()
    animation_pointer()
    texture_webp()
    unknown_used()
    unknown_required()
    quantized()
    texture_transform()
    meshopt()
    draco()
    draco_fallback()
    skin()
    morph()
    instancing()
    points_lines()
    lines_only()
