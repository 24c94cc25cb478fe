"""The paper's proportional law (Algorithm 2), u = lambda * pinv(J) * (f* - f), clamped, with the
levers the field uses around an estimated Jacobian (each off by default, so the default is the
paper's law):

- `jacobian`: which J the law inverts: the estimate J_hat (the paper), the goal Jacobian J*
  probed at the taught goal pose, their mean (J_hat + J*) / 2 (as in ViSP's "mean" IBVS; it
  also removes most of the camera retreat of large rotations about the optical axis), or
  `blend`: J* + w (J_hat - J*), w = 0.5 min(1, ||e|| / blend_px): the mean far from the goal,
  J* near it. J* is the Jacobian there, measured at rest with moves that excite every joint;
  an online estimate learns next to nothing in the last pixels, where the arm barely moves.
- `keep_in_view`: where the law uses J* (`goal`, `mean`, `blend`), the dots do not travel
  straight lines in the image: far from the goal they can swing out of it. When the command's
  image motion over `horizon_s`, predicted with J_hat (and the target's estimated motion),
  would bring a dot within `margin_px` of a border, nearer it than the dot is now and than its
  goal is, the law uses J_hat alone for that command, whose image paths run as straight toward
  the goals as J_hat allows (with `estimate` there is nothing to do).
- `max_error_px`: a trust region on the image step: the law acts on e scaled down to at most
  this norm, so the image moves at most gain * max_error_px px/s; from a far start the
  estimate then sees more increments per radian travelled and keeps up.
- `adaptive_gain`: ViSP's vpAdaptiveGain, lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf
  with x = ||e||_inf in px: the gain is l0 at zero error and falls to linf far from the goal, so
  the last pixels close quickly while large errors do not command large speeds.
- `damping`: damped least squares, u = lambda J^T (J J^T + mu^2 I)^-1 e, with mu^2 =
  max_px_rad^2 (1 - (s_min / threshold_px_rad)^2) once the smallest singular value s_min of J
  falls below the threshold (0 above it): bounds the step when J is near singular.

- `feed_forward`: for a moving target, u = pinv(J) (lambda e - d_hat) with d_hat the estimate's
  target image velocity (px/s; JacobianEstimate.target_velocity, from the tracking estimators):
  the image then follows the target instead of lagging it by about |d| / lambda px. An estimate
  without one (a static-target estimator) is used as it is.

Units: gains 1/s, slope 1/(s px), singular values and mu px/rad, u rad/s.
"""

from __future__ import annotations

from typing import Literal, TypeVar

import numpy as np
from pydantic import Field, model_validator

from uvs_core import hookimpl
from uvs_core.records import ControlInput, clamp_preserving_direction
from uvs_core.stages import Controller, StageConfig


class AdaptiveGain(StageConfig):
    gain_at_zero: float = Field(default=2.0, gt=0, description="l0: the gain at zero error, 1/s")
    gain_at_infinity: float = Field(default=0.5, gt=0, description="linf: the gain far from the goal, 1/s")
    slope_at_zero: float = Field(default=0.1, gt=0,
                                 description="l0': minus the slope of the gain at zero error, 1/(s px)")

    @model_validator(mode="after")
    def _falls(self):
        if self.gain_at_infinity > self.gain_at_zero:
            raise ValueError(f"gain_at_infinity ({self.gain_at_infinity}) must not exceed "
                             f"gain_at_zero ({self.gain_at_zero})")
        return self

    def at(self, error_inf_px: float) -> float:
        span = self.gain_at_zero - self.gain_at_infinity
        if span == 0:
            return self.gain_at_zero
        return span * float(np.exp(-self.slope_at_zero * error_inf_px / span)) + self.gain_at_infinity


class Damping(StageConfig):
    max_px_rad: float = Field(default=10.0, gt=0, description="mu at a singular J, px/rad")
    threshold_px_rad: float = Field(default=20.0, gt=0, description="damping starts when the smallest singular value "
                                                                    "of J falls below this, px/rad")

    def mu2(self, s_min: float) -> float:
        ratio = s_min / self.threshold_px_rad
        return self.max_px_rad**2 * (1 - ratio**2) if ratio < 1 else 0.0


