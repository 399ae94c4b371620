"""Every error type ikpose raises, in one place (imports nothing but the stdlib).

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


class IkposeError(ValueError):
    """Bad input from a user: a malformed file, an unknown bone, an impossible setting.

    The message is meant for the user and names what was wrong and where.
    """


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
