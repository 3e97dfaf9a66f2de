"""A restricted evaluator for xacro's ``${...}`` and ``$(eval ...)`` expressions.

The ``xacro`` package evaluates expressions with Python's ``eval``. Its only guard is a ban on
names that begin with ``__``, and it exposes ``python.type`` and ``python.vars``; chained, they
reach ``os.system`` without typing such a name, and ``$(eval ...)`` runs with Python's builtins.
A robot description would then run code as the user who reads it. ftarm never lets it: while
ftarm expands a xacro file, both evaluators are replaced by :func:`evaluate`, which walks the
expression's syntax tree and allows only

- literals, names of properties and arguments, and the displays ``[...]``, ``(...)``,
  ``{...}``; arithmetic, comparisons, ``and``/``or``/``not``, ``x if c else y``, indexing and
  slicing of strings, lists, tuples and dicts, f-strings;
- calls of an allow-list of functions: xacro's math (``pi``, ``radians``, ``sqrt``, ...), the
  conversions and helpers xacro exposes (``str``, ``float``, ``int``, ``len``, ``min``,
  ``max``, ``round``, ``abs``, ``sorted``, ``range``, ...), ``xacro.arg``, ``xacro.load_yaml``
  and xacro's messages, and a few string methods (``upper``, ``split``, ``replace``, ...);
- attributes only of xacro's namespaces (``math.pi``, ``python.len``, ``xacro.arg``) within
  that allow-list, and keys of loaded YAML dictionaries (``config.joint.limit``).

Everything else (``python.type``, ``python.vars``, ``str.format``, lambdas, comprehensions,
any other attribute) is refused with a message that names the construct. Results are capped in
size, so that an expression cannot ask for gigabytes (``'x' * 10**10``, ``10**10**10``).
"""

from __future__ import annotations

import ast
import contextlib
import math
import operator
import os
import re
import threading
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from ftarm.description.packages import PackageResolver, inside
from ftarm.exceptions import FtarmError, ModelError

#: The longest string, list, tuple, dict, set or range an expression may build.
MAX_ITEMS = 1_000_000

#: The most bits an integer an expression builds may have.
MAX_INT_BITS = 4096

#: The largest argument of ``math.factorial``, ``comb`` and ``perm``.
_MAX_FACTORIAL = 1000

#: A width or precision of seven digits or more in a format.
_WIDE = re.compile(r"\d{7,}")

#: Functions that a xacro expression may call, by the name xacro exposes them under (at the
#: top level and in its ``python`` namespace). Not here: ``type``, ``vars``, ``issubclass``,
#: ``hash``: nothing a robot description needs, and ``type``/``vars`` reach Python's
#: internals.
_BUILTINS = frozenset(
    {
        "list", "dict", "map", "len", "str", "float", "int", "bool", "min", "max", "round",
        "sorted", "range", "abs", "all", "any", "complex", "divmod", "enumerate", "filter",
        "frozenset", "isinstance", "ord", "repr", "reversed", "slice", "set", "sum", "tuple",
        "zip",
    }
)  # fmt: skip

#: The members of xacro's ``xacro`` namespace an expression may use.
_XACRO = frozenset(
    {
        "arg", "load_yaml", "abs_filename", "dotify", "message", "warning", "error",
        "print_location", "fatal", "tokenize",
    }
)  # fmt: skip

#: The methods of a string an expression may call (not ``format``/``format_map``, whose
#: field names reach attributes: ``'{0.__class__}'.format(x)``).
_STR_METHODS = frozenset(
    {
        "capitalize", "count", "endswith", "find", "isalnum", "isalpha", "isdigit", "join",
        "lower", "lstrip", "partition", "replace", "rfind", "rpartition", "rsplit", "rstrip",
        "split", "startswith", "strip", "title", "upper", "zfill",
    }
)  # fmt: skip

#: The names allowed in each of xacro's namespaces (``math`` allows every public member).
_NAMESPACES: dict[str, frozenset[str] | None] = {
    "python": _BUILTINS | {"True", "False"},
    "xacro": _XACRO,
    "math": None,
}

