"""Serial arm link benchmark: the SerialArm driver against the arm emulator over a pty.

(a) round-trip latency of SET_VELOCITY + its STATE reply, and the sustained back-to-back rate,
    with the emulator holding each frame for its 8N1 byte time at --baud (a pty itself moves
    bytes instantly, so without that the numbers say nothing about a real 115200 line), and
    unthrottled for comparison;
(b) a 100 Hz command loop for --duration seconds with --corrupt of the replies corrupted: no
    error, every injected fault detected, no watchdog trip while commands flow, and a trip
    within the watchdog period once they stop.

    .venv/bin/python benchmarks/serial_bench.py --duration 60
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time

import numpy as np
from results_file import write_results

from uvs_core.errors import DeviceError
from uvs_plugins.serial_arm import SerialArm
from uvs_plugins.serial_arm.arm_model import ArmSpec
from uvs_plugins.serial_arm.emulator import ArmEmulator
from uvs_plugins.serial_arm.faults import Faults


class EmulatorProcess:
    """The emulator in a process of its own, as `uvs arm-emulator` runs, so that it does not share
    the driver's interpreter lock: what is measured is the link, not two threads taking turns."""

    def __init__(self, spec: ArmSpec, faults: Faults, baud: int | None):
        self._conn, child = multiprocessing.Pipe()
        self._process = multiprocessing.get_context("spawn").Process(
            target=_serve, args=(child, spec, faults, baud), daemon=True)
        self._process.start()
        self.port = self._conn.recv()

    def counters(self):
        self._conn.send("counters")
        return self._conn.recv()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self._conn.send("stop")
        self._process.join(timeout=5)


def _serve(conn, spec, faults, baud):
    emulator = ArmEmulator(spec, faults, baudrate=baud).start()
    conn.send(emulator.port)
    while conn.recv() != "stop":
        conn.send(emulator.counters())
    emulator.stop()


def latency(baud: int | None, samples: int, spec: ArmSpec) -> dict:
    with EmulatorProcess(spec, Faults(), baud) as emulator, \
            SerialArm.from_options(port=emulator.port, baudrate=baud or 115200) as arm:
        u = np.full(spec.n_joints, 0.01)
        times, errors = [], 0
        start = time.perf_counter()
        for i in range(samples):
            t0 = time.perf_counter()
            try:
                arm.send_velocity(u * (i % 3))
            except DeviceError as exc:  # e.g. this process stalled past the watchdog period
                errors += 1
                print(f"    error: {exc}")
                arm.stop()
                continue
            times.append(time.perf_counter() - t0)
        elapsed = time.perf_counter() - start
    ms = np.array(times) * 1e3
    return {"median_ms": np.median(ms), "p99_ms": np.percentile(ms, 99), "max_ms": ms.max(),
            "rate_hz": samples / elapsed, "errors": errors}


