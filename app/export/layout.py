r"""A step's math laid out for a column of a given width: the page's derivation (``POST /api/layout``) and the
exports share these rules, with :mod:`app.export.latex`'s line breaking.

A step becomes a list of *blocks*, each ``{"math": latex}`` (one display) or ``{"prose": [[kind, text], …]}``
(a sentence that wraps: ``("text", words)`` and ``("math", inline latex)`` pieces):

* a long sum is broken at top-level + − = and list separators into aligned lines
  (:func:`app.export.latex.break_lines`);
* an ``aligned`` block whose rows are too wide becomes one block a row, each broken;
* a matrix too wide for the column (a 6-axis C, thousands of characters) is written entry by entry,
  ``C_{kj} = …`` a block, its zero entries named once (:func:`app.export.latex.matrix_entries`);
* a table of conditions and descriptions (``\begin{array}{ll} condition & \text{…} \\ …``, the singular sets) becomes
  the condition as math and its description as prose, which wraps.

Widths are the rough character counts of :func:`app.export.latex.math_width`.

>>> blocks = page_blocks(r"C = \begin{bmatrix}a + b + c + d & 0 \\ 0 & e + f + g\end{bmatrix}", width=10)
>>> [block["math"] for block in blocks]
['C_{11} = a + b + c + d', 'C_{22} = e + f + g', '\\text{every other entry is } 0']
>>> page_blocks(r"\begin{array}{ll}s_{5} = 0 & \text{wrist: axes }4\text{ and }6\text{ in line}\end{array}", width=80)
[{'math': 's_{5} = 0'}, {'prose': [['text', 'wrist: axes '], ['math', '4'], ['text', ' and '], ['math', '6'], ['text', ' in line']]}]
"""

from __future__ import annotations

import re

from app.export.latex import aligned_rows, break_lines, math_width, matrix_entries, matrix_width, split_top

MIN_WIDTH = 8  # no column is laid out narrower than this many characters

_CONDITIONS = re.compile(r"\\begin\{array\}\{ll\}(?P<body>.*)\\end\{array\}", re.S)


def _prose(cell: str) -> list[list[str]]:
    r"""``\text{a }x\text{ b}`` → [["text", "a "], ["math", "x"], ["text", " b"]]."""
    parts: list[list[str]] = []
    position = 0
    for match in re.finditer(r"\\text\{([^{}]*)\}", cell):
        if cell[position:match.start()].strip():
            parts.append(["math", cell[position:match.start()].strip()])
        parts.append(["text", match.group(1)])
        position = match.end()
    if cell[position:].strip():
        parts.append(["math", cell[position:].strip()])
    return parts


def _condition_rows(latex: str) -> list[tuple[str, str]] | None:
    """The (condition, description) rows of a step that is one ``array{ll}`` of math and ``\\text`` descriptions."""
    match = _CONDITIONS.fullmatch(latex.strip())
    if match is None:
        return None
    rows = []
    for row in split_top(match.group("body"), r"\\"):
        if not row.strip():
            continue
        cells = split_top(row, "&")
        if len(cells) != 2 or r"\text" not in cells[1]:
            return None
        rows.append((cells[0].strip(), cells[1].strip()))
    return rows or None


def page_blocks(latex: str, width: int) -> list[dict]:
    """The blocks of one step for a column ``width`` characters wide (module docstring); math that is not well
    formed (unbalanced braces) comes back as it is, one display.

    >>> page_blocks("x = {a + b", 8)
    [{'math': 'x = {a + b'}]
    """
    try:
        return _blocks(latex, max(MIN_WIDTH, int(width)))
    except ValueError:
        return [{"math": latex}]


def _blocks(latex: str, limit: int) -> list[dict]:
    conditions = _condition_rows(latex)
    if conditions is not None:
        blocks: list[dict] = []
        for condition, description in conditions:
            blocks += [{"math": break_lines(condition, limit)}, {"prose": _prose(description)}]
        return blocks
    if math_width(latex) <= limit:
        return [{"math": latex}]
    if latex.lstrip().startswith(r"\text{"):  # a sentence with some math in it: prose, which wraps
        return [{"prose": _prose(latex)}]
    entries = matrix_entries(latex) if matrix_width(latex) > limit else None
    if entries is not None:
        before, lines = entries
        return [{"math": break_lines(line, limit)} for line in ([before] if before else []) + lines]
    rows = aligned_rows(latex)
    if rows is not None and max(math_width(row) for row in rows) > limit:
        return [{"math": break_lines(row, limit)} for row in rows]
    return [{"math": break_lines(latex, limit)}]


def fitted_width(latex: str, fit: float) -> int:
    """The column's width in characters, from how much of the step's natural rendered width it holds: ``fit`` =
    available / rendered (pixels, measured by the page), so the character count needs no font metrics.

    >>> fitted_width(r"a + b + c + d", 0.5)
    8
    """
    return max(MIN_WIDTH, int(math_width(latex) * min(1.0, max(0.0, fit))))


def layout_task(items: list[tuple[str, float]]) -> list[list[dict]]:
    """``POST /api/layout`` in a worker: the blocks of each (latex, fit) for the page."""
    return [page_blocks(latex, fitted_width(latex, fit)) for latex, fit in items]
