"""Momentum and energy of free-flying bodies, read from Python."""

import numpy as np
from conftest import REPO

import piola


def spinning_cube_world():
    """A free Neo-Hookean cube (no gravity, no damping, explicit) plus a free
    rigid box spinning about a non-principal axis."""
    n = 3  # nodes per edge
    g = np.linspace(0.0, 0.1, n)
    vertices = np.array([[x, y, z] for z in g for y in g for x in g])
    elements = []
    idx = lambda i, j, k: i + n * (j + n * k)  # noqa: E731
    for k in range(n - 1):
        for j in range(n - 1):
            for i in range(n - 1):
                c = [idx(i + a, j + b, k + d) for d in (0, 1) for b in (0, 1) for a in (0, 1)]
                # Six positively oriented tetrahedra around the cube diagonal c0-c7.
                for p, q in ((1, 3), (3, 2), (2, 6), (6, 4), (4, 5), (5, 1)):
                    elements.append([c[0], c[p], c[q], c[7]])
    model = piola.Model(3, integrator="explicit", gravity=[0, 0, 0], duration=0.05)
    model.add_deformable(vertices, np.array(elements), piola.NeoHookean(1e5, 0.3), 1000, "cube")
    model.add_rigid_box("brick", [0.1, 0.05, 0.02], 500, [1.0, 0.0, 0.0],
                        velocity=[0.5, -0.2, 0.1], angular_momentum=[1e-3, 2e-3, -5e-4])
    world = model.build()
    # Translation plus a spin of 20 rad/s about an oblique axis through the centre.
    x = world.positions("cube")
    omega = np.array([2.0, 20.0, 5.0])
    world.set_velocities("cube", np.array([0.3, 0.1, -0.2]) + np.cross(omega, x - 0.05))
    return world


def test_momentum_and_energy_of_free_flight():
    world = spinning_cube_world()
    p0, l0 = world.linear_momentum(), world.angular_momentum()
    e0 = world.kinetic_energy() + world.elastic_energy()
    assert p0.shape == (3,) and l0.shape == (3,) and world.elastic_energy() == 0.0
    energies = []
    world.run(0.05, callback=lambda w: energies.append(w.kinetic_energy() + w.elastic_energy()))
    assert len(energies) >= 1
    # The spin stretched the cube: elastic energy was exchanged with kinetic.
    assert world.elastic_energy() > 1e-6 * e0
    scale = np.linalg.norm(p0)
    # Internal forces sum to zero and symplectic Euler conserves linear and
    # angular momentum exactly; what remains is rounding over the steps
    # (1e-12 relative is ~4500 ulps, far above what was seen).
    assert np.linalg.norm(world.linear_momentum() - p0) <= 1e-12 * scale
    assert np.linalg.norm(world.angular_momentum() - l0) <= 1e-10 * np.linalg.norm(l0)
    # Symplectic Euler keeps the energy within an O(dt) band; at the CFL
    # step the band is well under 1% of the energy.
    assert max(abs(e - e0) for e in energies) <= 1e-2 * e0


def test_rigid_box_in_free_flight():
    world = spinning_cube_world()
    v0 = world.rigid_velocity("brick")
    l0 = world.rigid_angular_momentum("brick")
    x0 = world.rigid_position("brick")
    q0 = world.rigid_orientation("brick")
    assert q0.tolist() == [1.0, 0.0, 0.0, 0.0]
    world.run(0.05)
    t = world.time
    assert abs(t - 0.05) <= 1e-15
    # No force: the velocity does not change and the centre moves by v t
    # (rounding of one addition per step, relative 1e-14).
    assert np.array_equal(world.rigid_velocity("brick"), v0)
    np.testing.assert_allclose(world.rigid_position("brick"), x0 + v0 * t, rtol=0, atol=1e-14)
    # Torque-free: the world angular momentum is conserved by the
    # energy-conserving rotation update (rounding only).
    np.testing.assert_allclose(world.rigid_angular_momentum("brick"), l0, rtol=1e-12, atol=0)
    q = world.rigid_orientation("brick")
    assert abs(np.linalg.norm(q) - 1.0) <= 1e-14
    assert abs(q[0]) < 1.0  # it turned


def test_a_contracting_muscle_has_negative_active_energy_and_stats_record_it(tmp_path):
    # scenes/muscle-contraction.json ramps the activation from 0 at t = 0 to
    # 1 at 0.4 s: the active energy starts at 0 and falls below 0 as the
    # fibers shorten; the elastic (passive) energy stays >= 0; stats.csv
    # records both as the World reports them, exactly (shortest round-trip).
    world = piola.World.from_scene(str(REPO / "scenes" / "muscle-contraction.json"))
    assert world.active_energy() == 0.0
    world.run(0.5, out=str(tmp_path / "run"), frames=5)
    assert world.active_energy() < 0.0 <= world.elastic_energy()
    header, *rows = (tmp_path / "run" / "stats.csv").read_text().splitlines()
    last = dict(zip(header.split(","), rows[-1].split(",")))
    assert float(last["active_energy"]) == world.active_energy()
    assert float(last["elastic_energy"]) == world.elastic_energy()
