"""Giving the blobs their dot numbers: from the cue (see uvs_plugins.white_blobs.cue), then by
frame-to-frame tracking, and back to the same numbers when a hidden dot reappears.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .centroid import where
from .config import WhiteBlobsConfig
from .cue import could_be_clipped_dots, in_ccw_order, pick_dots
from .measure import Blob, Detection

Point = tuple[float, float]  # (u, v) px


@dataclass
class Labelling:
    """The outcome for one frame.

    blobs : the blob of each label, None where unknown; length N
    valid : which labels are reliable; shape (N,), bool
    reasons : one line per problem, empty when all labels are valid
    inconsistent : tracking's labels contradicted the cue's rules (dot 1 not the largest, or the
        labels out of counter-clockwise order)
    relabelled : tracking was inconsistent, or a label it carried as valid went to another blob
        under the cue this frame (the cue is the authority; this flags a tracking error)
    """

    blobs: list[Blob | None]
    valid: np.ndarray
    reasons: list[str] = field(default_factory=list)
    inconsistent: bool = False
    relabelled: bool = False


def associate(previous: dict[int, Point], positions: list[Point], max_jump: float) -> dict[int, int]:
    """Greedy nearest-neighbour matching of labels to blobs, closest pairs first (by squared
    distance; ties: the earlier label, then the earlier blob).

    previous : label -> where it is expected (u, v)
    positions : (u, v) of the blobs of this frame
    Returns label -> index into positions, only for pairs closer than max_jump.
    """
    # Plain Python: a handful of pairs costs less than the numpy calls to set them up. Squared
    # distances: the same order as the distances, without a square root per pair.
    pairs = sorted([((u0 - u) * (u0 - u) + (v0 - v) * (v0 - v), row, col, label)
                    for row, (label, (u0, v0)) in enumerate(previous.items())
                    for col, (u, v) in enumerate(positions)])
    limit = max_jump * max_jump
    matches: dict[int, int] = {}
    used: set[int] = set()
    for squared, _, col, label in pairs:
        if squared > limit:
            break
        if label not in matches and col not in used:
            matches[label] = col
            used.add(col)
    return matches


# A hidden dot returns under its label only with its integrated intensity within this fraction of
# what it had (scaled by the target's image scale since): partly uncovered, its centroid is biased.
RETURN_MASS_TOLERANCE = 0.15
# Between two tracked frames a dot's integrated intensity changes against its siblings' by well
# under this fraction from motion alone; more, and something is covering (or uncovering) it.
REFERENCE_MASS_CHANGE = 0.04

# N blobs have the target's shape when a similarity maps the last whole view onto them within this
# fraction of the target's size (RMS distance of the dots from their centroid): far more than the
# perspective change between frames, far less than where a distractor stands in for a dot.
SHAPE_TOLERANCE = 0.1


def similarity_from(reference: np.ndarray, current: np.ndarray) -> tuple[complex, complex, complex]:
    """The 2-D similarity (rotation, scale, translation) that best maps `reference` points onto
    `current` ones (least squares; a translation alone for one point): (a, ref_mean, cur_mean) with
    z -> a (z - ref_mean) + cur_mean in complex coordinates u + iv; |a| is the scale.

    reference, current : ndarray, shape (K, 2), K >= 1
    """
    ref = reference[:, 0] + 1j * reference[:, 1]
    cur = current[:, 0] + 1j * current[:, 1]
    ref_mean, cur_mean = ref.mean(), cur.mean()
    spread = float(np.sum(np.abs(ref - ref_mean) ** 2))
    a = complex(np.sum(np.conj(ref - ref_mean) * (cur - cur_mean)) / spread) if len(ref) >= 2 and spread > 0 else 1.0
    return a, ref_mean, cur_mean


class Labeller:
    """Labels the blobs of successive frames; holds the tracking state: the last blob and image
    velocity per tracked label, and the target as last seen whole (every label tracked).

    A label enters the tracking state through the cue (all N dots, sizes unambiguous); tracking
    then carries it while the dot stays within track_max_jump_px of where it was expected, also
    across frames where the cue is ambiguous or other blobs are in view.

    Where a tracked label is expected: its last position moved on at the velocity it had between
    the last two frames (by their timestamps). While the arm turns fast and frames come slowly (the
    realtime schedule on a loaded machine), a dot moves further per frame than the jump bound
    allows, but seldom further than that from a constant-velocity guess.

    A dot that vanishes (occluded, out of view) leaves the tracked labels but not the whole-target
    view: while other dots are tracked, it is expected where the similarity (shift, roll, scale)
    carrying the tracked dots from that view to now puts it, and it gets its label back when a
    blob of its size (within size_ratio_min, scaled) appears there alone. So a hidden dot returns
    under its own label, and a distractor elsewhere cannot take it: the cue's labels are accepted
    over tracked ones only where they agree, or where tracking is inconsistent or has lost all.
    """

    def __init__(self, config: WhiteBlobsConfig):
        self.config = config
        self.count = config.count
        self.reset()

    def reset(self) -> None:
        self._last: dict[int, Blob] = {}
        self._velocity: dict[int, Point] = {}  # px/s, for labels seen in the last two frames
        self._last_time: float | None = None
        self._whole: dict[int, Blob] = {}  # every label, when last all were tracked
        self._expected: tuple[float, dict[int, Point]] | None = None  # the last expected(), by timestamp

    @property
    def tracking(self) -> bool:
        return bool(self._last)

    @property
    def tracking_all(self) -> bool:
        return len(self._last) == self.count

    def last_blobs(self) -> dict[int, Blob]:
        """The blob of each tracked label in the last frame (label is 0-based)."""
        return dict(self._last)

    def expected(self, timestamp: float) -> dict[int, Point]:
        """Where each tracked label should be at `timestamp`: its last position moved on at its
        velocity. Computed once per frame (the windows and the labelling both ask); not to be modified."""
        if self._expected is None or self._expected[0] != timestamp:
            elapsed = 0.0 if self._last_time is None else max(0.0, timestamp - self._last_time)
            expected = {}
            for label, blob in self._last.items():
                du, dv = self._velocity.get(label, (0.0, 0.0))
                expected[label] = (blob.u + du * elapsed, blob.v + dv * elapsed)
            self._expected = (timestamp, expected)
        return self._expected[1]

    def _hidden(self, expected: dict[int, Point]) -> dict[int, tuple[Point, float]]:
        """Where each label lost since the whole view should be, with the mass it should have there."""
        missing = [label for label in self._whole if label not in expected]
        if not missing or not expected:
            return {}
        common = list(expected)
        a, ref_mean, cur_mean = similarity_from(np.array([self._whole[k].position for k in common]),
                                                np.array([expected[k] for k in common]))
        hidden = {}
        for label in missing:
            z = a * (complex(*self._whole[label].position) - ref_mean) + cur_mean
            hidden[label] = ((float(z.real), float(z.imag)), self._whole[label].mass * abs(a) ** 2)
        return hidden

    def propose(self, detection: Detection, timestamp: float) -> Labelling:
        """The labels of this frame's blobs, leaving the tracking state as it was (see `accept`)."""
        good, border = detection.with_status("ok"), detection.with_status("border")
        tracked, guesses, hidden = None, {}, {}
        if self._last:
            expected = self.expected(timestamp)
            hidden = self._hidden(expected)
            guesses = {**expected, **{label: position for label, (position, _) in hidden.items()}}
            tracked = self._by_tracking(good, border, guesses, hidden)
            if tracked.valid.all():  # consistent with the cue's rules, so the cue could only agree
                return tracked
        dots, cue_problem = pick_dots(good, self.config)
        if dots is not None and could_be_clipped_dots(border, dots):
            dots, cue_problem = None, None
        if dots is not None and (tracked is None or self._cue_overrides(tracked, dots, guesses, hidden)):
            result = Labelling(list[Blob | None](dots), np.ones(self.count, bool))
            result.relabelled = tracked is not None and (tracked.inconsistent or any(
                was_valid and carried is not blob
                for was_valid, carried, blob in zip(tracked.valid, tracked.blobs, result.blobs, strict=True)))
        elif tracked is not None:
            result = tracked
            if cue_problem and not result.valid.all():
                result.reasons.append(cue_problem)
        else:
            result = self._lost(detection, cue_problem)
        return result

    def _cue_overrides(self, tracked: Labelling, dots: list[Blob], guesses: dict[int, Point],
                       hidden: dict[int, tuple[Point, float]]) -> bool:
        """Whether the cue's labels replace tracking's. Yes when tracking is inconsistent or has no
        valid label. Never when a hidden dot's blob does not have the dot's size (a distractor, or
        the dot still partly covered). Otherwise when the cue agrees with every label tracking
        holds and puts each dot tracking could not place where it was expected, or when the cue's
        N blobs have the shape of the target as last seen whole (tracking lost its way in a fast
        motion). What is left is a blob other than a dot completing the N (a distractor standing
        in for a hidden dot): tracking, which knows where the dots are, is kept."""
        if tracked.inconsistent or not tracked.valid.any():
            return True
        if any(abs(dots[label].mass / max(mass, 1e-12) - 1.0) > RETURN_MASS_TOLERANCE
               for label, (_, mass) in hidden.items()):
            return False
        jump = self.config.track_max_jump_px
        agrees = all(blob is carried if carried is not None else
                     label not in guesses or np.linalg.norm(blob.position - guesses[label]) <= jump
                     for label, (carried, blob) in enumerate(zip(tracked.blobs, dots, strict=False)))
        return agrees or self._has_the_whole_views_shape(dots)

    def _has_the_whole_views_shape(self, dots: list[Blob]) -> bool:
        """Whether these N blobs, in label order, are the last whole view moved by a similarity
        (within SHAPE_TOLERANCE of the target's size in the image)."""
        if len(self._whole) != self.count:
            return True
        reference = np.array([self._whole[label].position for label in range(self.count)])
        current = np.array([blob.position for blob in dots])
        a, ref_mean, cur_mean = similarity_from(reference, current)
        z = a * (reference[:, 0] + 1j * reference[:, 1] - ref_mean) + cur_mean
        residual = np.abs(z - (current[:, 0] + 1j * current[:, 1])).max()
        size = np.sqrt(np.mean(np.sum((current - current.mean(axis=0)) ** 2, axis=1)))
        return bool(residual <= SHAPE_TOLERANCE * size)

    def accept(self, result: Labelling, timestamp: float) -> None:
        """Make `result` (from `propose` with the same timestamp) the tracking state."""
        current = {label: blob for label, blob in enumerate(result.blobs) if blob is not None}
        elapsed = None if self._last_time is None else timestamp - self._last_time
        if elapsed is not None and elapsed > 0 and not result.relabelled:
            last = self._last
            self._velocity = {label: ((blob.u - last[label].u) / elapsed, (blob.v - last[label].v) / elapsed)
                              for label, blob in current.items() if label in last}
        elif elapsed != 0:  # a first frame, a relabel (the old positions were other dots), time going back
            self._velocity = {}
        self._last, self._last_time, self._expected = current, timestamp, None
        if len(current) == self.count:
            self._whole = self._still_whole(current)
        elif not current:  # nothing left to place a hidden dot by: the cue starts afresh
            self._whole = {}

    def _still_whole(self, current: dict[int, Blob]) -> dict[int, Blob]:
        """The reference view of every dot for when one is hidden: `current`, unless a dot's
        integrated intensity fell (or rose) against its siblings' since the reference by more
        than a frame's motion explains. That dot is being covered (an occluder sliding onto it,
        still tracked), and the whole reference view stays as it was: the dot is taken back when
        it is whole again, not at the size it had when the occluder first touched it, and where
        the others put it by a similarity from one moment's view (a reference of that dot alone
        from then, among the others' from now, would place it where it was then)."""
        if len(self._whole) != self.count:
            return current
        ratios = [blob.mass / max(self._whole[label].mass, 1e-12) for label, blob in current.items()]
        typical = median(ratios)
        if all(abs(ratio / max(typical, 1e-12) - 1.0) <= REFERENCE_MASS_CHANGE for ratio in ratios):
            return current
        return self._whole

    def _lost(self, detection: Detection, cue_problem: str | None) -> Labelling:
        reason = cue_problem or scene_summary(detection, self.count)
        return Labelling([None] * self.count, np.zeros(self.count, bool), [reason])

    def _by_tracking(self, good: list[Blob], border: list[Blob], guesses: dict[int, Point],
                     hidden: dict[int, tuple[Point, float]]) -> Labelling:
        """Carry the labels of the last frame to the blobs of this one nearest to where they were
        expected (`guesses`), and a hidden dot's label to a blob of its size where it should be."""
        candidates = good + border
        jump = self.config.track_max_jump_px
        positions = [(blob.u, blob.v) for blob in candidates]
        matches = associate(guesses, positions, jump)
        guesses = {**guesses, **self._turned_back(matches, positions, guesses)}
        unmatched = [candidates[i] for i in range(len(candidates)) if i not in matches.values()]
        result = Labelling([None] * self.count, np.zeros(self.count, bool))
        for label in range(self.count):
            self._carry_label(label, matches, candidates, unmatched, result, guesses)
        for label, (_, mass) in hidden.items():
            self._check_size_on_return(label, mass, result)
        self._check_against_cue_rules(result)
        return result

    def _turned_back(self, matches: dict[int, int], positions: list[Point],
                     guesses: dict[int, Point]) -> dict[int, Point]:
        """Match tracked labels not found near where their velocity puts them to blobs near where
        they were: a dot whose image motion turned back (a dither, a reversal) is off the
        constant-velocity guess by twice its motion in a frame. Adds to `matches`; returns the
        guesses those labels were matched from (their last positions)."""
        last = {label: (blob.u, blob.v) for label, blob in self._last.items()
                if label not in matches and label in guesses and guesses[label] != (blob.u, blob.v)}
        if not last:
            return {}
        free = [i for i in range(len(positions)) if i not in matches.values()]
        found = associate(last, [positions[i] for i in free], self.config.track_max_jump_px)
        matches.update({label: free[k] for label, k in found.items()})
        return {label: last[label] for label in found}

    def _carry_label(self, label: int, matches: dict[int, int], candidates: list[Blob],
                     unmatched: list[Blob], result: Labelling, expected: dict[int, Point]) -> None:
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

    def _check_size_on_return(self, label: int, mass: float, result: Labelling) -> None:
        """A blob where a hidden dot should be gets its label only if it has the dot's size: not
        another blob, nor the dot still partly covered (its centroid would be biased)."""
        blob = result.blobs[label]
        if blob is None:
            return
        ratio = blob.mass / max(mass, 1e-12)
        if abs(ratio - 1.0) > RETURN_MASS_TOLERANCE:
            result.blobs[label], result.valid[label] = None, False
            result.reasons = [line for line in result.reasons if not line.startswith(f"dot {label + 1} ")]
            result.reasons.append(f"dot {label + 1} not back yet: the blob at {blob.where()} where it should be "
                                  f"has {ratio:.2f}x its size (more than {RETURN_MASS_TOLERANCE:.0%} off)")

    def _check_against_cue_rules(self, result: Labelling) -> None:
        """Tracking must keep the large blob as dot 1 and, with all N in view, the dots in
        counter-clockwise order; if not, the association went wrong."""
        valid = [k for k, is_valid in enumerate(result.valid.tolist()) if is_valid]
        problem = None
        blobs = {k: blob for k in valid if (blob := result.blobs[k]) is not None}  # a valid label has its blob
        if 0 in blobs:
            rivals = [k for k in valid[1:] if k in blobs and blobs[k].mass >= blobs[0].mass]
            if rivals:
                problem = ", ".join(f"dot {k + 1}" for k in rivals) + " no smaller than dot 1"
        if problem is None and len(valid) == self.count >= 3:  # the order is defined over all N
            if not in_ccw_order([(blobs[k].u, blobs[k].v) for k in valid if k in blobs]):
                problem = "dots " + ", ".join(str(k + 1) for k in valid) + " out of counter-clockwise order"
        if problem:
            result.blobs = [None] * self.count
            result.valid[:] = False
            result.inconsistent = True
            result.reasons = [f"tracking inconsistent: {problem}; labels dropped until "
                              f"all {self.count} dots are visible with an unambiguous size cue"]


def median(values: list[float]) -> float:
    """The median of a few numbers (as statistics.median, at a fraction of its cost; np.median
    costs ~40x more on 4 numbers)."""
    ordered, middle = sorted(values), len(values) // 2
    return ordered[middle] if len(values) % 2 else (ordered[middle - 1] + ordered[middle]) / 2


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
