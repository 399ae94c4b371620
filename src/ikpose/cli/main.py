"""The ``ikpose`` command. Each sub-command lives in ``ikpose.cli.<name>`` and provides
``add_arguments(parser)`` and ``run(args) -> int``; bad input exits with status 2 and a
one-line message on stderr (file, line and reason for malformed files), never a traceback.
With no sub-command, ``ikpose`` opens the GUI on the bundled skeleton.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys

from ikpose.errors import IkposeError, escape_controls, printable

#: sub-command name -> (module under ikpose.cli, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "gui": ("gui", "open the interactive posing app (the default)"),
    "info": ("info", "print a skeleton's bone tree, dofs, limits and units, or summarise an animation"),
    "fk": ("fk", "forward kinematics: world positions of every bone"),
    "solve": ("solve", "solve inverse kinematics for a target, headless"),
    "render": ("render", "render a solve or a motion to video, offscreen"),
    "screenshot": ("screenshot", "render one frame to a PNG, offscreen"),
    "compare": ("compare", "write a report comparing every IK solver"),
    "bake": ("bake", "bake an animation file (keys, layers, plants) to AMC or BVH"),
    "export": ("export", "write a skeleton and its motion or pose as BVH, or a Blender rig (.blend)"),
    "clean": ("clean", "remove foot skate from a clip, or from every clip of a folder"),
}


#: what argparse must read as a negative number, not an option: ``--target -1e1 5 -2.5e-3``
NEGATIVE_NUMBER = re.compile(r"^-(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$")


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (exit status 2), pointing at
    ``--help`` instead of printing the whole usage."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {printable(message)} (see {self.prog} --help)\n")


class SafeText:
    """A text stream that writes through to ``stream`` with the characters a terminal acts on
    escaped (:func:`~ikpose.errors.escape_controls`): what a command prints on stdout (bone
    names in ``info``, ``solve``) cannot set colours or the window title."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text: str) -> int:
        self.stream.write(escape_controls(text))
        return len(text)

    def __getattr__(self, name):  # flush, fileno, isatty, buffer, encoding ...
        return getattr(self.stream, name)


def _load(name: str):
    return importlib.import_module(f"ikpose.cli.{COMMANDS[name][0]}")


def build_parser(available: dict[str, object]) -> argparse.ArgumentParser:
    parser = OneLineParser(prog="ikpose", description="Pose Acclaim ASF/AMC skeletons with inverse kinematics.")
    from ikpose import __version__

    parser.add_argument("--version", action="version", version=f"ikpose {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_, help_line) in COMMANDS.items():
        p = sub.add_parser(name, help=help_line, description=help_line)
        p._negative_number_matcher = NEGATIVE_NUMBER  # argparse's own takes -10 and -.5 but not -1e1
        module = available.get(name)
        if module is not None:
            module.add_arguments(p)
    return parser


def _available(names=None) -> dict[str, object]:
    """The modules of the sub-commands ``names`` (default every one): a command loads only its own."""
    return {name: _load(name) for name in (COMMANDS if names is None else names)}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version")):
        argv = ["gui"] + argv
    available = _available([argv[0]] if argv[0] in COMMANDS else [])  # the listing needs no module
    parser = build_parser(available)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    stdout = sys.stdout
    sys.stdout = SafeText(stdout)  # names from files reach the terminal escaped
    try:
        rc = int(available[args.command].run(args) or 0)
        for w in getattr(args, "warnings", ()):
            print(f"ikpose {args.command}: warning: {printable(w)}", file=sys.stderr)
        return rc
    except IkposeError as exc:
        print(f"ikpose {args.command}: error: {printable(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print(f"ikpose {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        if isinstance(sys.stdout, SafeText):
            sys.stdout = stdout


if __name__ == "__main__":
    raise SystemExit(main())
