"""Safe arithmetic expressions for problem files and model definitions.

User text is parsed with :func:`ast.parse` and walked against a whitelist: numbers, declared
names, ``+ - * / **``, unary signs, parentheses and a short list of functions.  Nothing is ever
passed to ``eval``; attribute access, subscripts, lambdas, comprehensions, keyword arguments and
calls outside the whitelist are rejected before anything is evaluated.
"""

from __future__ import annotations

import ast
import math
import unicodedata
from collections.abc import Iterable, Mapping
from typing import Any

from .errors import InputError

__all__ = ["FUNCTIONS", "Expression", "evaluate_bound", "parse_bound", "parse_expression"]

#: Functions allowed in expressions, with their numeric implementations.
FUNCTIONS = {
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "asin": math.asin,
    "acos": math.acos,
    "atan": math.atan,
    "sinh": math.sinh,
    "cosh": math.cosh,
    "tanh": math.tanh,
    "exp": math.exp,
    "log": math.log,
    "sqrt": math.sqrt,
    "abs": abs,
}

#: Named constants allowed in expressions.
CONSTANTS = {"pi": math.pi, "e": math.e}

_MAX_LENGTH = 2000  # long enough for any hand-written model, short enough to bound parse work
#: Largest numeric exponent (in magnitude) in an expression built symbolically.
MAX_EXPONENT = 1000
#: Most decimal digits of a power of two numbers built symbolically (a double has ~308).
MAX_DIGITS = 400
#: Deepest nesting of an expression (see :func:`_depth`); hand-written models need < 20.
MAX_DEPTH = 100

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
#: Operators that sympy flattens into one n-ary node (a chain of them counts as one level).
_GROUP: dict[type, str] = {ast.Add: "sum", ast.Sub: "sum", ast.Mult: "product", ast.Div: "product"}
_UNARY = {ast.UAdd: lambda a: +a, ast.USub: lambda a: -a}


class Expression:
    """A validated arithmetic expression.

    Parameters
    ----------
    text : str
        The source text, already checked by :func:`parse_expression`.
    tree : ast.Expression
        Its syntax tree.
    names : frozenset of str
        The free names (parameters or states) it uses.
    """

    __slots__ = ("names", "text", "tree")

    def __init__(self, text: str, tree: ast.Expression, names: frozenset[str]):
        self.text = text
        self.tree = tree
        self.names = names

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    @property
    def is_constant(self) -> bool:
        """True when the expression uses no free names."""
        return not self.names

    def evaluate(self, values: Mapping[str, float]) -> float:
        """Evaluate with floating-point arithmetic.

        Parameters
        ----------
        values : mapping of str to float
            A value for every free name.

        Returns
        -------
        float
        """
        body = self.tree.body
        # a number or a bare name (most matrix entries): no tree walk (a study builds
        # thousands of problems, 29 entries each for the benchmark)
        try:
            if isinstance(body, ast.Constant):
                result = float(body.value)  # type: ignore[arg-type]  # a validated number
            elif isinstance(body, ast.Name) and isinstance(values.get(body.id), float | int):
                result = float(values[body.id])
            else:
                result = self._walk(body, values)
        except OverflowError:  # an integer beyond the range of floating point
            raise InputError(f"expression `{_clip(self.text)}` cannot be evaluated: a result is"
                             " beyond the range of floating point (about 1e308)") from None
        if not math.isfinite(result):
            raise InputError(f"expression `{self.text}` evaluates to {result}")
        return result

    def _walk(self, body: ast.AST, values: Mapping[str, float]) -> float:
        """The tree walk of :meth:`evaluate` (an overflow is left to the caller's message)."""
        try:
            return float(_evaluate(body, values))
        except (ZeroDivisionError, ValueError, TypeError) as exc:
            raise InputError(f"expression `{self.text}` cannot be evaluated: {exc}") from None

    def to_sympy(self, symbols: Mapping[str, object]):
        """Build the equivalent sympy expression (no string is handed to sympy).

        Parameters
        ----------
        symbols : mapping of str to sympy.Symbol
            A symbol for every free name.
        """
        import sympy

        functions = {name: getattr(sympy, "Abs" if name == "abs" else name) for name in FUNCTIONS}
        constants = {"pi": sympy.pi, "e": sympy.E}
        return _to_sympy(self.tree.body, symbols, functions, constants, sympy, self.text)


def _fold(root: ast.AST, leaf, binary, unary, call):
    """Post-order fold of a validated tree without recursion (1,000 terms are fine).

    ``leaf(node)`` gives a value for a constant or a name; ``binary(node, a, b)``,
    ``unary(node, a)`` and ``call(node, a)`` combine the values of the children.
    """
    stack: list[tuple[ast.AST, bool]] = [(root, False)]
    values: list[Any] = []
    while stack:
        node, expanded = stack.pop()
        if isinstance(node, ast.Constant | ast.Name):
            values.append(leaf(node))
        elif not expanded:
            stack.append((node, True))
            children = _children(node)
            stack.extend((child, False) for child in reversed(children))
        elif isinstance(node, ast.BinOp):
            right = values.pop()
            values.append(binary(node, values.pop(), right))
        elif isinstance(node, ast.UnaryOp):
            values.append(unary(node, values.pop()))
        else:  # a whitelisted call of one argument
            values.append(call(node, values.pop()))
    return values.pop()


