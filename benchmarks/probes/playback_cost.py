"""What playback costs the sampler: a bare-WebSocket studio tab with walking bodies playing in a loop,
the CPU its playback takes, and the generate call timed while it plays and while it is paused. Once
with viser's public bone setters and once with `studio.stage.scene.pose_bones`, in the same process; first,
one body's frame of 24 bone poses sent both ways, on a mesh of its own.

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.playback_cost --bodies 1 6
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch
import viser

import studio.stage.scene
from odoriko_core.body import Shape
from odoriko_core.pipeline import Odoriko
from studio.server.app import Studio
from tests.studio_clients import bare_tab, free_port, text_spec

FAST_PATH = studio.stage.scene.pose_bones


def public_setters(mesh: viser.MeshSkinnedHandle, wxyz: np.ndarray, positions: np.ndarray) -> None:
    for bone, quaternion, position in zip(mesh.bones, wxyz, positions, strict=True):
        bone.wxyz = quaternion
        bone.position = position


def _frame_ms(frames: int = 400) -> dict[str, float]:
    """Milliseconds to send one body's frame (24 bones, every one moved) by each path."""
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        rng = np.random.default_rng(0)
        mesh = server.scene.add_mesh_skinned(
            "/probe",
            vertices=rng.random((30, 3)).astype(np.float32),
            faces=rng.integers(0, 30, (10, 3)).astype(np.uint32),
            bone_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (24, 1)),
            bone_positions=np.zeros((24, 3)),
            skin_weights=np.full((30, 24), 1 / 24),
        )
        wxyz, positions = rng.normal(size=(24, 4)), rng.normal(size=(24, 3))
        poses = ((wxyz, positions), (-wxyz, -positions))  # alternating: every frame moves every bone
        spent = {}
        for name, path in (("public setters", public_setters), ("pose_bones", FAST_PATH)):
            start = time.perf_counter()
            for frame in range(frames):
                path(mesh, *poses[frame % 2])
            spent[name] = (time.perf_counter() - start) / frames * 1e3
        return spent
    finally:
        server.stop()


def _generate_s(model: Odoriko, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.generate(text="a person walks forward", shapes=[Shape("female")], num_frames=196)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _playback_cpu(seconds: float) -> float:
    """CPU seconds per wall second of this process while nothing but playback runs."""
    cpu, wall = time.process_time(), time.perf_counter()
    time.sleep(seconds)
    return (time.process_time() - cpu) / (time.perf_counter() - wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bodies", type=int, nargs="+", default=[1, 6])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(
        "one body's frame of bone poses: " + ", ".join(f"{name} {ms:.2f} ms" for name, ms in _frame_ms().items()),
        flush=True,
    )
    model = Odoriko.from_pretrained()
    running = Studio(model, untrained=False, port=free_port())
    rows = []
    try:
        with bare_tab(running) as tab:
            for count in args.bodies:
                while len(tab.lineup.bodies) < count:
                    tab.row_edits.edit("Add")
                while len(tab.lineup.bodies) > count:
                    tab.row_edits.edit("Remove")
                spec = text_spec("a person walks forward", num_frames=100, steps=10)
                tab._requested = spec
                tab._submit_motion(spec, list(tab.lineup.bodies), whole=True)
                while any(body.clip is None for body in tab.lineup.bodies):
                    time.sleep(0.05)
                time.sleep(1.0)  # the results delivered
                clock = tab.viewport.clock
                clock.set_loop(True)
                for name, path in (("public setters", public_setters), ("pose_bones", FAST_PATH)):
                    studio.stage.scene.pose_bones = path
                    clock.pause()
                    time.sleep(0.3)
                    paused = _generate_s(model, args.repeats)
                    clock.play()
                    cpu = _playback_cpu(3.0)
                    playing = _generate_s(model, args.repeats)
                    rows.append((count, name, cpu, playing, paused))
                    print(
                        f"{count} bodies, {name}: playback {cpu:.3f} CPU s/s; generate playing {playing:.3f} s, "
                        f"paused {paused:.3f} s",
                        flush=True,
                    )
                clock.pause()
    finally:
        studio.stage.scene.pose_bones = FAST_PATH
        running.stop()
    print("\n| bodies playing | bone path | playback CPU (s per s) | generate, playing (s) | generate, paused (s) |")
    print("|---:|---|---:|---:|---:|")
    for count, name, cpu, playing, paused in rows:
        print(f"| {count} | {name} | {cpu:.3f} | {playing:.3f} | {paused:.3f} |")


if __name__ == "__main__":
    main()
