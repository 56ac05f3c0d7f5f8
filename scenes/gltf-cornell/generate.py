#!/usr/bin/env python3
"""Writes cornell.gltf and cornell.bin: the Cornell box of ../cornell (same vertices, same
triangles in the same order, same materials) as a glTF 2.0 scene, with its camera and a
KHR_lights_punctual spot light. Run once from this directory; the outputs are committed.

Every OBJ object becomes one mesh (one primitive, indexed, no normals: flat shading) on a
node of its own, in file order, so that the loader produces the OBJ's triangles exactly.
The spot light is the TOML scene's, in glTF's units: 1.2 W/sr x 683 lm/W = 819.6 cd, inner
cone 55 degrees, outer 70 degrees (glTF's own falloff, not the TOML scene's linear one).
"""
import json
import math
import struct

def main():
    mtl = {}
    order = []
    name = None
    for line in open("../cornell/cornell.mtl"):
        w = line.split()
        if not w or w[0].startswith("#"):
            continue
        if w[0] == "newmtl":
            name = w[1]
            order.append(name)
        elif w[0] == "Kd":
            mtl[name] = [float(x) for x in w[1:4]]

    objects = []  # (name, material, [positions], [faces])
    verts = []
    for line in open("../cornell/cornell.obj"):
        w = line.split()
        if not w or w[0].startswith("#"):
            continue
        if w[0] == "o":
            objects.append({"name": w[1], "material": None, "faces": []})
        elif w[0] == "usemtl":
            objects[-1]["material"] = w[1]
        elif w[0] == "v":
            verts.append(w[1:4])
        elif w[0] == "f":
            idx = [int(i) for i in w[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            objects[-1]["faces"].append(idx)

    blob = bytearray()
    views, accessors, meshes, nodes = [], [], [], []
    for obj in objects:
        used = sorted({i for f in obj["faces"] for i in f})
        local = {g: k for k, g in enumerate(used)}
        pos = [[struct.unpack("<f", struct.pack("<f", float(x)))[0] for x in verts[g]] for g in used]
        # tobj fans a polygon (0, 1, 2), (0, 2, 3), ...
        tris = []
        for f in obj["faces"]:
            for k in range(1, len(f) - 1):
                tris += [local[f[0]], local[f[k]], local[f[k + 1]]]
        # positions
        off = len(blob)
        for p in pos:
            blob += struct.pack("<3f", *p)
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(blob) - off, "target": 34962})
        accessors.append({
            "bufferView": len(views) - 1, "componentType": 5126, "count": len(pos), "type": "VEC3",
            "min": [min(p[i] for p in pos) for i in range(3)],
            "max": [max(p[i] for p in pos) for i in range(3)],
        })
        pa = len(accessors) - 1
        off = len(blob)
        for i in tris:
            blob += struct.pack("<H", i)
        while len(blob) % 4:
            blob += b"\0"
        views.append({"buffer": 0, "byteOffset": off, "byteLength": 2 * len(tris), "target": 34963})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5123, "count": len(tris), "type": "SCALAR"})
        meshes.append({"name": obj["name"], "primitives": [{
            "attributes": {"POSITION": pa}, "indices": len(accessors) - 1,
            "material": order.index(obj["material"]), "mode": 4}]})
        nodes.append({"name": obj["name"], "mesh": len(meshes) - 1})

    h = math.sqrt(0.5)
    nodes.append({"name": "camera", "camera": 0, "translation": [0.278, 0.273, -0.8],
                  "rotation": [0.0, 1.0, 0.0, 0.0]})  # half a turn about y: looks down +z
    nodes.append({"name": "spot", "translation": [0.278, 0.538, 0.2796],
                  "rotation": [-h, 0.0, 0.0, h],  # -90 degrees about x: -z becomes -y
                  "extensions": {"KHR_lights_punctual": {"light": 0}}})
    doc = {
        "asset": {"version": "2.0", "generator": "rsm-reference scenes/gltf-cornell/generate.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "scene": 0,
        "scenes": [{"name": "cornell", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": [{"name": m, "pbrMetallicRoughness": {
            "baseColorFactor": mtl[m] + [1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}
            for m in order],
        "cameras": [{"type": "perspective", "perspective": {
            "yfov": math.radians(39.3), "aspectRatio": 640 / 480, "znear": 0.01}}],
        "extensions": {"KHR_lights_punctual": {"lights": [{
            "name": "ceiling spot", "type": "spot", "color": [1.0, 1.0, 1.0],
            "intensity": 1.2 * 683,
            "spot": {"innerConeAngle": math.radians(55.0), "outerConeAngle": math.radians(70.0)}}]}},
        "buffers": [{"uri": "cornell.bin", "byteLength": len(blob)}],
        "bufferViews": views,
        "accessors": accessors,
    }
    open("cornell.bin", "wb").write(bytes(blob))
    with open("cornell.gltf", "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")

main()
