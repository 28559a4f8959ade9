"""The expression language of model files and option values, read without evaluating Python.

A TOML model file, a ``--set NAME=VALUE`` option and every other piece of text a user
passes are data.  They are parsed here with Python's :mod:`ast` (``mode="eval"``) and the
SymPy expression is built from an allow-list; nothing is ever handed to ``eval``, and
``sympy.sympify`` / ``parse_expr`` (which do evaluate Python) are never called on text.

The language
------------
* numbers: integers, decimals and ``e`` notation (``2``, ``0.15``, ``1.5e-3``); an
  imaginary literal ``2j`` is ``2*I``.  In an expression a decimal is a SymPy ``Float``
  with the digits as written; a value that is one number (``"0.15"``, ``"3/4"``) is read
  exactly by :func:`parse_number` (``"0.15"`` is 3/20);
* names: the model's own states and parameters (they take precedence), and the
  constants ``pi``, ``E`` and ``I`` (:data:`CONSTANTS`);
* ``+ - * / **``, unary ``-`` and ``+``, parentheses;
* calls, by plain name and with positional arguments, of the functions in
  :data:`FUNCTIONS`: the elementary functions the engine expands, ``Rational``, and the
  non-smooth ones (``Abs``, ``sign``, ``Heaviside``, ``Max``/``max``, ``Min``/``min``,
  ``floor``, ``ceiling``, ``Piecewise``) that :meth:`normalform.System.check_smooth`
  rejects where they depend on the states;
* ``Piecewise((expr, cond), ...)``, where a condition is a comparison ``<``, ``<=``,
  ``>``, ``>=``, ``True``/``False``, or their combination with ``&``, ``|``, ``~``.

Everything else (attribute access, subscripts, strings, f-strings, lambdas,
comprehensions, keyword and starred arguments, ``//``, ``%``, ``^``, ``==``, names
beginning with ``__``, names that are neither the model's nor the language's) is rejected
with an error that names the construct and its column, before anything is evaluated.
A name written with compatibility characters that Python's parser folds by NFKC
normalisation (fullwidth ``ｅｘｐ`` is read as ``exp``) is rejected too: the text must
say what it means.

Limits against resource exhaustion (:data:`LIMITS`): at most ``MAX_LENGTH`` characters,
``MAX_NODES`` syntax nodes and ``MAX_DEPTH`` levels of nesting (a chain ``a + b - c`` or
``a*b/c`` is one level); at most ``MAX_CHOICES`` arguments in all the ``Max``, ``Min`` and
``Piecewise`` calls (SymPy compares them pairwise); a numeric exponent (in ``**`` or in ``e`` notation) of at most
``MAX_EXPONENT`` in magnitude; every number, including every one SymPy computes while the
expression is built (``10**10**10``), below ``10**MAX_DIGITS`` in magnitude (and a
non-zero float above ``10**-MAX_DIGITS``).  Integer powers are checked before SymPy
evaluates them.

Examples
--------
>>> import sympy as sp
>>> x = sp.Symbol("x", real=True)
>>> parse_expression("mu*x - x**3/3 + sin(x)", {"x": x, "mu": sp.Symbol("mu", real=True)})
mu*x - x**3/3 + sin(x)
>>> parse_number("0.15"), parse_number("sqrt(2)/2")
(3/20, sqrt(2)/2)
>>> parse_expression("__import__('os').system('ls')", {"x": x})  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
normalform.errors.ModelFileError: expression: not allowed in an expression: the name '__import__' ... (column 1); ...
"""

from __future__ import annotations

import ast
import difflib
import math
import operator
import re
import types
import unicodedata
from typing import Any, Mapping

import sympy as sp

from ..errors import ModelFileError, NormalFormError, UnknownNameError

__all__ = ["parse_expression", "parse_number", "parse_name", "parse_assignment", "names_in", "latex_of", "FUNCTIONS", "CONSTANTS",
           "LIMITS"]

