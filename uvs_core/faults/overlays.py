"""Objects in front of the target: an occluder sweeping across dots, and an extra bright blob.
Both are placed from the camera's own image when they appear (they need to know where the dots
are) and then move on the frames' clock, so a lockstep run repeats them exactly."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from . import image_ops
from .config import DistractorFaults, OccluderFaults
from .frame_time import reached
from .image_faults import ImageFault

# Phases of an occluder's sweep (fractions of its duration) and its offset from the dot at each,
# in units of (free, cover): entering, crossing the dot while hiding it whole, leaving.
SWEEP_PHASES = (0.0, 0.1, 0.9, 1.0)
SWEEP_OFFSETS = ((-1, 0), (0, -1), (0, 1), (1, 0))
DISTRACTOR_CLEARANCE_PX = 4.0  # an inside distractor keeps at least this gap to every dot
PLACEMENT_TRIES = 200


def _in_window(t: float, start_s: float, duration_s: float | None) -> bool:
    return reached(t, start_s) and (duration_s is None or not reached(t, start_s + duration_s))


@dataclass(frozen=True)
class Sweep:
    """One occluder's straight path across one dot."""

    dot: np.ndarray  # (u, v) px
    direction: np.ndarray  # unit vector
    cover: float  # offset along `direction` up to which the dot is hidden whole, px
    free: float  # offset from which the occluder no longer touches the dot, px

    def centre_at(self, phase: float) -> np.ndarray:
        offsets = [a * self.free + b * self.cover for a, b in SWEEP_OFFSETS]
        return self.dot + float(np.interp(phase, SWEEP_PHASES, offsets)) * self.direction


class Occluder(ImageFault):
    name = "occluder"
    options: OccluderFaults

    def __init__(self, options: OccluderFaults, rng: np.random.Generator):
        super().__init__(options, rng)
        self.sweeps: list[Sweep] | None = None
        self.width = options.size_px
        self.height = options.height_px or options.size_px

    def acts(self, t: float, raw: np.ndarray) -> bool:
        if not _in_window(t, self.options.start_s, self.options.duration_s):
            return False
        if self.sweeps is None:
            dots = image_ops.find_bright_dots(raw)
            if not dots:
                return False  # none in view yet: look again in the next frame
            self.sweeps = self._plan(dots)
        return True

    def _plan(self, dots: list[image_ops.BrightDot]) -> list[Sweep]:
        chosen = self.rng.choice(len(dots), size=min(self.options.dots, len(dots)), replace=False)
        sweeps = []
        for index in sorted(chosen):
            angle = self.rng.uniform(0.0, 2.0 * math.pi)
            direction = np.array([math.cos(angle), math.sin(angle)])
            cover, free = self._reach(direction, dots[index].radius)
            if cover <= 0:
                u, v = dots[index].centre
                raise ConfigError.at("faults.camera.occluder.size_px", f"a {self.options.shape} of {self.width:g} x "
                                     f"{self.height:g} px cannot hide the dot at ({u:.0f}, {v:.0f}) px, "
                                     f"{2 * dots[index].radius:.0f} px across with its edge: give a larger size")
            sweeps.append(Sweep(dots[index].centre, direction, cover, free))
        return sweeps

    def _reach(self, direction: np.ndarray, dot_radius: float) -> tuple[float, float]:
        """(cover, free) offsets along `direction` for a dot of `dot_radius` (see Sweep)."""
        if self.options.shape == "disc":
            radius = self.width / 2
            return radius - dot_radius, radius + dot_radius
        halves = np.array([self.width / 2, self.height / 2])
        along = np.maximum(np.abs(direction), 1e-12)
        return float(np.min((halves - dot_radius) / along)), float(np.min((halves + dot_radius) / along))

    def paint(self, image: np.ndarray, t: float) -> np.ndarray:
        if self.sweeps is None:  # acts() plans the sweeps before the first frame it acts on
            raise RuntimeError("occluder: paint() before acts() planned the sweeps")
        phase = (t - self.options.start_s) / self.options.duration_s
        for sweep in self.sweeps:
            centre = sweep.centre_at(phase)
            if self.options.shape == "disc":
                image_ops.fill_disc(image, centre, self.width / 2, self.options.grey)
            else:
                image_ops.fill_rectangle(image, centre, (self.width, self.height), self.options.grey)
        return image


