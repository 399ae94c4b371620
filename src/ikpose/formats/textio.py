"""Shared text-file plumbing for the parsers: typed errors, size cap, decoding, line splitting,
ASCII numbers, and the one atomic writer (text or bytes) that never replaces what is not a
regular file."""

from __future__ import annotations

import codecs
import io
import json
import math
import os
import re
import stat
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol, TypeVar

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


#: how deep JSON input may nest ([[[...]]]): the task file needs 4 levels; Python's parser
#: recurses and would fail with a RecursionError at about a thousand
MAX_JSON_DEPTH = 64
#: the most digits a JSON integer may have (a 400-digit one overflows every float)
MAX_JSON_DIGITS = 20


class _JsonRefusal(Exception):
    def __init__(self, token: str, why: str):
        self.token, self.why = token, why


def _json_int(token: str) -> int:
    if len(token.lstrip("-")) > MAX_JSON_DIGITS:
        raise _JsonRefusal(token, f"an integer of {len(token.lstrip('-'))} digits (at most {MAX_JSON_DIGITS})")
    return int(token)


def _json_float(token: str) -> float:
    if len(token) > 60:
        raise _JsonRefusal(token, f"a number literal of {len(token)} characters")
    value = float(token)
    if not math.isfinite(value):
        raise _JsonRefusal(token, "a number too large for a float")
    return value


def _json_constant(token: str):
    raise _JsonRefusal(token, "not a JSON number (JSON has no NaN or Infinity)")


def json_depth(text: str) -> tuple[int, int]:
    """``(depth, index)``: the deepest nesting of ``[``/``{`` in JSON ``text`` (strings skipped)
    and where it is first reached. One pass, no recursion."""
    depth = best = at = 0
    i = 0
    brackets = re.compile(r'["\[\]{}]')
    string_end = re.compile(r'(?:[^"\\]|\\.)*"', re.S)
    while True:
        m = brackets.search(text, i)
        if m is None:
            return best, at
        c, i = m.group(), m.end()
        if c == '"':
            e = string_end.match(text, i)
            if e is None:
                return best, at
            i = e.end()
        elif c in "[{":
            depth += 1
            if depth > best:
                best, at = depth, m.start()
        else:
            depth -= 1


def loads_json(text: str, path, error: type[ParseError], *, max_depth: int = MAX_JSON_DEPTH):
    """Strict JSON from a file's ``text``: ``error`` naming the line for malformed JSON, nesting
    deeper than ``max_depth``, ``NaN``/``Infinity``, an integer over :data:`MAX_JSON_DIGITS`
    digits or a number beyond a float's range (never a RecursionError, ValueError or
    OverflowError)."""
    depth, at = json_depth(text)
    if depth > max_depth:
        raise error(path, text.count("\n", 0, at) + 1, f"JSON nested {depth} deep; at most {max_depth}")
    try:
        return json.loads(text, parse_int=_json_int, parse_float=_json_float, parse_constant=_json_constant)
    except json.JSONDecodeError as exc:
        raise error(path, exc.lineno, f"not valid JSON: {exc.msg}") from None
    except _JsonRefusal as exc:
        k = text.find(exc.token)
        line = text.count("\n", 0, k) + 1 if k >= 0 else None
        shown = exc.token if len(exc.token) <= 24 else exc.token[:20] + "..."
        raise error(path, line, f"{shown}: {exc.why}") from None


def check_regular_file(p: str | os.PathLike, error: type[ParseError], limit: int = MAX_FILE_BYTES) -> int:
    """The size of the regular file ``p``; ``error`` for anything else (a device or a pipe
    would never end) or a file over ``limit`` bytes. A missing file is an ``OSError``."""
    p = Path(p)
    st = p.stat()
    if not stat.S_ISREG(st.st_mode):
        raise error(p, None, "not a regular file")
    if st.st_size > limit:
        raise error(p, None, f"file is {st.st_size} bytes; the limit is {limit} bytes")
    return st.st_size


def read_text(path: str | os.PathLike, error: type[ParseError]) -> str:
    """Read a text file for a parser, raising ``error`` for missing, huge, binary or
    non-regular files (a device or a pipe would never end)."""
    p = Path(path)
    try:
        check_regular_file(p, error)
        with open(p, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)  # the file may grow while we read it
    except OSError as exc:
        raise error(p, None, f"cannot read file: {exc.strerror or exc}") from None
    return decode_text(data, p, error)


