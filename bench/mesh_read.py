"""Read time and size of one 162,000-tetrahedron box in the ASCII and binary
formats meshio writes, through piola.read_mesh (best of 3, interleaved).
Run pinned: taskset -c 1 python bench/mesh_read.py (needs meshio; docs/meshes.md)."""
import time, meshio, piola, os, numpy as np
v, t = piola.box_mesh([1.0, 1.0, 1.0], [30, 30, 30])
m = meshio.Mesh(v, [("tetra", t)])
files = {"msh41-ascii.msh": dict(file_format="gmsh", binary=False),
         "msh41-binary.msh": dict(file_format="gmsh", binary=True),
         "vtu-ascii.vtu": dict(binary=False), "vtu-zlib.vtu": dict(binary=True, compression="zlib"),
         "vtk-ascii.vtk": dict(binary=False), "vtk-binary.vtk": dict(binary=True)}
for f, o in files.items():
    meshio.write("/tmp/piola-mesh-read-" + f, m, **o)
best = {f: 1e9 for f in files}
for _ in range(3):
    for f in files:
        a = time.perf_counter(); rv, rt = piola.read_mesh("/tmp/piola-mesh-read-" + f); best[f] = min(best[f], time.perf_counter() - a)
        assert np.allclose(rv, v, atol=1e-9) and np.array_equal(rt, t) and ("ascii" in f or np.array_equal(rv, v)), f
print(len(t), "tets")
for f in files:
    print(f"{f:18s} {os.path.getsize('/tmp/piola-mesh-read-'+f)/1e6:7.2f} MB  {best[f]*1e3:7.1f} ms")
