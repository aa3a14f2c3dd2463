"""World.run(out=...) writes the outputs of `piola run` through the same
engine code (piola::recorder), frame by frame as the CLI steps a scene."""

import base64
import csv
import json
import os
import re
import subprocess
import xml.etree.ElementTree as ET
import zlib

import numpy as np
import pytest

import piola
from conftest import REPO

# Deformable pad with contact, static plane / box / post, dynamic disk, capsule
# and hinged arm, a kinematic paddle; 12 frames at 30/s reach the pad's
# landing on the floor (free fall from 0.3 m takes 0.25 s).
SCENE = REPO / "scenes" / "rigid-2d.json"
FRAMES = 12

# Files written byte for byte by the recorder (energy.svg and the pictures
# are drawn from them).
RECORDED = ["scene.pvd", "stats.csv", "rigid.csv", "frames.bin"]


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def frame_files(out):
    return sorted(p.name for p in (out / "frames").iterdir())


def contents(out):
    """Every recorded file of a run directory, by name."""
    names = RECORDED + ["energy.svg"] + [f"frames/{n}" for n in frame_files(out)]
    return {n: (out / n).read_bytes() for n in names}


class Trace:
    """What a callback sees after every step."""

    def __init__(self, world):
        self.samples = [self.sample(world)]

    @staticmethod
    def sample(w):
        return {
            "time": w.time,
            "kinetic_energy": w.kinetic_energy(),
            "elastic_energy": w.elastic_energy(),
            "gravitational_energy": w.gravitational_energy(),
            "momentum": w.linear_momentum(),
            "angular_momentum": w.angular_momentum(),
            "penetration": w.max_penetration(),
            "positions": w.positions("pad"),
            "rigid": [w.rigid_position(i) for i in range(len(w.rigid_bodies))],
        }

    def __call__(self, w):
        self.samples.append(self.sample(w))


def test_stats_rigid_rows_and_frames_are_the_states_the_run_passed_through(tmp_path):
    world = piola.World.from_scene(SCENE)
    trace = Trace(world)
    out = tmp_path / "run"
    steps = world.run(out=out, frames=FRAMES, callback=trace)
    assert steps == len(trace.samples) - 1

    stats = rows(out / "stats.csv")
    assert len(stats) == FRAMES + 1
    # Frame k holds the state after the frame's last step; frame 0 the
    # initial one. Every number is written in its shortest round-trip form,
    # so each reads back bitwise equal to what the callback saw.
    ends = [int(r["steps"]) for r in stats]
    assert ends[0] == 0 and ends[-1] == steps and all(np.diff(ends) > 0)
    for k, (row, end) in enumerate(zip(stats, ends)):
        s = trace.samples[end]
        assert float(row["time"]) == s["time"]
        for key in ("kinetic_energy", "elastic_energy", "gravitational_energy"):
            assert float(row[key]) == s[key], (k, key)
        assert [float(row["momentum_x"]), float(row["momentum_y"]), float(row["momentum_z"])] == [
            *s["momentum"], 0.0
        ]
        assert float(row["angular_momentum_z"]) == s["angular_momentum"][0]
        # The deepest penetration over the frame's steps (none in frame 0).
        start = ends[k - 1] if k else end
        deepest = max([t["penetration"] for t in trace.samples[start + 1 : end + 1]], default=0.0)
        assert float(row["max_penetration"]) == deepest
        # Frame k ends at k / frame_rate after the start; the time is the sum
        # of the steps (0.002 s, 17 per frame), which rounds by at most one
        # ulp of 0.4 s (5.6e-17) per step: 204 steps, 1.2e-14 s.
        assert abs(s["time"] - k / world.frame_rate) <= 1.2e-14
    # The pad touches the floor in frames 8 and 9 (penetrating by 6.5e-19 m,
    # rounding: contact keeps them apart); the column is the per-frame maximum.
    assert max(float(r["max_penetration"]) for r in stats) > 0.0

    # rigid.csv: one row per frame and rigid body, centre of mass exact.
    rigid = rows(out / "rigid.csv")
    names = world.rigid_bodies
    assert len(rigid) == (FRAMES + 1) * len(names)
    for i, row in enumerate(rigid):
        k, r = divmod(i, len(names))
        assert (int(row["id"]), row["name"]) == (r, names[r])
        x = trace.samples[ends[k]]["rigid"][r]
        assert [float(row["x"]), float(row["y"]), float(row["z"])] == [*x, 0.0]

    # scene.pvd lists every frame at its time; each frame is an unstructured
    # grid whose first points are the pad's nodes at that frame, exactly.
    collection = ET.parse(out / "scene.pvd").getroot().find("Collection")
    datasets = [(float(d.get("timestep")), d.get("file")) for d in collection]
    assert datasets == [(float(r["time"]), f"frames/{k:05d}.vtu") for k, r in enumerate(stats)]
    assert frame_files(out) == [f"{k:05d}.vtu" for k in range(FRAMES + 1)]
    nodes = len(world.rest_positions("pad"))
    for k, (_, name) in enumerate(datasets):
        piece = ET.parse(out / name).getroot().find("UnstructuredGrid/Piece")
        points = compressed_array(piece.find("Points/DataArray"), np.float64).reshape(-1, 3)
        assert int(piece.get("NumberOfPoints")) == len(points) > nodes
        pad = trace.samples[ends[k]]["positions"]
        assert np.array_equal(points[:nodes, :2], pad) and not points[:nodes, 2].any()
    # energy.svg: the four curves through every frame.
    svg = (out / "energy.svg").read_text()
    assert svg.count("<polyline") == 4


