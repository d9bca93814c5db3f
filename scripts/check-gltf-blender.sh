#!/usr/bin/env bash
# Checks that Blender's own glTF importer reads Drape's animated .glb: one mesh with a shape
# key per frame, animated over the whole run, and the last frame's shape where the simulation
# left it. Needs Blender and numpy for its importer (Debian: apt-get install blender
# python3-numpy). Usage: scripts/check-gltf-blender.sh
set -euo pipefail
cd "$(dirname "$0")/.."
command -v blender >/dev/null || { echo "blender is not installed (apt-get install blender python3-numpy)" >&2; exit 2; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cargo run -q --release -- run scenes/flag.toml --duration 1 --fps 30 --out "$out" --format obj,gltf -q
log=$(blender --background --factory-startup --python-exit-code 1 --python-expr "
import bpy, sys, numpy
# Debian's Blender 3.4 importer still uses numpy.bool, which numpy 1.24 removed.
if not hasattr(numpy, 'bool'):
    numpy.bool = bool
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath='$out/animation.glb')
meshes = [o for o in bpy.data.objects if o.type == 'MESH']
assert len(meshes) == 1, meshes
mesh = meshes[0]
keys = mesh.data.shape_keys.key_blocks
action = mesh.data.shape_keys.animation_data.action
start, end = action.frame_range
print('DRAPE-CHECK vertices', len(mesh.data.vertices), 'shape keys', len(keys), 'frames', start, end)
assert len(mesh.data.vertices) == 864, len(mesh.data.vertices)
assert len(keys) == 1 + 31, len(keys)  # Basis + one per frame
fps = bpy.context.scene.render.fps
assert abs((end - start) / fps - 1.0) < 0.05, (start, end, fps)  # the run lasted 1 s
# The last frame's key, evaluated at the last frame, matches the last OBJ frame.
bpy.context.scene.frame_set(int(end))
depsgraph = bpy.context.evaluated_depsgraph_get()
evaluated = mesh.evaluated_get(depsgraph).to_mesh()
obj = [l.split()[1:] for l in open('$out/frame_00030.obj') if l.startswith('v ')]
worst = 0.0
for v, p in zip(evaluated.vertices, obj):
    x, y, z = (float(c) for c in p)
    # glTF is y-up, Blender z-up: the importer maps (x, y, z) to (x, -z, y).
    w = mesh.matrix_world @ v.co
    worst = max(worst, abs(w.x - x), abs(w.y + z), abs(w.z - y))
print('DRAPE-CHECK largest deviation from the OBJ frame', worst)
assert worst < 1e-3, worst
print('DRAPE-CHECK', 'PASSED')
" 2>&1) || true
grep -E "DRAPE-CHECK|Error" <<<"$log" || true
grep -q "DRAPE-CHECK PASSED" <<<"$log" || { echo "Blender did not import the glTF as expected" >&2; exit 1; }
