"""The expression language of DH cells, parsed safely.

User text never reaches ``eval``, ``sympify`` or ``parse_expr``: it is parsed by
Python's ``ast`` module and only a whitelist of node types is turned, by this
module, into sympy objects.  The language (docs/contract.md, "Robot spec"):

* numbers (decimals become exact rationals, every digit typed kept), ``+ - * / ** ^`` and parentheses,
* names of real symbols (ASCII letters, digits and ``_``, not starting with ``_``),
* ``pi`` and the functions ``sin cos tan asin acos atan atan2 sqrt Abs``.

Habits from the textbook get a message naming them rather than "syntax
error": the star that marks the joint variable (``q1*``), a degree sign, a
Greek letter, implicit multiplication (``2q1``) and a call without
parentheses (``cos q1``).

Caps are checked before anything is built: 200 characters a cell, a nesting
depth of 40, exponents of at most 64 in absolute value and integers of at most
4096 bits (so ``9**9**9**9`` is refused at once instead of hanging).

>>> parse_expression("a2*cos(q1) + 0.5")
a2*cos(q1) + 1/2
>>> parse_expression("q1^2")
q1**2
>>> parse_expression("__import__('os')")
Traceback (most recent call last):
...
app.model.expressions.ExpressionError: unknown function '__import__'; allowed: sin, cos, tan, asin, acos, atan, atan2, sqrt, Abs
"""

from __future__ import annotations

import ast
import decimal
import math
import re
from collections.abc import Callable, Mapping

import sympy

MAX_CELL_LENGTH = 200
MAX_DEPTH = 40
MAX_EXPONENT = 64
MAX_INTEGER_BITS = 4096

NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
FUNCTIONS: dict[str, tuple[Callable[..., sympy.Expr], int]] = {
    "sin": (sympy.sin, 1),
    "cos": (sympy.cos, 1),
    "tan": (sympy.tan, 1),
    "asin": (sympy.asin, 1),
    "acos": (sympy.acos, 1),
    "atan": (sympy.atan, 1),
    "atan2": (sympy.atan2, 2),
    "sqrt": (sympy.sqrt, 1),
    "Abs": (sympy.Abs, 1),
}
# Names a student may type meaning "not a number" or infinity: refused, never symbols.
NOT_A_NUMBER_NAMES = {"nan", "inf", "infinity", "oo", "zoo"}
RESERVED_NAMES = set(FUNCTIONS) | {"pi"}


class ExpressionError(ValueError):
    """A cell that is not in the expression language; the message says why."""


def symbol(name: str) -> sympy.Symbol:
    """The real symbol called ``name``; every symbol of dhlab is real.

    >>> symbol("q1").is_real
    True
    """
    return sympy.Symbol(name, real=True)


def check_name(name: str) -> str:
    """Return ``name`` if it may name a symbol, else raise ExpressionError.

    >>> check_name("lc1")
    'lc1'
    >>> check_name("sin")
    Traceback (most recent call last):
    ...
    app.model.expressions.ExpressionError: 'sin' is a function or constant, not a name
    """
    if not isinstance(name, str) or not name:
        raise ExpressionError("a name must be a non-empty string")
    if not name.isascii():
        raise ExpressionError(f"only ASCII letters, digits and '_' may form a name ({name!r})")
    if name.startswith("_"):
        raise ExpressionError(f"names may not start with '_' ({name!r})")
    if not NAME_PATTERN.match(name):
        raise ExpressionError(f"{name!r} is not a valid name (letters, digits and '_', starting with a letter)")
    if name.lower() in NOT_A_NUMBER_NAMES:
        raise ExpressionError(f"{name!r} is not a finite number; every value must be finite")
    if name in RESERVED_NAMES:
        raise ExpressionError(f"{name!r} is a function or constant, not a name")
    return name


def _decimal_to_rational(value: float | int) -> sympy.Rational:
    if isinstance(value, bool):
        raise ExpressionError("booleans are not numbers here")
    if isinstance(value, int):
        if value.bit_length() > MAX_INTEGER_BITS:
            raise ExpressionError(f"integers may have at most {MAX_INTEGER_BITS} bits")
        return sympy.Integer(value)
    if not math.isfinite(value):
        raise ExpressionError("numbers must be finite")
    # repr gives the shortest decimal that round-trips, i.e. what the user typed.
    return sympy.Rational(repr(value))


