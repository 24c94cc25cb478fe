"""The realtime schedule: the paper's structure of independent threads exchanging data through
shared memory, each at its own fixed period on the wall clock (see run.py)."""

from .run import run_realtime

__all__ = ["run_realtime"]