def compressed_array(element, dtype):
    """The values of a frame's data array as docs/scene-format.md describes
    it: base64 of a UInt64 header [blocks, block size, last size, sizes...],
    then base64 of the zlib blocks."""
    text = "".join(element.text.split())
    blocks = int.from_bytes(base64.b64decode(text[:12])[:8], "little")
    header_chars = 4 * -(-8 * (3 + blocks) // 3)
    header = np.frombuffer(base64.b64decode(text[:header_chars]), dtype="<u8")
    data = base64.b64decode(text[header_chars:])
    ends = np.cumsum(header[3:])
    raw = b"".join(zlib.decompress(data[a:b]) for a, b in zip([0, *ends[:-1]], ends))
    return np.frombuffer(raw, dtype=dtype)


def test_every_python_route_to_a_scene_writes_the_same_bytes(tmp_path):
    # From the file and from the same scene as a dict (mesh-free, so the
    # directory does not matter): the recorder sees the same states.
    a = tmp_path / "file"
    b = tmp_path / "dict"
    piola.World.from_scene(SCENE).run(out=a, frames=4)
    piola.World.from_dict(json.loads(SCENE.read_text())).run(out=b, frames=4)
    assert contents(a) == contents(b)


@pytest.mark.skipif("PIOLA_BIN" not in os.environ, reason="PIOLA_BIN (a built piola CLI) not set")
def test_outputs_are_byte_identical_to_piola_run(tmp_path):
    cli, py = tmp_path / "cli", tmp_path / "py"
    subprocess.run(
        [os.environ["PIOLA_BIN"], "run", str(SCENE), "--out", str(cli), "--frames", str(FRAMES)],
        check=True,
        capture_output=True,
    )
    piola.World.from_scene(SCENE).run(out=py, frames=FRAMES)
    assert contents(py) == contents(cli)


def test_render_writes_the_pictures_and_a_fresh_run_clears_the_old_one(tmp_path):
    out = tmp_path / "run"
    piola.World.from_scene(SCENE).run(out=out, frames=6, render=True)
    png = (out / "preview.png").read_bytes()
    # PNG signature, then the IHDR width and height: the scene's render size.
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert (int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")) == (480, 320)
    assert (out / "preview.gif").read_bytes()[:6] == b"GIF89a"
    # Without overwrite the directory's outputs are kept and the run refused.
    with pytest.raises(ValueError, match=r"holds the outputs of an earlier run \(scene.pvd, stats.csv"):
        piola.World.from_scene(SCENE).run(out=out, frames=2)
    assert len(rows(out / "stats.csv")) == 7
    # A shorter run replacing them leaves no frame or picture of the
    # longer one behind.
    piola.World.from_scene(SCENE).run(out=out, frames=2, overwrite=True)
    assert frame_files(out) == ["00000.vtu", "00001.vtu", "00002.vtu"]
    assert not (out / "preview.png").exists() and not (out / "preview.gif").exists()
    assert len(rows(out / "stats.csv")) == 3


def test_a_run_stopped_by_an_error_keeps_the_frames_it_finished(tmp_path):
    world = piola.World.from_scene(SCENE)
    out = tmp_path / "run"
    calls = []

    def stop_in_frame_3(w):
        calls.append(w.time)
        if len(calls) == 2 * 17 + 5:  # 17 steps per frame
            raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop"):
        world.run(out=out, callback=stop_in_frame_3)
    # Frames 0, 1 and 2 are complete, energy plot included.
    assert len(rows(out / "stats.csv")) == 3
    assert frame_files(out) == ["00000.vtu", "00001.vtu", "00002.vtu"]
    assert (out / "energy.svg").read_text().count("<polyline") == 4

    # A step that fails (a node flung to 1e300 m/s overflows the next step)
    # names its frame; the step left the state as it was.
    world = piola.World.from_scene(SCENE)

    def fling_in_frame_2(w):
        if w.time > 1.1 / 30:
            v = w.velocities("pad")
            v[3] = [1e300, 1e300]
            w.set_velocities("pad", v)

    with pytest.raises(ValueError, match=r"^frame 2: .*\(outputs up to frame 1 in .* are complete\)$"):
        world.run(out=out, callback=fling_in_frame_2, overwrite=True)
    assert len(rows(out / "stats.csv")) == 2
    assert world.velocities("pad")[3].tolist() == [1e300, 1e300]


def test_output_arguments_are_checked(tmp_path):
    world = piola.World.from_scene(SCENE)
    with pytest.raises(ValueError, match="give out, the output directory"):
        world.run(0.1, frames=2)
    with pytest.raises(ValueError, match="give out, the output directory"):
        world.run(0.1, render=True)
    with pytest.raises(ValueError, match="give out, the output directory"):
        world.run(0.1, overwrite=True)
    with pytest.raises(ValueError, match="frames must be at least 1"):
        world.run(0.1, out=tmp_path / "x", frames=0)
    # An output directory that is a file: the error names it.
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match=re.escape(str(tmp_path / "file"))):
        world.run(0.1, out=tmp_path / "file")
    assert world.time == 0.0
