"""Writes bowl.obj: the static bowl of the demo scene (scenes/demo.json).

A thick spherical cap: the solid between two concentric spheres (outer
radius R, inner radius R - THICKNESS, centre at height R so the outer
bottom touches y = 0) below the rim plane y = RIM_HEIGHT. The surface is
closed and outward oriented: the outer cap faces away from the centre, the
inner cap towards it (out of the solid, into the bowl), the rim annulus up.

Run: python3 scenes/meshes/bowl.py  (standard library only)
"""

import math
from pathlib import Path

R = 0.7
THICKNESS = 0.05
RIM_HEIGHT = 0.35
AROUND = 48
RINGS = 12


def cap(radius, around, rings):
    """Rings of a sphere of `radius` about (0, R, 0) from the bottom pole up
    to the rim plane: the pole, then `rings` circles, the last on the rim."""
    top = math.acos((R - RIM_HEIGHT) / radius)
    points = [(0.0, R - radius, 0.0)]
    for k in range(1, rings + 1):
        theta = top * k / rings
        for j in range(around):
            phi = 2.0 * math.pi * j / around
            points.append(
                (
                    radius * math.sin(theta) * math.cos(phi),
                    R - radius * math.cos(theta),
                    radius * math.sin(theta) * math.sin(phi),
                )
            )
    return points


def cap_faces(base, around, rings, outward_down):
    """Triangles of a cap whose vertices start at `base`; `outward_down`
    orients them to face away from the sphere centre."""
    faces = []
    ring = lambda k, j: base + 1 + (k - 1) * around + j % around
    for j in range(around):
        faces.append((base, ring(1, j), ring(1, j + 1)))
    for k in range(1, rings):
        for j in range(around):
            a, b = ring(k, j), ring(k, j + 1)
            c, d = ring(k + 1, j), ring(k + 1, j + 1)
            faces += [(a, c, d), (a, d, b)]
    if not outward_down:
        faces = [(a, c, b) for a, b, c in faces]
    return faces


def main():
    outer = cap(R, AROUND, RINGS)
    inner = cap(R - THICKNESS, AROUND, RINGS)
    vertices = outer + inner
    faces = cap_faces(0, AROUND, RINGS, True) + cap_faces(len(outer), AROUND, RINGS, False)
    # The rim: the last ring of each cap, joined by an annulus facing up.
    o = lambda j: 1 + (RINGS - 1) * AROUND + j % AROUND
    i = lambda j: len(outer) + 1 + (RINGS - 1) * AROUND + j % AROUND
    for j in range(AROUND):
        faces += [(o(j), i(j), i(j + 1)), (o(j), i(j + 1), o(j + 1))]
    lines = ["# demo bowl, written by bowl.py"]
    lines += ["v %.9f %.9f %.9f" % v for v in vertices]
    lines += ["f %d %d %d" % (a + 1, b + 1, c + 1) for a, b, c in faces]
    Path(__file__).with_name("bowl.obj").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
