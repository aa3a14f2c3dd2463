"""Zero-copy views of the state: live, read-only, never dangling."""

import gc

import numpy as np
import pytest

import piola


def test_views_follow_the_world_without_copying(scene_2d):
    world = piola.World.from_dict(scene_2d)
    x = world.positions_view("beam")
    v = world.velocities_view(0)
    a = world.activations_view(0)
    assert x.shape == (world.positions(0).shape[0], 2) and x.dtype == np.float64
    assert v.shape == x.shape and a.shape == (world.elements(0).shape[0],)
    address = x.ctypes.data
    for _ in range(3):
        world.step()
        # Bitwise the state the copying getters read, after every step.
        assert np.array_equal(x, world.positions(0))
        assert np.array_equal(v, world.velocities(0))
        assert np.array_equal(a, world.activations(0))
    # The beam sagged under gravity: the view moved with it, in place.
    assert not np.array_equal(x, world.rest_positions(0))
    assert x.ctypes.data == address
    assert np.shares_memory(x, world.positions_view(0))


def test_views_are_read_only(scene_2d):
    world = piola.World.from_dict(scene_2d)
    x = world.positions_view(0)
    with pytest.raises(ValueError, match="read-only"):
        x[0, 0] = 1.0
    with pytest.raises(ValueError):
        x.setflags(write=True)
    # The way to write stays the validating setter.
    y = np.array(x)
    y[3] += [0.0, 1e-3]
    world.set_positions(0, y)
    assert np.array_equal(x, y)


def test_a_view_keeps_its_world_alive(scene_2d):
    rest = piola.World.from_dict(scene_2d).rest_positions(0)
    world = piola.World.from_dict(scene_2d)
    view = world.positions_view(0)
    world.step()
    stepped = world.positions(0)
    del world
    gc.collect()
    assert np.array_equal(view, stepped)
    assert not np.array_equal(view, rest)


def test_views_survive_a_failed_step_and_a_restore(scene_2d):
    world = piola.World.from_dict(scene_2d)
    x = world.positions_view(0)
    v = world.velocities_view(0)
    world.step()
    saved, x_saved = world.save_state(), np.array(x)
    world.step()
    world.step()
    world.restore_state(saved)
    assert np.array_equal(x, x_saved) and np.array_equal(x, world.positions(0))
    # A step that fails rolls the state back into the same buffers.
    fast = world.velocities(0)
    fast[7] = [1e300, 1e300]
    world.set_velocities(0, fast)
    with pytest.raises(ValueError):
        world.step()
    assert np.array_equal(x, x_saved) and np.array_equal(v, fast)