class KeepInView(StageConfig):
    margin_px: float = Field(default=40.0, gt=0, description="a dot the command would bring nearer the image "
                                                             "border than this (and than it is now, and than "
                                                             "its goal is) makes the law use J_hat alone, px")
    horizon_s: float = Field(default=0.5, gt=0, description="how far ahead the dots' motion under the command "
                                                            "is predicted (with J_hat), s")

    def threatened(self, f: np.ndarray, f_star: np.ndarray, motion: np.ndarray, size: tuple[int, int]) -> bool:
        """Whether moving the points f (m,) px by `motion` (m,) px brings one nearer a border of an
        image of `size` (w, h) px than margin_px, than it is now and than its goal f_star is to
        that border."""
        moved = border_distances(f + motion, size)
        return bool(np.any((moved < np.minimum(self.margin_px, border_distances(f_star, size)))
                           & (moved < border_distances(f, size))))


def border_distances(f: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(points, 4): each point of f (m,) = [u1, v1, ...] px, its distance to the left, right, top
    and bottom border of a (w, h) image."""
    points = f.reshape(-1, 2)
    width, height = size
    return np.column_stack([points[:, 0], width - points[:, 0], points[:, 1], height - points[:, 1]])


class ProportionalConfig(StageConfig):
    gain: float = Field(default=0.5, gt=0, description="lambda, 1/s: the feature error decays about as exp(-gain t) "
                                                       "(ignored when adaptive_gain is set)")
    adaptive_gain: AdaptiveGain | None = Field(default=None,
                                               description="ViSP's adaptive gain instead of a constant one "
                                                           "(null: constant `gain`)")
    jacobian: Literal["estimate", "goal", "mean", "blend"] = Field(default=
        "estimate", description="the J the law inverts: J_hat, J* probed at the goal pose, (J_hat + J*) / 2, or "
                                "blend: the mean far from the goal, J* within blend_px of it")
    blend_px: float = Field(default=10.0, gt=0,
                            description="jacobian: blend: below this error (||e||_2, px) the weight of "
                                        "J_hat falls from 1/2 in proportion to the error")
    blend_mismatch: float | None = Field(default=None, gt=0,
                                         description="jacobian: blend: the weight of J_hat is at least m / (2 x "
                                                     "this), m = ||J_hat - J*||_F / ||J*||_F: 1/2 where they differ "
                                                     "by this, J_hat alone at twice it, where J* belongs to another "
                                                     "arm configuration (e.g. the wrist flipped on the way); "
                                                     "null: off")
    keep_in_view: KeepInView | None = Field(default=None,
                                            description="jacobian: goal, mean or blend: J_hat alone for a "
                                                        "command that would take a dot near the image border "
                                                        "(null: off; with jacobian: estimate, whose image paths "
                                                        "are already straight, it does nothing)")
    max_error_px: float | None = Field(default=None, gt=0,
                                       description="trust region: the law acts on e scaled down to at "
                                                   "most this norm, px (null: no cap)")
    damping: Damping | None = Field(default=None,
                                    description="damped least squares instead of the plain pseudo-inverse "
                                                "(null: off)")
    rcond: float = Field(default=1e-3, gt=0, lt=1,
                         description="singular values of J below rcond * the largest are ignored "
                                     "in the pseudo-inverse")
    max_joint_velocity_rad_s: float | None = Field(default=None, gt=0,
                                                   description="extra clamp below the arm's own limits, rad/s")
    feed_forward: bool = Field(default=False, description="moving targets: subtract the estimated target image "
                                                          "velocity, u = pinv(J) (gain e - d_hat); needs an estimator "
                                                          "that estimates it (tracking_kalman, dynamic_broyden)")

    @model_validator(mode="after")
    def _mismatch_with_blend(self):
        if self.blend_mismatch is not None and self.jacobian != "blend":
            raise ValueError(f"blend_mismatch applies to jacobian: blend only (jacobian is {self.jacobian!r}): "
                             "set jacobian: blend or drop blend_mismatch")
        return self


def pinv_apply(J: np.ndarray, e: np.ndarray, rcond: float, damping: Damping | None = None) -> np.ndarray:
    """pinv(J, rcond) @ e from one thin SVD, without forming pinv(J) (half np.linalg.pinv's time
    on 8 x 6; this runs every control period). Singular values <= rcond * the largest count as 0,
    as in numpy's pinv. With `damping`, each 1 / s becomes s / (s^2 + mu^2)."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > rcond * s[0]
    s_kept = s[keep]
    factors = s_kept if damping is None else (s_kept**2 + damping.mu2(float(s[-1]))) / s_kept
    return Vt[keep].T @ ((U[:, keep].T @ e) / factors)


ProportionalT = TypeVar("ProportionalT", bound=ProportionalConfig)  # generic: Proportional[MoreOptions] extends it


class Proportional(Controller[ProportionalT]):
    """u = gain * pinv(J) * (f* - f), then a direction-preserving clamp; J the estimate, the goal
    Jacobian or their mean; optional adaptive gain and damped least squares."""

    name = "proportional"

    @property
    def uses_goal_jacobian(self) -> bool:
        return self.config.jacobian != "estimate"

    def jacobian(self, inputs: ControlInput) -> np.ndarray:
        J_hat, J_star = inputs.estimate.J, inputs.goal_jacobian
        if self.config.jacobian == "estimate":
            return J_hat
        if J_star is None:
            raise ValueError(f"proportional: jacobian {self.config.jacobian!r} needs the goal Jacobian, "
                             "and the schedule gave none")
        if self.config.jacobian == "goal":
            return J_star
        c = self.config
        weight = 0.5 if c.jacobian == "mean" else 0.5 * min(1.0, float(np.linalg.norm(inputs.error)) / c.blend_px)
        if c.blend_mismatch is not None:  # jacobian: blend (the config refuses it with the others)
            mismatch = float(np.linalg.norm(J_hat - J_star) / np.linalg.norm(J_star))
            weight = max(weight, min(1.0, mismatch / (2.0 * c.blend_mismatch)))
        return J_star + weight * (J_hat - J_star)

    def gain(self, error: np.ndarray) -> float:
        c = self.config
        return c.gain if c.adaptive_gain is None else c.adaptive_gain.at(float(np.max(np.abs(error), initial=0.0)))

    def command(self, inputs: ControlInput) -> np.ndarray:
        c, error = self.config, inputs.error
        step = error
        if c.max_error_px is not None:
            size = float(np.linalg.norm(error))
            step = error * min(1.0, c.max_error_px / size) if size > 0 else error
        gain, d_hat = self.gain(error), inputs.estimate.target_velocity
        subtracted = d_hat if c.feed_forward else None  # feed-forward: the target's image motion taken out first

        def law(J: np.ndarray) -> np.ndarray:
            if subtracted is not None:
                return pinv_apply(J, gain * step - subtracted, c.rcond, c.damping)
            return gain * pinv_apply(J, step, c.rcond, c.damping)

        u = law(self.jacobian(inputs))
        view, J_hat = c.keep_in_view, inputs.estimate.J
        if view is not None and inputs.image_size is not None:  # (with J_hat's law, the same command again)
            motion = J_hat @ u if d_hat is None else J_hat @ u + d_hat  # a moving target's dots move by J u + d
            if view.threatened(inputs.f, inputs.f_star, view.horizon_s * motion, inputs.image_size):
                u = law(J_hat)
        limits = np.asarray(inputs.velocity_limits, float)
        if c.max_joint_velocity_rad_s is not None:
            limits = np.minimum(limits, c.max_joint_velocity_rad_s)
        return clamp_preserving_direction(u, limits)


@hookimpl
def uvs_register_stages(register):
    register(Proportional)
