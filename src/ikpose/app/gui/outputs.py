"""What the running app writes besides recordings: the ``--state-out`` file and pictures of
the window. A write that fails (a full disk, a removed folder, a device or a pipe at the
path) is reported in the window's banner once and the app carries on."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ikpose.app.state import AppState
from ikpose.app.statefile import state_dict, write_atomic
from ikpose.errors import IkposeError
from ikpose.formats.textio import atomic_write


class StateFileWriter:
    """Writes ``--state-out`` when the app's signature changes (at most 30 times a second),
    twice a second as a heartbeat, and when forced (on exit). ``error``: why the last write
    failed, or None."""

    def __init__(self, path: str | None):
        self.path = path
        self.error: str | None = None
        self._reported: str | None = None
        self._written_sig = None
        self._last_write = 0.0

    def maybe_write(self, state: AppState, signature, frame_count: int, now: float, force: bool = False,
                    ui_fields: dict | None = None) -> None:
        """``ui_fields`` go into the file as its ``ui`` object (the panels' own fields)."""
        if not self.path:
            return
        if not force:
            if now - self._last_write < 1 / 30:
                return
            if signature == self._written_sig and now - self._last_write < 0.5:
                return
        self._last_write = now
        try:
            data = state_dict(state, frame_count=frame_count)
            if ui_fields is not None:
                data["ui"] = ui_fields
            write_atomic(self.path, data)
        except IkposeError as exc:  # say so once, keep running, try again at the next change or heartbeat
            self.error = f"state file: {exc}"
            if self.error != self._reported:
                state.error(self.error, time.time())
                self._reported = self.error
            return
        self.error = self._reported = None
        self._written_sig = signature


def save_picture(frame: np.ndarray, path: str) -> None:
    """``frame (h, w, 3)`` uint8 to ``path`` (format by suffix, PNG if unknown), atomically;
    :class:`~ikpose.errors.WriteError` when it cannot be written."""
    from PIL import Image

    fmt = Image.registered_extensions().get(Path(path).suffix.lower(), "PNG")
    atomic_write(path, lambda f: Image.fromarray(frame).save(f, format=fmt))
