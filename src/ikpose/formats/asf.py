"""Acclaim ASF (skeleton file, v1.10) text -> :class:`AsfSkeleton`.

(Longer than most modules: one grammar, one parser class, one section method each.)

The parser follows the Acclaim spec as real files use it: sections in any order,
keywords in any letter case, ``#`` comments anywhere, CRLF, tabs, parentheses and commas
as whitespace, ``limits`` spread over several lines, ``-inf``/``inf`` limits, id gaps,
bones without dofs, zero-length bones, hierarchy lines in any order.

Decisions (documented in the README too):

* ``direction`` is normalised; a bone's offset is ``length * unit(direction)``. (One real
  exporter writes ``direction`` with magnitude ``length``; the spec calls it a direction.)
  A zero ``direction`` gives a zero offset and a warning when ``length`` is not zero.
  Normalising divides by the largest component first, so ``direction 1e200 0 0`` is +x.
* Lines are counted at ``\\n`` only (``\\x0b``, ``\\x0c``, ``\\x85``, ``\\u2028`` are whitespace
  inside a line); a UTF-8 byte-order mark is dropped; numbers are ASCII (``1_000`` and
  non-ASCII digits are not numbers). Lengths and the root position are bounded (see
  :mod:`ikpose.formats.bounds`; the skeleton compiler checks them).
* Numbers are kept raw: ``:units length`` is recorded, not applied (see ``skeleton``).
  Angles stay in the file's ``:units angle`` here; the skeleton compiler makes radians.
* Bones listed in ``:bonedata`` but not reachable from the root in ``:hierarchy`` are kept
  in :attr:`AsfSkeleton.bones` but reported in :attr:`AsfSkeleton.warnings`; the skeleton
  compiler leaves them out.
* Unknown keywords inside a section give a warning, not an error (vendors extend the
  format); anything that makes the skeleton ambiguous is an :class:`AsfError`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from ikpose.core.rotations import parse_axis_order
from ikpose.errors import AsfError
from ikpose.formats.textio import ASCII_NUMBER, decode_text, parse_float, parse_int, read_text, split_lines

ROOT_NAME = "root"
ROTATION_DOFS = ("rx", "ry", "rz")
TRANSLATION_DOFS = ("tx", "ty", "tz")
DOF_TOKENS = ROTATION_DOFS + TRANSLATION_DOFS + ("l",)
#: ``:units mass`` and ``length`` outside this range are read as 1.0, with a warning (a length
#: unit of 1e-320 would make a raw unit infinitely many metres)
UNIT_RANGE = (1e-9, 1e9)


@dataclass(frozen=True)
class AsfUnits:
    mass: float = 1.0
    length: float = 1.0
    angle: str = "deg"  # "deg" or "rad"

    @property
    def degrees(self) -> bool:
        return self.angle == "deg"


@dataclass(frozen=True)
class AsfRoot:
    order: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")  # lower-case tokens
    axis: str = "XYZ"  # order of the orientation angles
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float] = (0.0, 0.0, 0.0)  # file angle units
    line: int | None = None  # line of ``position`` (None: not given)


@dataclass(frozen=True)
class AsfBone:
    name: str
    id: int | None
    direction: tuple[float, float, float]  # unit vector (or zero), world frame at rest
    length: float
    axis: tuple[float, float, float]  # file angle units
    axis_order: str  # e.g. "XYZ"
    dofs: tuple[str, ...]  # lower-case tokens in file order
    limits: tuple[tuple[float, float], ...]  # one (lo, hi) per dof, file units, may be +-inf
    bodymass: float | None = None
    cofmass: float | None = None
    line: int = 0  # line of the bone's ``begin``


@dataclass(frozen=True)
class AsfSkeleton:
    path: str
    version: str
    name: str
    units: AsfUnits
    documentation: str
    root: AsfRoot
    bones: tuple[AsfBone, ...]  # file order, root not included
    parents: dict[str, str] = field(default_factory=dict)  # child -> parent, hierarchy order
    children: dict[str, tuple[str, ...]] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def bone(self, name: str) -> AsfBone:
        for b in self.bones:
            if b.name == name:
                return b
        raise KeyError(name)


def load_asf(path: str | os.PathLike) -> AsfSkeleton:
    """Parse the ASF file at ``path``. Raises :class:`AsfError`."""
    return parse_asf(read_text(path, AsfError), path=str(path))


def parse_asf(text: str | bytes, *, path: str = "<string>") -> AsfSkeleton:
    """Parse ASF text (or bytes). Raises :class:`AsfError` naming ``path`` and line."""
    if isinstance(text, bytes):
        text = decode_text(text, path, AsfError)
    return _AsfParser(text, path).parse()


def _unit(v: tuple[float, float, float]) -> tuple[float, float, float] | None:
    """``v / |v|`` without overflow or underflow (beyond 1e+-150, scaled by its largest
    component first); None when ``|v|`` is 1e-12 or less (a zero direction)."""
    norm = sum(c * c for c in v) ** 0.5
    if 1e-150 < norm < 1e150:
        return tuple(c / norm for c in v) if norm > 1e-12 else None
    big = max(abs(c) for c in v)
    if big == 0.0:
        return None
    scaled = [c / big for c in v]
    norm = sum(c * c for c in scaled) ** 0.5
    if norm * big <= 1e-12:
        return None
    return tuple(c / norm for c in scaled)


def _tokens(line: str) -> list[str]:
    """Split a line: ``#`` starts a comment; parentheses and commas are whitespace."""
    hash_at = line.find("#")
    if hash_at >= 0:
        line = line[:hash_at]
    return line.replace("(", " ").replace(")", " ").replace(",", " ").split()