_BINARY: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
    ast.Pow: operator.pow,
    ast.LShift: operator.lshift,
    ast.RShift: operator.rshift,
    ast.BitOr: operator.or_,
    ast.BitXor: operator.xor,
    ast.BitAnd: operator.and_,
}

_UNARY: dict[type[ast.unaryop], Callable[[Any], Any]] = {
    ast.UAdd: operator.pos,
    ast.USub: operator.neg,
    ast.Not: operator.not_,
    ast.Invert: operator.invert,
}

_COMPARE: dict[type[ast.cmpop], Callable[[Any, Any], Any]] = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.In: lambda a, b: a in b,
    ast.NotIn: lambda a, b: a not in b,
    ast.Is: operator.is_,
    ast.IsNot: operator.is_not,
}

#: Values an expression may index, slice or test membership in.
_CONTAINERS = (str, list, tuple, dict, range)


class RefusedExpression(ValueError):
    """A xacro expression uses a construct ftarm does not evaluate, or builds too much."""


def _refuse(what: str) -> RefusedExpression:
    return RefusedExpression(
        f"ftarm does not evaluate {what} in a xacro expression "
        "(docs/cli.md says what a xacro file may use)"
    )


class _Evaluator:
    """Evaluates one expression's syntax tree against xacro's symbol table."""

    def __init__(self, symbols: Mapping[str, Any], allowed: Callable[[Any], bool]) -> None:
        self.symbols = symbols
        self.allowed = allowed

    def run(self, node: ast.AST) -> Any:
        method = getattr(self, f"_{type(node).__name__}", None)
        if method is None:
            raise _refuse(f"{_describe(node)}")
        return _checked(method(node))

    def _Expression(self, node: ast.Expression) -> Any:
        return self.run(node.body)

    def _Constant(self, node: ast.Constant) -> Any:
        if node.value is Ellipsis or isinstance(node.value, bytes):
            raise _refuse("bytes or '...'")
        return node.value

    def _Name(self, node: ast.Name) -> Any:
        try:
            return self.symbols[node.id]
        except KeyError:
            raise NameError(f"name '{node.id}' is not defined") from None

    def _List(self, node: ast.List) -> Any:
        return [self.run(item) for item in node.elts]

    def _Tuple(self, node: ast.Tuple) -> Any:
        return tuple(self.run(item) for item in node.elts)

    def _Set(self, node: ast.Set) -> Any:
        return {self.run(item) for item in node.elts}

    def _Dict(self, node: ast.Dict) -> Any:
        if any(key is None for key in node.keys):
            raise _refuse("'**' in a dict display")
        return {self.run(k): self.run(v) for k, v in zip(node.keys, node.values, strict=True)}  # type: ignore[arg-type]

    def _BinOp(self, node: ast.BinOp) -> Any:
        left, right = self.run(node.left), self.run(node.right)
        op = type(node.op)
        if op not in _BINARY:
            raise _refuse(f"the operator {op.__name__}")
        _check_operands(op, left, right)
        return _BINARY[op](left, right)

    def _UnaryOp(self, node: ast.UnaryOp) -> Any:
        return _UNARY[type(node.op)](self.run(node.operand))

    def _BoolOp(self, node: ast.BoolOp) -> Any:
        value: Any = None
        for item in node.values:
            value = self.run(item)
            if isinstance(node.op, ast.And) and not value:
                return value
            if isinstance(node.op, ast.Or) and value:
                return value
        return value

    def _Compare(self, node: ast.Compare) -> Any:
        left = self.run(node.left)
        for op, item in zip(node.ops, node.comparators, strict=True):
            right = self.run(item)
            if isinstance(op, (ast.In, ast.NotIn)) and not isinstance(right, (*_CONTAINERS, set)):
                raise _refuse(f"'in' on a {type(right).__name__}")
            if not _COMPARE[type(op)](left, right):
                return False
            left = right
        return True

    def _IfExp(self, node: ast.IfExp) -> Any:
        return self.run(node.body) if self.run(node.test) else self.run(node.orelse)

    def _Subscript(self, node: ast.Subscript) -> Any:
        value = self.run(node.value)
        if not isinstance(value, _CONTAINERS):
            raise _refuse(f"indexing a {type(value).__name__}")
        return value[self.run(node.slice)]

    def _Slice(self, node: ast.Slice) -> Any:
        parts = (node.lower, node.upper, node.step)
        return slice(*(None if part is None else self.run(part) for part in parts))

    def _JoinedStr(self, node: ast.JoinedStr) -> Any:
        return "".join(str(self.run(part)) for part in node.values)

    def _FormattedValue(self, node: ast.FormattedValue) -> Any:
        value = self.run(node.value)
        value = {-1: value, 115: str(value), 114: repr(value), 97: ascii(value)}[node.conversion]
        spec = "" if node.format_spec is None else str(self.run(node.format_spec))
        _check_width(spec)
        return format(value, spec)

    def _Attribute(self, node: ast.Attribute) -> Any:
        owner = self.run(node.value)
        name = node.attr
        namespace = _namespace_of(owner, self.symbols)
        if namespace is not None:
            allowed = _NAMESPACES[namespace]
            if name.startswith("_") or (allowed is not None and name not in allowed):
                raise _refuse(f"'{namespace}.{name}'")
            return owner[name]
        if isinstance(owner, dict):  # a loaded YAML dictionary: its keys read as attributes
            try:
                return owner[name]
            except KeyError:
                raise _refuse(f"the attribute '{name}' (not a key of this dictionary)") from None
        if isinstance(owner, str) and name in _STR_METHODS:
            return getattr(owner, name)
        raise _refuse(f"the attribute '.{name}' of a {type(owner).__name__}")

    def _Call(self, node: ast.Call) -> Any:
        function = self.run(node.func)
        if not self.allowed(function):
            raise _refuse(f"a call of {_describe(node.func)}")
        args: list[Any] = []
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise _refuse("'*' arguments")
            args.append(self.run(arg))
        kwargs: dict[str, Any] = {}
        for keyword in node.keywords:
            if keyword.arg is None:
                raise _refuse("'**' arguments")
            kwargs[keyword.arg] = self.run(keyword.value)
        for value in (*args, *kwargs.values()):
            if callable(value) and not self.allowed(value):
                raise _refuse(f"passing {_describe(node.func)} a function ftarm does not allow")
        _check_call(function, (*args, *kwargs.values()))
        return function(*args, **kwargs)


