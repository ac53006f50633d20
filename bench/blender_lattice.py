# The peer a user would reach for instead of simffd: Blender's Lattice modifier, on the same
# vertex count and a 2×2×21-point lattice (a 1×1×20-cell match lattice), timed headless.
#   blender -b --factory-startup --python bench/blender_lattice.py -- VERTICES [REPEATS]
# Prints one line: BLENDER_LATTICE {"vertices": V, "best_ms": ..., "median_ms": ...}
import json
import math
import statistics
import sys
import time

import bpy

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
target = int(args[0]) if args else 1000000
repeats = int(args[1]) if len(args) > 1 else 7

bpy.ops.wm.read_factory_settings(use_empty=True)

# A matchstick-shaped point grid along x: nx × ny × nz vertices, triangulated surface is not
# needed for the modifier's cost, so the mesh is a point cloud with the same vertex count.
n_side = max(2, math.ceil((target / 25.0) ** (1.0 / 3.0)))
nx, ny, nz = 25 * n_side, n_side, n_side
def axis(lo, hi, n):
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


coords = [0.0] * (3 * nx * ny * nz)
i = 0
for x in axis(0.0, 5.0, nx):
    for y in axis(-0.11, 0.11, ny):
        for z in axis(-0.11, 0.11, nz):
            coords[i:i + 3] = (x, y, z)
            i += 3
count = min(target, nx * ny * nz)
grid = coords[:3 * count]
mesh = bpy.data.meshes.new("match")
mesh.vertices.add(count)
mesh.vertices.foreach_set("co", grid)
mesh.update()
obj = bpy.data.objects.new("match", mesh)
bpy.context.scene.collection.objects.link(obj)

lat_data = bpy.data.lattices.new("proxy")
lat_data.points_u, lat_data.points_v, lat_data.points_w = 21, 2, 2
lat_data.interpolation_type_u = lat_data.interpolation_type_v = lat_data.interpolation_type_w = "KEY_LINEAR"
lattice = bpy.data.objects.new("proxy", lat_data)
lattice.location = (2.5, 0.0, 0.0)
lattice.scale = (5.1, 0.45, 0.45)
bpy.context.scene.collection.objects.link(lattice)
mod = obj.modifiers.new("Lattice", "LATTICE")
mod.object = lattice

depsgraph = bpy.context.evaluated_depsgraph_get()
times = []
for r in range(repeats + 1):
    # Bend the lattice a little differently each time so the modifier must re-evaluate.
    for p in lat_data.points:
        u = p.co[0] + 0.5
        p.co_deform = (p.co[0], p.co[1], p.co[2] + 0.05 * (r + 1) * u * u)
    lat_data.update_tag()
    obj.update_tag()
    t0 = time.perf_counter()
    depsgraph.update()
    evaluated = obj.evaluated_get(depsgraph)
    m = evaluated.to_mesh()
    t1 = time.perf_counter()
    evaluated.to_mesh_clear()
    if r > 0:  # the first evaluation warms caches and allocations
        times.append((t1 - t0) * 1000.0)

print("BLENDER_LATTICE " + json.dumps({
    "vertices": count, "lattice_points": [21, 2, 2], "best_ms": min(times),
    "median_ms": statistics.median(times), "threads": bpy.context.scene.render.threads}))