def reflect(x: float, lo: float, hi: float) -> float:
    """x folded into [lo, hi] as a point bouncing between the two."""
    if hi <= lo:
        return lo
    span = hi - lo
    y = (x - lo) % (2 * span)
    return lo + (y if y <= span else 2 * span - y)


@dataclass(frozen=True)
class BlobPath:
    """Where the distractor is, t_s after it appeared: start + velocity t, bouncing inside the
    box [lo, hi] (a box of zero height or width keeps it on one image edge)."""

    start: np.ndarray
    velocity: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def at(self, t_s: float) -> np.ndarray:
        moved = self.start + self.velocity * t_s
        return np.array([reflect(moved[i], self.lo[i], self.hi[i]) for i in range(2)])


class Distractor(ImageFault):
    name = "distractor"
    options: DistractorFaults

    def __init__(self, options: DistractorFaults, rng: np.random.Generator):
        super().__init__(options, rng)
        self.path: BlobPath | None = None

    def acts(self, t: float, raw: np.ndarray) -> bool:
        if not _in_window(t, self.options.start_s, self.options.duration_s):
            return False
        if self.path is None:
            self.path = self._plan(raw)
        return True

    def paint(self, image: np.ndarray, t: float) -> np.ndarray:
        if self.path is None:  # acts() plans the path before the first frame it acts on
            raise RuntimeError("distractor: paint() before acts() planned the path")
        image_ops.fill_disc(image, self.path.at(t - self.options.start_s), self.options.radius_px, self.options.grey)
        return image

    def _plan(self, raw: np.ndarray) -> BlobPath:
        height, width = raw.shape[:2]
        r = self.options.radius_px
        if self.options.place == "border":
            return self._on_border(width, height, r)
        angle = self.rng.uniform(0.0, 2.0 * math.pi)
        velocity = self.options.speed_px_s * np.array([math.cos(angle), math.sin(angle)])
        lo, hi = np.array([r + 1.0, r + 1.0]), np.array([width - r - 1.0, height - r - 1.0])
        if np.any(hi < lo):
            raise ConfigError.at("faults.camera.distractor.radius_px", f"a blob of radius {r:g} px does not fit "
                                 f"inside the {width} x {height} px image: give a smaller radius or place: border")
        return BlobPath(self._away_from_dots(raw, lo, hi, r), velocity, lo, hi)

    def _on_border(self, width: int, height: int, r: float) -> BlobPath:
        """Centred on a random edge, half in view; a moving one slides along that edge."""
        edge = int(self.rng.integers(4))  # top, bottom, left, right
        horizontal = edge < 2
        length = width if horizontal else height
        lo_along, hi_along = min(r, length / 2), max(length - r, length / 2)
        along = self.rng.uniform(lo_along, hi_along)
        across = (0.0, float(height), 0.0, float(width))[edge]
        speed = self.options.speed_px_s * self.rng.choice([-1.0, 1.0])
        if horizontal:
            return BlobPath(np.array([along, across]), np.array([speed, 0.0]),
                            np.array([lo_along, across]), np.array([hi_along, across]))
        return BlobPath(np.array([across, along]), np.array([0.0, speed]),
                        np.array([across, lo_along]), np.array([across, hi_along]))

    def _away_from_dots(self, raw: np.ndarray, lo: np.ndarray, hi: np.ndarray, r: float) -> np.ndarray:
        """A random point in [lo, hi] at least DISTRACTOR_CLEARANCE_PX from every dot (or the
        clearest of PLACEMENT_TRIES tries when the dots leave no such room)."""
        dots = image_ops.find_bright_dots(raw)
        best: np.ndarray | None = None
        best_gap = -math.inf
        for _ in range(PLACEMENT_TRIES):
            point = self.rng.uniform(lo, hi)
            gap = min((np.linalg.norm(point - d.centre) - d.radius - r for d in dots), default=math.inf)
            if gap >= DISTRACTOR_CLEARANCE_PX:
                return point
            if gap > best_gap:
                best, best_gap = point, gap
        assert best is not None, "every gap is finite, so the first try is kept at least"
        return best
