"""Giving the blobs their dot numbers: from an observable cue, then by frame-to-frame tracking.

Label convention (labels are 1-based in messages, 0-based indices in code):
- dot 1 is the blob with the largest integrated intensity (its "mass", proportional to its area),
  and only when that is at least `size_ratio_min` times the second largest;
- dots 2..N follow dot 1 counter-clockwise **as the image is seen on a screen** (u right, v down),
  by polar angle about the mean of all N centroids. In image coordinates that is increasing
  atan2(-(v - v_c), u - u_c); equivalently, the polygon p1, p2, ..., pN has a negative shoelace
  area sum(u_i v_(i+1) - u_(i+1) v_i) in (u, v-down) coordinates.
The cyclic order of points about their centroid survives in-plane rotation, translation, scale
and moderate perspective, so the goal image and a rolled start image agree on the labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .config import WhiteBlobsConfig
from .measure import Blob, Detection


@dataclass
class Labelling:
    """The outcome for one frame.

    blobs : the blob of each label, None where unknown; length N
    valid : which labels are reliable; shape (N,), bool
    reasons : one line per problem, empty when all labels are valid
    inconsistent : tracking's labels contradicted the size cue (dot 1 not the largest)
    relabelled : tracking was inconsistent, or a label it carried as valid went to another blob
        under the cue this frame (the cue is the authority; this flags a tracking error)
    """

    blobs: list[Blob | None]
    valid: np.ndarray
    reasons: list[str] = field(default_factory=list)
    inconsistent: bool = False
    relabelled: bool = False


def ccw_order(points: np.ndarray, first: int) -> np.ndarray:
    """Indices of `points` starting at `first`, then counter-clockwise on screen about their centroid.

    points : ndarray, shape (K, 2), (u, v) with v down
    """
    offsets = points - points.mean(axis=0)
    screen_angle = np.arctan2(-offsets[:, 1], offsets[:, 0])  # v down, so flip it for a y-up angle
    after_first = np.mod(screen_angle - screen_angle[first], 2.0 * np.pi)
    after_first[first] = -1.0  # first stays first
    return np.argsort(after_first, kind="stable")


def smallest_angle_gap_deg(points: np.ndarray) -> float:
    """Smallest difference in polar angle between any two points about their centroid, degrees."""
    offsets = points - points.mean(axis=0)
    angles = np.sort(np.arctan2(offsets[:, 1], offsets[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * np.pi]))
    return float(np.degrees(gaps.min()))


def label_by_cue(blobs: list[Blob], config: WhiteBlobsConfig) -> tuple[np.ndarray | None, str | None]:
    """Order exactly N usable blobs by the size cue and the on-screen counter-clockwise rule.

    Returns (order, None) with order[i] the index in `blobs` of dot i + 1, or (None, problem).
    """
    masses = np.array([blob.mass for blob in blobs])
    by_mass = np.argsort(-masses, kind="stable")
    if len(blobs) >= 2:
        ratio = masses[by_mass[0]] / max(masses[by_mass[1]], 1e-12)
        if ratio < config.size_ratio_min:
            return None, (f"blob sizes are ambiguous: largest / second-largest intensity-weighted area "
                          f"{ratio:.2f} < size_ratio_min {config.size_ratio_min:g}, so dot 1 is unknown")
    points = np.array([blob.position for blob in blobs])
    if len(blobs) >= 3:
        gap = smallest_angle_gap_deg(points)
        if gap < config.min_angle_gap_deg:
            return None, (f"two blobs are only {gap:.1f} deg apart around the blobs' centroid "
                          f"(< min_angle_gap_deg {config.min_angle_gap_deg:g}): their order is ambiguous")
    return ccw_order(points, int(by_mass[0])), None


def associate(previous: dict[int, np.ndarray], positions: np.ndarray, max_jump: float) -> dict[int, int]:
    """Greedy nearest-neighbour matching of labels to blobs, closest pairs first.

    previous : label -> where it is expected (2,)
    positions : ndarray, shape (M, 2), the blobs of this frame
    Returns label -> index into positions, only for pairs closer than max_jump.
    """
    if not previous or len(positions) == 0:
        return {}
    labels = list(previous)
    last = np.array([previous[label] for label in labels])
    distances = np.linalg.norm(last[:, None, :] - positions[None, :, :], axis=2)
    matches: dict[int, int] = {}
    used: set[int] = set()
    for flat in np.argsort(distances, axis=None):
        row, col = np.unravel_index(flat, distances.shape)
        if distances[row, col] > max_jump:
            break
        if labels[row] not in matches and col not in used:
            matches[labels[row]] = int(col)
            used.add(int(col))
    return matches


def where(points) -> str:
    return ", ".join(f"({u:.1f}, {v:.1f})" for u, v in points)


class Labeller:
    """Labels the blobs of successive frames; holds the tracking state (last position and image
    velocity per label).

    A label enters the tracking state only through the cue (all N dots visible, sizes
    unambiguous); tracking then carries it while the dot stays within track_max_jump_px of where
    it was expected, also across frames where the cue is ambiguous. A label whose dot vanishes
    leaves the state and comes back only through the cue, never by guessing.

    Where it is expected: its last position moved on at the velocity it had between the last two
    frames (by their timestamps). While the arm turns fast and frames come slowly (the realtime
    schedule on a loaded machine), a dot moves further per frame than the jump bound allows, but
    seldom further than that from a constant-velocity guess.
    """

    def __init__(self, config: WhiteBlobsConfig):
        self.config = config
        self.count = config.count
        self.reset()

    def reset(self) -> None:
        self._last: dict[int, np.ndarray] = {}
        self._velocity: dict[int, np.ndarray] = {}  # px/s, for labels seen in the last two frames
        self._last_time: float | None = None

    def _expected(self, timestamp: float) -> dict[int, np.ndarray]:
        elapsed = 0.0 if self._last_time is None else max(0.0, timestamp - self._last_time)
        return {label: position + self._velocity.get(label, 0.0) * elapsed for label, position in self._last.items()}

    def _remember(self, result: Labelling, timestamp: float) -> None:
        current = {label: blob.position for label, blob in enumerate(result.blobs) if blob is not None}
        elapsed = None if self._last_time is None else timestamp - self._last_time
        if elapsed is not None and elapsed > 0 and not result.relabelled:
            self._velocity = {label: (position - self._last[label]) / elapsed
                              for label, position in current.items() if label in self._last}
        elif elapsed != 0:  # a first frame, a relabel (the old positions were other dots), time going back
            self._velocity = {}
        self._last, self._last_time = current, timestamp

    @property
    def tracking(self) -> bool:
        return bool(self._last)

    def label(self, detection: Detection, timestamp: float = 0.0) -> Labelling:
        """The labels of this frame's blobs; `timestamp` (s) of the frame dates the velocities."""
        good, border = detection.with_status("ok"), detection.with_status("border")
        order, cue_problem = (label_by_cue(good, self.config)
                              if len(good) == self.count and not could_be_clipped_dots(border, good) else (None, None))
        tracked = self._by_tracking(good, border, self._expected(timestamp)) if self._last else None
        if order is not None:
            result = Labelling([good[i] for i in order], np.ones(self.count, bool))
            result.relabelled = tracked is not None and (tracked.inconsistent or any(
                was_valid and carried is not blob
                for was_valid, carried, blob in zip(tracked.valid, tracked.blobs, result.blobs, strict=True)))
        elif tracked is not None:
            result = tracked
            if cue_problem and not result.valid.all():
                result.reasons.append(cue_problem)
        else:
            result = self._lost(detection, cue_problem)
        self._remember(result, timestamp)
        return result

    def _lost(self, detection: Detection, cue_problem: str | None) -> Labelling:
        reason = cue_problem or scene_summary(detection, self.count)
        return Labelling([None] * self.count, np.zeros(self.count, bool), [reason])

    def _by_tracking(self, good: list[Blob], border: list[Blob], expected: dict[int, np.ndarray]) -> Labelling:
        """Carry the labels of the last frame to the blobs of this one nearest to where they were expected."""
        candidates = good + border
        positions = np.array([blob.position for blob in candidates]).reshape(-1, 2)
        jump = self.config.track_max_jump_px
        matches = associate(expected, positions, jump)
        unmatched = [candidates[i] for i in range(len(candidates)) if i not in matches.values()]
        result = Labelling([None] * self.count, np.zeros(self.count, bool))
        for label in range(self.count):
            self._carry_label(label, matches, candidates, unmatched, result, expected)
        self._check_dot1_is_largest(result)
        return result

    def _carry_label(self, label: int, matches: dict[int, int], candidates: list[Blob],
                     unmatched: list[Blob], result: Labelling, expected: dict[int, np.ndarray]) -> None:
        jump, name = self.config.track_max_jump_px, f"dot {label + 1}"
        if label not in expected:
            result.reasons.append(f"{name} was lost in an earlier frame; it is relabelled only when all "
                                  f"{self.count} dots are visible with an unambiguous size cue")
            return
        guess = expected[label]
        if label not in matches:
            result.reasons.append(f"{name} not found within {jump:g} px of where it was expected {where([guess])}")
            return
        blob = candidates[matches[label]]
        rivals = [other.position for other in unmatched if np.linalg.norm(other.position - guess) <= jump]
        if rivals:
            result.reasons.append(f"{name} is ambiguous: blobs at {where([blob.position] + rivals)} are all "
                                  f"within {jump:g} px of where it was expected {where([guess])}")
            return
        result.blobs[label] = blob  # a clipped dot stays tracked, but its centroid is not trusted
        if blob.status == "border":
            result.reasons.append(f"{name} touches the image border at {blob.where()}")
        else:
            result.valid[label] = True

    def _check_dot1_is_largest(self, result: Labelling) -> None:
        """Tracking must keep the large blob as dot 1; if not, the association went wrong."""
        first = result.blobs[0]
        if not result.valid[0] or first is None:
            return
        rivals = [k for k in range(1, self.count)
                  if result.valid[k] and (rival := result.blobs[k]) is not None and rival.mass >= first.mass]
        if rivals:
            names = ", ".join(f"dot {k + 1}" for k in rivals)
            result.blobs = [None] * self.count
            result.valid[:] = False
            result.inconsistent = True
            result.reasons = [f"tracking inconsistent: {names} no smaller than dot 1; labels dropped until "
                              f"all {self.count} dots are visible with an unambiguous size cue"]


