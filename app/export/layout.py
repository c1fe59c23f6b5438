r"""A step's math laid out for a column of a given width: the page's derivation (``POST /api/layout``) and the
exports share these rules, with :mod:`app.export.latex`'s line breaking.

A step becomes a list of *blocks*, each ``{"math": latex}`` (one display) or ``{"prose": [[kind, text], …]}``
(a sentence that wraps: ``("text", words)`` and ``("math", inline latex)`` pieces):

* a long sum is broken at top-level + − = and list separators into aligned lines
  (:func:`app.export.latex.break_lines`);
* an ``aligned`` block whose rows are too wide becomes one block a row, each broken;
* a matrix too wide for the column (a 6-axis C, thousands of characters) is written entry by entry,
  ``C_{kj} = …`` a block, its zero entries named once (:func:`matrix_entries`);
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

from app.export.latex import aligned_rows, break_lines, math_width
from app.export.text import scan

MIN_WIDTH = 8  # no column is laid out narrower than this many characters

_FINAL_MATRIX = re.compile(
    r"(?P<name>[^=]*?)\s*=\s*(?:(?P<product>[^=]*?)\s*=\s*)?\\begin\{bmatrix\}(?P<body>.*)\\end\{bmatrix\}\s*$", re.S)
_CONDITIONS = re.compile(r"\\begin\{array\}\{ll\}(?P<body>.*)\\end\{array\}", re.S)


def _split_top(latex: str, separator: str) -> list[str]:
    """``latex`` cut at each top-level ``separator`` token (``\\\\`` or ``&``), outside braces and environments."""
    pieces, start = [], 0
    for token in scan(latex):
        if token.top and token.text == separator:
            pieces.append(latex[start:token.start])
            start = token.start + len(token.text)
    pieces.append(latex[start:])
    return pieces


def _entry_name(name: str, k: int, j: int, wide: bool) -> str:
    """C, k, j → C_{kj}; D(q) → D_{kj}; T_{0}^{6} → (T_{0}^{6})_{kj}; indices with a comma past 9."""
    name = re.sub(r"\(q\)$", "", name.strip())
    index = f"{k},{j}" if wide else f"{k}{j}"
    return f"{name}_{{{index}}}" if re.fullmatch(r"[A-Za-z]", name) else rf"\left({name}\right)_{{{index}}}"


def matrix_entries(latex: str) -> tuple[str, list[str]] | None:
    r"""A step that ends with a matrix ``X = \begin{bmatrix}…\end{bmatrix}``: (what comes before it, without its
    trailing separator, or ""; the entries as ``X_{kj} = …``, the zero ones left out and named in one last line).
    None for any other step (no final matrix, or a matrix of matrices).

    >>> matrix_entries(r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = \begin{bmatrix}x & 0 \\ y & z\end{bmatrix}")
    ('C_{kj} = \\sum_i c_{ijk}\\dot q_i', ['C_{11} = x', 'C_{21} = y', 'C_{22} = z', '\\text{every other entry is } 0'])
    """
    final = _final_matrix(latex)
    if final is None:
        return None
    cut, match = final
    rows = [_split_top(row, "&") for row in _split_top(match.group("body"), r"\\")]
    wide = len(rows) > 9 or max(len(row) for row in rows) > 9
    entries, zeros = [], 0
    for k, row in enumerate(rows, start=1):
        for j, entry in enumerate(row, start=1):
            if entry.strip() == "0":
                zeros += 1
            else:
                entries.append(f"{_entry_name(match.group('name'), k, j, wide)} = {entry.strip()}")
    if zeros:
        entries.append(r"\text{every other entry is } 0")
    before = latex[:cut].strip()
    if match.group("product"):  # T_0^6 = A_1 ⋯ A_6 = [ … ]: the product stays a line of its own
        product = f"{match.group('name').strip()} = {match.group('product').strip()}"
        before = f"{before},\\quad {product}" if before else product
    return before, entries


def _final_matrix(latex: str) -> tuple[int, re.Match] | None:
    r"""Where the final ``X = \begin{bmatrix}…\end{bmatrix}`` of a step starts (0, or the position of the top-level
    ``,\quad`` before it) and its match (name, body); None when the step does not end with one such matrix."""
    if not latex.rstrip().endswith(r"\end{bmatrix}"):
        return None
    tokens = scan(latex)
    cut, rest = 0, latex.strip()
    for index in range(len(tokens) - 2, -1, -1):  # the last top-level ",\quad" (or ",\;"): what follows may be it
        token = tokens[index]
        if token.top and token.text == "," and tokens[index + 1].text in (r"\quad", r"\qquad", r"\;"):
            cut, rest = token.start, latex[tokens[index + 1].start + len(tokens[index + 1].text):].strip()
            break
    match = _FINAL_MATRIX.fullmatch(rest)
    if match is None or r"\begin{bmatrix}" in match.group("body") or not match.group("name").strip():
        return None
    return cut, match


def matrix_width(latex: str) -> int:
    """The width of the final matrix of a step (0 when it has none)."""
    final = _final_matrix(latex)
    return math_width(r"\begin{bmatrix}" + final[1].group("body") + r"\end{bmatrix}") if final else 0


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
    for row in _split_top(match.group("body"), r"\\"):
        if not row.strip():
            continue
        cells = _split_top(row, "&")
        if len(cells) != 2 or r"\text" not in cells[1]:
            return None
        rows.append((cells[0].strip(), cells[1].strip()))
    return rows or None


def page_blocks(latex: str, width: int) -> list[dict]:
    """The blocks of one step for a column ``width`` characters wide (module docstring)."""
    limit = max(MIN_WIDTH, int(width))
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
