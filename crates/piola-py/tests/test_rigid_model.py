"""Rigid bodies and joints built with piola.Model: the same worlds as the
scene dicts they stand for, with the masses of their shapes."""

import numpy as np
import pytest

import piola

STEPS = 200


def rigid_state(world):
    """Every rigid body's state, exact."""
    return [
        np.concatenate(
            [
                world.rigid_position(i),
                world.rigid_orientation(i),
                world.rigid_velocity(i),
                world.rigid_angular_momentum(i),
            ]
        ).tolist()
        for i in range(len(world.rigid_bodies))
    ]


def assert_same_after_steps(a, b):
    assert rigid_state(a) == rigid_state(b)
    for _ in range(STEPS):
        a.step()
        b.step()
    assert a.time == b.time
    assert rigid_state(a) == rigid_state(b)


def pendulum_3d():
    """A hook (static ball) holding a rod (box) by a hinge about z, the rod
    holding a bob (ball) by a ball joint, the bob welded to a tag (box)."""
    model = piola.Model(3, integrator="explicit", dt=0.002, duration=1.0)
    model.add_rigid_sphere("hook", 0.02, None, [0, 1, 0], kind="static")
    rod = model.add_rigid_box(
        "rod", [0.15, 0.01, 0.01], 800, [0.15, 1, 0], orientation=[1, 0, 0, 0]
    )
    model.add_rigid_sphere("bob", 0.04, 2000, [0.34, 1, 0], velocity=[0, 0, 0.1])
    model.add_rigid_box("tag", [0.01, 0.02, 0.01], 500, [0.34, 0.94, 0])
    model.add_joint("hinge", "hook", rod, [0, 1, 0], axis=[0, 0, 1])
    model.add_joint("ball", rod, "bob", [0.3, 1, 0])
    model.add_joint("weld", "bob", 3, [0.34, 0.96, 0])
    return model


PENDULUM_3D = {
    "settings": {
        "dimension": 3,
        "duration": 1.0,
        "frame_rate": 30.0,
        "dt": 0.002,
        "integrator": {"explicit": {}},
    },
    "rigid_bodies": [
        {"name": "hook", "kind": "static", "shape": {"ball": {"radius": 0.02}}, "position": [0, 1, 0]},
        {
            "name": "rod",
            "shape": {"box": {"size": [0.3, 0.02, 0.02]}},
            "density": 800,
            "position": [0.15, 1, 0],
            "orientation": {"quaternion": [1, 0, 0, 0]},
        },
        {
            "name": "bob",
            "shape": {"ball": {"radius": 0.04}},
            "density": 2000,
            "position": [0.34, 1, 0],
            "velocity": [0, 0, 0.1],
        },
        {"name": "tag", "shape": {"box": {"size": [0.02, 0.04, 0.02]}}, "density": 500, "position": [0.34, 0.94, 0]},
    ],
    "joints": [
        {"kind": {"hinge": {"axis": [0, 0, 1]}}, "body_a": "hook", "body_b": "rod", "anchor": [0, 1, 0]},
        {"kind": {"ball": {}}, "body_a": "rod", "body_b": "bob", "anchor": [0.3, 1, 0]},
        {"kind": {"weld": {}}, "body_a": "bob", "body_b": "tag", "anchor": [0.34, 0.96, 0]},
    ],
}


def test_a_jointed_pendulum_from_the_model_is_its_scene_dict_bitwise():
    model = pendulum_3d()
    a = model.build()
    b = piola.World.from_dict(PENDULUM_3D)
    assert a.rigid_bodies == b.rigid_bodies == ["hook", "rod", "bob", "tag"]
    assert_same_after_steps(a, b)
    # It swung about the hinge's axis alone: the rod's orientation stays a
    # rotation about z and its centre on the circle of radius 0.15 about the
    # hook (measured after the 0.4 s: 5e-14 off-axis quaternion components,
    # 5e-15 m off the circle; the bounds leave a factor of 2000 for rounding).
    q = a.rigid_orientation("rod")
    centre = a.rigid_position("rod")
    assert 2 * np.arctan2(q[3], q[0]) < -1.0  # down from the horizontal
    assert abs(q[1]) < 1e-10 and abs(q[2]) < 1e-10
    assert abs(np.hypot(centre[0], centre[1] - 1.0) - 0.15) < 1e-11