class TextConsumer(Protocol):
    """What :func:`feed_text` feeds: ``feed(piece)`` returns True to stop reading."""

    def feed(self, piece: str) -> bool: ...


_Consumer = TypeVar("_Consumer", bound=TextConsumer)


def feed_text(path: str | os.PathLike, error: type[ParseError], make_consumer: Callable[[int], _Consumer], *,
              chunk_bytes: int = 1 << 22) -> tuple[_Consumer, bool]:
    """Hand the text of a file to a consumer piece by piece, without holding the whole file:
    ``consumer = make_consumer(file_size)``, then ``consumer.feed(piece)`` for pieces of about
    ``chunk_bytes`` that end at a line break (the last one may not); ``feed`` returns True to
    stop reading (it has what it needs). Returns ``(consumer, reached_the_end)``.

    The text is what :func:`read_text` would give: UTF-8 (BOM dropped), else the whole file as
    Latin-1 (a fresh consumer is then fed from the start), control bytes refused with their
    line, non-regular and oversized files refused. A consumer that stops early or raises
    after reading only ASCII saw exactly that text whatever the rest holds."""
    p = Path(path)
    try:
        size = check_regular_file(p, error)
        for encoding in ("utf-8", "latin-1"):
            feed = _Feed(p, error, chunk_bytes, encoding)
            consumer = make_consumer(size)
            try:
                done = feed.run(consumer)
            except UnicodeDecodeError:
                continue
            except ParseError:
                if encoding == "utf-8" and feed.non_ascii and not feed.rest_is_utf8():
                    continue
                raise
            if not done and encoding == "utf-8" and feed.non_ascii and not feed.rest_is_utf8():
                continue
            return consumer, done
    except OSError as exc:
        raise error(p, None, f"cannot read file: {exc.strerror or exc}") from None
    raise AssertionError("unreachable: Latin-1 decodes every byte")  # pragma: no cover


class _Feed:
    """One pass of :func:`feed_text` in one encoding."""

    def __init__(self, p: Path, error, chunk_bytes: int, encoding: str):
        self.p, self.error, self.chunk_bytes, self.encoding = p, error, chunk_bytes, encoding
        self.non_ascii = False

    def run(self, consumer: TextConsumer) -> bool:
        """True when the whole file was fed; False when the consumer stopped early."""
        lines_before, total, pending, first = 0, 0, "", True
        dec = codecs.getincrementaldecoder(self.encoding)()
        with open(self.p, "rb") as f:
            while True:
                block = f.read(self.chunk_bytes)
                total += len(block)
                if total > MAX_FILE_BYTES:
                    raise self.error(self.p, None, f"file grew over the limit of {MAX_FILE_BYTES} bytes")
                text = pending + dec.decode(block, final=not block)
                if first:
                    text, first = text.removeprefix("\ufeff"), False
                cut = text.rfind("\n") + 1 if block else len(text)
                piece, pending = text[:cut], text[cut:]
                bad = _first_control_char(piece)
                if bad is not None:
                    line = lines_before + piece.count("\n", 0, bad) + 1
                    raise self.error(
                        self.p, line, f"binary data (control byte 0x{ord(piece[bad]):02x}); not a text file"
                    )
                lines_before += piece.count("\n")
                self.non_ascii = self.non_ascii or not piece.isascii()
                if piece and consumer.feed(piece):
                    return False
                if not block:
                    return True

    def rest_is_utf8(self) -> bool:
        """Whether the whole file decodes as UTF-8 (read again, without keeping it)."""
        dec = codecs.getincrementaldecoder("utf-8")()
        try:
            with open(self.p, "rb") as f:
                for block in iter(lambda: f.read(self.chunk_bytes), b""):
                    dec.decode(block)
            dec.decode(b"", final=True)
        except UnicodeDecodeError:
            return False
        return True


def decode_text(data: bytes, path: str | os.PathLike, error: type[ParseError]) -> str:
    """Bytes -> str; UTF-8 (a leading byte-order mark dropped), else Latin-1. Rejects NUL and
    other control bytes (binary data)."""
    if len(data) > MAX_FILE_BYTES:
        raise error(path, None, f"input is {len(data)} bytes; the limit is {MAX_FILE_BYTES} bytes")
    try:
        text = data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    check_text(text, path, error)
    return text