def _children(node: ast.AST) -> list[ast.AST]:
    if isinstance(node, ast.BinOp):
        return [node.left, node.right]
    if isinstance(node, ast.UnaryOp):
        return [node.operand]
    return list(node.args)  # type: ignore[attr-defined]  # validated: a call


def _power(base: float, exponent: float) -> float:
    """``base ** exponent`` in floats; an out-of-range result raises instead of wrapping."""
    result = base**exponent
    if isinstance(result, complex):
        raise ValueError(f"{base:g} ** {exponent:g} is not a real number")
    return result


def _evaluate(node: ast.AST, values: Mapping[str, float]) -> float:
    def leaf(node):
        if isinstance(node, ast.Constant):
            return float(node.value)
        if node.id in values:
            return float(values[node.id])
        return CONSTANTS[node.id]

    def binary(node, a, b):
        if isinstance(node.op, ast.Pow):
            return _power(a, b)
        return _BINARY[type(node.op)](a, b)

    def call(node, a):
        function: Any = FUNCTIONS[node.func.id]
        return function(a)

    return _fold(node, leaf, binary, lambda node, a: _UNARY[type(node.op)](a), call)


def _to_sympy(node, symbols, functions, constants, sympy, where):
    def leaf(node):
        if isinstance(node, ast.Constant):
            value = node.value
            return sympy.Integer(value) if isinstance(value, int) else sympy.Float(value)
        if node.id in symbols:
            return symbols[node.id]
        return constants[node.id]

    def binary(node, a, b):
        if isinstance(node.op, ast.Pow):
            _check_power(a, b, where, sympy)
        return _BINARY[type(node.op)](a, b)

    def call(node, a):
        return functions[node.func.id](a)

    return _fold(node, leaf, binary, lambda node, a: _UNARY[type(node.op)](a), call)


def _check_power(base, exponent, where: str, sympy) -> None:
    """Refuse powers whose exact (symbolic) value would take unbounded time to build.

    sympy computes ``9**9**9`` or ``(1/2)**1000000000`` exactly; a numeric exponent beyond
    ``MAX_EXPONENT`` in magnitude, or a numeric power with more than ``MAX_DIGITS`` digits, is
    bad input (no model needs either; a double holds only about 308 digits).
    """
    if not isinstance(exponent, sympy.Number):
        return
    if abs(exponent) > MAX_EXPONENT:
        raise InputError(
            f"`{where}`: exponent {_short(exponent)} is too large (at most {MAX_EXPONENT} in"
            " magnitude is allowed)"
        )
    if isinstance(base, sympy.Number) and base != 0:
        digits = abs(float(exponent)) * abs(math.log10(abs(float(base)) or 1e-308))
        if digits > MAX_DIGITS:
            raise InputError(
                f"`{where}`: the power {_short(base)} ** {_short(exponent)} has about"
                f" {digits:.3g} digits (at most {MAX_DIGITS} are allowed)"
            )


def _short(value) -> str:
    text = str(value)
    return text if len(text) <= 24 else f"{float(value):.6g}"


def _describe(node: ast.AST) -> str:
    names = {
        ast.Attribute: "attribute access",
        ast.Subscript: "subscripts",
        ast.Lambda: "lambda",
        ast.Call: "calls",
        ast.Compare: "comparisons",
        ast.BoolOp: "boolean operators",
        ast.IfExp: "conditional expressions",
        ast.ListComp: "comprehensions",
        ast.GeneratorExp: "comprehensions",
        ast.NamedExpr: "assignment expressions",
    }
    return names.get(type(node), type(node).__name__)


def _check_characters(source: str, where: str) -> None:
    """Refuse names that Unicode normalisation would turn into other names.

    Python's parser reads identifiers in NFKC form, so ``𝐤`` (mathematical bold k) would
    silently mean the parameter ``k``.  Names that are already normalised (``ω``) are fine.
    """
    if source.isascii():
        return
    for char in dict.fromkeys(source):
        normal = unicodedata.normalize("NFKC", char)
        if normal != char:
            raise InputError(
                f"`{where}`: character `{char}` (U+{ord(char):04X}) in `{_clip(source)}` would"
                f" be read as `{normal}`; write `{normal}` instead"
            )