# A clipped dot's extent can exceed the largest whole dot's only through perspective across the
# image; 1.5x is far beyond what a tilt of the board gives, and far below a robot link's sliver.
CLIPPED_EXTENT_RATIO = 1.5


def could_be_clipped_dots(border: list[Blob], good: list[Blob]) -> list[Blob]:
    """The border blobs that may be dots cut by the image edge. A clipped dot only loses area, and
    its chord and depth never exceed its diameter, so a border blob with more intensity-weighted
    area than every whole blob, or longer than every whole blob is wide (a robot link, a lamp at
    the edge of the view), is not one: with N whole blobs in view it leaves the cue unambiguous."""
    largest = max((blob.mass for blob in good), default=np.inf)
    widest = max((max(blob.bbox[2:]) for blob in good), default=np.inf)
    return [blob for blob in border
            if blob.mass <= largest and max(blob.bbox[2:]) <= CLIPPED_EXTENT_RATIO * widest]


def scene_summary(detection: Detection, count: int) -> str:
    """Why the frame cannot be labelled from the cue: the blob counts, with positions."""
    good, border, shape = (detection.with_status(s) for s in ("ok", "border", "shape"))
    found = [blob.position for blob in good]
    if len(good) > count:
        parts = [f"{len(good)} blobs pass the gates, expected {count}: at {where(found)}; "
                 f"which are extra is unknown"]
    elif len(good) < count:
        parts = [f"found {len(good)} blobs, expected {count}" + (f": at {where(found)}" if found else "")]
    else:
        parts = [f"found {count} blobs but cannot tell which are the dots"]
    if border:
        parts.append(f"{len(border)} blob(s) touch the image border at {where(b.position for b in border)}")
    parts += [f"blob at {blob.where()} rejected: {blob.note}" for blob in shape]
    return "; ".join(parts)
