"""serial_arm: a 6-DOF (or n-DOF) arm whose joint-velocity controller is on a serial link, and a
software emulator of such an arm. The protocol is in docs/serial-protocol.md.

pyserial is imported only when a SerialArm connects, so this module imports without it.
"""

from uvs_core import hookimpl

from .driver import SerialArm

__all__ = ["SerialArm"]


@hookimpl
def uvs_register_stages(register):
    register(SerialArm)


@hookimpl
def uvs_register_commands(register):
    from . import cli  # argparse wiring only; the emulator needs no extra packages

    register("arm-emulator", cli.HELP, cli.add_arguments, cli.run)
