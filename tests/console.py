"""The ``console`` blocks of the README and the docs pages, as runnable examples.

A ``console`` block holds shell commands after ``$ `` with the output they print below
them. Every such block is run as written, in the page's own temporary directory (the
blocks of one page share it, in page order, so that a later command may read what an
earlier one wrote), and the shown output is checked:

- an expected line matches an actual line word for word, numbers to the digits shown
  (a shown ``0.8499`` matches 0.84985 to 0.84995) or within the block's stated noise;
- ``...`` within an expected line matches any run of words there (at its end: any rest
  of the line);
- an expected line ``...`` alone matches any number of lines;
- a command with no output shown must only succeed (or exit with the stated status).

A comment just before the block says what it needs, in the README as
``<!-- console: ... -->`` and in a MyST page as ``% console: ...``, options separated by
``;`` (``<!-- console: extra=dem; slow; noise=2% -->``):

- ``extra=dem`` / ``extra=continuum``: run only where that optional extra is installed;
- ``slow``: takes longer than the suite's budget (~30 s); run with HOPPERFLOW_SLOW_DOCS=1;
- ``noise=5%``: numbers agree within 5 % (a simulation's statistical noise);
- ``skip=reason``: not run at all (installs, for instance); the reason is required;
- ``exit=N``: the block's commands end with status N (bad-input examples).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

FENCE = re.compile(r"^(`{3,}|~{3,})\s*console\s*$")
ANNOTATION = re.compile(r"^\s*(?:<!--\s*console:(?P<html>.*?)-->|%\s*console:(?P<myst>.*))\s*$")
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass
class Command:
    line: int
    text: str
    expected: list[str] = field(default_factory=list)


@dataclass
class Block:
    page: Path
    line: int
    commands: list[Command]
    options: dict[str, str]

    @property
    def name(self) -> str:
        return f"{self.page.name}:{self.line}"


def parse_options(text: str) -> dict[str, str]:
    out = {}
    for item in text.split(";"):
        item = item.strip()
        if not item:
            continue
        key, _, value = item.partition("=")
        out[key.strip()] = value.strip()
    return out


def blocks(page: Path) -> list[Block]:
    """The console blocks of a Markdown page, in order."""
    lines = page.read_text(encoding="utf-8").splitlines()
    found, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        options = {}
        j = i - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        if j >= 0 and (a := ANNOTATION.match(lines[j])):
            options = parse_options(a.group("html") or a.group("myst") or "")
        close = m.group(1)
        body, start = [], i + 1
        i += 1
        while i < len(lines) and not lines[i].startswith(close):
            body.append(lines[i])
            i += 1
        found.append(Block(page, start, _commands(body, start), options))
        i += 1
    return found


def _commands(body: list[str], start: int) -> list[Command]:
    cmds: list[Command] = []
    for k, text in enumerate(body):
        if text.startswith("$ "):
            cmds.append(Command(start + k + 1, text[2:]))
        elif cmds:
            cmds[-1].expected.append(text)
        elif text.strip():
            raise ValueError(f"line {start + k + 1}: output before any command: {text!r}")
    return cmds


def _tolerance(shown: str, noise: float) -> float:
    """How far a value printed as ``shown`` may lie from the computed one."""
    value = float(shown)
    mantissa = shown.lower().split("e")[0]
    exponent = int(shown.lower().split("e")[1]) if "e" in shown.lower() else 0
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    digits = 0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-9)
    return max(digits, noise * abs(value))


def line_matches(expected: str, actual: str, noise: float = 0.0) -> bool:
    """``expected`` (with ``...`` for any run of words) against one printed line."""
    segments = [_tokens(part) for part in expected.split("...")]
    return _segments_match(segments, _tokens(actual), noise)


def _segments_match(segments, tokens, noise) -> bool:
    head, rest = segments[0], segments[1:]
    if not rest:  # the last segment ends the line
        return len(tokens) == len(head) and _same(head, tokens, noise)
    if not _same(head, tokens[: len(head)], noise) or len(tokens) < len(head):
        return False
    tail = tokens[len(head) :]
    return any(_segments_match(rest, tail[k:], noise) for k in range(len(tail) + 1))


def _same(expected, actual, noise) -> bool:
    if len(expected) != len(actual):
        return False
    for e, a in zip(expected, actual, strict=True):
        if isinstance(e, str) or isinstance(a, str):
            if e != a:
                return False
        elif abs(float(e[0]) - float(a[0])) > _tolerance(e[0], noise):
            return False
    return True


PUNCTUATION = re.compile(r"([;,:()\[\]{}=])")


def _words(text: str) -> list[str]:
    return PUNCTUATION.sub(r" \1 ", text).split()


def _tokens(text: str) -> list:
    """Words, punctuation and numbers (numbers as 1-tuples of their text), spacing
    ignored."""
    out: list = []
    pos = 0
    for m in NUMBER.finditer(text):
        before = text[pos : m.start()]
        # a number glued to a word (x2, 1e6 in a name) stays part of the word
        if before and (before[-1].isalpha() or before[-1] == "_"):
            continue
        out += _words(before)
        out.append((m.group(),))
        pos = m.end()
    out += _words(text[pos:])
    return out


def output_matches(expected: list[str], actual: list[str], noise: float = 0.0) -> str | None:
    """None where ``actual`` matches ``expected``; otherwise what does not match."""
    return _match(expected, actual, noise, 0, 0)


def _match(exp, act, noise, i, j) -> str | None:
    while i < len(exp):
        if exp[i].strip() == "...":
            if i + 1 == len(exp):
                return None
            for k in range(j, len(act) + 1):
                if _match(exp, act, noise, i + 1, k) is None:
                    return None
            return f"nothing after line {j + 1} matches {exp[i + 1]!r}"
        if j >= len(act):
            return f"missing line {exp[i]!r}"
        if not line_matches(exp[i], act[j], noise):
            return f"expected {exp[i]!r}, got {act[j]!r}"
        i, j = i + 1, j + 1
    if j < len(act):
        return f"unexpected line {act[j]!r}"
    return None