def _describe(node: ast.AST) -> str:
    """A short name for a piece of syntax, for the refusal message."""
    try:
        text = ast.unparse(node)
    except Exception:  # pragma: no cover - unparse handles every node
        text = type(node).__name__
    kinds = {
        "Lambda": "a lambda",
        "ListComp": "a comprehension",
        "SetComp": "a comprehension",
        "DictComp": "a comprehension",
        "GeneratorExp": "a generator expression",
        "NamedExpr": "an assignment ':='",
        "Await": "'await'",
        "Yield": "'yield'",
        "Starred": "'*'",
    }
    kind = kinds.get(type(node).__name__)
    return kind if kind is not None else repr(text if len(text) <= 60 else text[:57] + "...")


def _namespace_of(owner: Any, symbols: Mapping[str, Any]) -> str | None:
    """The name of xacro's namespace ``owner`` is (``python``, ``math``, ``xacro``), if any."""
    for name in _NAMESPACES:
        try:
            if symbols[name] is owner:
                return name
        except KeyError:
            continue
    return None


def _check_operands(op: type[ast.operator], left: Any, right: Any) -> None:
    """Refuse an operation whose result would be larger than the caps."""
    if op is ast.Mod and isinstance(left, str):
        _check_width(left)
    elif op is ast.Pow and _is_int(left) and _is_int(right):
        if right * abs(left).bit_length() > MAX_INT_BITS and abs(left) > 1:
            raise _refuse(f"a power of more than {MAX_INT_BITS} bits")
    elif op is ast.LShift and _is_int(right) and right > MAX_INT_BITS:
        raise _refuse(f"a shift of more than {MAX_INT_BITS} bits")
    elif op is ast.Mult:
        _check_repeat(left, right)
        _check_repeat(right, left)


