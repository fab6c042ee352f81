"""Test oracle for the reports: trace every number printed in a report's Markdown to the
JSON value (by key) it renders.

A report's ``render(results)`` must print only values of the results dict, through
``amaps_mj.reports.common.fmt`` (or ``str`` of the value itself). To check that by key:

1. every numeric leaf of the results is replaced by a tagged copy (a ``float``/``int``
   subclass that remembers its path); arithmetic on it gives a plain number, so a value
   computed inside ``render`` loses its tag;
2. ``render`` runs with ``fmt`` (and ``str`` of a tagged value) wrapped to enclose each
   printed value in markers that carry the call's index; the Markdown without the markers
   must be exactly the plain render (the markers change nothing else);
3. every number token of the Markdown (tables and prose; code, headings, links, figure
   and table labels and prose stored verbatim in the JSON left out, as before) must lie
   inside a marked value whose argument is a tagged JSON leaf, and that leaf's value at
   its path in the original results, formatted with the call's arguments, must be the
   printed text;
4. causal check: for a sample of traced values, perturbing that one JSON value and
   re-rendering must print the perturbed value for that key.

Numbers that are not traced are returned (with their line) so a test can hold them
against an explicit, reasoned list.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass

from amaps_mj.reports import common

OPEN, MID, CLOSE = "\x02", "\x03", "\x04"
SPAN = re.compile(OPEN + r"(\d+)" + MID + "(.*?)" + CLOSE, re.S)
NUM = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
LABELS = re.compile(r"(Fig\.|Table|figure|issue|PR|section) ?\d+|§\d+(\.\d+)?|3-1-3"
                    r"|\d+(\.\d+)*\.png"
                    r"|\d{4}-\d{2}-\d{2} \d{2}:\d{2}")


class _Tagged:
    path: tuple
    sink: list | None = None

    def __str__(self):  # f"{x}" and str(x) of a JSON value: traced like fmt
        text = self._plain_str()
        sink = _Tagged.sink
        if sink is None:
            return text
        sink.append(Call(self.path, self, (), {}, text, "str"))
        return f"{OPEN}{len(sink) - 1}{MID}{text}{CLOSE}"


class TaggedFloat(_Tagged, float):
    def _plain_str(self):
        return float.__repr__(self)


class TaggedInt(_Tagged, int):
    def _plain_str(self):
        return int.__repr__(self)


@dataclass
class Call:
    path: tuple | None
    value: object
    args: tuple
    kwargs: dict
    text: str
    how: str


@dataclass
class Token:
    text: str
    line_no: int
    col: int
    line: str  # the line as printed
    call: int | None  # index of the traced value it lies in, or None


def tag(obj, path=()):
    """A copy of a JSON-like object whose numbers carry their path."""
    if isinstance(obj, dict):
        return {k: tag(v, (*path, k)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [tag(v, (*path, i)) for i, v in enumerate(obj)]
    if isinstance(obj, bool) or not isinstance(obj, (int, float)):
        return obj
    t = (TaggedFloat if isinstance(obj, float) else TaggedInt)(obj)
    t.path = path
    return t


def at(res, path):
    for k in path:
        res = res[k]
    return res


def json_texts(obj, min_len: int = 20) -> list[str]:
    """The string leaves at least min_len long (prose stored in the JSON, such as a
    threshold's reason, printed verbatim)."""
    if isinstance(obj, dict):
        return [t for v in obj.values() for t in json_texts(v, min_len)]
    if isinstance(obj, list):
        return [t for v in obj for t in json_texts(v, min_len)]
    return [obj] if isinstance(obj, str) and len(obj) >= min_len else []


def traced_render(render, res: dict, modules, tagged: dict | None = None
                  ) -> tuple[str, list[Call]]:
    """render(tagged res) with fmt wrapped in ``modules`` (each binds ``fmt``);
    ``tagged``: ``tag(res)`` made already."""
    calls: list[Call] = []
    real = common.fmt

    def fmt(x, *args, **kwargs):
        text = real(x, *args, **kwargs)
        calls.append(Call(getattr(x, "path", None), x, args, kwargs, text, "fmt"))
        return f"{OPEN}{len(calls) - 1}{MID}{text}{CLOSE}"

    saved = [(m, m.fmt) for m in modules]
    _Tagged.sink = calls
    try:
        for m, _ in saved:
            m.fmt = fmt
        md = render(tag(res) if tagged is None else tagged)
    finally:
        _Tagged.sink = None
        for m, f in saved:
            m.fmt = f
    return md, calls


def _blank(s: str) -> str:
    return re.sub(r"[^\n]", " ", s)


def tokens(marked: str, res: dict) -> list[Token]:
    """The number tokens of the marked Markdown that must come from the run, each with the
    index of the traced value it lies in (None: not traced)."""
    # Positions of the traced values in the unmarked text.
    owner: list[int | None] = []
    plain_parts: list[str] = []
    pos = 0
    for m in SPAN.finditer(marked):
        before = marked[pos:m.start()]
        plain_parts.append(before)
        owner.extend([None] * len(before))
        plain_parts.append(m.group(2))
        owner.extend([int(m.group(1))] * len(m.group(2)))
        pos = m.end()
    plain_parts.append(marked[pos:])
    owner.extend([None] * (len(marked) - pos))
    plain = "".join(plain_parts)
    masked = plain
    for t in sorted(set(json_texts(res)), key=len, reverse=True):
        masked = masked.replace(t, _blank(t))
    out: list[Token] = []
    in_code = False
    offset = 0
    shown = plain.split("\n")
    for no, line in enumerate(masked.split("\n")):
        start = offset
        offset += len(line) + 1
        if line.startswith("```"):
            in_code = not in_code
            continue
        if in_code or line.startswith("#") or line.startswith("!["):
            continue
        for pat in (r"\[[^\]]*\]\([^)]*\)", r"`[^`]*`"):  # links, inline code
            line = re.sub(pat, lambda m: _blank(m.group(0)), line)
        line = LABELS.sub(lambda m: _blank(m.group(0)), line)
        for m in NUM.finditer(line):
            calls = {owner[start + i] for i in range(m.start(), m.end())}
            call = calls.pop() if len(calls) == 1 else None
            out.append(Token(m.group(0), no, m.start(), shown[no], call))
    return out


def strip(marked: str) -> str:
    return SPAN.sub(lambda m: m.group(2), marked)


def check_trace(render, res: dict, modules) -> tuple[list[Token], list[Token], list[str]]:
    """(traced tokens, untraced tokens, problems). Problems: the markers changed the
    Markdown, or a traced value does not print its JSON value at its path."""
    plain = render(copy.deepcopy(res))
    marked, calls = traced_render(render, res, modules)
    problems = []
    if strip(marked) != plain:
        problems.append("rendering with traced values changes the Markdown")
    toks = tokens(marked, res)
    traced, untraced = [], []
    for t in toks:
        c = calls[t.call] if t.call is not None else None
        if c is None or c.path is None:
            untraced.append(t)
            continue
        value = at(res, c.path)
        expect = common.fmt(value, *c.args, **c.kwargs) if c.how == "fmt" else repr(value)
        if expect != c.text or value != c.value:
            problems.append(f"{t.text!r} at {c.path} prints {c.text!r}, the value gives "
                            f"{expect!r}")
        traced.append(t)
    return traced, untraced, problems


def unexplained(untraced: list[Token], allowed, width: int = 160
                ) -> tuple[list[str], list[int]]:
    """The untraced numbers that no ``allowed`` entry covers (each as its text and the start
    of its line, ``width`` characters) and the indices of the entries that covered none.
    ``allowed``: (pattern over the printed line that must span the number, reason) pairs."""
    used, loose = set(), []
    for t in untraced:
        hit = [i for i, (pat, _) in enumerate(allowed)
               if any(m.start() <= t.col < m.end() for m in re.finditer(pat, t.line))]
        used.update(hit)
        if not hit:
            loose.append(f"{t.text!r} in: {t.line[:width]}")
    return loose, [i for i in range(len(allowed)) if i not in used]


def perturbed(value, sign: int = 1):
    """A value that prints differently at any precision (ints stay ints), moved up
    (sign 1) or down (-1): a value printed as the largest (smallest) of several stays
    the one printed when moved up (down)."""
    if isinstance(value, int):
        return value + sign
    return value + sign * (0.5 * abs(value) + 1.0)


def check_causal(render, res: dict, modules, paths) -> tuple[list, list[str], list]:
    """For each path: set that one JSON value to :func:`perturbed` (up, then down if the
    value is no longer printed) and re-render; every value traced at that path must now
    print the perturbed value. Returns (confirmed paths, failures, steering paths: values
    the rendering uses as a key or an index, so that a perturbed one cannot render)."""
    confirmed, bad, steering = [], [], []
    tagged = tag(res)
    for path in paths:
        parent = at(tagged, path[:-1])
        old = parent[path[-1]]
        seen = []
        for sign in (1, -1):
            new = perturbed(at(res, path), sign)
            parent[path[-1]] = tag(new, path)
            try:
                _, calls = traced_render(render, res, modules, tagged)
            except (KeyError, IndexError, TypeError):
                seen = None
                break
            finally:
                parent[path[-1]] = old
            mine = [c for c in calls if c.path == path]
            want = [common.fmt(new, *c.args, **c.kwargs) if c.how == "fmt" else repr(new)
                    for c in mine]
            seen.append((new, [c.text for c in mine]))
            if mine:
                break
        if seen is None:
            steering.append(path)
        elif seen[-1][1] and seen[-1][1] == want:
            confirmed.append(path)
        else:
            bad.append(f"{path}: perturbed to {seen}, which does not print the new value")
    return confirmed, bad, steering


def whole_png(path) -> bool:
    """A PNG file written to its end: the signature first, the IEND chunk last (a file cut
    short, or a placeholder, fails)."""
    b = path.read_bytes()
    return b[:8] == b"\x89PNG\r\n\x1a\n" and b[-8:-4] == b"IEND" and len(b) > 100
