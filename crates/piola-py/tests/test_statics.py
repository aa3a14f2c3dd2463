"""Static solves and reactions from Python, called as docs/python.md
describes them: the "static" integrator, World.reactions(), pins as one
constraint, node-list regions."""

import json

import numpy as np
import pytest

import piola
from conftest import REPO, cantilever_2d


def test_the_patch_test_scene_reads_its_reaction_from_python():
    # scenes/patch-test.json: 1000 Pa on the x = 1 face of a unit cube on
    # rollers, a linear material: the x rollers carry exactly -1000 N (1e-12:
    # rounding of positions near 1 m against displacements near 1e-2 m).
    world = piola.World.from_scene(REPO / "scenes" / "patch-test.json")
    assert world.reactions() == []
    world.run()
    reactions = world.reactions()
    assert [(r["body"], r["constraint"]) for r in reactions] == [("cube", 0), ("cube", 1), ("cube", 2)]
    assert reactions[0]["force"].shape == (3,) and reactions[0]["moment"].shape == (3,)
    np.testing.assert_allclose(reactions[0]["force"], [-1000.0, 0.0, 0.0], rtol=0, atol=1e-9)
    # Hooke's law: eps_xx = 1000 / 1e5 on the loaded face.
    x = world.positions("cube")[:, 0]
    x0 = world.rest_positions("cube")[:, 0]
    np.testing.assert_allclose(x - x0, 1e-2 * x0, rtol=0, atol=1e-14)


def test_a_static_model_with_pins_carries_its_weight_through_one_constraint():
    vertices, elements = piola.box_mesh([0.4, 0.1, 0.1], [8, 2, 2])
    model = piola.Model(3, integrator="static", duration=1.0, frame_rate=2, tolerance=1e-10)
    model.add_deformable(
        vertices, elements, piola.NeoHookean(2e4, 0.4), 1000, "bar", pins=vertices[:, 0] == 0
    )
    world = model.build()
    world.run()
    assert world.time == 1.0
    (reaction,) = world.reactions()
    # The clamp holds the bar's weight (Newton tolerance 1e-10 of it).
    weight = 1000 * 0.4 * 0.1 * 0.1 * 9.81
    np.testing.assert_allclose(reaction["force"], [0.0, weight, 0.0], rtol=0, atol=1e-8 * weight)
    assert world.velocities("bar").max() == 0.0


def test_reactions_in_2d_have_an_in_plane_force_and_a_moment_about_z():
    world = piola.World.from_dict(cantilever_2d())
    world.step()
    (reaction,) = world.reactions()
    assert reaction["force"].shape == (2,) and reaction["moment"].shape == (1,)
    # The clamp at x = 0 holds a beam hanging to the right: it pushes up and
    # turns it counter-clockwise (positive moment about z).
    assert reaction["force"][1] > 0 and reaction["moment"][0] > 0


def test_explicit_worlds_report_the_clamps_reaction_after_a_step():
    scene = cantilever_2d()
    scene["settings"]["integrator"] = {"explicit": {}}
    del scene["settings"]["dt"]
    world = piola.World.from_dict(scene)
    assert world.reactions() == []
    world.step()
    (clamp,) = world.reactions()
    assert clamp["body"] == "beam" and clamp["constraint"] == 0
    # The beam starts falling from rest; the clamp holds it up.
    assert clamp["force"].shape == (2,) and clamp["force"][1] > 0.0


def test_a_static_solve_of_a_free_body_names_the_free_motion():
    vertices, elements = piola.box_mesh([0.1, 0.1, 0.1], [1, 1, 1])
    model = piola.Model(3, integrator="static")
    model.add_deformable(vertices, elements, piola.NeoHookean(1e5, 0.3), 1000, "cube")
    with pytest.raises(ValueError, match=r"translation along \(1, 0, 0\)"):
        model.build()


def test_a_node_list_region_selects_those_nodes_and_refuses_missing_ones():
    scene = cantilever_2d()
    # The 10 x 2 rectangle numbers its nodes along x first, 11 per row:
    # nodes 0, 11 and 22 are its left edge.
    scene["bodies"][0]["constraints"] = [{"region": {"nodes": [0, 11, 22]}}]
    world = piola.World.from_dict(scene)
    world.step()
    np.testing.assert_array_equal(world.positions("beam")[[0, 11, 22]], world.rest_positions("beam")[[0, 11, 22]])
    assert world.positions("beam")[1, 1] != world.rest_positions("beam")[1, 1]
    scene["bodies"][0]["constraints"] = [{"region": {"nodes": [0, 999]}}]
    with pytest.raises(ValueError, match=r"nodes\[1\].*node 999 does not exist: the mesh has 33 nodes"):
        piola.World.from_dict(scene)


