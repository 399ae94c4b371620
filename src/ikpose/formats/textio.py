"""Shared text-file plumbing for the parsers: typed errors, size cap, decoding, atomic writes."""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tempfile
from pathlib import Path

from ikpose.errors import ParseError, UsageError, WriteError

#: Files larger than this are rejected before reading (a 10,000-bone ASF is ~2 MB; the
#: longest CMU AMC trials are ~20 MB).
MAX_FILE_BYTES = 256 * 1024 * 1024


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: mode of the files ikpose writes: 0666 less the umask (read once: os.umask is process-wide
#: and not thread-safe to poke), not a temporary file's 0600
NEW_FILE_MODE = 0o666 & ~_read_umask()


def json_dumps(obj) -> str:
    """Strict JSON (no ``NaN``/``Infinity``, which JSON has not): non-finite numbers become
    ``null``; numpy scalars and arrays become numbers and lists."""
    return json.dumps(_json_safe(obj), separators=(",", ":"), allow_nan=False)


def _json_safe(obj):
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return _json_safe(obj.tolist())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj


def read_text(path: str | os.PathLike, error: type[ParseError]) -> str:
    """Read a text file for a parser, raising ``error`` for missing, huge, binary or
    non-regular files (a device or a pipe would never end)."""
    p = Path(path)
    try:
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):
            raise error(p, None, "not a regular file")
        if st.st_size > MAX_FILE_BYTES:
            raise error(p, None, f"file is {st.st_size} bytes; the limit is {MAX_FILE_BYTES} bytes")
        with open(p, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)  # the file may grow while we read it
    except OSError as exc:
        raise error(p, None, f"cannot read file: {exc.strerror or exc}") from None
    return decode_text(data, p, error)


def decode_text(data: bytes, path: str | os.PathLike, error: type[ParseError]) -> str:
    """Bytes -> str; UTF-8, else Latin-1. Rejects NUL and other control bytes (binary data)."""
    if len(data) > MAX_FILE_BYTES:
        raise error(path, None, f"input is {len(data)} bytes; the limit is {MAX_FILE_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    bad = _first_control_char(text)
    if bad is not None:
        line = text.count("\n", 0, bad) + 1
        raise error(path, line, f"binary data (control byte 0x{ord(text[bad]):02x}); not a text file")
    return text


_CONTROL = re.compile(r"[\x00-\x08\x0e-\x1f\x7f]")


def _first_control_char(text: str) -> int | None:
    m = _CONTROL.search(text)
    return m.start() if m else None


def parse_float(token: str, path, line: int, error: type[ParseError], what: str, *, allow_inf: bool = False) -> float:
    """A finite float (or +-inf when ``allow_inf``), else ``error`` naming ``what``."""
    t = token.lower()
    if allow_inf and t in ("inf", "+inf", "infinity", "+infinity"):
        return math.inf
    if allow_inf and t in ("-inf", "-infinity"):
        return -math.inf
    try:
        value = float(token)
    except ValueError:
        raise error(path, line, f"{what}: {token!r} is not a number") from None
    if not math.isfinite(value):
        raise error(path, line, f"{what}: {token!r} is not a finite number")
    return value


def atomic_write_text(path: str | os.PathLike, text: str, *, fsync: bool = True) -> None:
    """Write ``text`` to a temporary file beside ``path``, flush (and fsync), then rename it
    over ``path``: readers see the old file or the new one, never half of one. The file
    gets the usual permissions (``0666`` less the umask), not the temporary file's 0600."""
    p = Path(path)
    try:
        _write_replace(p, text, fsync)
    except OSError as exc:
        raise WriteError(f"cannot write {p}: {exc.strerror or exc}") from None


def _write_replace(p: Path, text: str, fsync: bool) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.chmod(tmp, NEW_FILE_MODE)
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def parse_size(text: str, *, what: str = "size", low: int = 16, high: int = 8192) -> tuple[int, int]:
    """``"1280x720"`` -> ``(1280, 720)``; :class:`~ikpose.errors.UsageError` naming ``what``
    unless both numbers are integers in ``low..high``."""
    try:
        w, h = (int(v) for v in str(text).strip().lower().split("x"))
    except ValueError:
        raise UsageError(f"{what} must look like 1280x720, not {text!r}") from None
    if not (low <= w <= high and low <= h <= high):
        raise UsageError(f"{what} must be between {low}x{low} and {high}x{high}, not {text!r}")
    return w, h
