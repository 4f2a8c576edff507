# Builds ICT-FaceKit faces in Blender (one mesh object per person, its 53 expressions as shape
# keys, under a head empty), keys the shape-key weights and the head's rotation and location for
# each take, and exports every take with Blender's own glTF exporter and its default options: a
# training dataset from a real exporter (issue 14).
#
# Usage: blender -b --python tools/blender/export_takes.py -- RIG_DIR OUT_DIR [flat|smooth]
#          [--persons N] [--frames N]
#   RIG_DIR: ../shared/data/ict-face (neutral.obj, expressions.npy/.txt, identities.npy).
#   flat (default): the mesh as from_pydata makes it, flat-shaded (the exporter splits every
#   face corner); smooth: every face smooth-shaded (vertices shared).
# Writes
#   OUT_DIR/data/<person>/<expression>.glb     the exported takes, plus data/dataset.toml (cm)
#   OUT_DIR/truth/<person>/<expression>.npy    Blender's own evaluation of each take (depsgraph,
#                                              shape keys + head motion, every frame), world
#                                              coordinates in glTF's y-up axes, in the vertex
#                                              order facegen gives the welded file
#   OUT_DIR/truth/topology.obj, truth/dataset.toml
# so `facegen eval MODEL OUT_DIR/truth` measures a model against what Blender shows.
# Tested with Blender 3.4.1 from Debian (apt-get install blender python3-numpy).
import json
import math
import pathlib
import struct
import sys

import numpy as np

np.bool = bool  # Blender 3.4's glTF add-on still uses numpy.bool, gone in numpy 1.24.

import bpy  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:]
rig, out = pathlib.Path(args[0]), pathlib.Path(args[1])
shading = args[2] if len(args) > 2 and not args[2].startswith("--") else "flat"
persons_wanted = int(args[args.index("--persons") + 1]) if "--persons" in args else 3
frames = int(args[args.index("--frames") + 1]) if "--frames" in args else 48
FPS = 30

names = rig.joinpath("expressions.txt").read_text().split()
E = np.load(rig / "expressions.npy").astype(np.float64)  # (53, V, 3), cm, y up
I = np.load(rig / "identities.npy").astype(np.float64)
neutral, faces = [], []
for line in rig.joinpath("neutral.obj").read_text().splitlines():
    if line.startswith("v "):
        neutral.append([float(x) for x in line.split()[1:4]])
    elif line.startswith("f "):
        faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
neutral = np.asarray(neutral)
index = {n: i for i, n in enumerate(names)}


def to_blender(p):
    """ICT's y-up (x, y, z) as Blender's z-up (x, -z, y); the exporter maps it back exactly."""
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def smooth(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def envelope(tau, onset, apex):
    """0 at both ends, rises over [0, onset], holds for apex, falls back by tau = 1."""
    return np.minimum(smooth(tau / onset), smooth((1.0 - tau) / max(1.0 - onset - apex, 1e-6)))


EXPRESSIONS = {
    "smile": ({"mouthSmile_L": 0.6, "mouthSmile_R": 0.6, "cheekSquint_L": 0.4,
               "cheekSquint_R": 0.4, "eyeSquint_L": 0.25, "eyeSquint_R": 0.25}, 0.3, 0.3,
              (4.0, 3.0, 2.0)),
    "surprise": ({"jawOpen": 0.5, "browInnerUp_L": 0.7, "browInnerUp_R": 0.7,
                  "browOuterUp_L": 0.6, "browOuterUp_R": 0.6, "eyeWide_L": 0.5,
                  "eyeWide_R": 0.5}, 0.2, 0.35, (-3.0, 6.0, -2.0)),
}
PERSONS = [("A", 101, 1.0, 1.0), ("B", 202, 0.85, 0.7), ("C", 303, 1.1, 1.3),
           ("D", 404, 0.95, 0.9)][:persons_wanted]
PIVOT = np.array([0.0, -12.0, -3.0])  # ICT coordinates, cm: the neck


def quaternion(yaw, pitch, roll):
    """(w, x, y, z) of Ry(yaw) Rx(pitch) Rz(roll) in ICT's axes, degrees, as Blender's axes."""
    def axis(v, deg):
        h = math.radians(deg) / 2
        return np.array([math.cos(h), *(math.sin(h) * np.asarray(v, float))])

    def mul(a, b):
        aw, ax, ay, az = a
        bw, bx, by, bz = b
        return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                         aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])

    # ICT y is Blender z, ICT x is x, ICT z is -y.
    return mul(mul(axis([0, 0, 1], yaw), axis([1, 0, 0], pitch)), axis([0, -1, 0], roll))


