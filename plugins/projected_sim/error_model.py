"""The measurement error of white_blobs on rendered frames, as a model fitted to them
(benchmarks/fit_feature_error.py writes feature_error.json): a bias that depends on where the
dot is and how it is tilted, and a noise whose size depends on the dot's apparent size and tilt.

The noise is not drawn afresh each frame: a rendered image is a deterministic function of the
pose, so an arm at rest sees the same centroids frame after frame, and a dot that moves a
fraction of a pixel sees its error change smoothly. The model draws, once per run, a Gaussian
random field of the dot's image position (one per dot and axis, random Fourier features) with
the correlation length fitted from pose pairs; the error of a frame is sigma times the field at
the dot's position.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..sapien_sim.geometry.camera_spec import Intrinsics
from ..sapien_sim.geometry.disc_image import DiscImages

MODEL_FILE = Path(__file__).resolve().parent / "feature_error.json"
FIELD_TERMS = 64  # random Fourier features per dot and axis
LOG_CHI2_1_MEAN = -1.2703628454614782  # E[log X] for X ~ chi^2 with 1 degree of freedom: psi(1/2) + log 2


def dot_descriptors(images: DiscImages, K: Intrinsics) -> np.ndarray:
    """(N, 3): apparent radius px, tilt rad, distance from the principal point px, per dot."""
    rho = np.hypot(images.centroid[:, 0] - K.cx, images.centroid[:, 1] - K.cy)
    return np.column_stack([images.radius_px, images.tilt_rad, rho])


@dataclass(frozen=True)
class FeatureErrorModel:
    """bias = (c_u, c_v) + (b0 + b1 rho/100 + b2 sin t) e_rho, px;
    sigma = exp(s0 + s1 log(r/10) + s2 sin t), px, per axis; correlation length_px."""

    offset: tuple[float, float]
    radial: tuple[float, float, float]
    log_sigma: tuple[float, float, float]
    length_px: float
    principal: tuple[float, float] = (320.0, 240.0)

    # ----- the model -----------------------------------------------------------------------------
    def bias(self, predicted: np.ndarray, descriptors: np.ndarray) -> np.ndarray:
        """(N, 2) px for dots at predicted (N, 2) with descriptors (N, 3)."""
        outward = self._outward(predicted, descriptors)
        size = self.radial[0] + self.radial[1] * descriptors[:, 2] / 100 + self.radial[2] * np.sin(descriptors[:, 1])
        return np.asarray(self.offset) + size[:, None] * outward

    def sigma(self, descriptors: np.ndarray) -> np.ndarray:
        """(N,) px: the noise's standard deviation per axis."""
        s0, s1, s2 = self.log_sigma
        return np.exp(s0 + s1 * np.log(descriptors[:, 0] / 10) + s2 * np.sin(descriptors[:, 1]))

    def _outward(self, predicted: np.ndarray, descriptors: np.ndarray) -> np.ndarray:
        offset = predicted - np.asarray(self.principal)
        rho = descriptors[:, 2:3]
        return np.divide(offset, rho, out=np.zeros_like(offset), where=rho > 1e-9)

    def field(self, rng: np.random.Generator, dots: int) -> "NoiseField":
        return NoiseField(rng, dots, self.length_px)

    # ----- fitting and storage -------------------------------------------------------------------
    @classmethod
    def fit(cls, residual: np.ndarray, predicted: np.ndarray, descriptors: np.ndarray,
            principal: tuple[float, float] = (320.0, 240.0)) -> "FeatureErrorModel":
        """Least squares of the bias on residuals (k, 2) = measured - predicted, then a
        regression of log(residual^2) after the bias for sigma (length_px left 1: see with_length)."""
        draft = cls((0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, principal)
        outward = draft._outward(predicted, descriptors)
        shape = np.column_stack([np.ones(len(residual)), descriptors[:, 2] / 100, np.sin(descriptors[:, 1])])
        rows_u = np.column_stack([np.ones(len(residual)), np.zeros(len(residual)), shape * outward[:, :1]])
        rows_v = np.column_stack([np.zeros(len(residual)), np.ones(len(residual)), shape * outward[:, 1:]])
        coef = np.linalg.lstsq(np.vstack([rows_u, rows_v]), np.concatenate([residual[:, 0], residual[:, 1]]),
                               rcond=None)[0]
        biased = replace(draft, offset=(float(coef[0]), float(coef[1])), radial=tuple(float(c) for c in coef[2:]))
        left = residual - biased.bias(predicted, descriptors)
        regressors = np.column_stack([np.ones(len(left)), np.log(descriptors[:, 0] / 10), np.sin(descriptors[:, 1])])
        X = np.vstack([regressors, regressors])
        y = np.log(np.maximum(np.concatenate([left[:, 0], left[:, 1]]) ** 2, 1e-30)) - LOG_CHI2_1_MEAN
        s = np.linalg.lstsq(X, y, rcond=None)[0] / 2
        return replace(biased, log_sigma=(float(s[0]), float(s[1]), float(s[2])))

    def with_length(self, length_px: float) -> "FeatureErrorModel":
        return replace(self, length_px=float(length_px))

    def as_json(self) -> dict:
        return {"offset_px": list(self.offset), "radial_px": list(self.radial), "log_sigma": list(self.log_sigma),
                "length_px": self.length_px, "principal_px": list(self.principal)}

    @classmethod
    def from_json(cls, data: dict) -> "FeatureErrorModel":
        return cls(tuple(data["offset_px"]), tuple(data["radial_px"]), tuple(data["log_sigma"]),
                   float(data["length_px"]), tuple(data["principal_px"]))

    @classmethod
    def load(cls, path: Path = MODEL_FILE) -> "FeatureErrorModel":
        return cls.from_json(json.loads(path.read_text()))


class NoiseField:
    """`dots` x 2 independent unit-variance random fields over the image plane, correlation
    exp(-d^2 / (2 length^2)) between points d px apart (random Fourier features, drawn once)."""

    def __init__(self, rng: np.random.Generator, dots: int, length_px: float, terms: int = FIELD_TERMS):
        self.frequencies = rng.normal(0.0, 1.0 / length_px, size=(dots, 2, terms, 2))
        self.phases = rng.uniform(0.0, 2 * math.pi, size=(dots, 2, terms))
        self.scale = math.sqrt(2.0 / terms)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(dots, 2): the fields of each dot at its position points (dots, 2) px."""
        angle = np.einsum("daki,di->dak", self.frequencies, points) + self.phases
        return self.scale * np.cos(angle).sum(axis=-1)
