"""Saving and restoring state: exact, through bytes and through NumPy arrays."""

import numpy as np
import pytest

import piola
from conftest import REPO


def test_save_restore_is_exact(scene_2d):
    world = piola.World.from_dict(scene_2d)
    world.run(0.02)
    saved = world.save_state()
    t = world.time
    for _ in range(3):
        world.step()
    after_a = world.positions("beam"), world.velocities("beam"), world.time

    world.restore_state(saved)
    assert world.time == t
    assert world.save_state() == saved
    for _ in range(3):
        world.step()
    after_b = world.positions("beam"), world.velocities("beam"), world.time
    assert after_a[0].tobytes() == after_b[0].tobytes()
    assert after_a[1].tobytes() == after_b[1].tobytes()
    assert after_a[2] == after_b[2]


def test_numpy_round_trip_is_exact(scene_2d):
    world = piola.World.from_dict(scene_2d)
    world.run(0.02)
    x, v = world.positions(0), world.velocities(0)
    assert x.shape == v.shape == (11 * 3, 2) and x.dtype == v.dtype == np.float64
    saved = world.save_state()
    # Writing back what was read changes nothing, to the bit.
    world.set_positions(0, x)
    world.set_velocities(0, v)
    assert world.save_state() == saved
    # The arrays are copies: changing them does not touch the world.
    x += 1.0
    assert world.save_state() == saved
    # A state moved across worlds through arrays continues identically.
    other = piola.World.from_dict(scene_2d)
    other.restore_state(saved)
    world.step()
    other.step()
    assert world.save_state() == other.save_state()


def test_state_from_another_world_is_refused(scene_2d):
    world = piola.World.from_dict(scene_2d)
    scene_2d["bodies"][0]["mesh"]["rectangle"]["cells"] = [5, 2]
    smaller = piola.World.from_dict(scene_2d)
    try:
        smaller.restore_state(world.save_state())
    except ValueError as e:
        assert "body 'beam' has 33 nodes and 40 elements, the scene's 18 and 20" in str(e)
    else:
        raise AssertionError("restore_state accepted a state of another shape")


def test_restore_in_contact_continues_bitwise():
    # Rigid bodies resting on each other: the bytes carry the contact warm
    # start (the impulses the next step starts from) as well as the State,
    # so the steps after a restore repeat to the bit. Without it they
    # differed by ~1e-17 m after 20 steps.
    world = piola.World.from_scene(str(REPO / "scenes" / "rigid-2d.json"))
    world.run(0.5)
    assert world.contacts(), "the scene should be in contact by t = 0.5 s"
    saved = world.save_state()
    for _ in range(20):
        world.step()
    after_a = world.save_state()
    world.restore_state(saved)
    assert world.save_state() == saved
    for _ in range(20):
        world.step()
    assert world.save_state() == after_a


@pytest.mark.parametrize(
    "name, body, position, orientation, velocity",
    [
        ("rigid-2d.json", "disk", [0.1, 0.5], [0.3], [1.0, -2.0]),
        ("box-stack.json", "box 1", [0.1, 0.5, -0.2], [0.0, 0.0, 1.0, 0.0], [1.0, -2.0, 0.5]),
    ],
)
def test_rigid_setters_take_one_vector_of_shape_d(name, body, position, orientation, velocity):
    world = piola.World.from_scene(str(REPO / "scenes" / name))
    world.set_rigid_pose(body, position, orientation)
    world.set_rigid_velocity(body, np.array(velocity))
    assert world.rigid_position(body).tolist() == position
    assert world.rigid_velocity(body).tolist() == velocity
    assert np.allclose(world.rigid_orientation(body), orientation, rtol=0, atol=1e-15)
    d = len(position)
    with pytest.raises(ValueError, match=rf"position: shape \[1, {d}\], expected \({d},\)"):
        world.set_rigid_pose(body, [position])
    with pytest.raises(ValueError, match="velocity: value NaN is not finite"):
        world.set_rigid_velocity(body, [float("nan")] * d)
    # A refused value leaves the body as it was.
    assert world.rigid_position(body).tolist() == position