def _depth(root: ast.AST) -> int:
    """Nesting depth of an expression, a chain of ``+ -`` or of ``* /`` counting once.

    ``1+1+…+1`` is a left-leaning chain as deep as it is long, yet flat to sympy; a tower
    such as ``x**x**…**x`` or ``-(-(…))`` is not flattened and would make sympy recurse.
    """
    deepest = 0
    stack: list[tuple[ast.AST, int]] = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        if isinstance(node, ast.Constant | ast.Name):
            continue
        group = _GROUP.get(type(getattr(node, "op", None)))
        for child in _children(node):
            same = group is not None and _GROUP.get(type(getattr(child, "op", None))) == group
            stack.append((child, depth if same else depth + 1))
    return deepest


def _clip(source: str, width: int = 40) -> str:
    return source if len(source) <= width else source[: width - 1] + "…"


def parse_expression(
    text: str | float | int, names: Iterable[str], *, where: str = "expression"
) -> Expression:
    """Parse and validate an arithmetic expression.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"-k/m1"``; a number is accepted as a constant.
    names : iterable of str
        The names the expression may use (parameters, states).
    where : str
        How to name the expression in error messages, e.g. ``"A[2][0]"``.

    Returns
    -------
    Expression

    Raises
    ------
    InputError
        On a syntax error, an unknown name, or any construct outside the whitelist.
    """
    allowed = set(names)
    if isinstance(text, bool):
        raise InputError(f"`{where}` must be a number or an expression, got a boolean")
    if isinstance(text, int | float):
        if not math.isfinite(text):
            raise InputError(f"`{where}` must be finite, got {text}")
        text = repr(float(text)) if isinstance(text, float) else str(text)
    if not isinstance(text, str):
        raise InputError(
            f"`{where}` must be a number or an expression string, got {type(text).__name__}"
        )
    source = text.strip()
    if not source:
        raise InputError(f"`{where}` is an empty expression")
    if len(source) > _MAX_LENGTH:
        raise InputError(f"`{where}` is longer than {_MAX_LENGTH} characters")
    if "#" in source:  # Python would read the rest as a comment and drop it silently
        raise InputError(f"`{where}`: `#` is not allowed in `{source}` (no comments inside "
                         "an expression)")
    _check_characters(source, where)
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise InputError(f"`{where}`: syntax error in `{source}` ({exc.msg})") from None
    except (RecursionError, MemoryError):
        raise InputError(f"`{where}`: `{_clip(source)}` is nested too deeply") from None

    used: set[str] = set()
    for node in ast.walk(tree.body):
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise InputError(f"`{where}`: only numbers are allowed as literals in `{source}`")
        elif isinstance(node, ast.Name):
            if not isinstance(node.ctx, ast.Load):
                raise InputError(f"`{where}`: assignment is not allowed in `{source}`")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BINARY:
                raise InputError(
                    f"`{where}`: operator {type(node.op).__name__} is not allowed in `{source}`;"
                    " use + - * / **"
                )
        elif isinstance(node, ast.UnaryOp):
            if type(node.op) not in _UNARY:
                raise InputError(f"`{where}`: operator not allowed in `{source}`")
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                raise InputError(
                    f"`{where}`: only the functions {', '.join(sorted(FUNCTIONS))} may be called,"
                    f" in `{source}`"
                )
            if node.keywords or len(node.args) != 1:
                raise InputError(
                    f"`{where}`: `{node.func.id}` takes exactly one argument, in `{source}`"
                )
        elif isinstance(node, ast.operator | ast.unaryop | ast.expr_context):
            pass
        else:
            raise InputError(f"`{where}`: {_describe(node)} not allowed in `{source}`")

    depth = _depth(tree.body)
    if depth > MAX_DEPTH:
        raise InputError(f"`{where}`: `{_clip(source)}` is nested {depth} levels deep (at "
                         f"most {MAX_DEPTH}; a sum or product of many terms is fine)")
    called = {id(call.func) for call in ast.walk(tree.body) if isinstance(call, ast.Call)}
    for node in ast.walk(tree.body):
        if isinstance(node, ast.Name):
            if id(node) in called:
                continue
            if node.id in allowed:
                used.add(node.id)
            elif node.id not in CONSTANTS:
                known = ", ".join(sorted(allowed)) or "none"
                raise InputError(
                    f"`{where}`: unknown name `{node.id}` in `{source}` (known names: {known})"
                )
    return Expression(source, tree, frozenset(used))


def parse_bound(value, names, where: str, inputs: int):
    """A control bound: one expression, or one per input (a list of ``inputs``)."""
    if isinstance(value, list | tuple):
        if len(value) != inputs:
            raise InputError(f"`{where}` must be a number or {inputs} numbers (one per input), "
                             f"got {len(value)}")
        return [parse_expression(e, names, where=f"{where}[{j}]") for j, e in enumerate(value)]
    return parse_expression(value, names, where=where)


def evaluate_bound(bound, values: Mapping[str, float]):
    """The value of a bound from :func:`parse_bound` (None stays None)."""
    if bound is None:
        return None
    if isinstance(bound, list):
        return [e.evaluate(values) for e in bound]
    return bound.evaluate(values)