#: Longest text accepted (characters).
MAX_LENGTH = 10_000
#: Most syntax nodes (numbers, names, operators, calls) in one expression.
MAX_NODES = 5_000
#: Most arguments of all the Max, Min and Piecewise calls of one expression (SymPy compares them pairwise).
MAX_CHOICES = 8
#: Deepest nesting of parentheses, calls, powers and unary signs (a chain of + - or * / is one level).
MAX_DEPTH = 60
#: Largest magnitude of a numeric exponent, in ``a**b`` and in e-notation (``1e-300``).
MAX_EXPONENT = 1000
#: Every number (literal or computed while building) lies below 10**MAX_DIGITS in magnitude.
MAX_DIGITS = 1000

LIMITS = types.MappingProxyType({
    "MAX_LENGTH": MAX_LENGTH, "MAX_NODES": MAX_NODES, "MAX_DEPTH": MAX_DEPTH, "MAX_CHOICES": MAX_CHOICES,
    "MAX_EXPONENT": MAX_EXPONENT, "MAX_DIGITS": MAX_DIGITS,
})
_CHOICE_FUNCTIONS = ("Max", "Min", "max", "min", "Piecewise")

_INT_BOUND = 10**MAX_DIGITS
_NUM = r"(?P<m{0}>\d+\.?\d*|\.\d+)(?:[eE](?P<e{0}>[+-]?\d+))?"
_PLAIN_NUMBER = re.compile(r"\s*[+-]?" + _NUM.format(1) + r"(?:\s*/\s*[+-]?" + _NUM.format(2) + r")?\s*\Z", re.ASCII)
_MAX_BITS = math.ceil(MAX_DIGITS * math.log2(10))

_SMOOTH = (
    "exp", "log", "ln", "sqrt", "cbrt",
    "sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan", "acot", "asec", "acsc", "atan2",
    "sinh", "cosh", "tanh", "coth", "sech", "csch", "asinh", "acosh", "atanh", "acoth", "asech", "acsch",
    "erf", "erfc", "Rational",
)
_NONSMOOTH = ("Abs", "sign", "Heaviside", "Max", "Min", "floor", "ceiling", "Piecewise")

#: The functions an expression may call, by name (``abs``, ``max``, ``min`` are SymPy's ``Abs``, ``Max``, ``Min``).
FUNCTIONS: Mapping[str, Any] = types.MappingProxyType(
    {**{n: getattr(sp, n) for n in _SMOOTH + _NONSMOOTH}, "abs": sp.Abs, "max": sp.Max, "min": sp.Min}
)
#: The constants an expression may use (a model's own name of the same spelling takes precedence).
CONSTANTS: Mapping[str, sp.Basic] = types.MappingProxyType({"pi": sp.pi, "E": sp.E, "I": sp.I})

_ARITH = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}
_CHAIN = {ast.Add: 0, ast.Sub: 0, ast.Mult: 1, ast.Div: 1}  # operators that form one level of a chain
_COMPARE = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge}
_LOGIC = {ast.BitAnd: operator.and_, ast.BitOr: operator.or_}
_OPERATOR_TEXT = {
    ast.FloorDiv: "'//'", ast.Mod: "'%'", ast.MatMult: "'@'", ast.LShift: "'<<'", ast.RShift: "'>>'",
    ast.BitAnd: "'&'", ast.BitOr: "'|'", ast.BitXor: "'^' (write powers as x**2)", ast.Invert: "'~'",
    ast.Not: "'not'", ast.Eq: "'=='", ast.NotEq: "'!='", ast.Is: "'is'", ast.IsNot: "'is not'",
    ast.In: "'in'", ast.NotIn: "'not in'", ast.And: "'and'", ast.Or: "'or'",
}
_NODE_TEXT = {
    ast.Attribute: "attribute access", ast.Subscript: "a subscript", ast.Lambda: "a lambda",
    ast.ListComp: "a comprehension", ast.SetComp: "a comprehension", ast.DictComp: "a comprehension",
    ast.GeneratorExp: "a generator expression", ast.List: "a list", ast.Tuple: "a tuple", ast.Set: "a set",
    ast.Dict: "a dict", ast.IfExp: "a conditional expression (use Piecewise)", ast.NamedExpr: "an assignment ':='",
    ast.Starred: "a starred argument", ast.JoinedStr: "an f-string", ast.Await: "'await'", ast.Yield: "'yield'",
    ast.YieldFrom: "'yield from'", ast.Slice: "a slice", ast.FormattedValue: "an f-string",
}
_LANGUAGE = ("An expression may use numbers, the model's names, pi, E, I, + - * / **, parentheses and calls "
             "of " + ", ".join(sorted(FUNCTIONS, key=str.lower)))


