"""Every error type ikpose raises, in one place (imports nothing but the stdlib), and the one
formatting of the messages shown to a user (:func:`printable`).

Two families:

- :class:`IkposeError` (a ``ValueError``): bad input from a user, a malformed file, an
  unknown bone, an impossible setting, an output that cannot be written. The message is
  meant for the user and names what was wrong and where; the CLI prints it on one line and
  exits with status 2, the GUI shows it in its banner.
- :class:`RenderError`, :class:`WindowError` (``RuntimeError``): the machine cannot do
  what was asked (no OpenGL, no display). Not the user's input.
"""

from __future__ import annotations

import os
import re

#: characters a terminal may act on: C0 controls but tab (newline too in a message), DEL, the
#: C1 controls (0x9b is CSI on some terminals), the bidirectional overrides that reorder text
_UNSAFE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
_UNSAFE_OR_NEWLINE = re.compile("[\x00-\x08\x0a-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
#: a run of more than this many characters without a space (a bone name of 100 MB) is cut
LONG_WORD = 120
_LONG_WORD = re.compile(rf"\S{{{LONG_WORD + 1},}}")
#: the longest message, in characters
MAX_MESSAGE = 2000


def _escape(m: re.Match) -> str:
    c = ord(m.group())
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def escape_controls(text: str, *, newlines: bool = False) -> str:
    """``text`` with every character a terminal would act on written as ``\\xNN`` /
    ``\\uNNNN`` (colour, cursor and window-title sequences never reach the terminal);
    ``newlines=True`` escapes line breaks too."""
    return (_UNSAFE_OR_NEWLINE if newlines else _UNSAFE).sub(_escape, text)


def _cut(m: re.Match) -> str:
    w = m.group()
    return f"{w[:80]}...[{len(w)} characters]...{w[-20:]}"


def cut_long(text: str) -> str:
    """``text`` with each run of more than :data:`LONG_WORD` non-space characters cut to its
    start and end with its length between (``aaaa...[100000000 characters]...zz``)."""
    return text if len(text) <= LONG_WORD else _LONG_WORD.sub(_cut, text)


def printable(text: str, limit: int = MAX_MESSAGE) -> str:
    """THE formatting of every message ikpose shows (errors, warnings, the GUI's banner): one
    line, control characters and line breaks escaped (:func:`escape_controls`), long names cut
    (:func:`cut_long`), at most ``limit`` characters."""
    text = escape_controls(cut_long(str(text)), newlines=True)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def why(exc: BaseException) -> str:
    """The reason an error gives, for a message that names the path itself: an OSError's
    ``strerror`` ("No such file or directory", not "[Errno 2] No such file ...: 'path'")."""
    return (exc.strerror if isinstance(exc, OSError) else None) or str(exc)


class IkposeError(ValueError):
    """Bad input from a user: a malformed file, an unknown bone, an impossible setting.

    The message is meant for the user and names what was wrong and where; it is made
    :func:`printable` once, here (escaped controls, long names cut), wherever it is shown.
    """

    def __init__(self, *args):
        if args and isinstance(args[0], str):
            args = (printable(args[0]),) + args[1:]
        super().__init__(*args)


# -- files -------------------------------------------------------------------------------
class ParseError(IkposeError):
    """A malformed input file. ``str()`` reads ``path:line: message``; attributes ``path``,
    ``line`` (1-based, or None when the whole file is at fault) and ``message``."""

    def __init__(self, path: str | os.PathLike, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")

    def __reduce__(self):  # picklable despite the custom __init__
        return (type(self), (self.path, self.line, self.message))


class AsfError(ParseError):
    """Malformed ASF input. Attributes ``path``, ``line`` (1-based or None), ``message``."""


class AmcError(ParseError):
    """Malformed AMC input, or one that does not fit the skeleton. ``path:line: message``."""


class BvhError(ParseError):
    """A malformed BVH file.  ``str()`` is ``path:line: message``."""


class TaskFileError(ParseError):
    """A malformed task (handles) file.  ``str()`` is ``path:line: message``."""


class ArgumentError(IkposeError, TypeError):
    """A public function given an argument of the wrong type (two arguments swapped, a pose
    where a skeleton goes). Also a ``TypeError``."""


def check_argument(value, kinds: type | tuple, call: str, name: str, expected: str) -> None:
    """:class:`ArgumentError` unless ``value`` is one of ``kinds``: ``call`` is the function's
    signature as the message shows it (``"load_motion(path, skeleton)"``), ``name`` the
    argument, ``expected`` what it should be in words."""
    if isinstance(value, kinds) and not isinstance(value, bool):
        return
    got = type(value).__name__
    raise ArgumentError(f"{call}: {name} must be {expected}, not {'None' if value is None else 'a ' + got}"
                        + (" (are the arguments in the right order?)" if _looks_swapped(value) else ""))


def _looks_swapped(value) -> bool:
    """Whether ``value`` is one of the things another argument of a public function takes."""
    return type(value).__name__ in ("Skeleton", "Pose", "Motion", "BvhMotion", "Task", "str", "PosixPath",
                                    "WindowsPath", "IKProblem", "IKSettings")


class AnimationFileError(ParseError):
    """A malformed animation file (:mod:`ikpose.anim.animfile`). ``str()`` is ``path:line: message``;
    the message names the field (``keys[2].frame: ...``)."""


class WriteError(IkposeError):
    """A file could not be written (bad folder, no permission, disk full, not a regular file)."""


# -- the model ---------------------------------------------------------------------------
class SkeletonError(IkposeError):
    """Bad use of a skeleton: unknown bone name, wrong array shapes."""


class MirrorError(SkeletonError):
    """A skeleton with nothing to mirror: no bone names pair up left and right and no two
    bones mirror each other in the rest pose."""


class AnimationError(IkposeError):
    """A bad animation (:mod:`ikpose.anim`): an unknown bone, a frame outside the range, two keys
    on one frame, overlapping constraints on one bone. The message names the field."""


class IKInputError(IkposeError):
    """Bad input to a solve: unknown bone, NaN/inf target or weight, empty chain, bad settings."""


# -- outputs and the command line --------------------------------------------------------
class RecordError(IkposeError):
    """A recording could not be started, fed or finished.  The message names the path.

    A subclass of :class:`IkposeError`, so the CLI reports it like other user errors.
    """


class UsageError(IkposeError):
    """A command-line argument that cannot be honoured (exit status 2)."""


# -- the machine -------------------------------------------------------------------------
class RenderError(RuntimeError):
    """OpenGL could not be set up."""


class WindowError(RuntimeError):
    """The app's window could not be opened (no display, no OpenGL 3.3)."""
