"""Benchmark (not a test): reading node positions from Python, copy vs view.

    python crates/piola-py/bench/read_state.py [--cells N]

Builds the explicit standard beam of `piola bench fem-beam` with N x N/4 x
N/4 cells (default 40: 4,961 nodes, 24,000 tetrahedra) and times, in one
run, `positions(0)` (a fresh copy), `positions_view(0)` (the engine's memory)
and one explicit step. Prints one JSON line; the ratios are what to quote.
"""

import argparse
import json
import time

import piola


def beam(cells):
    return {
        "settings": {"dimension": 3, "duration": 1.0, "frame_rate": 60, "dt": 1e-5, "integrator": {"explicit": {}}},
        "bodies": [
            {
                "name": "beam",
                "material": {
                    "density": 1000,
                    "model": {"neo_hookean": {"youngs_modulus": 1e5, "poisson_ratio": 0.3}},
                },
                "mesh": {"box": {"size": [0.4, 0.1, 0.1], "cells": [cells, cells // 4, cells // 4]}},
                "constraints": [{"region": {"box": {"min": [0, 0, 0], "max": [0, 0.1, 0.1]}}}],
            }
        ],
    }


def seconds_per_call(f, min_seconds=0.5):
    calls, start = 0, time.perf_counter()
    while True:
        f()
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds:
            return elapsed / calls


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=40)
    cells = parser.parse_args().cells
    world = piola.World.from_dict(beam(cells))
    copy = seconds_per_call(lambda: world.positions(0))
    view = seconds_per_call(lambda: world.positions_view(0))
    step = seconds_per_call(lambda: world.step(1e-5))
    print(
        json.dumps(
            {
                "nodes": world.positions(0).shape[0],
                "copy_s": copy,
                "view_s": view,
                "step_s": step,
                "copy_over_view": copy / view,
                "copy_over_step": copy / step,
                "view_over_step": view / step,
            }
        )
    )


if __name__ == "__main__":
    main()