def _excerpt(text: str, limit: int = 100) -> str:
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f" (+{len(text) - limit} characters)"


class _Parser:
    """One parse: validation of the whole tree first, then construction of the SymPy expression."""

    def __init__(self, text: str, names: Mapping[str, Any], where: str, kind: str):
        self.text, self.names, self.where, self.kind = text, names, where, kind
        self.lead = len(text) - len(text.lstrip()) if isinstance(text, str) else 0
        self.src = text.strip().replace("\r\n", "\n").replace("\r", "\n") if isinstance(text, str) else ""
        self.lines = self.src.split("\n")
        self.blines = [line.encode("utf-8") for line in self.lines]  # ast offsets count UTF-8 bytes

    # ------------------------------------------------------------------ positions and errors
    def position(self, node: ast.AST) -> str:
        line = getattr(node, "lineno", 1)
        raw = self.blines[line - 1][: getattr(node, "col_offset", 0)]
        col = len(raw.decode("utf-8", errors="replace")) + 1 + (self.lead if line == 1 else 0)
        return f"column {col}" if len(self.lines) == 1 else f"line {line}, column {col}"

    def segment(self, node: ast.AST) -> str:
        """The text of a node as written (before Python's NFKC folding of names)."""
        if node.lineno == node.end_lineno:
            return self.blines[node.lineno - 1][node.col_offset:node.end_col_offset].decode("utf-8", "replace")
        return ast.get_source_segment(self.src, node) or ""

    def fail(self, message: str, cls=ModelFileError):
        raise cls(f"{self.where}: {message}; in {_excerpt(self.text)}.")

    # ------------------------------------------------------------------ entry
    def parse(self) -> sp.Basic:
        if not isinstance(self.text, str):
            raise ModelFileError(f"{self.where}: expected a string, got {self.text!r}.")
        if len(self.text) > MAX_LENGTH:
            raise ModelFileError(f"{self.where}: the expression has {len(self.text)} characters, more than the "
                                 f"limit of {MAX_LENGTH}; split it or define intermediate parameters.")
        if not self.src:
            raise ModelFileError(f"{self.where}: cannot parse an empty expression; write a number or a formula.")
        try:
            tree = ast.parse(self.src, mode="eval")
        except SyntaxError as exc:
            col = f" at column {exc.offset + self.lead}" if exc.offset and (exc.lineno or 1) == 1 else ""
            raise ModelFileError(f"{self.where}: cannot parse {_excerpt(self.text)}: {exc.msg}{col}.") from None
        except (RecursionError, MemoryError, ValueError):
            raise ModelFileError(f"{self.where}: cannot parse {_excerpt(self.text)}: it is nested too deeply or "
                                 f"has too many terms for Python's parser; split it.") from None
        self.validate(tree.body)
        try:
            return self.build(tree.body)
        except ModelFileError:
            raise
        except (TypeError, ValueError, ArithmeticError, AttributeError, IndexError, NotImplementedError) as exc:
            raise ModelFileError(f"{self.where}: cannot parse {_excerpt(self.text)} as a SymPy expression "
                                 f"({type(exc).__name__}: {exc}).") from None

    # ------------------------------------------------------------------ validation (nothing is evaluated)
    def validate(self, root: ast.expr) -> None:
        problems: list[tuple[tuple[int, int, int], str]] = []
        unknown: list[tuple[tuple[int, int], str, ast.AST]] = []
        stack = [(root, 1, "expr")]
        count = 0
        self.choices = 0

        def bad(node, what):
            inner = node.value if isinstance(node, ast.Subscript) else node.func if isinstance(node, ast.Call) else None
            if isinstance(node, ast.Attribute) and getattr(node, "end_col_offset", None) is not None:
                node = ast.Name(id="", lineno=node.end_lineno, col_offset=node.end_col_offset - len(node.attr) - 1)
            elif inner is not None and getattr(inner, "end_col_offset", None) is not None:  # at '[' or '('
                node = ast.Name(id="", lineno=inner.end_lineno, col_offset=inner.end_col_offset)
            problems.append(((getattr(node, "lineno", 1), getattr(node, "col_offset", 0), -depth),
                             f"{what} ({self.position(node)})"))

        while stack:
            node, depth, ctx = stack.pop()
            count += 1
            if count > MAX_NODES:
                self.fail(f"the expression has more than {MAX_NODES} parts, the limit; split it")
            if depth > MAX_DEPTH:
                self.fail(f"the expression is nested more than {MAX_DEPTH} levels deep ({self.position(node)}), "
                          "the limit")
            if ctx == "pair":  # an argument of Piecewise
                if isinstance(node, ast.Tuple) and len(node.elts) == 2 and not any(
                        isinstance(e, ast.Starred) for e in node.elts):
                    stack += [(node.elts[0], depth + 1, "expr"), (node.elts[1], depth + 1, "cond")]
                else:
                    bad(node, "a Piecewise argument that is not a pair (expression, condition)")
                continue
            if ctx == "cond":
                if isinstance(node, ast.Constant) and isinstance(node.value, bool):
                    continue
                if isinstance(node, ast.Compare):
                    if len(node.ops) != 1:
                        bad(node, "a chained comparison (write (a < b) & (b < c))")
                    elif type(node.ops[0]) not in _COMPARE:
                        bad(node, f"the comparison {_OPERATOR_TEXT.get(type(node.ops[0]), '?')} (use <, <=, >, >=)")
                    else:
                        stack += [(node.left, depth + 1, "expr"), (node.comparators[0], depth + 1, "expr")]
                    continue
                if isinstance(node, ast.BinOp) and type(node.op) in _LOGIC:
                    stack += [(node.left, depth + 1, "cond"), (node.right, depth + 1, "cond")]
                    continue
                if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Invert):
                    stack.append((node.operand, depth + 1, "cond"))
                    continue
                if isinstance(node, ast.BoolOp) or (isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not)):
                    bad(node, "'and'/'or'/'not' in a condition (use &, |, ~)")
                    continue
                bad(node, "a Piecewise condition that is not a comparison (<, <=, >, >=), True or False")
                continue
            # ctx == "expr"
            if isinstance(node, ast.Constant):
                self.check_literal(node, bad)
            elif isinstance(node, ast.Name):
                if self.check_spelling(node, bad):
                    if node.id.startswith("__"):
                        bad(node, f"the name {node.id!r} (names beginning with '__' never are allowed)")
                    elif node.id in self.names or node.id in CONSTANTS:
                        pass
                    elif node.id in FUNCTIONS:
                        bad(node, f"the function {node.id!r} without arguments (call it: {node.id}(...))")
                    else:
                        unknown.append(((node.lineno, node.col_offset), node.id, node))
            elif isinstance(node, ast.BinOp):
                op = type(node.op)
                if op in _CHAIN:
                    group = _CHAIN[op]
                    operands = [node.right]
                    left = node.left
                    while isinstance(left, ast.BinOp) and _CHAIN.get(type(left.op)) == group:
                        operands.append(left.right)
                        left = left.left
                        count += 1
                    operands.append(left)
                    stack += [(o, depth + 1, "expr") for o in operands]
                elif op is ast.Pow:
                    stack += [(node.left, depth + 1, "expr"), (node.right, depth + 1, "expr")]
                else:
                    bad(node, f"the operator {_OPERATOR_TEXT.get(op, op.__name__)}")
                    stack += [(node.left, depth + 1, "expr"), (node.right, depth + 1, "expr")]
            elif isinstance(node, ast.UnaryOp):
                if not isinstance(node.op, (ast.USub, ast.UAdd)):
                    bad(node, f"the operator {_OPERATOR_TEXT.get(type(node.op), '?')}")
                stack.append((node.operand, depth + 1, "expr"))
            elif isinstance(node, ast.Call):
                self.check_call(node, depth, stack, bad, unknown)
            elif isinstance(node, ast.Compare):
                bad(node, "a comparison (allowed only as a condition of Piecewise)")
            elif isinstance(node, ast.BoolOp):
                bad(node, f"the operator {_OPERATOR_TEXT[type(node.op)]}")
            else:
                what = _NODE_TEXT.get(type(node), f"a {type(node).__name__} expression")
                if isinstance(node, ast.Attribute):
                    what = f"attribute access '.{node.attr}'"
                bad(node, what)
                if isinstance(node, (ast.Attribute, ast.Subscript)):
                    stack.append((node.value, depth + 1, "expr"))
        if problems:  # the constructs and unknown functions first (sorted by position), then unknown names
            depth = 0
            for _, name, node in unknown:
                if self.is_called(node):
                    bad(node, f"the function {name!r}, unknown to the language")
            problems.sort(key=lambda p: p[0])
            for _, name, node in unknown:
                if not self.is_called(node):
                    bad(node, f"the name {name!r}, unknown to the language")
            more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
            listing = "; ".join(p for _, p in problems[:3])
            self.fail(f"not allowed in an expression: {listing}{more}. {_LANGUAGE}")
        if unknown:
            unknown.sort(key=lambda u: u[0])
            self.unknown_names(unknown)

    def check_literal(self, node: ast.Constant, bad) -> None:
        v = node.value
        if isinstance(v, bool) or v is None or v is Ellipsis:
            bad(node, f"the constant {v!r}" + (" (allowed only as a Piecewise condition)" if isinstance(v, bool) else ""))
        elif isinstance(v, str):
            bad(node, f"the string {_excerpt(v, 40)}")
        elif isinstance(v, bytes):
            bad(node, "a bytes literal")
        elif isinstance(v, int):
            if abs(v) >= _INT_BOUND:
                bad(node, f"an integer of more than {MAX_DIGITS} digits")
        elif isinstance(v, (float, complex)):
            text = self.segment(node).lower().replace("_", "")
            mantissa, _, exponent = text.rstrip("j").partition("e")
            if len(mantissa) > MAX_DIGITS + 2:
                bad(node, f"a number of more than {MAX_DIGITS} digits")
            elif exponent and abs(int(exponent)) > MAX_EXPONENT:
                bad(node, f"the number {self.segment(node)!r}, whose exponent exceeds the limit {MAX_EXPONENT}")
        else:  # pragma: no cover - ast has no other constants
            bad(node, f"the constant {v!r}")

    def check_spelling(self, node: ast.Name, bad) -> bool:
        written = self.segment(node)
        if written and written != node.id:
            chars = ", ".join(f"{c!r} {unicodedata.name(c, 'U+%04X' % ord(c))}" for c in dict.fromkeys(written)
                              if unicodedata.normalize("NFKC", c) != c)
            bad(node, f"the name {written!r}, written with look-alike characters ({chars}) that Python reads as "
                      f"{node.id!r}; write it in plain characters")
            return False
        return True

    def check_call(self, node: ast.Call, depth, stack, bad, unknown) -> None:
        for kw in node.keywords:
            bad(kw if hasattr(kw, "lineno") else node,
                f"the keyword argument '{kw.arg}='" if kw.arg else "a '**' argument")
            stack.append((kw.value, depth + 1, "expr"))
        func = node.func
        args = [a for a in node.args if not isinstance(a, ast.Starred)]
        for a in node.args:
            if isinstance(a, ast.Starred):
                bad(a, "a starred argument")
        if not isinstance(func, ast.Name):
            if not isinstance(func, ast.Attribute):
                bad(node, "a call of an expression (functions are called by their plain name)")
            stack.append((func, depth + 1, "expr"))
            stack += [(a, depth + 1, "expr") for a in args]
            return
        if not self.check_spelling(func, bad):
            return
        name = func.id
        if name.startswith("__"):
            bad(func, f"the name {name!r} (names beginning with '__' never are allowed)")
        elif name in self.names:
            bad(func, f"a call of {name!r}, which is a name of the model, not a function")
        elif name not in FUNCTIONS:
            func._called = True
            unknown.append(((func.lineno, func.col_offset), name, func))
        if name in _CHOICE_FUNCTIONS and name not in self.names:
            self.choices += len(node.args)
            if self.choices > MAX_CHOICES:
                self.fail(f"the Max, Min and Piecewise calls have more than {MAX_CHOICES} arguments in all "
                          f"({self.position(node)}), the limit; SymPy compares them pairwise")
        ctx = "pair" if name == "Piecewise" else "expr"
        stack += [(a, depth + 1, ctx) for a in args]

    def unknown_names(self, unknown) -> None:
        listing = ", ".join(f"{name!r} ({self.position(node)})" for _, name, node in unknown)
        functions = sorted({name for _, name, node in unknown if self.is_called(node)})
        hint = ""
        for _, name, node in unknown:
            pool = list(FUNCTIONS) if name in functions else list(self.names) + list(CONSTANTS)
            close = difflib.get_close_matches(name, pool, n=1)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
                break
        odd = {c for _, name, _ in unknown for c in name if ord(c) > 127}
        if odd:
            hint += " (the text contains non-ASCII characters " + ", ".join(
                f"{c!r} {unicodedata.name(c, 'U+%04X' % ord(c))}" for c in sorted(odd)) + ")"
        many = len(unknown) > 1
        if self.kind == "number":
            message = (f"{self.where}: {_excerpt(self.text)} uses {listing}; a value is a number, written with "
                       f"digits, pi, E, + - * / ** and functions such as sqrt(2){hint}.")
        elif functions and len(functions) == len(unknown):
            message = (f"{self.where} uses {listing}, which {'are' if many else 'is'} not {'functions' if many else 'a function'} "
                       f"of the expression language{hint}; the functions are "
                       f"{', '.join(sorted(FUNCTIONS, key=str.lower))}.")
        else:
            message = (f"{self.where} uses {listing}, which {'are' if many else 'is'} neither a state nor a parameter "
                       f"of the model{hint}. Declare it under [parameters] or fix the spelling.")
        raise UnknownNameError(message)

    def is_called(self, name_node) -> bool:
        return getattr(name_node, "_called", False)

    # ------------------------------------------------------------------ construction
    def build(self, node: ast.expr) -> Any:
        if isinstance(node, ast.Constant):
            return self.number(node)
        if isinstance(node, ast.Name):
            return self.names[node.id] if node.id in self.names else CONSTANTS[node.id]
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op in _CHAIN:
                group = _CHAIN[op]
                chain = [(op, node.right)]
                left = node.left
                while isinstance(left, ast.BinOp) and _CHAIN.get(type(left.op)) == group:
                    chain.append((type(left.op), left.right))
                    left = left.left
                acc = self.build(left)
                for o, operand in reversed(chain):
                    acc = self.checked(_ARITH[o](acc, self.build(operand)), node)
                return acc
            if op is ast.Pow:
                base, exp = self.build(node.left), self.build(node.right)
                self.guard_power(base, exp, node)
                if base is sp.E:
                    self.guard_exp(exp, node)
                return self.checked(base**exp, node)
            return self.checked(_LOGIC[op](self.build(node.left), self.build(node.right)), node)
        if isinstance(node, ast.UnaryOp):
            value = self.build(node.operand)
            if isinstance(node.op, ast.USub):
                return self.checked(-value, node)
            if isinstance(node.op, ast.UAdd):
                return +value
            return ~value  # Invert, in a condition
        if isinstance(node, ast.Compare):
            return _COMPARE[type(node.ops[0])](self.build(node.left), self.build(node.comparators[0]))
        if isinstance(node, ast.Call):
            name = node.func.id
            if name == "Piecewise":
                pairs = [(self.build(a.elts[0]), self.build(a.elts[1])) for a in node.args]
                return self.checked(sp.Piecewise(*pairs), node)
            args = [self.build(a) for a in node.args]
            if name == "exp" and args:
                self.guard_exp(args[0], node)
            return self.checked(FUNCTIONS[name](*args), node)
        raise AssertionError(f"unvalidated node {type(node).__name__}")  # pragma: no cover

    def number(self, node: ast.Constant) -> sp.Basic:
        v = node.value
        if isinstance(v, bool):
            return v
        if isinstance(v, int):
            return sp.Integer(v)
        text = self.segment(node)
        if isinstance(v, complex):
            text = text[:-1]
            real = sp.Float(text) if ("." in text or "e" in text.lower()) else sp.Integer(int(text))
            return self.checked(real, node) * sp.I
        return self.checked(sp.Float(text), node)

    def guard_power(self, base, exp, node) -> None:
        """Refuse ``base**exp`` before SymPy evaluates it if the result would be beyond the limits."""
        if not (isinstance(exp, sp.Basic) and exp.is_Number) or not isinstance(base, sp.Basic):
            return
        if abs(exp) > MAX_EXPONENT:
            self.fail(f"the exponent {_short(exp)} ({self.position(node)}) exceeds the limit {MAX_EXPONENT}")
        if exp.is_Rational:
            sizes = (max(abs(int(r.p)), int(r.q)) for r in base.atoms(sp.Rational))
            digits = sum(math.log10(n) for n in sizes if n > 1) * float(abs(exp))
            if digits > MAX_DIGITS:
                self.fail(f"the power ({self.position(node)}) would have about {digits:.0f} digits, more than "
                          f"the limit of {MAX_DIGITS}")

    def guard_exp(self, arg, node) -> None:
        """exp(c*log(b)) is evaluated by SymPy as b**c: check it as a power first."""
        if not isinstance(arg, sp.Basic) or not arg.has(sp.log):
            return
        for term in sp.Add.make_args(arg):
            factors = sp.Mul.make_args(term)
            logs = [f for f in factors if isinstance(f, sp.log)]
            if len(logs) == 1:
                coeff = sp.Mul(*[f for f in factors if f is not logs[0]])
                if coeff.is_Number:
                    self.guard_power(logs[0].args[0], coeff, node)

    def checked(self, value, node):
        """Refuse a result holding a number beyond the limits (it would grow further)."""
        if isinstance(value, sp.Basic):
            for x in (value, *value.args[:1], *(value.args[-1:] if value.is_Pow else ())):
                if x.is_Number and _too_big(x):
                    self.fail(f"the number computed at {self.position(node)} exceeds the limit "
                              f"(10**{MAX_DIGITS} in magnitude)")
        return value