def _decimal_literal(literal: str) -> sympy.Rational:
    """The exact value of a decimal literal as typed (``1e-3``, ``0.4318``), within the integer cap."""
    parts = decimal.Decimal(literal).as_tuple()
    if (len(parts.digits) + abs(parts.exponent)) * math.log2(10) > MAX_INTEGER_BITS:
        raise ExpressionError(f"the number {literal} needs more than {MAX_INTEGER_BITS} bits")
    return sympy.Rational(literal)


def number(value: float | int | str) -> sympy.Expr:
    """An exact sympy number from a JSON/YAML number (cells may be plain numbers).

    >>> number(0.1)
    1/10
    """
    if isinstance(value, str):
        return parse_expression(value)
    return _decimal_to_rational(value)


def _check_power(base: sympy.Expr, exponent: sympy.Expr) -> None:
    if exponent.free_symbols:
        raise ExpressionError("an exponent must be a number, not contain symbols")
    if not exponent.is_number or not exponent.is_real:
        raise ExpressionError("an exponent must be a real number")
    magnitude = abs(float(exponent))
    if magnitude > MAX_EXPONENT:
        raise ExpressionError(f"exponents may be at most {MAX_EXPONENT} in absolute value")
    if base.is_Rational and exponent.is_Integer:
        bits = max(abs(base.p).bit_length(), abs(base.q).bit_length())
        if bits * magnitude > MAX_INTEGER_BITS:
            raise ExpressionError(f"the number {base}**{exponent} has more than {MAX_INTEGER_BITS} bits")


class _Builder:
    """Turn a whitelisted ``ast`` tree into a sympy expression."""

    def __init__(self, names: Mapping[str, sympy.Expr] | None, source: str = ""):
        self.names = names
        self.source = source  # the parsed text: a decimal literal is read from it, not from its float

    def build(self, node: ast.AST, depth: int = 0) -> sympy.Expr:
        if depth > MAX_DEPTH:
            raise ExpressionError(f"the expression is nested more than {MAX_DEPTH} levels deep")
        method = getattr(self, "_" + type(node).__name__, None)
        if method is None:
            raise ExpressionError(f"{_describe(node)} is not allowed in an expression")
        return method(node, depth + 1)

    def _Expression(self, node: ast.Expression, depth: int) -> sympy.Expr:
        return self.build(node.body, depth)

    def _Constant(self, node: ast.Constant, depth: int) -> sympy.Expr:
        if isinstance(node.value, float):
            if not math.isfinite(node.value):
                raise ExpressionError("numbers must be finite")
            # exactly the digits typed, however many (a float keeps 17): 0.123456789012345678901 stays itself
            literal = ast.get_source_segment(self.source, node)
            return _decimal_literal(literal.replace("_", "")) if literal else _decimal_to_rational(node.value)
        if isinstance(node.value, int) and not isinstance(node.value, bool):
            return _decimal_to_rational(node.value)
        raise ExpressionError(f"{_describe(node)} is not allowed in an expression")

    def _Name(self, node: ast.Name, depth: int) -> sympy.Expr:
        name = node.id
        if name == "pi":
            return sympy.pi
        if name in FUNCTIONS:
            raise ExpressionError(f"the function {name!r} must be called, e.g. {name}(q1)")
        check_name(name)
        if self.names is not None and name in self.names:
            return self.names[name]
        return symbol(name)

    def _UnaryOp(self, node: ast.UnaryOp, depth: int) -> sympy.Expr:
        operand = self.build(node.operand, depth)
        if isinstance(node.op, ast.USub):
            return -operand
        if isinstance(node.op, ast.UAdd):
            return operand
        raise ExpressionError(f"the operator {_OPERATOR_NAMES.get(type(node.op), '?')} is not allowed")

    def _BinOp(self, node: ast.BinOp, depth: int) -> sympy.Expr:
        # Walk a left-leaning chain (a + b - c * d ...) iteratively: a long flat sum is not deep nesting.
        chain = []
        while isinstance(node, ast.BinOp) and type(node.op) in _CHAINED:
            chain.append(node)
            node = node.left
        if chain:
            result = self.build(node, depth)
            for link in reversed(chain):
                result = self._combine(type(link.op), result, self.build(link.right, depth))
            return result
        return self._combine(type(node.op), self.build(node.left, depth), self.build(node.right, depth))

    def _combine(self, op: type, left: sympy.Expr, right: sympy.Expr) -> sympy.Expr:
        if op not in _BINARY:
            raise ExpressionError(f"the operator {_OPERATOR_NAMES.get(op, '?')} is not allowed")
        if op is ast.Pow:
            _check_power(left, right)
            return _real(left**right, "the power")
        if op is ast.Div and right == 0:
            raise ExpressionError("division by zero")
        return _BINARY[op](left, right)

    def _Call(self, node: ast.Call, depth: int) -> sympy.Expr:
        if not isinstance(node.func, ast.Name):
            raise ExpressionError("only the functions sin cos tan asin acos atan atan2 sqrt Abs may be called")
        name = node.func.id
        if name not in FUNCTIONS:
            raise ExpressionError(
                f"unknown function {name!r}; allowed: {', '.join(FUNCTIONS)}"
            )
        if node.keywords:
            raise ExpressionError(f"{name}() takes no keyword arguments")
        function, arity = FUNCTIONS[name]
        if len(node.args) != arity:
            raise ExpressionError(f"{name}() takes {arity} argument{'s' if arity > 1 else ''}, got {len(node.args)}")
        args = [self.build(arg, depth) for arg in node.args]
        result = function(*args)
        if result.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            raise ExpressionError(f"{name}() is undefined here")
        return _real(result, f"{name}()")