def check_text(text: str, path, error: type[ParseError]) -> None:
    """``error`` naming the line of the first control character (binary data) in ``text``."""
    bad = _first_control_char(text)
    if bad is not None:
        line = text.count("\n", 0, bad) + 1
        raise error(path, line, f"binary data (control byte 0x{ord(text[bad]):02x}); not a text file")


def split_lines(text: str) -> list[str]:
    """The lines of ``text`` as an editor numbers them: split at ``\\n`` only (a ``\\r`` before
    it dropped). ``str.splitlines`` also splits at ``\\x0b``, ``\\x0c``, ``\\x85``, ``\\u2028``...,
    which would put reported line numbers out of step with the file; those stay inside a line
    (whitespace between tokens). A BOM at the start is dropped."""
    lines = text.removeprefix("\ufeff").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


_CONTROL = re.compile(r"[\x00-\x08\x0e-\x1f\x7f]")


def _first_control_char(text: str) -> int | None:
    m = _CONTROL.search(text)
    return m.start() if m else None


#: a number as files write it: ASCII digits, optional sign, point and exponent. ``float()``
#: also takes ``1_000``, ``nan``, Arabic-Indic or full-width digits; files do not.
ASCII_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
ASCII_INTEGER = re.compile(r"[+-]?[0-9]+")
_NON_FINITE = re.compile(r"[+-]?(?:inf|infinity|nan)", re.IGNORECASE)


def parse_float(token: str, path, line: int, error: type[ParseError], what: str, *, allow_inf: bool = False) -> float:
    """A finite float written in ASCII (or +-inf when ``allow_inf``), else ``error`` naming ``what``."""
    t = token.lower()
    if allow_inf and t in ("inf", "+inf", "infinity", "+infinity"):
        return math.inf
    if allow_inf and t in ("-inf", "-infinity"):
        return -math.inf
    if _NON_FINITE.fullmatch(token):
        raise error(path, line, f"{what}: {token[:40]!r} is not a finite number")
    if not ASCII_NUMBER.fullmatch(token):
        raise error(path, line, f"{what}: {token[:40]!r} is not a number")
    value = float(token)
    if not math.isfinite(value):
        raise error(path, line, f"{what}: {token[:40]!r} is not a finite number")
    return value


def parse_int(token: str, path, line: int, error: type[ParseError], what: str) -> int:
    """An integer written in ASCII digits (``12``, ``-3``), else ``error`` naming ``what``."""
    if not ASCII_INTEGER.fullmatch(token):
        raise error(path, line, f"{what}: {token[:40]!r} is not an integer")
    return int(token)


#: temporary files of ours untouched for this long are leftovers of a killed run: the next
#: write to the same target removes them
STALE_SECONDS = 60.0


#: the longest file name (one path component) Linux file systems take, in bytes
MAX_NAME_BYTES = 255


