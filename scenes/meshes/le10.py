"""Writes the NAFEMS LE10 thick-plate meshes scenes/meshes/le10-N.msh with
Gmsh (pip install gmsh): a quarter of the elliptic annulus between
(x/2)^2 + y^2 = 1 and (x/3.25)^2 + (y/2.75)^2 = 1, 0.6 thick (z from -0.3 to
0.3), as N radial by 2N tangential structured cells of two triangles,
extruded in N/2 layers per half-thickness (each prism cut into three
tetrahedra). Physical groups: "symmetry_x" (the face x = 0), "symmetry_y"
(y = 0), "outer" (the outer curved face), "outer_midline" (its line at
z = 0), "top" (z = 0.3), "D" (the point (2, 0, 0.3)), "plate" (the volume).
Binary MSH 4.1. Run from the repository root: python scenes/meshes/le10.py
(N = 4, 8, 16, the meshes in the repository), or name the levels:
python scenes/meshes/le10.py 32 (197k tetrahedra, 18 MB)."""

import sys

import gmsh

for n in [int(a) for a in sys.argv[1:]] or (4, 8, 16):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(f"le10-{n}")
    g = gmsh.model.geo
    z0 = -0.3
    centre = g.addPoint(0, 0, z0)
    d, c = g.addPoint(2, 0, z0), g.addPoint(3.25, 0, z0)
    a, b = g.addPoint(0, 1, z0), g.addPoint(0, 2.75, z0)
    on_y0 = g.addLine(d, c)
    outer = g.addEllipseArc(c, centre, c, b)
    on_x0 = g.addLine(b, a)
    inner = g.addEllipseArc(a, centre, d, d)
    loop = g.addCurveLoop([on_y0, outer, on_x0, inner])
    bottom = g.addPlaneSurface([loop])
    for line, cells in ((on_y0, n), (on_x0, n), (outer, 2 * n), (inner, 2 * n)):
        g.mesh.setTransfiniteCurve(line, cells + 1)
    g.mesh.setTransfiniteSurface(bottom, "Left", [d, c, b, a])
    # Two layers, so that the outer face's line at z = 0 is a curve.
    lower = g.extrude([(2, bottom)], 0, 0, 0.3, numElements=[n // 2])
    middle = lower[0][1]
    upper = g.extrude([(2, middle)], 0, 0, 0.3, numElements=[n // 2])
    g.synchronize()
    # extrude gives [top, volume, then the sides in the order of the loop].
    sides = lambda layer: {name: layer[2 + k][1] for k, name in enumerate(("y0", "outer", "x0", "inner"))}
    low, high = sides(lower), sides(upper)
    gmsh.model.addPhysicalGroup(2, [low["x0"], high["x0"]], name="symmetry_x")
    gmsh.model.addPhysicalGroup(2, [low["y0"], high["y0"]], name="symmetry_y")
    gmsh.model.addPhysicalGroup(2, [low["outer"], high["outer"]], name="outer")
    gmsh.model.addPhysicalGroup(2, [upper[0][1]], name="top")
    # The line shared by the two layers' outer faces.
    shared = set(gmsh.model.getBoundary([(2, low["outer"])], oriented=False)) & set(
        gmsh.model.getBoundary([(2, high["outer"])], oriented=False)
    )
    (midline,) = [tag for dim, tag in shared if dim == 1]
    gmsh.model.addPhysicalGroup(1, [midline], name="outer_midline")
    top_points = gmsh.model.getBoundary([(2, upper[0][1])], combined=False, recursive=True)
    (point_d,) = [t for _, t in top_points if abs(gmsh.model.getValue(0, t, [])[0] - 2.0) < 1e-12 and abs(gmsh.model.getValue(0, t, [])[1]) < 1e-12]
    gmsh.model.addPhysicalGroup(0, [point_d], name="D")
    gmsh.model.addPhysicalGroup(3, [lower[1][1], upper[1][1]], name="plate")
    gmsh.model.mesh.generate(3)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.Binary", 1)
    gmsh.write(f"scenes/meshes/le10-{n}.msh")
    gmsh.finalize()