def _is_int(value: Any) -> bool:
    return isinstance(value, int)


def _check_repeat(seq: Any, count: Any) -> None:
    """Refuse ``seq * count`` when it would hold more than :data:`MAX_ITEMS` items."""
    if isinstance(seq, (str, list, tuple)) and _is_int(count) and len(seq) * count > MAX_ITEMS:
        raise _refuse(f"a sequence of more than {MAX_ITEMS} items")


def _check_width(text: str) -> None:
    """Refuse a format (``'%09999999d' % x``, ``f"{x:9999999}"``) that asks for a huge width."""
    if _WIDE.search(text):
        raise _refuse(f"a format wider than {MAX_ITEMS} characters")


def _check_call(function: Any, args: tuple[Any, ...]) -> None:
    """Refuse a call whose result or running time would be over the caps."""
    owner = getattr(function, "__self__", None)
    if isinstance(owner, str):  # 'x'.zfill(n), s.replace(a, b), s.join(...)
        grow = sum(len(a) for a in args if isinstance(a, str))
        grow += sum(abs(a) for a in args if isinstance(a, int))
        if len(owner) * (1 + grow) > MAX_ITEMS and grow > 1:
            raise _refuse(f"a string of more than {MAX_ITEMS} characters")
    large = any(isinstance(a, int) and abs(a) > _MAX_FACTORIAL for a in args)
    if large and function in (math.factorial, math.comb, math.perm):
        raise _refuse(f"{function.__name__} of more than {_MAX_FACTORIAL}")


def _checked(value: Any) -> Any:
    """``value``, refused when it is over the size caps."""
    if isinstance(value, (str, list, tuple, dict, set, frozenset, range)):
        if len(value) > MAX_ITEMS:
            raise _refuse(f"a value of more than {MAX_ITEMS} items")
    elif isinstance(value, int) and value.bit_length() > MAX_INT_BITS:
        raise _refuse(f"an integer of more than {MAX_INT_BITS} bits")
    return value


def evaluate(
    expression: str,
    symbols: Mapping[str, Any],
    allowed: Callable[[Any], bool],
) -> Any:
    """Evaluate one xacro expression without Python's ``eval``.

    Args:
        expression: The text inside ``${...}`` or ``$(eval ...)``.
        symbols: Name lookup: xacro's property table (with its global symbols), or the
            arguments and functions of ``$(eval ...)``.
        allowed: Whether a value may be called.

    Raises:
        RefusedExpression: for a construct outside the allowed set, or a result over the caps.
        SyntaxError, NameError, TypeError, ...: as Python would for an allowed construct.
    """
    tree = ast.parse(expression.strip(), mode="eval")
    return _Evaluator(symbols, allowed).run(tree)


def _callables(symbols: Any) -> Callable[[Any], bool]:
    """A test of whether a value is one of the allowed functions of xacro's global symbols
    (at the top level or in its ``python``, ``xacro`` and ``math`` namespaces)."""
    symbols = getattr(symbols, "root", symbols)  # a xacro table: its global symbols
    maths = {name for name in vars(math) if not name.startswith("_")}
    names: dict[str, frozenset[str] | set[str]] = {
        "python": _BUILTINS,
        "xacro": _XACRO,
        "math": maths,
    }
    pools: list[tuple[Any, frozenset[str] | set[str]]] = [(symbols, _BUILTINS | _XACRO | maths)]
    pools += [(symbols[ns], names[ns]) for ns in names if ns in symbols]
    functions = [v for pool, keep in pools for k, v in dict.items(pool) if k in keep]
    functions += [getattr(math, name) for name in maths]
    functions = [f for f in functions if callable(f)]
    allowed = {id(f) for f in functions}

    def test(value: Any) -> bool:
        if id(value) in allowed:
            return True
        # A bound method of a string: only the listed ones.
        owner = getattr(value, "__self__", None)
        return isinstance(owner, str) and getattr(value, "__name__", "") in _STR_METHODS

    test.functions = functions  # type: ignore[attr-defined]  # keeps the ids valid
    return test


