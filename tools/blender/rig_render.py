# Imports a rig glb (`facegen export --rig RIG -o take.glb`) with Blender's own glTF importer,
# checks that its shape keys carry the rig's names, and renders one frame with Cycles on the CPU:
# the picture of the rig playing in Blender.
#
# Usage: blender -b --python tools/blender/rig_render.py -- TAKE.glb NAMES.txt FRAME OUT.png [FPS]
#   NAMES.txt: the rig's shape names, whitespace-separated (ICT-FaceKit's expressions.txt)
#   FPS: the export's rate (default 30), so that keyframe t lands on frame t.
# Prints the shape keys and the weights Blender plays at FRAME; exits non-zero when a name is
# missing. Tested with Blender 3.4.1 from Debian (apt-get install blender python3-numpy).
import math
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer still uses numpy.bool, gone in numpy 1.24.

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:]
glb, names_file, frame, out = args[0], args[1], int(args[2]), args[3]
fps = int(args[4]) if len(args) > 4 else 30
names = open(names_file).read().split()

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = fps
bpy.ops.import_scene.gltf(filepath=glb)
meshes = [o for o in scene.objects if o.type == "MESH"]
if len(meshes) != 1:
    sys.exit(f"expected one mesh in {glb}, found {len(meshes)}")
obj = meshes[0]
keys = [k.name for k in obj.data.shape_keys.key_blocks[1:]]
missing = [n for n in names if n not in keys]
print(f"{glb}: {len(obj.data.vertices)} vertices, {len(keys)} shape keys; "
      f"rig names missing: {missing or 'none'}")
scene.frame_set(frame)
playing = sorted(((k.value, k.name) for k in obj.data.shape_keys.key_blocks[1:]), reverse=True)
print(f"frame {frame}: " + ", ".join(f"{n} {v:.3f}" for v, n in playing[:6]))

# Camera in front of the face (Blender is z-up: the face looks along -y), a sun and a key light.
depsgraph = bpy.context.evaluated_depsgraph_get()
evaluated = obj.evaluated_get(depsgraph)
corners = [evaluated.matrix_world @ Vector(c) for c in evaluated.bound_box]
lo = Vector([min(c[i] for c in corners) for i in range(3)])
hi = Vector([max(c[i] for c in corners) for i in range(3)])
centre = (lo + hi) / 2
size = max(hi - lo)
camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
scene.collection.objects.link(camera)
camera.location = centre + Vector((0.35 * size, -2.2 * size, 0.15 * size))
direction = centre - camera.location
camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
scene.camera = camera
sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", type="SUN"))
sun.data.energy = 3.0
sun.rotation_euler = (math.radians(60), 0, math.radians(-30))
scene.collection.objects.link(sun)
world = bpy.data.worlds.new("world")
world.color = (0.25, 0.27, 0.3)
scene.world = world
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 16
scene.cycles.use_denoising = False
scene.render.resolution_x, scene.render.resolution_y = 480, 560
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print(f"wrote {out}")
sys.exit(1 if missing else 0)
