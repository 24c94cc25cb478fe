"""The score of a tracking task (`task.track`): the run servos for duration_s whatever the error,
and is scored after it first settles.

    settled     the error stayed below settle_px for settle_hold_s (the first time: time_to_settle_s,
                from the first control step)
    all steps   RMS of the measured error from the first step (rms_error_all_px: a number for a
                run that never settles too)
    after it    RMS and max of the error (px), measured (the features) and true (the simulator's
                projections, when there is a ground truth), and lost-track events: each time the
                error rises above lost_px, or the features are lost, from a step where it was not
    joint use   with the commands: per joint the peak |u| (rad/s) and the peak |du/dt| (rad/s^2)
                after settling, and the peak measured |q_dot|

The judge feeds it step by step (summary.json "tracking"); `score_record` scores a record's rows
the same way (the bench, and tests on synthetic records).
"""

from __future__ import annotations

import math

import numpy as np

from ..config.model import TrackingConfig

TIME_TOLERANCE_S = 1e-9  # step times are sums of periods: 15 x 0.02 - 0.2 falls short of 0.1


class TrackingScorer:
    def __init__(self, track: TrackingConfig):
        self.track = track
        self.t_first: float | None = None
        self.settled_at: float | None = None
        self._below_since: float | None = None
        self._errors: list[float] = []
        self._all_errors: list[float] = []  # from the first step: a score for a run that never settles
        self._true_errors: list[float] = []
        self._lost = False
        self.lost_events = 0
        self._u_prev: tuple[float, np.ndarray] | None = None
        self._u_peak: np.ndarray | None = None
        self._du_peak: np.ndarray | None = None
        self._q_dot_peak: np.ndarray | None = None

    @property
    def settled(self) -> bool:
        return self.settled_at is not None

    def elapsed(self, t: float) -> float:
        """Seconds since the first step scored."""
        return 0.0 if self.t_first is None else t - self.t_first

    def add(self, t: float, error_px: float, true_error_px: float | None = None, lost: bool = False,
            u: np.ndarray | None = None, q_dot: np.ndarray | None = None) -> None:
        """One control step at time t: its error (NaN when unmeasured), true error, whether the
        features were lost, and optionally the command sent and the measured joint speeds."""
        self.t_first = t if self.t_first is None else self.t_first
        lost = lost or not math.isfinite(error_px)
        if not lost:
            self._all_errors.append(error_px)
        if not self.settled:
            self._wait_for_settle(t, error_px, lost)
            self._u_prev = None if u is None else (t, np.asarray(u, float))
            return
        off_track = lost or error_px > self.track.lost_px
        self.lost_events += off_track and not self._lost
        self._lost = off_track
        if not lost:
            self._errors.append(error_px)
        if true_error_px is not None and math.isfinite(true_error_px):
            self._true_errors.append(true_error_px)
        if u is not None:
            self._joint_use(t, np.asarray(u, float), None if q_dot is None else np.asarray(q_dot, float))

    def _wait_for_settle(self, t: float, error_px: float, lost: bool) -> None:
        if lost or error_px >= self.track.settle_px:
            self._below_since = None
            return
        self._below_since = t if self._below_since is None else self._below_since
        if t - self._below_since >= self.track.settle_hold_s - TIME_TOLERANCE_S:
            self.settled_at = t

    def _joint_use(self, t: float, u: np.ndarray, q_dot: np.ndarray | None) -> None:
        self._u_peak = np.abs(u) if self._u_peak is None else np.maximum(self._u_peak, np.abs(u))
        if self._u_prev is not None and t > self._u_prev[0]:
            du = np.abs(u - self._u_prev[1]) / (t - self._u_prev[0])
            self._du_peak = du if self._du_peak is None else np.maximum(self._du_peak, du)
        self._u_prev = (t, u)
        if q_dot is not None:
            self._q_dot_peak = np.abs(q_dot) if self._q_dot_peak is None else np.maximum(self._q_dot_peak,
                                                                                         np.abs(q_dot))

    def result(self) -> dict:
        """The score (docs/tracking.md); None for what could not be measured."""
        def rms(values):
            return float(np.sqrt(np.mean(np.square(values)))) if values else None

        def peak(values):
            return float(np.max(values)) if values else None

        def joints(values):
            return None if values is None else [float(v) for v in values]

        return {"settled": self.settled,
                "time_to_settle_s": None if self.settled_at is None else self.elapsed(self.settled_at),
                "rms_error_px": rms(self._errors), "max_error_px": peak(self._errors),
                "rms_error_all_px": rms(self._all_errors),
                "rms_true_error_px": rms(self._true_errors), "max_true_error_px": peak(self._true_errors),
                "lost_track_events": self.lost_events, "scored_steps": len(self._errors),
                "peak_joint_velocity_rad_s": joints(self._u_peak),
                "peak_joint_acceleration_rad_s2": joints(self._du_peak),
                "peak_measured_joint_velocity_rad_s": joints(self._q_dot_peak)}


def score_record(rows: list[dict], track: TrackingConfig) -> dict:
    """The tracking score of a record's steps.jsonl rows (docs/record-format.md)."""
    scorer = TrackingScorer(track)
    for row in rows:
        error = row.get("error_px")
        truth = row.get("truth") or {}
        valid = row.get("valid")  # None: no sample at all this step
        lost = not all(valid) if valid is not None else row.get("zero_reason") is not None
        scorer.add(float(row["t"]), float("nan") if error is None else float(error), truth.get("error_px"),
                   lost=lost, u=row.get("u"), q_dot=row.get("q_dot"))
    return scorer.result()