def soak(baud: int | None, duration_s: float, rate_hz: float, corrupt_p: float, spec: ArmSpec) -> dict:
    faults = Faults(corrupt_p=corrupt_p, seed=1)
    with EmulatorProcess(spec, faults, baud) as emulator, \
            SerialArm.from_options(port=emulator.port, baudrate=baud or 115200) as arm:
        period = 1.0 / rate_hz
        errors, command_times = 0, []
        start = next_tick = time.monotonic()
        while time.monotonic() - start < duration_s:
            sent_at = time.monotonic()
            try:
                arm.send_velocity(0.5 * np.sin(2 * np.pi * 0.2 * (sent_at - start) + np.arange(spec.n_joints)))
            except DeviceError as exc:  # counted, not fatal: the point is to see whether any happen
                errors += 1
                print(f"    error at t={sent_at - start:.2f} s: {exc}")
                arm.stop()  # re-enable motion if it was the watchdog
            command_times.append(time.monotonic() - sent_at)
            next_tick = max(next_tick + period, time.monotonic())  # a late cycle is not made up for
            time.sleep(max(0.0, next_tick - time.monotonic()))
        elapsed = time.monotonic() - start
        trips_while_flowing = emulator.counters().watchdog_trips
        time.sleep(3 * spec.watchdog_s)  # commands stop here
        counters = emulator.counters()
        stats, parsed = arm.link_stats
        arm.stop()  # clear the trip so close() can stop cleanly
    detected = parsed.crc_errors + parsed.length_errors + parsed.truncated
    ms = np.array(command_times) * 1e3
    return {"cycles": len(ms), "rate_hz": len(ms) / elapsed, "errors": errors,
            "median_ms": np.median(ms), "p99_ms": np.percentile(ms, 99), "max_ms": ms.max(),
            "over_period": int(np.sum(ms > period * 1e3)),
            "injected": counters.replies_corrupted, "detected": detected, "crc": parsed.crc_errors,
            "length": parsed.length_errors, "truncated": parsed.truncated, "retries": stats.retries,
            "timeouts": stats.timeouts, "trips_while_flowing": trips_while_flowing,
            "trips_after_stop": counters.watchdog_trips - trips_while_flowing,
            "trip_after_s": counters.last_trip_after_s}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="soak test length, s (default 60)")
    parser.add_argument("--samples", type=int, default=2000, help="round trips for the latency test")
    parser.add_argument("--baud", type=int, default=115200, help="line speed the emulator emulates")
    parser.add_argument("--rate", type=float, default=100.0, help="soak command rate, Hz")
    parser.add_argument("--corrupt", type=float, default=0.01, help="soak reply corruption probability")
    parser.add_argument("--joints", type=int, default=6)
    args = parser.parse_args()
    spec = ArmSpec(n_joints=args.joints, watchdog_s=0.25)
    load = os.getloadavg()[0]
    print(f"emulator in its own process; {os.cpu_count()} CPUs, load average {load:.1f} at the start")

    request, reply = 7 + 4 * spec.n_joints, 7 + 5 + 8 * spec.n_joints
    wire_ms = (request + reply) * 10 / args.baud * 1e3
    print(f"(a) SET_VELOCITY ({request} B) + STATE ({reply} B), {spec.n_joints} joints, "
          f"{args.samples} round trips; bytes on the wire alone: {wire_ms:.2f} ms at {args.baud} baud")
    print(f"    {'line':<22}{'median ms':>10}{'p99 ms':>10}{'max ms':>10}{'rate Hz':>10}{'errors':>8}")
    latencies = {}
    for label, baud in ((f"{args.baud} baud emulated", args.baud), ("pty, unthrottled", None)):
        r = latencies[label] = latency(baud, args.samples, spec)
        print(f"    {label:<22}{r['median_ms']:>10.2f}{r['p99_ms']:>10.2f}{r['max_ms']:>10.2f}"
              f"{r['rate_hz']:>10.0f}{r['errors']:>8}")

    print(f"(b) {args.rate:.0f} Hz for {args.duration:.0f} s, {args.corrupt:.1%} of replies corrupted, "
          f"{args.baud} baud emulated, watchdog {spec.watchdog_s} s")
    r = soak(args.baud, args.duration, args.rate, args.corrupt, spec)
    trip = r["trip_after_s"]
    checks = {
        "no error raised": r["errors"] == 0,
        "every corruption detected": r["detected"] >= r["injected"],
        "no watchdog trip while commanding": r["trips_while_flowing"] == 0,
        "watchdog trip after commands stop": r["trips_after_stop"] == 1
        and trip is not None and spec.watchdog_s <= trip <= spec.watchdog_s + 0.02,
    }
    rows = [("cycles, achieved rate", f"{r['cycles']}, {r['rate_hz']:.1f} Hz"),
            ("command time median / p99 / max, ms", f"{r['median_ms']:.2f} / {r['p99_ms']:.2f} / {r['max_ms']:.2f}"),
            ("commands longer than one period", r["over_period"]), ("errors raised", r["errors"]),
            ("corrupted replies injected", r["injected"]),
            ("detected (crc / length / truncated)", f"{r['detected']} ({r['crc']} / {r['length']} / {r['truncated']})"),
            ("retries / timeouts", f"{r['retries']} / {r['timeouts']}"),
            ("watchdog trips while commanding", r["trips_while_flowing"]),
            ("watchdog trips after stop", r["trips_after_stop"]),
            ("silence before the trip, s", f"{trip:.4f}" if trip is not None else "-")]
    for name, value in rows:
        print(f"    {name:<38}{value}")
    for name, ok in checks.items():
        print(f"    {'PASS' if ok else 'FAIL'}  {name}")
    write_results("serial", {"wire_ms": wire_ms, "round_trip": latencies, "soak": r, "checks": checks,
                             "load_average_at_start": load})
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