def _too_big(x: sp.Number) -> bool:
    if x.is_Rational:
        return abs(int(x.p)) >= _INT_BOUND or int(x.q) >= _INT_BOUND
    if x.is_Float:
        sign, man, exp, bc = x._mpf_
        return bool(man) and abs(exp + bc) > _MAX_BITS
    return False


def _short(x) -> str:
    try:
        return str(x) if abs(int(x.p)).bit_length() < 200 else "a number of about %d digits" % (
            abs(int(x.p)).bit_length() * math.log10(2))
    except (AttributeError, TypeError, ValueError):
        return str(x)


# ---------------------------------------------------------------------- public
def parse_expression(text: str, names: Mapping[str, Any] | None = None, *, where: str = "expression") -> sp.Basic:
    """Parse ``text`` in the expression language onto the given names, without evaluating Python.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"mu*x - y - (x**2 + y**2)*x"``.
    names : mapping str -> sympy object
        The model's names (states, parameters) and what they stand for; they take
        precedence over the constants pi, E, I.
    where : str
        Where the text comes from, for error messages (``"models/m.toml: equation for x'"``).

    Returns
    -------
    sympy.Basic

    Raises
    ------
    ModelFileError
        The text is not an expression of the language, or exceeds a limit (:data:`LIMITS`);
        the message names the construct and its column.
    UnknownNameError
        The text uses a name that is neither in ``names`` nor a constant or function of the
        language (a :class:`ModelFileError` and an :class:`UnknownSymbolError`).

    Examples
    --------
    >>> r = sp.Symbol("r", real=True)
    >>> parse_expression("r*(2 - r) - 0.5*Abs(r)", {"r": r})
    r*(2 - r) - 0.5*Abs(r)
    >>> parse_expression("r.__class__", {"r": r})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    normalform.errors.ModelFileError: expression: not allowed in an expression: attribute access '.__class__' (column 2). ...
    """
    return _Parser(text, dict(names or {}), where, "model").parse()