def keyframes(fcurve, values):
    fcurve.keyframe_points.add(len(values))
    co = np.empty(2 * len(values))
    co[0::2] = np.arange(1, len(values) + 1)
    co[1::2] = values
    fcurve.keyframe_points.foreach_set("co", co)
    fcurve.update()


def build_take(person, seed, amplitude, head_scale, expression):
    channels, onset, apex, head = EXPRESSIONS[expression]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = FPS
    scene.frame_start, scene.frame_end = 1, frames
    coeff = np.random.default_rng(seed).normal(size=20)
    geometry = neutral + np.tensordot(coeff, I[:20], axes=1)
    mesh = bpy.data.meshes.new(f"face_{person}")
    mesh.from_pydata(to_blender(geometry).tolist(), [], faces)
    if shading == "smooth":
        mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    mesh.update()
    face = bpy.data.objects.new("face", mesh)
    head_empty = bpy.data.objects.new("head", None)
    scene.collection.objects.link(head_empty)
    scene.collection.objects.link(face)
    face.parent = head_empty
    face.location = tuple(to_blender(-PIVOT))
    face.shape_key_add(name="Basis", from_mix=False)
    basis = to_blender(geometry).astype(np.float32).ravel()
    for n, name in enumerate(names):
        key = face.shape_key_add(name=name, from_mix=False)
        key.data.foreach_set("co", (basis + to_blender(E[n]).astype(np.float32).ravel()))
    tau = np.linspace(0.0, 1.0, frames)
    env = envelope(tau, onset, apex)
    weights = np.zeros((frames, len(names)))
    for c, a in channels.items():
        weights[:, index[c]] = np.clip(a * amplitude * env, 0.0, 1.0)
    keys = mesh.shape_keys
    keys.animation_data_create()
    keys.animation_data.action = bpy.data.actions.new("KeyAction")
    for n, name in enumerate(names):
        keyframes(keys.animation_data.action.fcurves.new(f'key_blocks["{name}"].value'),
                  weights[:, n])
    head_empty.rotation_mode = "QUATERNION"
    head_empty.location = tuple(to_blender(PIVOT))
    head_empty.animation_data_create()
    head_empty.animation_data.action = bpy.data.actions.new("HeadAction")
    henv = envelope(tau, onset * 1.2, apex)
    sway = np.sin(2 * math.pi * tau)
    q = np.array([quaternion(*(np.asarray(head) * head_scale * henv[t] + np.array([1.0, 0.5, 0.0]) * sway[t]))
                  for t in range(frames)])
    loc = to_blender(PIVOT) + np.outer(henv, to_blender(np.array([0.3, 0.2, 0.5]) * head_scale))
    action = head_empty.animation_data.action
    for i in range(4):
        keyframes(action.fcurves.new("rotation_quaternion", index=i, action_group="head"), q[:, i])
    for i in range(3):
        keyframes(action.fcurves.new("location", index=i, action_group="head"), loc[:, i])
    return scene, face


