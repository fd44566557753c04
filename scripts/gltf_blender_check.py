# One-off check of `mofrag export-gltf` output with Blender's own glTF importer:
#   blender -b --factory-startup --python scripts/gltf_blender_check.py -- F.glb [TIME_S ...]
# Prints the imported mesh, its shape keys, and at each time (s) the shape-key values that are
# not 0 and the object's rotation (quaternion w, x, y, z) and location, in Blender's frame (Z up:
# the importer turns glTF's +Y up into +Z).
import sys

import bpy
import numpy

# Debian 12's Blender 3.4 glTF importer still uses numpy.bool, which numpy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if not args:
    sys.exit("usage: blender -b --python gltf_blender_check.py -- F.glb [TIME_S ...]")
path, times = args[0], [float(t) for t in args[1:]] or [0.0]

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
fps = scene.render.fps / scene.render.fps_base
meshes = [o for o in scene.objects if o.type == "MESH"]
for o in meshes:
    keys = o.data.shape_keys.key_blocks if o.data.shape_keys else []
    print(f"object {o.name}: {len(o.data.vertices)} vertices, {len(o.data.polygons)} faces, {len(keys)} shape keys")
    print("shape keys:", ", ".join(k.name for k in keys))
    if o.data.shape_keys and o.data.shape_keys.animation_data and o.data.shape_keys.animation_data.action:
        a = o.data.shape_keys.animation_data.action
        print(f"shape-key action {a.name}: frames {a.frame_range[0]:g}..{a.frame_range[1]:g} at {fps:g} fps")
    for t in times:
        # The importer keys glTF time t at frame t * fps.
        frame = t * fps
        scene.frame_set(int(frame), subframe=frame - int(frame))
        values = {k.name: round(k.value, 4) for k in keys[1:] if abs(k.value) > 1e-4}
        q = o.matrix_world.to_quaternion()
        loc = o.matrix_world.to_translation()
        print(f"t={t:g} s (frame {frame:g}): shape keys {values}")
        print(f"t={t:g} s: rotation wxyz ({q.w:.5f}, {q.x:.5f}, {q.y:.5f}, {q.z:.5f}) location ({loc.x:.4f}, {loc.y:.4f}, {loc.z:.4f})")