def parse_number(text: str, *, where: str = "value") -> sp.Expr:
    """A number written as text: exactly when it is one decimal or fraction, else an expression of constants.

    ``"0.15"`` is 3/20, ``"-3/4"`` is -3/4, ``"1e-3"`` is 1/1000 (read by
    ``sympy.Rational`` after the text has been checked); ``"sqrt(2)/2"`` or ``"2*pi"`` are
    parsed as expressions without names, in which decimals are Floats (``"0.1*pi"``).

    Examples
    --------
    >>> parse_number("0.15"), parse_number("2*pi"), parse_number("1e-3")
    (3/20, 2*pi, 1/1000)
    """
    plain = _PLAIN_NUMBER.match(text) if isinstance(text, str) and len(text) <= MAX_LENGTH else None
    if plain is None:
        expr = _Parser(text, {}, where, "number").parse()
    else:  # one decimal or fraction, as sympy.Rational reads it (also "007", which Python's parser refuses)
        exponents = [int(e) for e in plain.group("e1", "e2") if e]
        digits = [len(d) for d in plain.group("m1", "m2") if d]
        if any(abs(e) > MAX_EXPONENT for e in exponents) or any(d > MAX_DIGITS + 1 for d in digits):
            raise ModelFileError(f"{where}: the number {_excerpt(text)} exceeds the limits ({MAX_DIGITS} digits, "
                                 f"exponents up to {MAX_EXPONENT}).")
        expr = None
    try:  # the text passed the checks (length, exponents), so Rational's own reading is cheap
        value = sp.Rational(text.strip())
    except (TypeError, ValueError, ZeroDivisionError):
        if expr is None:
            raise ModelFileError(f"{where}: {_excerpt(text)} is not a finite number.") from None
        return expr
    if _too_big(value):
        raise ModelFileError(f"{where}: the number {_excerpt(text)} exceeds the limit (10**{MAX_DIGITS} in "
                             "magnitude).")
    return value


