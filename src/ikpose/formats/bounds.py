"""The range of lengths and positions ikpose accepts from a file.

Real skeletons are in metres, centimetres or inches (a CMU skeleton is about 30 raw units
tall, 1.7 m) and motion-capture roots stay on a stage some metres wide. Far beyond that the
arithmetic goes wrong without a word: forward kinematics adds lengths, a Jacobian multiplies
them, the damped solvers square the skeleton's height and square again, so a bone of 1e51
overflows a float and one of 1e154 leaves the SVD nothing to converge on. Such files are
refused when they are read, with the reason, instead of failing in a drag.

``MAX_COORDINATE`` bounds, in the file's raw units: every bone length, every component of the
root's position, every translation value of a motion (the root's, a bone's ``tx ty tz l``),
the sum of all bone lengths (the farthest any point can be from the root), and every angle
value of a motion (degrees or radians). No real file comes within many orders of magnitude
of it. ``MIN_EXTENT`` is the smallest non-zero sum of bone lengths: below it the tolerances,
which are relative to the skeleton's size, fall under the resolution of the positions.
"""

from __future__ import annotations

MAX_COORDINATE = 1e9
MIN_EXTENT = 1e-9


def out_of_range(value: float, limit: float = MAX_COORDINATE) -> bool:
    """True when ``|value|`` exceeds ``limit`` (or is not a number)."""
    return not -limit <= value <= limit


def range_message(what: str, value: float, limit: float = MAX_COORDINATE) -> str:
    """The reason given for a value past ``limit``."""
    return f"{what} {value:g} is out of range: |value| must be at most {limit:g} (see the README's bounds)"
