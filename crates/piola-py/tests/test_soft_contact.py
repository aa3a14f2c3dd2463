"""Barrier contact from Python, called as docs/python.md describes it:
Model.enable_contact, Model.enable_soft_contact, World.newton_reports()
and World.surface_intersections()."""

import numpy as np
import pytest

import piola


def head_on(**soft):
    """Two 0.1 m rubber squares (2D, 8 x 8 cells each) 2 cm apart, meeting
    at 2 m/s each, no gravity, no friction."""
    vertices, triangles = piola.rectangle_mesh([0.1, 0.1], [8, 8])
    model = piola.Model(2, dt=1 / 400, duration=0.1, gravity=[0, 0], tolerance=1e-10)
    material = piola.StableNeoHookean(1e5, 0.4)
    left = model.add_deformable(vertices - [0.11, 0.05], triangles, material, 1000, "left", velocity=[2, 0])
    right = model.add_deformable(vertices + [0.01, -0.04], triangles, material, 1000, "right", velocity=[-2, 0])
    model.enable_contact(left, friction=0.0)
    model.enable_contact(right, friction=0.0)
    model.enable_soft_contact(**soft)
    return model


def test_two_soft_squares_meet_head_on_without_passing_through_and_keep_their_momentum():
    world = head_on(dhat=1e-4).build()
    one_square = 1000 * 0.1 * 0.1 * 2.0  # kg/m^2 x m^2 x m/s
    most_pairs = 0
    for _ in range(40):
        world.step()
        # The independent check: no face pair crosses after any step.
        assert world.surface_intersections() == 0
        (report,) = world.newton_reports()
        assert report["converged"]
        most_pairs = max(most_pairs, report["contact_pairs"])
    assert most_pairs > 0, "the squares never came within dhat"
    # No external force and equal and opposite barrier forces: the total
    # momentum stays zero to the Newton residual (1e-10 of the forces) times
    # the step, within 1e-9 of one square's momentum (issue 18's bound).
    p = world.linear_momentum()
    assert np.all(np.abs(p) <= 1e-9 * one_square)
    # They bounce: after 0.1 s the left one moves left, the right one right.
    v_left = world.velocities("left")[:, 0].mean()
    v_right = world.velocities("right")[:, 0].mean()
    assert v_left < 0 < v_right


def test_soft_contact_settings_reach_the_scene_and_bad_ones_are_refused():
    model = head_on(dhat=2e-4, stiffness=1e3, friction_velocity=1e-4, friction_iterations=3)
    soft = model.to_dict()["settings"]["integrator"]["implicit"]["soft_contact"]
    assert soft == {"dhat": 2e-4, "stiffness": 1e3, "friction_velocity": 1e-4, "friction_iterations": 3}
    world = model.build()
    world.step()
    # A fixed stiffness is the one reported.
    assert world.newton_reports()[0]["barrier_stiffness"] == 1e3
    with pytest.raises(ValueError, match="dhat"):
        head_on(dhat=0.0).build()
    with pytest.raises(ValueError, match="friction_iterations"):
        head_on(friction_iterations=0).build()
    explicit = piola.Model(2, integrator="explicit")
    with pytest.raises(ValueError, match="implicit integrator"):
        explicit.enable_soft_contact()


def test_reports_are_empty_before_the_first_step():
    world = head_on().build()
    assert world.newton_reports() == []
    assert world.surface_intersections() == 0


def test_positions_set_into_another_body_are_refused_at_the_next_step():
    # The squares start 2 cm apart; moved onto the other one from Python,
    # the next step names both bodies and leaves the state as it was.
    world = head_on().build()
    world.step()
    world.set_positions("left", world.positions("left") + [0.07, 0.0])
    before = world.positions("left").copy()
    with pytest.raises(ValueError, match="intersect") as refused:
        world.step()
    assert "body 'left'" in str(refused.value) and "body 'right'" in str(refused.value)
    assert np.array_equal(world.positions("left"), before)
    assert world.surface_intersections() > 0