def _real(value: sympy.Expr, what: str) -> sympy.Expr:
    if value.is_number and value.is_extended_real is False:
        raise ExpressionError(f"{what} is not a real number here")
    return value


_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: None,
}
_CHAINED = (ast.Add, ast.Sub, ast.Mult, ast.Div)
_OPERATOR_NAMES = {
    ast.FloorDiv: "'//'", ast.Mod: "'%'", ast.MatMult: "'@'", ast.LShift: "'<<'",
    ast.RShift: "'>>'", ast.BitOr: "'|'", ast.BitXor: "'^'", ast.BitAnd: "'&'", ast.Invert: "'~'", ast.Not: "'not'",
}
_NODE_NAMES = {
    "Attribute": "attribute access ('.')", "Subscript": "indexing ('[]')", "Lambda": "'lambda'",
    "Compare": "a comparison", "BoolOp": "'and'/'or'", "IfExp": "'if ... else'",
    "List": "a list", "Tuple": "a tuple (',')", "Dict": "a dictionary", "Set": "a set",
    "ListComp": "a comprehension", "GeneratorExp": "a comprehension", "Starred": "'*'",
    "NamedExpr": "':='", "JoinedStr": "a string", "Await": "'await'", "Yield": "'yield'",
}


def _describe(node: ast.AST) -> str:
    if isinstance(node, ast.Constant):
        kind = "a string" if isinstance(node.value, str) else f"the constant {node.value!r}"
        return kind
    return _NODE_NAMES.get(type(node).__name__, f"'{type(node).__name__}'")


# A name marked with the book's star: followed by the end, ')', ',' or a spaced '+'/'-'
# ("q1* + pi/2" would otherwise parse silently as q1*(+pi/2)).
_STARRED_NAME = re.compile(r"\b([A-Za-z][A-Za-z0-9_]*)\s*\*(?!\*)\s*(?=$|[),]|[+-]\s)")
_GREEK = {
    "θ": "theta (or q)", "ϑ": "theta (or q)", "α": "alpha", "π": "pi", "Δ": "a name such as d",
    "δ": "a name such as d", "φ": "phi", "ψ": "psi", "β": "beta", "γ": "gamma",
}
_NUMBER_THEN_NAME = re.compile(r"(?<![A-Za-z0-9_.])(\d+(?:\.\d*)?)\s*([A-Za-z][A-Za-z0-9_]*)")
_CALL_WITHOUT_PARENTHESES = re.compile(r"\b(" + "|".join(FUNCTIONS) + r")\s+([A-Za-z0-9_.]+)")