def replaceable_target(path: str | os.PathLike, error: type[Exception] = WriteError) -> Path:
    """Where a write to ``path`` goes under the output policy (docs/reliability.md): ``path``
    itself, or for a symlink the file it points to (the link stays). ``error`` (a
    :class:`~ikpose.errors.WriteError` by default) for a name over :data:`MAX_NAME_BYTES`
    bytes, a symlink loop, and when the target exists and is not a regular file (a device
    such as ``/dev/null``, a fifo, a socket, a directory: renaming a new file over it would
    destroy it) or is read-only (its owner took away the write permission)."""
    p = Path(path)
    check_name_length(p, error)
    try:
        target = Path(os.path.realpath(p, strict=False)) if p.is_symlink() else p
        st = target.stat()
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise error(f"cannot write {p}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = _file_kind(st.st_mode)
        shown = f"{p} ({kind} {target})" if target != p else f"{p} ({kind})"
        raise error(f"cannot write {shown}: it exists and is not a regular file; ikpose replaces only regular files")
    if not st.st_mode & stat.S_IWUSR or not os.access(target, os.W_OK):
        raise error(f"cannot write {p}: the file is read-only; ikpose does not replace read-only files "
                    "(make it writable or choose another name)")
    return target


def check_name_length(path: str | os.PathLike, error: type[Exception] = WriteError) -> None:
    """``error`` when a component of ``path`` is longer than :data:`MAX_NAME_BYTES` bytes
    (the file system would refuse it with "File name too long")."""
    for part in Path(path).parts:
        n = len(os.fsencode(part))
        if n > MAX_NAME_BYTES:
            shown = part[:40] + "..." if len(part) > 40 else part
            raise error(f"cannot write {shown!r}: the name is {n} bytes; file names are at most {MAX_NAME_BYTES}")


def check_output(path: str | os.PathLike, inputs=(), *, option: str = "--out", folder: bool = False,
                 error: type[Exception] = WriteError) -> Path:
    """Check an output path before any work (the output policy, docs/reliability.md): the
    checks of :func:`replaceable_target` (for a file; a ``folder`` output only its name and
    symlink loops), and never one of ``inputs`` (paths read by the same command), compared
    by device and inode so that another spelling, a hard link or a symlink are caught.
    Returns where the output goes."""
    p = Path(path)
    check_name_length(p, error)
    try:
        out_st = os.stat(p)
    except OSError:
        pass  # not there yet (it cannot be an input), or a symlink loop (refused below)
    else:
        for inp in inputs:
            try:
                in_st = os.stat(inp)
            except OSError:
                continue
            if (in_st.st_dev, in_st.st_ino) == (out_st.st_dev, out_st.st_ino):
                raise error(f"{option} {p} is the input {inp}: ikpose does not write over a file it reads "
                            "(choose another output name)")
    return p if folder else replaceable_target(p, error)


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a fifo"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def remove_stale(folder: Path, pattern: re.Pattern, *, older_than: float = STALE_SECONDS) -> list[Path]:
    """Remove the regular files in ``folder`` whose whole name matches ``pattern`` (our own
    temporary-file names) and that nothing has written to for ``older_than`` seconds: what
    a killed run left. Symlinks and anything else are left alone; errors are ignored."""
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if not pattern.fullmatch(e.name):
            continue
        try:
            st = e.stat(follow_symlinks=False)
            if stat.S_ISREG(st.st_mode) and now - st.st_mtime > older_than:
                os.unlink(e.path)
                removed.append(Path(e.path))
        except OSError:
            pass
    return removed


def _temp_prefix(name: str) -> str:
    """``.NAME.``: the start of a temporary file's name for a target called ``name``, the name
    cut to 200 bytes so that the temporary's name fits in :data:`MAX_NAME_BYTES`."""
    return f".{cut_name(name)}."


def _temp_pattern(name: str) -> re.Pattern:
    """The names :func:`atomic_write` gives its temporary files for a target called ``name``."""
    return re.compile(re.escape(_temp_prefix(name)) + r"[a-z0-9_]{8}\.tmp")


def atomic_write(path: str | os.PathLike, write: Callable[[io.BufferedWriter], object], *, fsync: bool = True) -> None:
    """Call ``write(f)`` on a binary file beside ``path``, flush (and fsync), then rename it over
    ``path``: readers see the old file or the new one, never half of one, and a failure (a
    full disk, a read-only folder) leaves no temporary file. A new file gets the usual
    permissions (``0666`` less the umask), not the temporary file's 0600. Raises
    :class:`~ikpose.errors.WriteError`, also when ``path`` exists and is not a regular file
    or is read-only, or its name is too long (see :func:`replaceable_target`); an existing
    file keeps its permissions. Temporary files of an earlier, killed write to the same
    target older than :data:`STALE_SECONDS` are removed."""
    p = Path(path)
    target = replaceable_target(p)
    try:
        _write_replace(target, write, fsync)
    except OSError as exc:
        raise WriteError(f"cannot write {p}: {exc.strerror or exc}") from None


def atomic_write_text(path: str | os.PathLike, text: str, *, fsync: bool = True) -> None:
    """:func:`atomic_write` of ``text`` as UTF-8 with ``\\n`` line ends."""
    atomic_write(path, lambda f: f.write(text.encode("utf-8")), fsync=fsync)


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = True) -> None:
    """:func:`atomic_write` of ``data``."""
    atomic_write(path, lambda f: f.write(data), fsync=fsync)


_swept: set[tuple[str, str]] = set()  # (folder, name): leftovers looked for once per process


