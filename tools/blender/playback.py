# Plays a glTF animation in Blender (its own glTF importer, shape keys and drivers) and compares
# the evaluated mesh at every keyframe with reference frames (an npy from `facegen export --format
# npy` with the same options): what a Blender user sees, measured.
#
# Usage: blender -b --python tools/blender/playback.py -- FILE.glb REFERENCE.npy [FPS]
#   FPS: the export's --fps (default 30); the scene runs at it so keyframe t lands on frame t.
# Prints the largest vertex distance (data units) and exits non-zero above 1e-4.
# Tested with Blender 3.4.1 from Debian (apt-get install blender python3-numpy).
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer still uses numpy.bool, gone in numpy 1.24.

import bpy  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:]
glb, reference = args[0], args[1]
fps = int(args[2]) if len(args) > 2 else 30

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = fps
bpy.ops.import_scene.gltf(filepath=glb)
meshes = [o for o in scene.objects if o.type == "MESH"]
if len(meshes) != 1:
    sys.exit(f"expected one mesh in {glb}, found {len(meshes)}")
obj = meshes[0]
want = numpy.load(reference)
frames, vertices = want.shape[0], want.shape[1]
keys = obj.data.shape_keys
print(f"{glb}: {len(obj.data.vertices)} vertices, "
      f"{len(keys.key_blocks) - 1 if keys else 0} shape keys, {frames} frames")

worst = 0.0
depsgraph = bpy.context.evaluated_depsgraph_get()
for t in range(frames):
    scene.frame_set(t)
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    if len(mesh.vertices) != vertices:
        sys.exit(f"Blender made {len(mesh.vertices)} vertices of the {vertices} in the file")
    co = numpy.empty(3 * vertices, dtype=numpy.float64)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    m = numpy.array(evaluated.matrix_world)
    world = co @ m[:3, :3].T + m[:3, 3]
    # Blender is z-up: glTF (x, y, z) = Blender (x, z, -y).
    gltf = numpy.stack([world[:, 0], world[:, 2], -world[:, 1]], axis=1)
    worst = max(worst, float(numpy.linalg.norm(gltf - want[t], axis=1).max()))
    evaluated.to_mesh_clear()

print(f"largest vertex distance Blender vs reference over {frames} frames: {worst:.3e}")
sys.exit(0 if worst < 1e-4 else 1)