def test_a_2d_hinge_and_a_polygon_from_the_model_are_their_scene_dict_bitwise():
    # An L-shaped bracket (polygon) hinged at its corner to a static post,
    # turned 0.3 rad and spinning: a 2D hinge takes no axis.
    outline = np.array([[0, 0], [0.3, 0], [0.3, 0.1], [0.1, 0.1], [0.1, 0.4], [0, 0.4]])
    model = piola.Model(2, integrator="explicit", dt=0.002)
    model.add_rigid_box("post", [0.01, 0.01], None, [0.5, 1.0], kind="static")
    model.add_rigid_polygon(
        "bracket", outline, 0.01, 600, [0.5, 1.0], orientation=[0.3], angular_momentum=0.01
    )
    model.add_joint("hinge", "post", "bracket", [0.5, 1.0])
    scene = {
        "settings": {"dimension": 2, "duration": 1.0, "frame_rate": 30.0, "dt": 0.002,
                     "integrator": {"explicit": {}}},
        "rigid_bodies": [
            {"name": "post", "kind": "static", "shape": {"box": {"size": [0.02, 0.02]}},
             "position": [0.5, 1.0]},
            {"name": "bracket", "density": 600, "position": [0.5, 1.0],
             "orientation": {"radians": 0.3}, "angular_momentum": 0.01,
             "shape": {"polygon": {"vertices": outline.tolist(), "resolution": 0.01}}},
        ],
        "joints": [{"kind": {"hinge": {}}, "body_a": "post", "body_b": "bracket", "anchor": [0.5, 1.0]}],
    }
    a, b = model.build(), piola.World.from_dict(scene)
    # The angle and the angular momentum are the state as given, exactly.
    assert a.rigid_orientation("bracket").tolist() == [0.3]
    assert a.rigid_angular_momentum("bracket").tolist() == [0.01]
    assert_same_after_steps(a, b)
    # Two rectangles of 0.3 x 0.1 and 0.1 x 0.3: 0.06 m^2 at 600 kg/m^2.
    assert a.rigid_mass("bracket") == pytest.approx(36.0, rel=1e-12, abs=0)
    assert a.rigid_mass("post") == float("inf")


def cube(a):
    """The closed, outward surface of the cube [0, a]^3: 8 corners, 12 triangles."""
    vertices = np.array([[x, y, z] for z in (0, a) for y in (0, a) for x in (0, a)], dtype=float)
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    faces = np.array([t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))])
    return vertices, faces


def test_a_mesh_body_from_arrays_has_the_mass_and_centre_of_its_solid():
    a, rho = 0.2, 700.0
    vertices, faces = cube(a)
    model = piola.Model(3, integrator="explicit", dt=0.002)
    model.add_rigid_mesh("cube", vertices, faces, 0.01, rho, [1.0, 2.0, 3.0])
    # The tetrahedron of docs/scene-format.md: a^3 / 6 at its right angle.
    tet = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
    model.add_rigid_mesh("tet", tet, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], 0.01, rho)
    world = model.build()
    # The divergence-theorem integrals of a closed mesh are exact for a
    # polyhedron up to rounding: 1e-12 relative is thousands of ulps.
    assert world.rigid_mass("cube") == pytest.approx(rho * a**3, rel=1e-12, abs=0)
    assert world.rigid_mass("tet") == pytest.approx(rho * 0.1**3 / 6, rel=1e-12, abs=0)
    # position places the vertices' origin, the corner: the state is the
    # centre of mass, a / 2 further along each axis.
    np.testing.assert_allclose(world.rigid_position("cube"), [1.1, 2.1, 3.1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(world.rigid_position("tet"), [0.025] * 3, rtol=0, atol=1e-15)
    # Gravity alone (no contact: the two are 3.6 m apart): free fall,
    # v = g t after the steps.
    world.run(0.1)
    np.testing.assert_allclose(world.rigid_velocity("cube"), [0, -0.981, 0], rtol=0, atol=1e-13)


def test_model_rigid_errors_are_value_errors():
    model = piola.Model(3, dt=0.01)
    model.add_rigid_sphere("a", 0.1, 1000, [0, 0, 0])
    with pytest.raises(ValueError, match="joint kind 'slider' must be 'ball', 'weld' or 'hinge'"):
        model.add_joint("slider", "a", "b", [0, 0, 0])
    with pytest.raises(ValueError, match="axis belongs to a hinge, not a ball joint"):
        model.add_joint("ball", "a", "b", [0, 0, 0], axis=[0, 0, 1])
    with pytest.raises(ValueError, match=r"body_b: no rigid body 5 \(the model has 1\)"):
        model.add_joint("ball", 0, 5, [0, 0, 0])
    with pytest.raises(ValueError, match="kind 'kinematic' must be 'dynamic' or 'static'"):
        model.add_rigid_sphere("k", 0.1, None, [0, 0, 0], kind="kinematic")
    with pytest.raises(ValueError, match="add_rigid_polygon is 2D"):
        model.add_rigid_polygon("p", [[0, 0], [1, 0], [0, 1]], 0.01, 1)
    with pytest.raises(ValueError, match=r"faces: vertex indices must lie in \[0, 8\)"):
        model.add_rigid_mesh("m", cube(1.0)[0], [[0, 1, 8]], 0.01, 1)
    with pytest.raises(ValueError, match=r"orientation: \[angle\] in 2D, \[w, x, y, z\] in 3D"):
        model.add_rigid_box("b", [1, 1, 1], 1, [0, 0, 0], orientation=[0.3])
    # What the scene loader refuses names the JSON path.
    model.add_joint("ball", "a", "nobody", [0, 0, 0])
    with pytest.raises(ValueError, match=r"<model>: joints\[0\]\.body_b: no rigid body named 'nobody'"):
        model.build()
    open_mesh = piola.Model(3, dt=0.01)
    open_mesh.add_rigid_mesh("m", cube(1.0)[0], cube(1.0)[1][:-1], 0.01, 1)
    with pytest.raises(ValueError, match=r"<model>: rigid_bodies\[0\]\.shape\.mesh: "):
        open_mesh.build()
