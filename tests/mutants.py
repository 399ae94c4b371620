"""Grammar-aware mutants of real ASF / AMC / BVH text, for the fuzz tests (seeded, no I/O).

A mutant is one small edit of a real file that a parser could plausibly meet: a number
replaced by an extreme or foreign spelling (``1e308``, ``nan``, ``1_000``, Unicode digits),
a token deleted, duplicated or swapped, a line deleted, duplicated, moved or cut, the file
cut short (at a line boundary or inside a line), odd line breaks and whitespace, a BOM,
stray control or non-ASCII characters, keywords in another letter case.
"""

from __future__ import annotations

import random
import re

#: spellings a number token may be replaced with: extremes, non-finite, foreign digits,
#: things float() accepts but a file should not contain
NUMBER_SPELLINGS = (
    "0",
    "-0",
    "1",
    "-1",
    "1e-320",
    "5e-324",
    "1e-300",
    "1e51",
    "1e154",
    "1.3e154",
    "1e200",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "-1e999",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "1_000",
    "²",
    "\u0661\u0662",
    "\uff11\uff12",
    "0x10",
    "1e",
    "--1",
    "1.2.3",
    "",
    "+",
    ".",
    "1e-5",
    "123456789012345678901234567890",
    "  7",
    "3.",
    ".5",
    "+.5e+2",
    "1,5",
    "1d0",
    "١",
    "९",
)

ODD_BREAKS = ("\x0b", "\x0c", "\x85", "\u2028", "\u2029", "\r", "\x1c", "\t", "\xa0")

_NUMBER = re.compile(r"(?<![\w.+-])[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?![\w.])")


def _numbers(text: str) -> list[re.Match]:
    return list(_NUMBER.finditer(text))


def mutate(text: str, rng: random.Random, kind: int | None = None) -> tuple[str, str]:
    """One mutant of ``text`` and a short description of the edit; ``kind`` picks the edit
    (an index into :data:`MUTATIONS`, taken modulo its length), else a random one."""
    edit = rng.choice(MUTATIONS) if kind is None else MUTATIONS[kind % len(MUTATIONS)]
    return edit(text, rng)


def _replace_number(text, rng):
    nums = _numbers(text)
    if not nums:
        return _cut(text, rng)
    m = rng.choice(nums)
    new = rng.choice(NUMBER_SPELLINGS)
    return text[: m.start()] + new + text[m.end():], f"number {m.group()!r} at {m.start()} -> {new!r}"


def _scale_numbers(text, rng):
    """Every number on one line multiplied by a huge or tiny factor (whole bones, roots)."""
    lines = text.split("\n")
    idx = [i for i, line in enumerate(lines) if _NUMBER.search(line)]
    if not idx:
        return _cut(text, rng)
    i = rng.choice(idx)
    factor = rng.choice(("e51", "e154", "e200", "e308", "e-320", "e-200"))
    lines[i] = _NUMBER.sub(lambda m: (m.group() if "e" in m.group().lower() else m.group() + factor), lines[i])
    return "\n".join(lines), f"line {i + 1} numbers x1{factor}"


def _all_lengths(text, rng):
    """Every ``length`` (ASF bones and units) set to one extreme."""
    return _every(text, "length", rng.choice(("1e308", "1e154", "1e51", "1e-320", "0", "1e9", "1e10")))


def _all_of_keyword(text, rng):
    """Every number of a keyword's lines (ASF ``direction``, ``position``...; AMC ``root``) set to one extreme."""
    word = rng.choice(("direction", "position", "axis", "limits", "root", "orientation"))
    return _every(text, word, rng.choice(("1e308", "1.4e154", "1e200", "1e-320", "0", "-1e308")))


def _every(text, word, value):
    pat = re.compile(rf"(?im)^(\s*{word}\b)([^\n#]*)")

    def sub(m):
        return m.group(1) + _NUMBER.sub(value, m.group(2))

    return pat.sub(sub, text), f"every {word} -> {value}"


def _delete_token(text, rng):
    toks = list(re.finditer(r"\S+", text))
    if not toks:
        return text + "x", "append x"
    m = rng.choice(toks)
    return text[: m.start()] + text[m.end():], f"delete token {m.group()[:20]!r}"


def _duplicate_token(text, rng):
    toks = list(re.finditer(r"\S+", text))
    if not toks:
        return text, "nothing"
    m = rng.choice(toks)
    return text[: m.end()] + " " + m.group() + text[m.end():], f"duplicate token {m.group()[:20]!r}"


def _swap_tokens(text, rng):
    toks = list(re.finditer(r"\S+", text))
    if len(toks) < 2:
        return text, "nothing"
    i = rng.randrange(len(toks) - 1)
    a, b = toks[i], toks[i + 1]
    return (text[: a.start()] + b.group() + text[a.end(): b.start()] + a.group() + text[b.end():],
            f"swap {a.group()[:20]!r} {b.group()[:20]!r}")


def _delete_line(text, rng):
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    del lines[i]
    return "\n".join(lines), f"delete line {i + 1}"


def _duplicate_line(text, rng):
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])
    return "\n".join(lines), f"duplicate line {i + 1}"


def _move_line(text, rng):
    lines = text.split("\n")
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines.insert(j, lines.pop(i))
    return "\n".join(lines), f"move line {i + 1} to {j + 1}"


def _cut(text, rng):
    at = rng.randrange(len(text) + 1)
    return text[:at], f"cut at char {at}"


def _cut_at_line(text, rng):
    ends = [m.end() for m in re.finditer("\n", text)]
    if not ends:
        return _cut(text, rng)
    at = rng.choice(ends)
    return text[:at], f"cut after line {text.count(chr(10), 0, at)}"


