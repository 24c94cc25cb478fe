"""What the bench tests run `uvs bench` with, instead of a simulator and worker processes: the
kinematic test world's stages (and a third-party copy of its features), an engine that makes
each trial's row at once, a two-variant suite, and cmd_bench called as `uvs bench` calls it.
Their fixtures (the host, no figures, the SIGTERM handler, the progress clock): conftest.py."""

from __future__ import annotations

import argparse
from pathlib import Path

from uvs_core import hookimpl
from uvs_core.bench import command
from uvs_core.testing import kinematic_world


class ThirdPartyDots(kinematic_world.FakeDots):
    """fake_dots from another package (this test module): a variant with third-party code."""

    name = "third_party_dots"


class Plugin:
    @hookimpl
    def uvs_register_stages(self, register):
        for cls in (*kinematic_world.STAGES, ThirdPartyDots):
            register(cls)


class StagesPlugin:
    """Registers the given stage classes (a test's own)."""

    def __init__(self, *stages):
        self.stages = stages

    @hookimpl
    def uvs_register_stages(self, register):
        for cls in self.stages:
            register(cls)


class FakeEngine:
    """Stands in for run_local: a row per trial at once; the trials of `crash` seeds fail."""

    def __init__(self, crash=()):
        self.ran: list[str] = []
        self.crash = set(crash)

    def __call__(self, trials, jobs, on_row):
        for trial in trials:
            self.ran.append(trial.key)
            if trial.seed in self.crash:
                on_row({**trial.head(), "status": "failed", "error": "RuntimeError: boom"})
                continue
            on_row({**trial.head(), "status": "ok", "success": True, "converged": True, "ended_clean": True,
                    "time_to_converge_s": 1.0 + trial.seed, "final_true_error_px": 0.01, "reprobes": 0,
                    "J_hat_error_median": 0.1, "J_hat_error_max": 0.2, "compute_ms": 0.123456,
                    "J_hat_error_path": None})
def write_suite(tmp_path: Path, pipeline_extra: str = "", trials: int = 3) -> Path:
    (tmp_path / "pipeline.yaml").write_text(kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep")
                                            + pipeline_extra)
    suite = tmp_path / "suite.yaml"
    suite.write_text(f"""\
name: small
pipeline: pipeline.yaml
trials: {trials}
baseline: builtin
variants:
  - name: builtin
  - name: third
    set: ["features={{type: third_party_dots}}"]
scenarios:
  - name: here
""")
    return suite


def bench(host, suite, local, monkeypatch, capsys, **options) -> tuple[int, str, str]:
    """cmd_bench as `uvs bench` calls it, the local engine replaced by `local`: (status, stdout, stderr)."""
    monkeypatch.setattr(command, "run_local", local)
    args = argparse.Namespace(suite=str(suite), results=None, jobs=1, engine="local", address=None,
                              out=suite.parent / "out" / "small.jsonl" if suite != "report" else None,
                              retry_failed=False, only=[])
    vars(args).update(options)
    status = command.cmd_bench(args, host)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


class Clock:
    def __init__(self, now: float):
        self.now = now

    def __call__(self) -> float:
        return self.now
