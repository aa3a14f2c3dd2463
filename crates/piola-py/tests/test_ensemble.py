"""piola.ensemble: serial results equal direct runs and Ray runs, bitwise."""

import importlib.util
import os

import pytest

import piola
from conftest import cantilever_2d

HAVE_RAY = importlib.util.find_spec("ray") is not None
# `.ci/run` installs Ray and sets this, so there the Ray test cannot skip.
REQUIRE_RAY = os.environ.get("PIOLA_REQUIRE_RAY") == "1"
OUTPUTS = ["positions", "velocities", "time", "kinetic_energy", "linear_momentum", "state"]


def variants():
    return [cantilever_2d(youngs_modulus=e, duration=0.03) for e in (5e4, 1e5, 2e5)]


def assert_bitwise_equal(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        for key in ra:
            x, y = ra[key], rb[key]
            if isinstance(x, dict):
                assert x.keys() == y.keys()
                for body in x:
                    assert x[body].dtype == y[body].dtype and x[body].tobytes() == y[body].tobytes()
            elif hasattr(x, "tobytes"):
                assert x.tobytes() == y.tobytes()
            else:
                assert x == y


def test_serial_ensemble_equals_direct_runs():
    results = piola.ensemble(variants(), outputs=OUTPUTS, backend="serial")
    assert len(results) == 3
    for scene, result in zip(variants(), results):
        world = piola.World.from_dict(scene)
        world.run()
        assert result["state"] == world.save_state()
        assert result["positions"]["beam"].tobytes() == world.positions("beam").tobytes()
        assert result["time"] == world.time
    # The sweep really varied something: the lowest node differs between the
    # variants by far more than rounding (measured: 5e-4 m between 5e4 and 1e5 Pa).
    tip = [r["positions"]["beam"][:, 1].min() for r in results]
    assert min(abs(tip[0] - tip[1]), abs(tip[1] - tip[2]), abs(tip[0] - tip[2])) > 1e-5


def test_bad_variant_and_output():
    with pytest.raises(ValueError, match=r"variant 1: <dict>: settings.dimension"):
        bad = cantilever_2d()
        bad["settings"]["dimension"] = 4
        piola.ensemble([cantilever_2d(), bad], backend="serial")
    with pytest.raises(ValueError, match="unknown outputs"):
        piola.ensemble([cantilever_2d()], outputs=["tip"], backend="serial")


@pytest.mark.skipif(not (HAVE_RAY or REQUIRE_RAY), reason="ray is not installed (pip install ./crates/piola-py[ray])")
def test_ray_ensemble_equals_serial_bitwise():
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = piola.ensemble(variants(), outputs=OUTPUTS, backend="ray")
    finally:
        ray.shutdown()
    serial = piola.ensemble(variants(), outputs=OUTPUTS, backend="serial")
    assert_bitwise_equal(on_ray, serial)
