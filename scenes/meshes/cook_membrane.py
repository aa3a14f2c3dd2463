"""Writes the Cook's membrane meshes scenes/meshes/cook-membrane-N.msh with
Gmsh (pip install gmsh): the trapezoid (0, 0), (48, 44), (48, 60), (0, 44)
in N x N structured cells, each cut into two triangles, with the physical
groups the scenes use: "clamp" (the left edge), "load" (the right edge),
"C" (the point (48, 52), the middle of the right edge), "membrane" (the
surface). Run from the repository root: python scenes/meshes/cook_membrane.py"""

import gmsh

for n in (4, 8, 16, 32, 64):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(f"cook-{n}")
    g = gmsh.model.geo
    corners = [g.addPoint(*p, 0) for p in ((0, 0), (48, 44), (48, 52), (48, 60), (0, 44))]
    bottom = g.addLine(corners[0], corners[1])
    right_low = g.addLine(corners[1], corners[2])
    right_high = g.addLine(corners[2], corners[3])
    top = g.addLine(corners[3], corners[4])
    left = g.addLine(corners[4], corners[0])
    loop = g.addCurveLoop([bottom, right_low, right_high, top, left])
    surface = g.addPlaneSurface([loop])
    for line, cells in ((bottom, n), (top, n), (left, n), (right_low, n // 2), (right_high, n // 2)):
        g.mesh.setTransfiniteCurve(line, cells + 1)
    g.mesh.setTransfiniteSurface(surface, "Left", [corners[0], corners[1], corners[3], corners[4]])
    g.synchronize()
    gmsh.model.addPhysicalGroup(1, [left], name="clamp")
    gmsh.model.addPhysicalGroup(1, [right_low, right_high], name="load")
    gmsh.model.addPhysicalGroup(0, [corners[2]], name="C")
    gmsh.model.addPhysicalGroup(2, [surface], name="membrane")
    gmsh.model.mesh.generate(2)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.write(f"scenes/meshes/cook-membrane-{n}.msh")
    gmsh.finalize()
