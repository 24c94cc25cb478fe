"""`uvs arm-emulator`: run the software arm in the foreground until Ctrl-C."""

from __future__ import annotations

import argparse
import os
import sys

from .arm_model import ArmSpec
from .emulator import ArmEmulator, Faults

HELP = "run a software arm on a pseudo-terminal that speaks the serial_arm protocol"


def _probability(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"a probability must be in [0, 1], got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--joints", type=int, default=6, help="number of joints (default 6)")
    parser.add_argument("--watchdog-s", type=float, default=0.25,
                        help="stop the arm after this long without a valid frame (default 0.25)")
    parser.add_argument("--velocity-limit", type=float, default=1.0, help="joint speed limit, rad/s (default 1)")
    parser.add_argument("--position-limit", type=float, default=3.0, help="joint range +-limit, rad (default 3)")
    parser.add_argument("--time-constant-s", type=float, default=0.05,
                        help="lag of the joint velocity behind the command (default 0.05)")
    parser.add_argument("--initial-joints", type=float, nargs="+", default=None, metavar="Q",
                        help="joint positions at power-on, rad, one per joint (default all zero)")
    parser.add_argument("--baud", type=int, default=115200,
                        help="emulate the byte time of this line speed; 0 = as fast as the pty goes (default 115200)")
    parser.add_argument("--corrupt", type=_probability, default=0.0, help="probability of flipping a bit in a reply")
    parser.add_argument("--drop", type=_probability, default=0.0, help="probability of losing each sent byte")
    parser.add_argument("--delay-s", type=float, default=0.0, help="extra delay before each reply, s")
    parser.add_argument("--disconnect-after-s", type=float, default=None, help="close the port after this long")
    parser.add_argument("--seed", type=int, default=None, help="seed of the fault injection")
    parser.add_argument("--link", default=None, help="also make this path a symlink to the port (stable name)")


def run(args: argparse.Namespace) -> int:
    try:
        spec = ArmSpec(args.joints, args.position_limit, args.velocity_limit, args.time_constant_s, args.watchdog_s,
                       initial_joints_rad=tuple(args.initial_joints) if args.initial_joints else None)
    except ValueError as exc:
        print(f"arm-emulator: {exc}", file=sys.stderr)
        return 2
    faults = Faults(args.drop, args.corrupt, args.delay_s, args.disconnect_after_s, args.seed)
    emulator = ArmEmulator(spec, faults, baudrate=args.baud or None)
    port = emulator.open()
    if args.link:
        if os.path.islink(args.link):
            os.unlink(args.link)
        os.symlink(port, args.link)
    print(f"arm emulator listening on {port}" + (f" (also {args.link})" if args.link else ""), flush=True)
    try:
        emulator.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
        if args.link and os.path.islink(args.link):
            os.unlink(args.link)
    c = emulator.counters()
    print(f"arm emulator stopped: {c.frames_ok} frames ok, {c.crc_failures} CRC failures, "
          f"{c.length_errors} bad lengths, {c.watchdog_trips} watchdog trips, "
          f"{c.replies_corrupted} replies corrupted, {c.bytes_dropped} bytes dropped", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="arm-emulator", description=HELP)
    add_arguments(parser)
    return run(parser.parse_args(argv))