class _AsfParser:
    def __init__(self, text: str, path: str):
        self.path = path
        self.lines = split_lines(text)
        self.warnings: list[str] = []
        self.version = ""
        self.name = ""
        self.units = AsfUnits()
        self.doc: list[str] = []
        self.root = AsfRoot()
        self.bones: list[AsfBone] = []
        self.hierarchy: list[tuple[int, list[str]]] = []
        self.seen_sections: set[str] = set()

    # -- helpers -------------------------------------------------------------
    def err(self, line: int | None, msg: str) -> AsfError:
        return AsfError(self.path, line, msg)

    def warn(self, line: int, msg: str) -> None:
        self.warnings.append(f"{self.path}:{line}: {msg}")

    def num(self, tok: str, line: int, what: str, *, allow_inf: bool = False) -> float:
        return parse_float(tok, self.path, line, AsfError, what, allow_inf=allow_inf)

    def vec3(self, toks: list[str], line: int, what: str) -> tuple[float, float, float]:
        if len(toks) < 3:
            raise self.err(line, f"{what} needs 3 numbers, got {len(toks)}")
        return tuple(self.num(t, line, what) for t in toks[:3])  # type: ignore[return-value]

    # -- top level -------------------------------------------------------------
    def parse(self) -> AsfSkeleton:
        if not any(_tokens(line) for line in self.lines):
            raise self.err(None, "empty file: no ASF content")
        i = 0
        n = len(self.lines)
        while i < n:
            toks = _tokens(self.lines[i])
            if not toks:
                i += 1
                continue
            key = toks[0].lower()
            if not key.startswith(":"):
                raise self.err(i + 1, f"expected a ':section' keyword, found {toks[0]!r}")
            section = key[1:]
            if section in self.seen_sections and section in ("root", "bonedata", "hierarchy"):
                raise self.err(i + 1, f"section :{section} appears twice")
            self.seen_sections.add(section)
            end = self._section_end(i + 1)
            handler = getattr(self, f"_sec_{section}", None)
            if handler is None:
                self.warn(i + 1, f"unknown section {toks[0]!r} ignored")
            else:
                handler(i, toks[1:], end)
            i = end
        if "bonedata" not in self.seen_sections:
            raise self.err(None, "no :bonedata section (truncated or not an ASF file?)")
        if "hierarchy" not in self.seen_sections:
            raise self.err(None, "no :hierarchy section (truncated file?)")
        parents, children = self._link()
        return AsfSkeleton(
            path=self.path,
            version=self.version,
            name=self.name,
            units=self.units,
            documentation="\n".join(self.doc).strip(),
            root=self.root,
            bones=tuple(self.bones),
            parents=parents,
            children=children,
            warnings=tuple(self.warnings),
        )

    def _section_end(self, start: int) -> int:
        """Index of the next line that starts with a ':' keyword (or len(lines))."""
        for j in range(start, len(self.lines)):
            toks = _tokens(self.lines[j])
            if toks and toks[0].startswith(":"):
                return j
        return len(self.lines)

    def _body(self, start: int, end: int):
        for j in range(start, end):
            toks = _tokens(self.lines[j])
            if toks:
                yield j + 1, toks

    # -- sections ----------------------------------------------------------------
    def _sec_version(self, i: int, rest: list[str], end: int) -> None:
        self.version = " ".join(rest)
        for ln, toks in self._body(i + 1, end):
            raise self.err(ln, f"unexpected {toks[0]!r} after :version")

    def _sec_name(self, i: int, rest: list[str], end: int) -> None:
        self.name = " ".join(rest)
        for ln, toks in self._body(i + 1, end):
            raise self.err(ln, f"unexpected {toks[0]!r} after :name")

    def _sec_documentation(self, i: int, rest: list[str], end: int) -> None:
        first = self.lines[i].split(None, 1)
        if len(first) > 1:
            self.doc.append(first[1].strip())
        self.doc.extend(self.lines[j].strip() for j in range(i + 1, end))

    def _sec_skin(self, i: int, rest: list[str], end: int) -> None:
        pass  # skin file names: not used by ikpose

    def _sec_units(self, i: int, rest: list[str], end: int) -> None:
        mass, length, angle = 1.0, 1.0, "deg"
        items = list(self._body(i + 1, end))
        if rest:
            items.insert(0, (i + 1, rest))
        for ln, toks in items:
            key = toks[0].lower()
            if len(toks) < 2:
                raise self.err(ln, f"unit {toks[0]!r} has no value")
            if key in ("mass", "length"):
                value = float(toks[1]) if ASCII_NUMBER.fullmatch(toks[1]) else 0.0
                if not UNIT_RANGE[0] <= value <= UNIT_RANGE[1]:
                    self.warn(ln, f"non-numeric, non-positive or absurd {key} unit {toks[1][:40]!r} (not within "
                                  f"{UNIT_RANGE[0]:g}..{UNIT_RANGE[1]:g}); using 1.0")
                    value = 1.0
                if key == "mass":
                    mass = value
                else:
                    length = value
            elif key == "angle":
                a = toks[1].lower()
                if a in ("deg", "degree", "degrees"):
                    angle = "deg"
                elif a in ("rad", "radian", "radians"):
                    angle = "rad"
                else:
                    raise self.err(ln, f"angle unit must be 'deg' or 'rad', not {toks[1]!r}")
            else:
                self.warn(ln, f"unknown unit {toks[0]!r} ignored")
        self.units = AsfUnits(mass=mass, length=length, angle=angle)

    def _sec_root(self, i: int, rest: list[str], end: int) -> None:
        order, axis = AsfRoot.order, AsfRoot.axis
        position, orientation = AsfRoot.position, AsfRoot.orientation
        position_line = None
        for ln, toks in self._body(i + 1, end):
            key, args = toks[0].lower(), toks[1:]
            if key == "order":
                order = self._dof_tokens(args, ln, "root order")
                if "l" in order:
                    raise self.err(ln, "root order cannot contain 'l'")
            elif key == "axis":
                if len(args) != 1:
                    raise self.err(ln, "root axis needs one order token such as XYZ")
                axis = self._axis_order(args[0], ln)
            elif key == "position":
                position, position_line = self.vec3(args, ln, "root position"), ln
            elif key == "orientation":
                orientation = self.vec3(args, ln, "root orientation")
            else:
                self.warn(ln, f"unknown root field {toks[0]!r} ignored")
        self.root = AsfRoot(order=order, axis=axis, position=position, orientation=orientation, line=position_line)

    def _axis_order(self, token: str, ln: int) -> str:
        try:
            axes = parse_axis_order(token)
        except ValueError:
            raise self.err(ln, f"bad axis order {token!r} (expected a permutation of XYZ)") from None
        if len(axes) != 3:
            raise self.err(ln, f"bad axis order {token!r} (expected a permutation of XYZ)")
        return token.upper()

    def _dof_tokens(self, args: list[str], ln: int, what: str) -> tuple[str, ...]:
        dofs = tuple(a.lower() for a in args)
        for d in dofs:
            if d not in DOF_TOKENS:
                raise self.err(ln, f"{what}: unknown dof token {d!r} (expected rx ry rz tx ty tz l)")
        if len(set(dofs)) != len(dofs):
            raise self.err(ln, f"{what}: repeated dof token in {' '.join(args)!r}")
        return dofs

    def _sec_bonedata(self, i: int, rest: list[str], end: int) -> None:
        names = {ROOT_NAME}
        block: list[tuple[int, list[str]]] | None = None
        begin_line = 0
        for ln, toks in self._body(i + 1, end):
            key = toks[0].lower()
            if key == "begin":
                if block is not None:
                    raise self.err(ln, f"'begin' inside the bone that began on line {begin_line} (missing 'end')")
                block, begin_line = [], ln
                if len(toks) > 1:
                    block.append((ln, toks[1:]))
            elif key == "end" and block is not None:
                bone = self._bone(block, begin_line)
                if bone.name in names:
                    raise self.err(begin_line, f"duplicate bone name {bone.name!r}")
                names.add(bone.name)
                self.bones.append(bone)
                block = None
            elif block is None:
                raise self.err(ln, f"expected 'begin' of a bone, found {toks[0]!r}")
            else:
                block.append((ln, toks))
        if block is not None:
            raise self.err(begin_line, "bone has no 'end' (truncated file?)")

    def _bone(self, block: list[tuple[int, list[str]]], begin: int) -> AsfBone:
        f: dict[str, Any] = {}  # field name -> its parsed value (types per field, checked as read)
        limits: list[float] = []  # the limit numbers in order, paired below
        in_limits = False
        limits_line = begin
        for ln, toks in block:
            key = toks[0].lower()
            args = toks[1:]
            if key in ("id", "name", "direction", "length", "axis", "dof", "limits", "bodymass", "cofmass"):
                if key in f:
                    raise self.err(ln, f"bone field {key!r} given twice")
                in_limits = False
            if key == "id":
                if len(args) != 1:
                    raise self.err(ln, "id needs one integer")
                f["id"] = parse_int(args[0], self.path, ln, AsfError, "id")
            elif key == "name":
                if len(args) != 1:
                    raise self.err(ln, "name needs exactly one word")
                f["name"] = args[0]
            elif key == "direction":
                f["direction"] = self.vec3(args, ln, "direction")
                if len(args) != 3:
                    raise self.err(ln, f"direction needs 3 numbers, got {len(args)}")
                f["direction_line"] = ln
            elif key == "length":
                if len(args) != 1:
                    raise self.err(ln, "length needs one number")
                length = self.num(args[0], ln, "length")
                if length < 0:
                    raise self.err(ln, f"negative length {length}")
                f["length"] = length
            elif key == "axis":
                if len(args) != 4:
                    raise self.err(ln, "axis needs 3 angles and an order token, e.g. 'axis 0 0 20 XYZ'")
                f["axis"] = self.vec3(args[:3], ln, "axis")
                f["axis_order"] = self._axis_order(args[3], ln)
            elif key == "dof":
                f["dof"] = self._dof_tokens(args, ln, "dof")
            elif key == "limits":
                f["limits"] = True
                in_limits, limits_line = True, ln
                self._limit_values(args, ln, limits)
            elif key in ("bodymass", "cofmass"):
                if len(args) != 1:
                    raise self.err(ln, f"{key} needs one number")
                f[key] = self.num(args[0], ln, key)
            elif in_limits:
                self._limit_values(toks, ln, limits)
            else:
                self.warn(ln, f"unknown bone field {toks[0]!r} ignored")
        if "name" not in f:
            raise self.err(begin, "bone has no name")
        name = f["name"]
        for req in ("direction", "length"):
            if req not in f:
                raise self.err(begin, f"bone {name!r} has no {req}")
        if "axis" not in f:
            self.warn(begin, f"bone {name!r} has no axis; using 0 0 0 XYZ")
        dofs = f.get("dof", ())
        if len(limits) % 2:
            raise self.err(limits_line, f"bone {name!r}: odd number of limit values")
        pairs = [(limits[k], limits[k + 1]) for k in range(0, len(limits), 2)]
        if "limits" in f and len(pairs) != len(dofs):
            raise self.err(limits_line, f"bone {name!r} has {len(dofs)} dofs but {len(pairs)} limits")
        for lo, hi in pairs:
            if lo > hi:
                raise self.err(limits_line, f"bone {name!r}: lower limit {lo} is above upper limit {hi}")
        if not pairs:
            pairs = [(-float("inf"), float("inf"))] * len(dofs)
        direction = _unit(f["direction"])
        if direction is None:
            direction = (0.0, 0.0, 0.0)
            if f["length"] > 0:
                self.warn(f["direction_line"], f"bone {name!r} has a zero direction; its offset is zero")
        return AsfBone(
            name=name,
            id=f.get("id"),
            direction=direction,
            length=f["length"],
            axis=f.get("axis", (0.0, 0.0, 0.0)),
            axis_order=f.get("axis_order", "XYZ"),
            dofs=dofs,
            limits=tuple(pairs),
            bodymass=f.get("bodymass"),
            cofmass=f.get("cofmass"),
            line=begin,
        )

    def _limit_values(self, toks: list[str], ln: int, out: list[float]) -> None:
        for t in toks:
            out.append(self.num(t, ln, "limit", allow_inf=True))

    def _sec_hierarchy(self, i: int, rest: list[str], end: int) -> None:
        inside = False
        closed = False
        for ln, toks in self._body(i + 1, end):
            key = toks[0].lower()
            if key == "begin" and not inside and len(toks) == 1:
                inside = True
            elif key == "end" and inside and len(toks) == 1:
                inside, closed = False, True
            elif not inside:
                raise self.err(ln, f"hierarchy line outside begin/end: {' '.join(toks)!r}")
            else:
                self.hierarchy.append((ln, toks))
        if inside or not closed:
            raise self.err(end if end else None, "hierarchy has no 'end' (truncated file?)")

    def _link(self) -> tuple[dict[str, str], dict[str, tuple[str, ...]]]:
        known = {b.name for b in self.bones}
        parent: dict[str, str] = {}
        children: dict[str, list[str]] = {}
        for ln, toks in self.hierarchy:
            p = toks[0]
            if p != ROOT_NAME and p not in known:
                raise self.err(ln, f"unknown bone {p!r} in hierarchy")
            if len(toks) < 2:
                self.warn(ln, f"hierarchy line for {p!r} lists no children")
            for c in toks[1:]:
                if c == ROOT_NAME:
                    raise self.err(ln, "root cannot be a child")
                if c not in known:
                    raise self.err(ln, f"unknown bone {c!r} in hierarchy")
                if c in parent:
                    raise self.err(ln, f"bone {c!r} has two parents: {parent[c]!r} and {p!r}")
                if c == p:
                    raise self.err(ln, f"bone {c!r} is its own parent")
                parent[c] = p
                children.setdefault(p, []).append(c)
        # cycles: follow parents from each bone; no recursion
        state: dict[str, int] = {}  # 1 = on current path, 2 = done
        line_of = {c: ln for ln, toks in self.hierarchy for c in toks[1:]}
        for start in parent:
            path = []
            node = start
            while node in parent and state.get(node) != 2:
                if state.get(node) == 1:
                    cyc = path[path.index(node):] + [node]
                    raise self.err(line_of[node], "cycle in hierarchy: " + " -> ".join(cyc))
                state[node] = 1
                path.append(node)
                node = parent[node]
            for q in path:
                state[q] = 2
        # which bones reach the root
        reach = {ROOT_NAME}
        stack = [ROOT_NAME]
        while stack:
            q = stack.pop()
            for c in children.get(q, ()):
                reach.add(c)
                stack.append(c)
        by_name = {b.name: b for b in self.bones}
        for b in self.bones:
            if b.name not in reach:
                why = (
                    "not in the hierarchy"
                    if b.name not in parent and b.name not in children
                    else "not connected to root"
                )
                self.warn(by_name[b.name].line, f"bone {b.name!r} is {why}; it is ignored")
        return parent, {k: tuple(v) for k, v in children.items()}
