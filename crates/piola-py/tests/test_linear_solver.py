"""The implicit integrator's linear solver from Python, as docs/python.md
and docs/scene-format.md describe it: settings.integrator.implicit.
linear_solver in a scene, and the cg_iterations of World.newton_reports()."""

import numpy as np
import piola


def stiff_beam(linear_solver):
    """The standard beam at 20 x 5 x 5 cells (3,000 tets), E = 1e7."""
    return {
        "settings": {
            "dimension": 3,
            "duration": 0.05,
            "frame_rate": 60,
            "dt": 1 / 60,
            "gravity": [0, -9.81, 0],
            "integrator": {"implicit": {"linear_solver": linear_solver}},
        },
        "materials": {
            "stiff": {
                "density": 1000,
                "model": {"neo_hookean": {"youngs_modulus": 1e7, "poisson_ratio": 0.3}},
            }
        },
        "bodies": [
            {
                "name": "beam",
                "material": "stiff",
                "mesh": {"box": {"size": [0.4, 0.1, 0.1], "cells": [20, 5, 5]}},
                "constraints": [
                    {"region": {"half_space": {"point": [0, 0, 0], "normal": [-1, 0, 0]}}}
                ],
            }
        ],
    }


def test_the_iterative_solver_matches_the_direct_one_and_reports_its_cg_iterations():
    positions, cg = {}, {}
    for solver in ("direct", "iterative"):
        world = piola.World.from_dict(stiff_beam(solver))
        cg[solver] = 0
        for _ in range(2):
            world.step()
            (report,) = world.newton_reports()
            assert report["converged"]
            cg[solver] += report["cg_iterations"]
        positions[solver] = world.positions("beam")
    sag = np.abs(positions["direct"] - world.rest_positions("beam")).max()
    assert sag > 1e-4, "the beam sags"
    # Both solve every Newton system to a relative residual of 1e-10, far
    # below the Newton tolerance: the states agree to 1e-9 of the sag.
    assert np.abs(positions["direct"] - positions["iterative"]).max() <= 1e-9 * sag
    # Multigrid CG takes about 20 iterations per Newton iteration here.
    assert cg["iterative"] >= 10, cg
