"""The peer benchmark of issue 20: Piola's `rigid-pile` and `pyramid`
against MuJoCo and Rapier, in one run, each engine pinned to one core and
the engines interleaved round by round. Prints per scene and engine the
median over rounds of each run's median ms per step, its ratio to
Rapier's, the deepest penetration and the largest drift of any box.

    python bench/peers/run.py [--rounds 3] [--core 1] [--seconds S]
        [--piola target/release/piola] [--python PYTHON]

Set up (bench/peers/README.md): `pip install mujoco numpy` for PYTHON,
`cargo build --release` in bench/peers/rapier, and Piola's release build.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def engines(args):
    rapier = os.path.join(HERE, "rapier", "target", "release", "piola-peer-rapier")
    mujoco = [args.python, os.path.join(HERE, "mujoco_scenes.py")]
    seconds = [] if args.seconds is None else [str(args.seconds)]
    duration = [] if args.seconds is None else ["--duration", str(args.seconds)]
    return {
        "piola": lambda scene: [args.piola, "bench", scene, "--threads", "1", "--json"] + duration,
        "rapier": lambda scene: [rapier, scene] + seconds,
        "mujoco": lambda scene: mujoco + [scene] + seconds,
    }


def run(command, core):
    out = subprocess.run(["taskset", "-c", str(core)] + command, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--core", type=int, default=1)
    parser.add_argument("--seconds", type=float)
    parser.add_argument("--piola", default=os.path.join(ROOT, "target", "release", "piola"))
    parser.add_argument("--python", default=sys.executable)
    args = parser.parse_args()
    commands = engines(args)
    for scene in ["rigid-pile", "pyramid"]:
        results = {name: [] for name in commands}
        for _ in range(args.rounds):
            for name, command in commands.items():
                results[name].append(run(command(scene), args.core))
        rapier = statistics.median(r["ms_per_step"] for r in results["rapier"])
        print(f"{scene} ({args.rounds} rounds, core {args.core})")
        print(f"  {'engine':<8} {'ms/step':>9} {'x Rapier':>9} {'penetration m':>14} {'drift m':>9}  rounds' ms/step")
        for name, runs in results.items():
            ms = [r["ms_per_step"] for r in runs]
            median = statistics.median(ms)
            penetration = max(r["max_penetration"] for r in runs)
            drift = max(r["max_drift"] for r in runs)
            spread = ", ".join(f"{m:.2f}" for m in ms)
            print(f"  {name:<8} {median:>9.3f} {median / rapier:>9.2f} {penetration:>14.2e} {drift:>9.3f}  {spread}")


if __name__ == "__main__":
    main()