def textbook_habit(text: str) -> str | None:
    """A message for a cell written the way the book prints it, or None.

    >>> textbook_habit("d1*")
    'drop the *: the book marks the joint variable with it (write d1)'
    >>> textbook_habit("90°")
    'write angles in radians without the degree sign: 90° is pi/2, 30° is pi/6'
    >>> textbook_habit("a2*cos(q1)") is None
    True
    """
    starred = _STARRED_NAME.search(text)
    if starred:
        return f"drop the *: the book marks the joint variable with it (write {starred.group(1)})"
    if "°" in text:
        return "write angles in radians without the degree sign: 90° is pi/2, 30° is pi/6"
    for letter, name in _GREEK.items():
        if letter in text:
            return f"write {letter!r} in ASCII letters: {name}"
    return None


def _syntax_habit(text: str) -> str | None:
    """A message for a syntax error that a textbook habit explains, or None."""
    implicit = _NUMBER_THEN_NAME.search(text)
    if implicit and not re.fullmatch(r"[eE][+-]?\d*", implicit.group(2)):
        number, name = implicit.groups()
        return f"write the product with '*': {number}*{name}, not {number}{name}"
    call = _CALL_WITHOUT_PARENTHESES.search(text)
    if call:
        return f"a function's argument goes in parentheses: {call.group(1)}({call.group(2)})"
    return None


def _parenthesis_depth(text: str) -> int:
    depth = deepest = 0
    for char in text:
        if char == "(":
            depth += 1
            deepest = max(deepest, depth)
        elif char == ")":
            depth -= 1
    return deepest


def parse_expression(
    text: str | int | float,
    names: Mapping[str, sympy.Expr] | None = None,
    max_length: int = MAX_CELL_LENGTH,
) -> sympy.Expr:
    """Parse one cell of the expression language into a sympy expression.

    ``names`` optionally maps names to expressions (the answer checker uses it
    for textbook shorthand such as ``c23``); other names become real symbols.
    ``max_length`` is raised only to read back dhlab's own (long) results.

    >>> parse_expression("atan2(1, 1)")
    pi/4
    >>> parse_expression("9**9**9**9")
    Traceback (most recent call last):
    ...
    app.model.expressions.ExpressionError: exponents may be at most 64 in absolute value
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return _decimal_to_rational(text)
    if not isinstance(text, str):
        raise ExpressionError("an expression must be a string or a number")
    if len(text) > max_length:
        raise ExpressionError(f"an expression may have at most {max_length} characters (this one has {len(text)})")
    stripped = text.strip()
    if not stripped:
        raise ExpressionError("the expression is empty")
    habit = textbook_habit(stripped)
    if habit:
        raise ExpressionError(habit)
    for position, char in enumerate(text):
        if not char.isascii() or (not char.isprintable() and char not in " \t"):
            raise ExpressionError(f"character {char!r} at position {position + 1} is not allowed (ASCII only)")
    if _parenthesis_depth(stripped) > MAX_DEPTH:
        raise ExpressionError(f"the expression is nested more than {MAX_DEPTH} levels deep")
    try:
        # '^' means power with the precedence of '**' (Python would read it as XOR, binding looser than '+')
        tree = ast.parse(stripped.replace("^", "**"), mode="eval")
    except SyntaxError as error:
        habit = _syntax_habit(stripped)
        if habit:
            raise ExpressionError(habit) from None
        where = f" at position {error.offset}" if error.offset else ""
        raise ExpressionError(f"syntax error{where}: {error.msg}") from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError("the expression cannot be parsed") from None
    expression = _Builder(names, stripped.replace("^", "**")).build(tree)
    if expression.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise ExpressionError("the expression is not a finite number")
    return expression


def typed_forms(value: str | int | float) -> tuple[bool, bool]:
    """How a cell (already accepted by :func:`parse_expression`) writes its numbers: (it has a decimal
    literal, it divides by a whole number).  :mod:`app.model.numbers` prints the robot's results the same way.

    >>> typed_forms("0.4318"), typed_forms("l1/2"), typed_forms("q2 - pi/2"), typed_forms(0.5), typed_forms(3)
    ((True, False), (False, True), (False, True), (True, False), (False, False))
    """
    if isinstance(value, float):
        return True, False
    if not isinstance(value, str):
        return False, False
    tree = ast.parse(value.strip().replace("^", "**"), mode="eval")  # accepted already: bounded and whitelisted
    decimal_typed = divided = False
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, float):
            decimal_typed = True
        elif (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div) and isinstance(node.right, ast.Constant)
              and isinstance(node.right.value, int)):
            divided = True
    return decimal_typed, divided