def evaluate(scene, face):
    """Every frame as Blender evaluates it: world coordinates, glTF's y-up axes (F x V x 3)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out = []
    for f in range(1, frames + 1):
        scene.frame_set(f)
        evaluated = face.evaluated_get(depsgraph)
        m = evaluated.to_mesh()
        co = np.empty(3 * len(m.vertices), dtype=np.float32)
        m.vertices.foreach_get("co", co)
        evaluated.to_mesh_clear()
        mw = np.array(evaluated.matrix_world, dtype=np.float64)
        world = co.reshape(-1, 3).astype(np.float64) @ mw[:3, :3].T + mw[:3, 3]
        out.append(np.stack([world[:, 0], world[:, 2], -world[:, 1]], axis=-1))
    return np.stack(out).astype(np.float32)


def read_glb(path):
    """The face primitive's base POSITION, its target displacements and its triangles."""
    data = path.read_bytes()
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + json_len])
    blob = data[20 + json_len + 8:]

    def accessor(i, dtype, width):
        a = doc["accessors"][i]
        view = doc["bufferViews"][a["bufferView"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        return np.frombuffer(blob, dtype=dtype, count=a["count"] * width, offset=start).reshape(
            a["count"], width)

    (primitive,) = doc["meshes"][0]["primitives"]
    base = accessor(primitive["attributes"]["POSITION"], "<f4", 3)
    targets = [accessor(t["POSITION"], "<f4", 3) for t in primitive["targets"]]
    itype = {5121: "<u1", 5123: "<u2", 5125: "<u4"}[doc["accessors"][primitive["indices"]]["componentType"]]
    triangles = accessor(primitive["indices"], itype, 1).reshape(-1, 3)
    return doc, base, targets, triangles


def welded_truth(glb, blender_basis, truth):
    """The truth in the welded file's vertex order (facegen's rule: identical base and
    displacements merge, first occurrence first), and the welded triangles."""
    doc, base, targets, triangles = read_glb(glb)
    rows = np.concatenate([base] + targets, axis=1) + 0.0  # -0 as 0
    _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # welded j = the j-th distinct row in file order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    welded = rank[inverse.ravel()]
    lookup = {tuple(p): i for i, p in enumerate(blender_basis)}
    vertex_of_file = np.array([lookup[tuple(p)] for p in base])
    kept = first[order]
    tri = welded[triangles]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    return truth[:, vertex_of_file[kept]], base[kept], tri, len(base), [a.get("name") for a in doc["animations"]]


(out / "data").mkdir(parents=True, exist_ok=True)
(out / "truth").mkdir(parents=True, exist_ok=True)
report = []
for person, seed, amplitude, head_scale in PERSONS:
    for expression in EXPRESSIONS:
        scene, face = build_take(person, seed, amplitude, head_scale, expression)
        glb = out / "data" / person / f"{expression}.glb"
        glb.parent.mkdir(exist_ok=True)
        bpy.ops.export_scene.gltf(filepath=str(glb))
        truth = evaluate(scene, face)
        basis = np.empty(3 * len(face.data.vertices), dtype=np.float32)
        face.data.vertices.foreach_get("co", basis)
        b = basis.reshape(-1, 3)
        basis_gltf = np.stack([b[:, 0], b[:, 2], -b[:, 1]], axis=-1)
        truth, welded_base, tri, file_vertices, animations = welded_truth(glb, basis_gltf, truth)
        (out / "truth" / person).mkdir(exist_ok=True)
        np.save(out / "truth" / person / f"{expression}.npy", truth)
        if not (out / "truth" / "topology.obj").exists():
            text = "".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in welded_base)
            text += "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tri)
            (out / "truth" / "topology.obj").write_text(text)
        report.append(f"{person}/{expression}: {glb.stat().st_size} bytes, {file_vertices} glTF "
                      f"vertices, {truth.shape[1]} welded, animations {animations}")
        print(report[-1])
for d in ("data", "truth"):
    (out / d / "dataset.toml").write_text(f'units = "cm"\nfps = {FPS}\n')
(out / "export_takes.txt").write_text("\n".join(report) + "\n")
print(f"blender {bpy.app.version_string}, {shading}, {len(report)} takes of {frames} frames")
