"""Objects shared by the stages of one pipeline run (e.g. one simulated world that provides both
the arm and the camera). Drivers look them up by key; the first one to need a resource creates it.
"""

from __future__ import annotations

from typing import Any, Callable


class Resources:
    def __init__(self):
        self._items: dict[str, Any] = {}
        self._closers: list[Callable[[], None]] = []

    def get(self, key: str) -> Any | None:
        return self._items.get(key)

    def get_or_create(self, key: str, factory: Callable[[], Any], close: Callable[[Any], None] | None = None) -> Any:
        if key not in self._items:
            item = factory()
            self._items[key] = item
            if close is not None:
                self._closers.append(lambda: close(item))
        return self._items[key]

    def close(self) -> None:
        """Release created resources, last created first."""
        while self._closers:
            self._closers.pop()()
        self._items.clear()