_LOCK = threading.Lock()


#: ``$(find NAME)`` and the path after it (to recognise a renamed package folder).
_FIND = re.compile(r"\$\(find\s+([^\s)]+)\)([^\s$\"']*)")


@contextlib.contextmanager
def restricted_xacro(packages: PackageResolver | None = None) -> Iterator[list[FtarmError]]:
    """Within this context, the ``xacro`` package evaluates expressions with :func:`evaluate`.

    With ``packages``, ``$(find NAME)`` is that resolver's folder (no ROS needed), and the
    files a xacro includes or loads as YAML must be inside the resolver's roots
    (:meth:`PackageResolver.roots`).

    xacro keeps its state in module globals, so expansions are serialised by a lock; the
    original evaluators are restored on exit.

    Yields:
        A list that receives the refusal of a package or a file (xacro wraps exceptions in
        its own; the caller raises the first of these instead).
    """
    import xacro
    import xacro.substitution_args as substitution_args

    refusals: list[FtarmError] = []
    with (
        _LOCK,
        _packages_hooks(xacro, substitution_args, packages, refusals),
        _size_hooks(xacro, refusals),
    ):
        globals_allowed = _callables(xacro._global_symbols)
        original_safe_eval = xacro.safe_eval
        original_eval = substitution_args._eval

        def safe_eval(expr: str, globals: Mapping[str, Any], locals: Any = None) -> Any:
            return evaluate(expr, globals if locals is None else locals, globals_allowed)

        def eval_substitution(s: str, context: dict[str, Any]) -> str:
            args = context.setdefault("arg", {})
            functions: dict[str, Any] = {
                "arg": lambda name: substitution_args.convert_value(
                    substitution_args._eval_arg(name, args=args), "auto"
                ),
                "dirname": lambda: substitution_args._eval_dirname(context.get("filename")),
                "env": substitution_args._eval_env,
                "optenv": substitution_args._eval_optenv,
                "find": substitution_args._eval_find,
            }
            functions.update((k, v) for k, v in vars(math).items() if not k.startswith("_"))
            own = {id(f) for f in functions.values() if callable(f)}

            def allowed(value: Any) -> bool:
                return id(value) in own or globals_allowed(value)

            lookup = substitution_args._DictWrapper(args, functions)
            return str(evaluate(s, _Lookup(lookup), allowed))

        xacro.safe_eval = safe_eval
        substitution_args._eval = eval_substitution
        try:
            yield refusals
        finally:
            xacro.safe_eval = original_safe_eval
            substitution_args._eval = original_eval


@contextlib.contextmanager
def _packages_hooks(
    xacro: Any,
    substitution_args: Any,
    packages: PackageResolver | None,
    refusals: list[FtarmError],
) -> Iterator[None]:
    """``$(find)`` from ``packages``, and includes and YAML files checked against its roots."""
    if packages is None:
        yield
        return
    originals = (
        xacro.eval_text,
        xacro.abs_filename_spec,
        xacro.get_include_files,
        substitution_args._eval_find,
    )
    eval_text, abs_filename_spec, get_include_files, _ = originals
    hints: dict[str, str] = {}

    def refused(exc: FtarmError) -> FtarmError:
        refusals.append(exc)
        return exc

    def find(name: str) -> str:
        try:
            return str(packages.find(name, hints.get(name, "")))
        except FtarmError as exc:
            raise refused(exc) from None

    def checked(filename: str) -> str:
        real = Path(os.path.realpath(filename))
        roots = packages.roots()
        if not inside(real, roots):
            shown = ", ".join(str(r) for r in roots[:4]) + (", ..." if len(roots) > 4 else "")
            link = f" (a link to {real})" if real != Path(os.path.abspath(filename)) else ""
            raise refused(
                ModelError(
                    f"the xacro reads {os.path.normpath(filename)}{link}, which is outside "
                    f"the description's folder and the package folders ({shown}); ftarm reads "
                    "only there: move it inside or name its package in `packages`",
                    parameter="packages",
                )
            )
        return filename

    def hinted_eval_text(text: Any, symbols: Any) -> Any:
        if isinstance(text, str) and "$(find" in text:
            hints.update((m.group(1), m.group(2)) for m in _FIND.finditer(text))
        return eval_text(text, symbols)

    def checked_include_files(filename_spec: str, symbols: Any) -> Iterator[str]:
        for filename in get_include_files(filename_spec, symbols):
            yield checked(filename)

    xacro.eval_text = hinted_eval_text
    xacro.abs_filename_spec = lambda spec: checked(abs_filename_spec(spec))
    xacro.get_include_files = checked_include_files
    substitution_args._eval_find = find
    try:
        yield
    finally:
        (
            xacro.eval_text,
            xacro.abs_filename_spec,
            xacro.get_include_files,
            substitution_args._eval_find,
        ) = originals


