"""What the fault-injecting camera adds to a read, per fault, on paper-sized frames (640 x 480
grey, the four dots of the simulator's board): each fault alone at a rate of 1 (every frame
affected), side by side with the same camera unwrapped, alternating reads so both see the same
machine state. Not a timed test: numbers for the notes.

    .venv/bin/python benchmarks/camera_faults_cost.py [--reads 300]

The inner camera hands out pre-rendered frames, so a bare read costs next to nothing and the
difference between the columns is the wrapper's own cost, to compare with the cost of a frame
in a run (sapien_camera renders one in ~8-40 ms, white_blobs extracts it in ~1-4 ms).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from uvs_core.context import context_for
from uvs_core.faults.camera import with_camera_faults
from uvs_core.faults.config import CameraFaultsConfig
from uvs_core.records import Frame
from uvs_core.stages import CameraDriver
from uvs_core.testing.synthetic_images import render_discs

SIZE = (480, 640)
DOTS = [[260.0, 180.0], [260.0, 300.0], [380.0, 300.0], [380.0, 180.0]]
RADII = [15.0, 10.0, 10.0, 10.0]

# Each fault at its most expensive: acting on every frame.
FAULTS = {
    "drop": {"drop": {"rate": 1.0}},
    "freeze": {"freeze": {"rate": 1.0}},
    "latency": {"latency": {"rate": 1.0, "delay_s": 0.1, "duration_s": 1000.0}},
    "noise": {"noise": {"sigma": 2.0}},
    "brightness": {"brightness": {"rate": 1.0, "duration_s": 1000.0}},
    "blur": {"blur": {"rate": 1.0, "frames": 1000}},
    "occluder": {"occluder": {"start_s": 0.0, "duration_s": 1000.0, "size_px": 60}},
    "distractor": {"distractor": {"radius_px": 8.0, "place": "inside", "speed_px_s": 40.0}},
}


class ReadyFrames(CameraDriver):
    """Hands out pre-rendered frames at 50 frames/s of stamped time."""

    name = "ready_frames"

    def _connect(self, resources) -> None:
        self.images = [render_discs(SIZE, np.add(DOTS, [k, 0.0]), RADII, supersample=2) for k in range(8)]
        self.count = 0

    def _close(self) -> None:
        pass

    def read(self) -> Frame:
        self.count += 1
        return Frame(self.images[self.count % len(self.images)], self.count * 0.02, self.count)


def timed_read(camera) -> float:
    started = time.perf_counter()
    camera.read()
    return time.perf_counter() - started


def measure(reads: int) -> list[dict]:
    rows = []
    for name, faults in FAULTS.items():
        bare = ReadyFrames()
        wrapped = with_camera_faults(ReadyFrames(), CameraFaultsConfig.model_validate(faults))
        for camera in (bare, wrapped):
            camera.connect()
            camera.start_run(context_for("camera", 0))
        bare_s, wrapped_s = [], []
        for _ in range(reads):
            bare_s.append(timed_read(bare))
            wrapped_s.append(timed_read(wrapped))
        bare_ms, wrapped_ms = 1000 * np.median(bare_s[10:]), 1000 * np.median(wrapped_s[10:])
        rows.append({"fault": name, "bare_ms": bare_ms, "wrapped_ms": wrapped_ms,
                     "p99_ms": 1000 * np.percentile(wrapped_s[10:], 99), "injected": wrapped.injected[name]})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reads", type=int, default=300)
    args = parser.parse_args()
    print(f"| fault | bare read, ms (p50) | with the fault, ms (p50 / p99) | frames affected of {args.reads} |")
    print("|---|---|---|---|")
    for row in measure(args.reads):
        print(f"| {row['fault']} | {row['bare_ms']:.4f} | {row['wrapped_ms']:.3f} / {row['p99_ms']:.3f} | "
              f"{row['injected']} |")


if __name__ == "__main__":
    main()
