"""Undo / redo stack of app snapshots (pure Python, no GL).

Callers push the state *before* a change (one entry per drag, slider edit, pin, reset,
load); :meth:`UndoStack.undo` takes the current state and returns the one to restore.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class Snapshot:
    """Everything an undo step restores. ``handles`` is a tuple of
    :class:`ikpose.posing.Handle` (immutable); ``posing`` (preferred angles, stiffness,
    posture weight); the skeleton objects are immutable and shared, poses are copied."""

    skeleton: Any
    skeleton_path: str
    motion: Any
    motion_path: str | None
    frame: int | None
    start_pose: Any
    pose: Any
    handles: tuple
    effector: str | None
    label: str = ""
    posing: tuple = ()
    timeline: Any = None  # (Animation, frame, path) of the app's timeline, or None

@dataclass
class UndoStack(Generic[T]):
    """Linear history with a redo branch that a new push discards."""

    limit: int = 200
    _undo: list = field(default_factory=list)
    _redo: list = field(default_factory=list)

    def push(self, before: T) -> None:
        """Record ``before`` (the state just before a change); clears the redo list."""
        self._undo.append(before)
        if len(self._undo) > self.limit:
            del self._undo[0]
        self._redo.clear()

    def undo(self, current: T) -> T | None:
        """The state to restore (None if nothing to undo); ``current`` goes to redo."""
        if not self._undo:
            return None
        self._redo.append(current)
        return self._undo.pop()

    def redo(self, current: T) -> T | None:
        if not self._redo:
            return None
        self._undo.append(current)
        return self._redo.pop()

    def drop_last(self) -> T | None:
        """Forget the newest undo entry (a change that turned out to be a no-op)."""
        return self._undo.pop() if self._undo else None

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    @property
    def redo_count(self) -> int:
        return len(self._redo)

    def __len__(self) -> int:
        return len(self._undo)

    def labels(self) -> list[str]:
        return [getattr(s, "label", "") for s in self._undo]

    def clear(self) -> None:
        self._undo.clear()
        self._redo.clear()