def test_cell_fields_read_hookes_stress_of_the_patch_test():
    world = piola.World.from_scene(REPO / "scenes" / "patch-test.json")
    world.run()
    sigma = world.cell_field("cube", "cauchy_stress")
    m = len(world.elements("cube"))
    assert sigma.shape == (m, 3, 3)
    expected = np.zeros((3, 3))
    expected[0, 0] = 1000.0
    # Linear tetrahedra reproduce the uniform state; 1e-9 Pa of 1000 is
    # the rounding of displacements near 1e-2 m on positions near 1 m.
    np.testing.assert_allclose(sigma, np.broadcast_to(expected, sigma.shape), rtol=0, atol=1e-9)
    np.testing.assert_allclose(world.cell_field("cube", "principal_stresses")[:, 0], 1000.0, rtol=1e-12)
    np.testing.assert_allclose(world.cell_field("cube", "von_mises"), 1000.0, rtol=1e-12)
    strain = world.cell_field("cube", "small_strain")
    np.testing.assert_allclose(strain[:, 0, 0], 1e-2, rtol=1e-12)
    np.testing.assert_allclose(strain[:, 1, 1], -0.3e-2, rtol=1e-12)
    assert world.cell_field("cube", "J").shape == (m,)
    with pytest.raises(ValueError, match="no field 'stress'; the fields are J, von_mises"):
        world.cell_field("cube", "stress")


def test_point_fields_of_the_patch_test_are_its_uniform_stress_at_every_node():
    world = piola.World.from_scene(REPO / "scenes" / "patch-test.json")
    world.run()
    n = len(world.positions("cube"))
    expected = np.zeros((3, 3))
    expected[0, 0] = 1000.0
    # As the cell fields (1e-9 Pa: rounding of 1e-2 m on 1 m positions);
    # a constant field is its own average and projection.
    for method in ["volume_average", "l2_projection"]:
        sigma = world.point_field("cube", f"cauchy_stress_{method}")
        assert sigma.shape == (n, 3, 3)
        np.testing.assert_allclose(sigma, np.broadcast_to(expected, sigma.shape), rtol=0, atol=1e-9)
        vm = world.point_field("cube", f"von_mises_{method}")
        assert vm.shape == (n,)
        np.testing.assert_allclose(vm, 1000.0, rtol=1e-12)
        principal = world.point_field("cube", f"principal_stresses_{method}")
        assert principal.shape == (n, 3)
        np.testing.assert_allclose(principal[:, 0], 1000.0, rtol=1e-12)
    with pytest.raises(ValueError, match="no field 'von_mises'; the fields are von_mises_volume_average"):
        world.point_field("cube", "von_mises")


def test_sets_of_a_gmsh_file_and_cooks_membrane_from_python():
    world = piola.World.from_scene(REPO / "scenes" / "cook-membrane.json")
    sets = world.sets("membrane")
    assert sorted(sets) == ["C", "clamp", "load", "membrane"]
    assert sets["clamp"]["dimension"] == 1 and sets["clamp"]["facets"].shape == (16, 2)
    (c,) = sets["C"]["nodes"]
    np.testing.assert_array_equal(world.rest_positions("membrane")[c], [48.0, 52.0])
    world.run()
    # u_y at C on the 16 x 16 mesh (docs/verification.md), to the printed digits.
    u = world.positions("membrane")[c] - world.rest_positions("membrane")[c]
    assert abs(u[1] - 23.412000) < 1e-6
    (clamp,) = world.reactions()
    np.testing.assert_allclose(clamp["force"], [0.0, -1.0], atol=1e-9)


def test_the_cook_membrane_probe_reads_the_tip_displacement_from_python():
    # scenes/cook-membrane.json probes u at C = (48, 52): 23.412 on its
    # N = 16 mesh (docs/verification.md), read here as the CLI writes it.
    world = piola.World.from_scene(REPO / "scenes" / "cook-membrane.json")
    assert list(world.probes()) == ["C"]
    np.testing.assert_array_equal(world.probes()["C"], [0.0, 0.0, 0.0])
    world.run()
    (u,) = world.probes().values()
    assert u.shape == (3,) and u.dtype == np.float64
    assert abs(u[1] - 23.412) < 5e-4 and u[2] == 0.0
    # C is a node of the mesh: the interpolation gives that node's value.
    c = np.flatnonzero(np.all(world.rest_positions("membrane") == [48.0, 52.0], axis=1))
    np.testing.assert_array_equal(u[:2], world.positions("membrane")[c[0]] - [48.0, 52.0])


def test_a_constraints_moment_about_point_sets_the_reactions_moment():
    # scenes/patch-test.json with the x rollers' moment taken about the
    # centre of their face, (0, 0.5, 0.5): the face contracts by nu 1e-2
    # toward the origin, so the -1000 N acts 1.5 mm off that point
    # (crates/piola/tests/static_solve.rs derives the numbers).
    scene = json.loads((REPO / "scenes" / "patch-test.json").read_text())
    scene["bodies"][0]["constraints"][0]["moment_about"] = [0, 0.5, 0.5]
    world = piola.World.from_dict(scene)
    world.run()
    np.testing.assert_allclose(world.reactions()[0]["moment"], [0.0, 1.5, -1.5], rtol=0, atol=1e-9)
