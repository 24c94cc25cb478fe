"""FaultInjectingCamera: the pipeline's camera with the faults of `faults.camera` injected into
its frames. RunSession wraps the camera in it when any camera fault is on (`with_camera_faults`).

The wrapper keeps the inner camera's optional capabilities (uvs_core.capabilities, e.g.
OffloadableRendering) visible to isinstance checks, forwarding each to the inner camera, and
claims none that the inner camera lacks: with_camera_faults builds one wrapper class per inner
camera class and set of capabilities.
"""

from __future__ import annotations

import functools
import inspect
from typing import Any, Protocol

import numpy as np

from .. import capabilities
from ..context import RunContext, seeded_rng
from ..records import Frame
from ..resources import Resources
from ..stages import CameraDriver, Stage, as_kind
from . import image_ops
from .config import CameraFaultsConfig
from .delivery import FrameDelivery
from .image_faults import Blur, BrightnessStep, ImageFault, PixelNoise
from .overlays import Distractor, Occluder

RNG_STREAM = "camera_faults"  # uvs_core.context.seeded_rng stream: other stages' numbers never shift

# Painting order: objects in front of the target, then the optics, the exposure, the sensor.
IMAGE_FAULTS: tuple[type[ImageFault], ...] = (Distractor, Occluder, Blur, BrightnessStep, PixelNoise)


class FaultInjectingCamera(CameraDriver):
    """Wraps another camera and injects faults into its frames: dropped, frozen and late frames,
    pixel noise, brightness steps, blur, an occluder over dots, a distractor blob. Deterministic
    for a given run seed and sequence of inner frames. `injected` counts the frames each fault
    that is on affected in this run."""

    name = "fault_injecting_camera"  # with_camera_faults's classes name the inner camera instead

    def __init__(self, inner: CameraDriver, faults: CameraFaultsConfig):
        super().__init__()
        self.inner, self.faults = inner, faults
        self._start(seeded_rng(0, RNG_STREAM))

    def start_run(self, context: RunContext) -> None:
        """The inner camera gets the run context as it would unwrapped; the faults draw from
        their own stream of the run's seed."""
        self.inner.start_run(context)
        super().start_run(context)
        self._start(seeded_rng(context.seed, RNG_STREAM))

    def _start(self, rng: np.random.Generator) -> None:
        # one generator per fault, so that turning one fault on never moves another's faults
        names = list(CameraFaultsConfig.model_fields)
        seeds = rng.integers(2**63, size=len(names))
        streams = {name: np.random.default_rng(seed) for name, seed in zip(names, seeds, strict=True)}
        self.delivery = FrameDelivery(self.faults, streams)
        self.image_faults = [cls(getattr(self.faults, cls.name), streams[cls.name])
                             for cls in IMAGE_FAULTS if getattr(self.faults, cls.name).on]
        self.injected: dict[str, int] = dict.fromkeys(self.faults.active, 0)
        self.t_first: float | None = None  # fault times count from the run's first frame
        self.last: Frame | None = None
        self.seq = 0

    def _connect(self, resources: Resources) -> None:
        self.inner.connect(resources)

    def _close(self) -> None:
        self.inner.close()

    def close(self) -> None:
        """Always forwarded: the inner camera may hold resources after a connect that failed
        (its close is safe then), which this wrapper's own state does not show."""
        self._connected = False
        self._close()

    def read(self) -> Frame:
        raw = self.inner.read()
        if self.t_first is None:
            self.t_first = raw.timestamp
        # every image fault decides at every read, whatever is delivered: a dropped or frozen
        # read must not shift the reads another fault hits
        acting = [fault for fault in self.image_faults if fault.acts(raw.timestamp - self.t_first, raw.image)]
        delivery = self.delivery.choose(raw, self.last)
        if delivery.fault is not None:
            self.injected[delivery.fault] += 1
        if delivery.kind != "new":
            assert self.last is not None, "choose() delivers the first read as new"
            if delivery.kind == "repeat":
                return self.last
            image, timestamp = self.last.image, raw.timestamp  # frozen
        else:
            source = delivery.source
            image, timestamp = self._paint(source, source.timestamp - self.t_first, acting), source.timestamp
        self.seq += 1
        self.last = Frame(image=image, timestamp=timestamp, seq=self.seq)
        return self.last

    def _paint(self, source: Frame, t: float, acting: list[ImageFault]) -> np.ndarray:
        """source's image through the image faults `acting` at this read (unchanged, not copied,
        when none); t: source's time, s after the run's first frame."""
        if not acting:
            return source.image
        image = image_ops.to_float(source.image)
        for fault in acting:
            image = fault.paint(image, t)
            self.injected[fault.name] += 1
        return image_ops.to_uint8(image)


def injected_counts(camera: CameraDriver) -> dict[str, int]:
    """Frames affected per camera fault in this run, for the summary ({} without camera faults)."""
    return dict(camera.injected) if isinstance(camera, FaultInjectingCamera) else {}


def with_camera_faults(inner: Stage, faults: CameraFaultsConfig) -> FaultInjectingCamera:
    """`inner` (the pipeline's camera stage) wrapped in a FaultInjectingCamera that has exactly
    inner's capabilities."""
    camera = as_kind(inner, CameraDriver)
    return _wrapper_class(type(camera), _capabilities_of(camera))(camera, faults)


CAPABILITIES: tuple[type, ...] = tuple(
    value for value in vars(capabilities).values()
    if isinstance(value, type) and value is not Protocol and Protocol in value.__mro__)


def _members(protocol: type) -> list[str]:
    names = {*vars(protocol), *getattr(protocol, "__annotations__", {})}
    return sorted(name for name in names if not name.startswith("_"))


def _capabilities_of(camera: CameraDriver) -> tuple[type, ...]:
    missing = object()
    return tuple(protocol for protocol in CAPABILITIES
                 if all(inspect.getattr_static(camera, name, missing) is not missing for name in _members(protocol)))


def _forwarded(name: str) -> property:
    return property(lambda self: getattr(self.inner, name), doc=f"the wrapped camera's {name}")


@functools.lru_cache(maxsize=None)
def _wrapper_class(inner_class: type[CameraDriver], protocols: tuple[type, ...]) -> type[FaultInjectingCamera]:
    # the class body type() gets: forwarding properties, then the class attributes and dunders
    namespace: dict[str, Any] = {name: _forwarded(name) for protocol in protocols for name in _members(protocol)}
    namespace.update(name=f"{inner_class.name}+faults", calibrated=inner_class.calibrated,
                     __doc__=f"{inner_class.name} with faults injected (see FaultInjectingCamera)",
                     __module__=__name__)
    return type(f"FaultInjecting{inner_class.__name__}", (FaultInjectingCamera,), namespace)
