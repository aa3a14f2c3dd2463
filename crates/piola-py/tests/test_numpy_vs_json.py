"""A body built from NumPy arrays steps exactly like the same scene from JSON."""

import numpy as np
import pytest

import piola


def test_numpy_body_equals_json_scene_bitwise(scene_file):
    # The JSON scene: a 3D cantilever from the box generator, clamped at x = 0.
    scene = {
        "settings": {
            "dimension": 3,
            "duration": 0.02,
            "frame_rate": 100,
            "dt": 0.005,
            "integrator": {"implicit": {"tolerance": 1e-8, "max_iterations": 50}},
        },
        "bodies": [
            {
                "name": "beam",
                "material": {
                    "density": 1000,
                    "model": {"neo_hookean": {"youngs_modulus": 2e5, "poisson_ratio": 0.35}},
                },
                "mesh": {"box": {"size": [0.4, 0.1, 0.1], "cells": [8, 2, 2]}},
                "damping": {"stiffness_proportional": 0.01},
                "constraints": [
                    {"region": {"half_space": {"point": [0, 0, 0], "normal": [-1, 0, 0]}}}
                ],
            }
        ],
    }
    from_json = piola.World.from_scene(scene_file(scene))

    # The same body from arrays: the generator's nodes and elements, pinned by index.
    vertices = from_json.rest_positions("beam")
    elements = from_json.elements("beam")
    assert vertices.shape == (9 * 3 * 3, 3) and vertices.dtype == np.float64
    assert elements.shape == (8 * 2 * 2 * 6, 4) and elements.dtype == np.int64
    model = piola.Model(3, integrator="implicit", dt=0.005, duration=0.02, frame_rate=100,
                        tolerance=1e-8, max_iterations=50)
    model.add_deformable(
        vertices, elements, piola.NeoHookean(2e5, 0.35), density=1000, name="beam",
        pins=np.flatnonzero(vertices[:, 0] == 0.0), damping={"stiffness_proportional": 0.01},
    )
    from_numpy = model.build()

    assert from_json.run() == from_numpy.run() == 4
    a, b = from_json.positions("beam"), from_numpy.positions("beam")
    # Bitwise: the same scene loader and the same steps; any difference is a bug.
    assert a.tobytes() == b.tobytes()
    assert from_json.velocities(0).tobytes() == from_numpy.velocities(0).tobytes()
    assert from_json.save_state() == from_numpy.save_state()
    # The beam did move (the test is not comparing two resting meshes): the
    # free end falls by about g t^2 / 2 = 2e-3 m at t = 0.02 s before the
    # beam's stiffness matters; stiffness can only reduce that.
    sag = vertices[:, 1].mean() - a[:, 1].mean()
    assert 1e-4 < sag < 2e-3
    # Pinned nodes are exactly at rest.
    pinned = vertices[:, 0] == 0.0
    assert np.array_equal(a[pinned], vertices[pinned])


def test_handwritten_2d_mesh_equals_inline_json(scene_file):
    # Two triangles of a unit square (dyadic coordinates), explicit integrator.
    nodes = np.array([[0.0, 0.0], [0.25, 0.0], [0.25, 0.25], [0.0, 0.25]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    scene = {
        "settings": {"dimension": 2, "duration": 0.01, "frame_rate": 100,
                     "integrator": {"explicit": {"cfl": 0.5}}},
        "bodies": [{
            "name": "square",
            "material": {"density": 10, "model": {"stable_neo_hookean": {"youngs_modulus": 1e4, "poisson_ratio": 0.3}}},
            "mesh": {"inline": {"nodes": nodes.tolist(), "elements": tris.tolist()}},
            "constraints": [{"region": {"box": {"min": [0, 0], "max": [0.25, 0]}}}],
        }],
    }
    from_json = piola.World.from_scene(scene_file(scene))
    model = piola.Model(2, integrator="explicit", cfl=0.5, duration=0.01, frame_rate=100)
    model.add_deformable(nodes, tris, piola.StableNeoHookean(1e4, 0.3), 10, "square", pins=[0, 1])
    from_numpy = model.build()
    assert from_json.default_dt == from_numpy.default_dt
    from_json.run()
    from_numpy.run()
    assert from_json.save_state() == from_numpy.save_state()
    # The free top nodes fell under gravity (about g t^2 / 2 = 4.9e-4 m, less
    # what the element's stiffness holds back).
    drop = 0.25 - from_numpy.positions(0)[2:, 1]
    assert np.all((drop > 0) & (drop < 4.9e-4 * 1.01))


def test_pins_as_a_boolean_mask_equal_pins_as_indices():
    # A 3 x 3 grid of two-triangle squares, the x = 0 column pinned.
    g = np.linspace(0.0, 0.25, 4)
    nodes = np.array([[x, y] for y in g for x in g])
    tris = np.array([t for j in range(3) for i in range(3)
                     for t in ([4 * j + i, 4 * j + i + 1, 4 * j + i + 5],
                               [4 * j + i, 4 * j + i + 5, 4 * j + i + 4])])
    mask = nodes[:, 0] == 0.0

    def world(pins):
        model = piola.Model(2, integrator="explicit", cfl=0.5, duration=0.01, frame_rate=100)
        model.add_deformable(nodes, tris, piola.StableNeoHookean(1e4, 0.3), 10, "grid", pins=pins)
        w = model.build()
        w.run()
        return w

    by_mask, by_index = world(mask), world(np.flatnonzero(mask))
    assert by_mask.save_state() == by_index.save_state()
    moved = by_mask.positions(0)
    assert np.array_equal(moved[mask], nodes[mask])
    assert np.all(moved[~mask, 1] < nodes[~mask, 1])
    with pytest.raises(ValueError, match=r"pins: a boolean mask of shape \(3,\), expected \(16,\)"):
        world(mask[:3])
    with pytest.raises(ValueError, match="pins: node indices"):
        world([0.0, 4.0])