def _odd_break(text, rng):
    at = rng.randrange(len(text) + 1)
    ch = rng.choice(ODD_BREAKS)
    return text[:at] + ch + text[at:], f"insert {ch!r} at {at}"


def _odd_break_in_name(text, rng):
    """A line-break-like character inside a word (a bone name, a keyword)."""
    words = list(re.finditer(r"[A-Za-z]{3,}", text))
    if not words:
        return _odd_break(text, rng)
    m = rng.choice(words)
    k = m.start() + rng.randrange(1, len(m.group()))
    ch = rng.choice(ODD_BREAKS)
    return text[:k] + ch + text[k:], f"insert {ch!r} into {m.group()!r}"


def _bom(text, rng):
    return "\ufeff" + text, "BOM"


def _crlf(text, rng):
    return text.replace("\n", "\r\n") if "\r\n" not in text else text.replace("\r\n", "\n"), "toggle CRLF"


def _stray_char(text, rng):
    at = rng.randrange(len(text) + 1)
    ch = rng.choice(("\x00", "\x01", "\x7f", "é", "\ufffd", "#", ":", "(", ")", ",", "-", "\u00b2", "\u200b"))
    return text[:at] + ch + text[at:], f"insert {ch!r} at {at}"


def _case(text, rng):
    words = list(re.finditer(r"(?m)^\s*(:?[A-Za-z]+)", text))
    if not words:
        return text, "nothing"
    m = rng.choice(words)
    w = m.group(1)
    new = w.swapcase()
    return text[: m.start(1)] + new + text[m.end(1):], f"case {w!r} -> {new!r}"


def _frame_number(text, rng):
    """A frame-number-like line (a lone integer) rewritten or removed."""
    lines = text.split("\n")
    idx = [i for i, line in enumerate(lines) if re.fullmatch(r"\s*\d+\s*", line)]
    if not idx:
        return _replace_number(text, rng)
    i = rng.choice(idx)
    new = rng.choice(("\u00b2", "\u0661\u0662", "\uff11\uff12", "1_000", "-1", "0", "99999999999999999999", "", "+3",
                      lines[i].strip() + " 0", str(int(lines[i]) + rng.choice((-1, 1, 2)))))
    lines[i] = new
    return "\n".join(lines), f"frame line {i + 1} -> {new!r}"


MUTATIONS = (
    _replace_number, _replace_number, _replace_number, _scale_numbers, _all_lengths, _all_of_keyword, _delete_token,
    _duplicate_token,
    _swap_tokens, _delete_line, _duplicate_line, _move_line, _cut, _cut_at_line, _odd_break, _odd_break_in_name,
    _bom, _crlf, _stray_char, _case, _frame_number,
)


# -- JSON (task files) ---------------------------------------------------------------------------
#: what a JSON value may be replaced with: huge and long numbers, the constants JSON has not,
#: strings where numbers go, wrong types, deep nesting, terminal escapes, long names
JSON_VALUES = (
    "9" * 400, "-" + "9" * 400, "9" * 5000, "1e999", "-1e999", "1e308", "1e-400", "NaN", "Infinity", "-Infinity",
    '"inf"', '"nan"', '"12"', "true", "null", "[]", "{}", "[1, 2]", "[1, 2, 3, 4]", '"\\u001b]0;title\\u0007"',
    '"' + "x" * 5000 + '"', "[" * 5000 + "]" * 5000, "[" * 60 + "1" + "]" * 60, "0", "-0", "1e6", "-1",
)

_JSON_NUMBER = re.compile(r"-?(?:0|[1-9]\d*)(?:\.\d+)?(?:[eE][+-]?\d+)?")
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def _json_value(text, rng):
    """A number or a string of the file replaced by one of :data:`JSON_VALUES`."""
    spots = list(_JSON_NUMBER.finditer(text)) + [m for m in _JSON_STRING.finditer(text) if rng.random() < 0.3]
    if not spots:
        return _cut(text, rng)
    m = rng.choice(spots)
    new = rng.choice(JSON_VALUES)
    return text[: m.start()] + new + text[m.end():], f"value {m.group()[:20]!r} -> {new[:20]!r}"


def _json_key(text, rng):
    """A key renamed (unknown key), removed with its value, or a handle duplicated."""
    keys = list(re.finditer(r'"(\w+)"\s*:', text))
    if not keys:
        return _json_value(text, rng)
    m = rng.choice(keys)
    choice = rng.randrange(3)
    if choice == 0:
        return text[: m.start(1)] + m.group(1) + "x" + text[m.end(1):], f"key {m.group(1)!r} renamed"
    if choice == 1:
        handles = re.search(r"\{[^{}]*\"bone\"[^{}]*\}", text)
        if handles:
            return text[: handles.end()] + ", " + handles.group() + text[handles.end():], "handle duplicated"
    return text[: m.start()] + '"' + "k" * 3000 + '":' + text[m.end():], "a 3000-character key"


def mutate_json(text: str, rng: random.Random, kind: int | None = None) -> tuple[str, str]:
    """One mutant of JSON ``text``: a JSON-aware edit (:data:`JSON_MUTATIONS`) half of the
    time, else one of the text edits of :func:`mutate`."""
    edits = JSON_MUTATIONS + MUTATIONS
    edit = rng.choice(edits) if kind is None else edits[kind % len(edits)]
    return edit(text, rng)


JSON_MUTATIONS = (_json_value, _json_value, _json_value, _json_value, _json_key, _json_key) * 3