def parse_name(text: Any, *, where: str = "name") -> str:
    """A plain name (a state or parameter name given as text), checked like the names of expressions.

    Examples
    --------
    >>> parse_name(" k_a2 ")
    'k_a2'
    """
    if not isinstance(text, str):
        raise ModelFileError(f"{where}: expected a name, got {text!r}.")
    name = text.strip()
    if not name.isidentifier() or unicodedata.normalize("NFKC", name) != name or name.startswith("__"):
        raise ModelFileError(f"{where}: {text!r} is not a plain name (letters, digits and '_', not beginning "
                             "with '__').")
    return name


def parse_assignment(item: str, *, option: str = "--set") -> tuple[str, sp.Expr]:
    """A command-line ``NAME=VALUE``: a plain name and a number, both read as data.

    The number is exact (a decimal becomes a rational), never evaluated as code.

    Parameters
    ----------
    item : str
        The ``NAME=VALUE`` text.
    option : str, default "--set"
        The option named in error messages.

    Returns
    -------
    tuple of (str, sympy.Expr)
        The name and the exact number.

    Raises
    ------
    ModelFileError
        Not ``NAME=VALUE``, a name that is not plain, or a value that is not a number.

    Examples
    --------
    >>> from normalform.model import parse_assignment
    >>> parse_assignment("k_a=54.1223")
    ('k_a', 541223/10000)
    """
    if not isinstance(item, str) or "=" not in item:
        raise ModelFileError(f"{option} expects NAME=VALUE, got {item!r}.")
    name, value = item.split("=", 1)
    name = parse_name(name, where=option)
    return name, parse_number(value, where=f"{option} {name}")


