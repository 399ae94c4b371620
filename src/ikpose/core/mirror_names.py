"""Left/right from bone names: the naming rules that pair a bone with its mirror (numpy free).

A *rule* finds a side tag in a name and swaps it for the other side's; a bone is paired by a
rule only when the swapped name exists in the file and the pairing is one-to-one. The rules,
all case-insensitive except the last:

* ``left/right``: the word ``left`` or ``right`` where it starts a word (at the start, after a
  non-letter, or capitalised: ``LeftArm``, ``mixamorig:LeftHand``, ``upperarm_left``,
  ``HandRight``) or ends the name (``handleft``); not inside one (``cleftx``);
* ``L/R token``: a lone ``l``/``r`` between separators (``_ . - space`` and the name's ends):
  ``hand_L``, ``thigh.R``, ``foot_l``, ``L_hand``, ``Bip01 L Thigh``, ``hand.L.001``;
* ``l/r prefix``: a glued first letter, at the start or after a namespace (``: | > /``), whose
  partner exists: CMU's ``lhumerus``/``rhumerus``, a BVH connector ``root>lfemur``;
* ``L/R suffix``: a glued capital last letter after a lower-case one (``ArmL``/``ArmR``).

:func:`pair_by_name` picks the rule that pairs the most bones of the file (ties go to the
order above); :func:`name_side` says which side one name is on.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_SEP = r"[_.\-\s]"
_NS = r"[:|>/]"

#: (label, pattern with the side tag as group "s", whether the tag alone says the side)
RULES: tuple[tuple[str, re.Pattern, bool], ...] = (
    ("left/right", re.compile(r"(?:^|(?<=[^A-Za-z])|(?<=[a-z])(?=[LR])|(?=(?i:left|right)$))"
                              r"(?P<s>(?i:left|right))"), True),
    ("L/R token", re.compile(rf"(?:^|(?<={_SEP})|(?<={_NS}))(?P<s>(?i:[lr]))(?=$|{_SEP})"), True),
    ("l/r prefix", re.compile(rf"(?:^|(?<={_NS}))(?P<s>(?i:[lr]))(?=[A-Za-z0-9])"), False),
    ("L/R suffix", re.compile(r"(?<=[a-z])(?P<s>[LR])$"), False),
)
_SWAP = {"l": "r", "r": "l", "left": "right", "right": "left"}


def _swap_tag(tag: str) -> str:
    """The other side's tag in the same case pattern: ``L`` -> ``R``, ``Left`` -> ``Right``."""
    other = _SWAP[tag.lower()]
    if tag.isupper():
        return other.upper()
    if tag[0].isupper():
        return other.capitalize()
    return other


def _tag_side(tag: str) -> str:
    return "left" if tag.lower().startswith("l") else "right"


def swapped_names(name: str, pattern: re.Pattern) -> list[tuple[str, str]]:
    """Each ``(mirror name, side of name)`` the rule's pattern gives, one per tag it finds."""
    out = []
    for m in pattern.finditer(name):
        tag = m.group("s")
        out.append((name[: m.start("s")] + _swap_tag(tag) + name[m.end("s"):], _tag_side(tag)))
    return out


@dataclass(frozen=True)
class NamePairing:
    """What the names say: ``partner`` per bone (itself when unpaired), ``side`` per bone
    (``"left"``, ``"right"`` or ``""``) and the rule's label (``""`` when none paired any)."""

    partner: tuple[int, ...]
    side: tuple[str, ...]
    rule: str

    @property
    def n_pairs(self) -> int:
        return sum(1 for b, p in enumerate(self.partner) if p > b)


class _Index:
    """Bone index by exact name, else by case-folded name where that is unique in the file."""

    def __init__(self, names):
        self.exact = {n: i for i, n in enumerate(names)}
        folded: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            folded.setdefault(n.casefold(), []).append(i)
        self.folded = {k: v[0] for k, v in folded.items() if len(v) == 1}

    def find(self, name: str) -> int | None:
        hit = self.exact.get(name)
        return hit if hit is not None else self.folded.get(name.casefold())


def _pair_with(names, pattern: re.Pattern, index: _Index) -> tuple[list[int], list[str]]:
    n = len(names)
    claim: list[tuple[int, str] | None] = [None] * n
    for b, name in enumerate(names):
        hits = {(j, side) for other, side in swapped_names(name, pattern)
                if (j := index.find(other)) is not None and j != b}
        if len(hits) == 1:
            claim[b] = hits.pop()
    partner, side = list(range(n)), [""] * n
    for b in range(n):
        claimed = claim[b]
        if claimed is None:
            continue
        p, s = claimed
        back = claim[p]
        if back is not None and back[0] == b and back[1] != s:  # mutual, one left and one right
            partner[b], side[b] = p, s
    return partner, side


def pair_by_name(names) -> NamePairing:
    """Pair bones by the rule that pairs the most of them (see the module docstring)."""
    names = list(names)
    index = _Index(names)
    best = NamePairing(tuple(range(len(names))), ("",) * len(names), "")
    for label, pattern, _ in RULES:
        partner, side = _pair_with(names, pattern, index)
        found = NamePairing(tuple(partner), tuple(side), label)
        if found.n_pairs > best.n_pairs:
            best = found
    return best


def name_set(names) -> frozenset:
    """The names casefolded, for many :func:`name_side` calls on one skeleton (made once)."""
    return frozenset(n.casefold() for n in names)


def name_side(name: str, names) -> str:
    """``"left"``, ``"right"`` or ``""`` for one bone name: a ``left``/``right`` word or a lone
    ``L``/``R`` tag says it alone; a glued ``l``/``r`` prefix or ``L``/``R`` suffix only when
    the mirrored name is also in ``names`` (``lhand`` with ``rhand``; case is ignored).
    ``names`` may be a :func:`name_set` (a frozenset): then it is used as it is."""
    present = names if isinstance(names, frozenset) else name_set(names)
    for _, pattern, alone in RULES:
        for other, side in swapped_names(name, pattern):
            if alone or other.casefold() in present:
                return side
    return ""