@contextlib.contextmanager
def recording_environment() -> Iterator[list[str]]:
    """Within this context, the names of the environment variables a xacro's ``$(env NAME)``
    and ``$(optenv NAME ...)`` read are recorded (in order, once each), so that a description
    whose text carries their values can say so. Use it inside :func:`restricted_xacro`.

    Yields:
        The list that receives the names.
    """
    import xacro.substitution_args as substitution_args

    names: list[str] = []
    originals = (substitution_args._eval_env, substitution_args._eval_optenv)
    eval_env, eval_optenv = originals

    def note(name: str) -> None:
        if name not in names:
            names.append(name)

    def env(name: str) -> Any:
        note(name)
        return eval_env(name)

    def optenv(name: str, default: str = "") -> Any:
        note(name)
        return eval_optenv(name, default)

    substitution_args._eval_env, substitution_args._eval_optenv = env, optenv
    try:
        yield names
    finally:
        substitution_args._eval_env, substitution_args._eval_optenv = originals


#: Most element expansions of one xacro document (each macro call and each element it
#: evaluates counts): a macro calling the previous one twice, 24 deep, would make 2^24.
MAX_EXPANSIONS = 50_000

#: Longest text one xacro property or attribute may evaluate to [characters] (31 properties
#: each doubling a string would make 2^31).
MAX_TEXT = MAX_ITEMS


@contextlib.contextmanager
def _size_hooks(xacro: Any, refusals: list[FtarmError]) -> Iterator[None]:
    """Bound the expanded document: its element expansions and the length of each text."""
    originals = (xacro.eval_all, xacro.eval_text)
    eval_all, eval_text = originals
    count = [0]

    def refused(what: str) -> FtarmError:
        exc = ModelError(
            f"the xacro expands to {what}; ftarm refuses descriptions that grow without bound "
            "(a macro that calls another twice, level after level, or properties that double "
            "a string)"
        )
        refusals.append(exc)
        return exc

    def counted_eval_all(node: Any, macros: Any, symbols: Any) -> Any:
        count[0] += 1
        if count[0] > MAX_EXPANSIONS:
            raise refused(f"more than {MAX_EXPANSIONS:,} element expansions")
        return eval_all(node, macros, symbols)

    def bounded_eval_text(text: Any, symbols: Any) -> Any:
        value = eval_text(text, symbols)
        if isinstance(value, str) and len(value) > MAX_TEXT:
            raise refused(f"a text of more than {MAX_TEXT:,} characters")
        return value

    xacro.eval_all = counted_eval_all
    xacro.eval_text = bounded_eval_text
    try:
        yield
    finally:
        xacro.eval_all, xacro.eval_text = originals


class _Lookup(Mapping[str, Any]):
    """A read-only mapping over ``$(eval ...)``'s name lookup (arguments, then functions)."""

    def __init__(self, wrapper: Any) -> None:
        self.wrapper = wrapper

    def __getitem__(self, key: str) -> Any:
        return self.wrapper[key]

    def __iter__(self) -> Iterator[str]:  # pragma: no cover - never iterated
        return iter(())

    def __len__(self) -> int:  # pragma: no cover - never measured
        return 0