def _write_replace(p: Path, write: Callable[[io.BufferedWriter], object], fsync: bool) -> None:
    folder = p.parent if str(p.parent) else Path(".")
    if (str(folder), p.name) not in _swept:
        _swept.add((str(folder), p.name))
        remove_stale(folder, _temp_pattern(p.name))
    fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(p.name), suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        replace_file(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def kept_mode(target: str | os.PathLike) -> int:
    """The permissions a write to ``target`` gives: an existing file's own, else
    :data:`NEW_FILE_MODE`."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        return NEW_FILE_MODE


def cut_name(name: str, limit: int = 200) -> str:
    """``name`` cut to at most ``limit`` bytes (UTF-8, whole characters): room for the parts a
    temporary file's name adds."""
    data = os.fsencode(name)
    return name if len(data) <= limit else data[:limit].decode("utf-8", "ignore")


def replace_file(tmp: str | os.PathLike, target: str | os.PathLike) -> None:
    """The last step of every write: give the finished temporary file ``tmp`` the target's
    permissions (an existing file keeps its mode; a new one gets :data:`NEW_FILE_MODE`), check
    the target again (it may have become a fifo or a device meanwhile) and rename ``tmp`` over
    it. ``target`` is what :func:`replaceable_target` returned (a symlink already followed)."""
    os.chmod(tmp, kept_mode(target))
    replaceable_target(target)
    os.replace(tmp, target)


def _folder_target(path: str | os.PathLike) -> Path:
    p = Path(path)
    check_name_length(p)
    return Path(os.path.realpath(p))  # a symlink to a folder: the folder it points to; "." has a name


def check_folder(path: str | os.PathLike, ours: re.Pattern) -> Path:
    """Where :func:`write_folder` would put a folder of outputs, checked before any work:
    :class:`~ikpose.errors.WriteError` when it exists and is not a folder, or holds anything
    but files whose names match ``ours`` (an earlier run's outputs: a folder of the user's is
    never replaced), or its parent folder is missing."""
    target = _folder_target(path)
    if not target.parent.is_dir():
        raise WriteError(f"cannot write {path}: folder {target.parent} does not exist")
    try:
        entries = list(os.scandir(target))
    except FileNotFoundError:
        return target
    except NotADirectoryError:
        raise WriteError(f"cannot write {path}: it exists and is not a folder") from None
    except OSError as exc:
        raise WriteError(f"cannot write {path}: {exc.strerror or exc}") from None
    for e in entries:
        if ours.fullmatch(e.name) and not e.is_file(follow_symlinks=False):
            raise WriteError(f"cannot write {Path(path) / e.name}: it exists and is not a regular file; ikpose "
                             "replaces only regular files")
    foreign = [e.name for e in entries if not ours.fullmatch(e.name)]
    if foreign:
        n = len(foreign)
        raise WriteError(f"cannot write {path}: the folder holds {n} file{'s' if n > 1 else ''} this command "
                         f"did not write (e.g. {foreign[0][:60]!r}); ikpose replaces only a folder it wrote "
                         "(choose a new or empty folder)")
    return target


def write_folder(path: str | os.PathLike, write: Callable[[Path], None], ours: re.Pattern) -> Path:
    """Write a folder of outputs whole, then swap it in (the output policy for folders):
    ``write(tmp)`` fills a fresh folder beside ``path``; then, holding a lock on the parent
    folder (two runs take turns), the old folder (checked by :func:`check_folder`) is renamed
    aside, the new one renamed to ``path`` and the old removed. Readers see one run's folder,
    never a mix of two runs; a failed or killed run leaves the old folder as it was (a killed
    run's partial folder is swept by the next run after :data:`STALE_SECONDS`)."""
    import fcntl
    import shutil

    target = check_folder(path, ours)
    parent, stem = target.parent, f".{cut_name(target.name)}."
    partial = re.compile(re.escape(stem) + r"[a-z0-9_]{8}\.(?:partial|old)")
    now = time.time()
    for e in os.scandir(parent):
        try:
            stale = e.is_dir(follow_symlinks=False) and now - e.stat().st_mtime > STALE_SECONDS
            if stale and partial.fullmatch(e.name):
                shutil.rmtree(e.path, ignore_errors=True)
        except OSError:
            pass
    try:
        tmp = Path(tempfile.mkdtemp(prefix=stem, suffix=".partial", dir=parent))
        os.chmod(tmp, 0o777 & ~_read_umask())
    except OSError as exc:
        raise WriteError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        write(tmp)
        fd = os.open(parent, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            check_folder(path, ours)
            old = None
            if target.exists():
                old = Path(tempfile.mkdtemp(prefix=stem, suffix=".old", dir=parent))
                os.rename(target, old / "x")
            os.rename(tmp, target)
        finally:
            os.close(fd)  # releases the lock
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        raise WriteError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return target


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