def names_in(text: str) -> dict[str, sp.Symbol]:
    """The plain names a text uses as values (not the language's functions or constants), as plain Symbols.

    For text whose names are not known in advance (an expression read back from a JSON
    report); nothing is evaluated, and :func:`parse_expression` still checks everything.

    Examples
    --------
    >>> sorted(names_in("k_a2**2*sin(R) - pi"))
    ['R', 'k_a2']
    """
    if not isinstance(text, str) or len(text) > MAX_LENGTH:
        return {}
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return {}
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id: sp.Symbol(n.id) for n in ast.walk(tree) if isinstance(n, ast.Name) and id(n) not in called
            and n.id not in FUNCTIONS and n.id not in CONSTANTS and not n.id.startswith("__")}


def latex_of(text: str) -> str | None:
    """LaTeX math for an expression string read as data (:func:`parse_expression`), or None if it does not parse.

    The typesetter of :meth:`normalform.Report.to_latex`: a report document may come from a JSON
    file, so its expressions are parsed, never evaluated.

    Parameters
    ----------
    text : str
        An expression in the model language.

    Returns
    -------
    str or None
        LaTeX (SymPy's printer), or None when ``text`` is not a valid expression.

    Examples
    --------
    >>> from normalform.model import latex_of
    >>> print(latex_of("k_a*alpha**3"))
    \\alpha^{3} k_{a}
    >>> latex_of("1 +") is None
    True
    """
    try:
        return sp.latex(parse_expression(str(text), names_in(str(text))))
    except NormalFormError:
        return None
