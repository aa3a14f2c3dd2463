"""Piola's `rigid-pile` and `pyramid` benchmarks in MuJoCo (its defaults:
Euler, Newton solver, pyramidal cones, no sleeping; the contact time
constant at least two steps):
`python mujoco_scenes.py SCENE [SECONDS]` prints one JSON line with the
median ms per step, the deepest penetration of any contact over the run
and the largest displacement of any box from its start."""

import json
import sys
import time

import mujoco
import numpy as np


def box(name, half, at, friction):
    x, y, z = at
    return (
        f'<body name="{name}" pos="{x} {y} {z}"><freejoint/>'
        f'<geom type="box" size="{half} {half} {half}" density="1" friction="{friction} 0.005 0.0001"/>'
        "</body>"
    )


def rigid_pile():
    """1000 cubes of edge 0.5 m, density 1, a 10x10x10 grid at a 0.6 m
    pitch, lowest faces 1 m above the ground; friction 0.5; dt = 1/240 s; 5 s."""
    bodies = [
        box(f"c{i}_{j}_{k}", 0.25, (0.6 * (i - 4.5), 0.6 * (j - 4.5), 1.25 + 0.6 * k), 0.5)
        for i in range(10)
        for j in range(10)
        for k in range(10)
    ]
    return 1.0 / 240.0, 0.5, bodies, 5.0


def pyramid():
    """210 unit cubes of 1 kg in the x-z plane, a base row of 20, each row on
    the one below, offset by half a box; friction 0.6; dt = 1/60 s; 20 s."""
    bodies = []
    for row in range(20):
        n = 20 - row
        for k in range(n):
            bodies.append(box(f"b{row}_{k}", 0.5, (k - 0.5 * (n - 1), 0.0, 0.5 + row), 0.6))
    return 1.0 / 60.0, 0.6, bodies, 20.0


def main():
    name = sys.argv[1] if len(sys.argv) > 1 else "rigid-pile"
    scenes = {"rigid-pile": rigid_pile, "pyramid": pyramid}
    if name not in scenes:
        sys.exit(f"unknown scene {name}: rigid-pile or pyramid")
    dt, friction, bodies, seconds = scenes[name]()
    if len(sys.argv) > 2:
        seconds = float(sys.argv[2])
    # MuJoCo's contact is a spring-damper of time constant `solref`; its
    # documentation asks for at least two time steps (the default 0.02 s is
    # less than that at 1/60 s).
    timeconst = max(0.02, 2 * dt)
    xml = (
        f'<mujoco><option timestep="{dt}" gravity="0 0 -9.81"/>'
        f'<default><geom solref="{timeconst} 1"/></default>'
        f'<size memory="200M"/><worldbody>'
        f'<geom type="plane" size="200 200 1" friction="{friction} 0.005 0.0001"/>'
        + "".join(bodies)
        + "</worldbody></mujoco>"
    )
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    starts = data.xpos[1:].copy()
    steps = round(seconds / dt)
    times = []
    penetration = drift = 0.0
    for _ in range(steps):
        t = time.perf_counter()
        mujoco.mj_step(model, data)
        times.append((time.perf_counter() - t) * 1e3)
        if data.ncon:
            penetration = max(penetration, -float(data.contact.dist[: data.ncon].min()))
        drift = max(drift, float(np.linalg.norm(data.xpos[1:] - starts, axis=1).max()))
    times.sort()
    print(json.dumps({
        "engine": f"mujoco {mujoco.__version__}",
        "scene": name,
        "steps": steps,
        "ms_per_step": times[len(times) // 2],
        "max_penetration": penetration,
        "max_drift": drift,
    }))


if __name__ == "__main__":
    main()
