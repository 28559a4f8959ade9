"""Immutable results all the way down, and their JSON form (private helper of every result class).

:func:`freeze` turns what a result holds into read-only values: numpy arrays into read-only
copies, mappings into :class:`types.MappingProxyType` (nested ones too), lists into tuples,
sets into frozensets; objects that know how to freeze themselves (``__freeze__``) are asked to.
:class:`FrozenResult` is the mixin of the frozen result dataclasses: it freezes every field
after construction (after the class's own ``__post_init__``), pickles through plain
containers, and gives a generic :meth:`~FrozenResult.to_dict`, a short ``repr`` and the
notebook displays (rendered by :mod:`normalform.reporting`).
"""

from __future__ import annotations

import dataclasses
import functools
import numbers
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .reporting import render_result_latex, render_result_markdown

__all__ = ["freeze", "thaw", "freeze_fields", "jsonable", "FrozenResult", "short_repr"]

#: the longest ``repr`` a result prints (characters)
REPR_LIMIT = 600

#: exact types freeze and jsonable return unchanged; tested by type before the slower
#: isinstance checks against abstract classes (numbers.Number, Mapping), which dominated
#: building and serialising results (benchmarks/bench_regression.py, workload f)
_PLAIN_IMMUTABLE = frozenset({str, bytes, int, float, complex, bool, type(None)})
_PLAIN_JSON = frozenset({str, int, float, bool, type(None)})


def freeze(value: Any) -> Any:
    """A read-only version of ``value``.

    Parameters
    ----------
    value : anything a result holds

    Returns
    -------
    The same value for immutable ones; a read-only copy for an ndarray (an array the
    result owns, so the caller's array stays writeable); a ``MappingProxyType`` over
    frozen values for a mapping; a tuple (or the same namedtuple type) of frozen values
    for a list or tuple; a frozenset for a set; ``value.__freeze__()`` where defined.
    """
    if type(value) in _PLAIN_IMMUTABLE:  # fast path; the same answer as the checks below
        return value
    if isinstance(value, np.ndarray):
        if value.flags.writeable or value.base is not None:
            value = np.array(value, copy=True)
        value.setflags(write=False)
        return value
    if isinstance(value, (str, bytes, numbers.Number)) or value is None:
        return value
    if isinstance(value, (dict, MappingProxyType)):
        return MappingProxyType({k: freeze(v) for k, v in value.items()})
    if isinstance(value, list) or type(value) is tuple:
        return tuple(freeze(v) for v in value)
    if isinstance(value, tuple) and hasattr(value, "_fields"):  # a namedtuple keeps its type
        return type(value)(*(freeze(v) for v in value))
    if isinstance(value, (set, frozenset)):
        return frozenset(freeze(v) for v in value)
    hook = getattr(type(value), "__freeze__", None)
    if hook is not None:
        return hook(value)
    return value


def thaw(value: Any) -> Any:
    """Plain containers again (mapping proxies -> dicts), for pickling; arrays stay as they are.

    Returns
    -------
    ``value`` with every ``MappingProxyType`` (at any depth in tuples and mappings) a dict.
    """
    if isinstance(value, MappingProxyType):
        return {k: thaw(v) for k, v in value.items()}
    if type(value) is tuple:
        return tuple(thaw(v) for v in value)
    return value


def freeze_fields(obj: Any) -> None:
    """Freeze every dataclass field of ``obj`` in place (``object.__setattr__``, for frozen classes)."""
    for f in dataclasses.fields(obj):
        old = getattr(obj, f.name)
        new = freeze(old)
        if new is not old:
            object.__setattr__(obj, f.name, new)


def _is_model(value: Any) -> bool:
    """The model a result was computed for (a System, a compiled model): not part of its data."""
    return type(value).__name__ in {"System", "NumericModel", "SeriesRing", "Kernel", "SparseTensor",
                                    "MechanicalForm"}


def jsonable(value: Any) -> Any:
    """``value`` as JSON-serialisable data.

    Returns
    -------
    floats, ints, bools, strings and None as they are; complex numbers as ``[re, im]``; arrays as nested lists; mappings as dicts
    with string keys; sequences as lists; SymPy expressions as strings; results through their
    ``to_dict()``; the model a result refers to by its name.
    """
    if type(value) in _PLAIN_JSON:  # fast paths; the same answers as the checks below
        return value
    if type(value) is dict:
        return {str(k): jsonable(v) for k, v in value.items()}
    if type(value) is list:
        return [jsonable(v) for v in value]
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real) and not hasattr(value, "free_symbols"):
        return float(value)  # non-finite ones stay floats (NaN, Infinity), as the report's JSON writes them
    if isinstance(value, complex):
        return [jsonable(value.real), jsonable(value.imag)]
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return [jsonable(v) for v in value.tolist()] if value.ndim else jsonable(value.item())
        if np.iscomplexobj(value):
            return jsonable(np.stack([value.real, value.imag], axis=-1))
        return [jsonable(v) for v in value.tolist()] if value.ndim else jsonable(value.item())
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in value]
    if _is_model(value):
        return getattr(value, "name", type(value).__name__)
    to_dict = getattr(value, "to_dict", None)
    if callable(to_dict):
        return to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, numbers.Complex) and not hasattr(value, "free_symbols"):
        return jsonable(complex(value))
    if callable(value):
        return getattr(value, "__name__", type(value).__name__)
    return str(value)


def _short(value: Any) -> str | None:
    """A few characters for a field in a repr, or None to leave it out."""
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.10g}"
    if isinstance(value, complex):
        return f"{value:.6g}"
    if isinstance(value, str):
        return repr(value) if len(value) <= 40 else repr(value[:37] + "...")
    if isinstance(value, np.ndarray):
        return f"<array {value.shape}>" if value.size > 4 else np.array2string(value, precision=6)
    if isinstance(value, (tuple, list)):
        return f"<{len(value)} items>"
    if isinstance(value, Mapping):
        return f"<{len(value)} entries>"
    if _is_model(value):
        return repr(getattr(value, "name", type(value).__name__))
    if hasattr(value, "free_symbols"):
        s = str(value)
        return s if len(s) <= 40 else s[:37] + "..."
    return None


def short_repr(name: str, items: Mapping[str, Any] | Any, limit: int = REPR_LIMIT) -> str:
    """``Name(key = value, ...)`` of at most ``limit`` characters, with no array dumps.

    Returns
    -------
    str
    """
    parts = []
    for k, v in (items.items() if isinstance(items, Mapping) else items):
        s = v if isinstance(v, str) and k.startswith("_") else _short(v)
        if s is not None:
            parts.append(s if k.startswith("_") else f"{k} = {s}")
    text = f"{name}({', '.join(parts)})"
    return text if len(text) <= limit else text[:limit - 4] + "...)"


class FrozenResult:
    """Mixin of the frozen result dataclasses: immutable all the way down, ``to_dict``, display.

    Every field is frozen (:func:`freeze`) after construction, after the class's own
    ``__post_init__`` if it has one.
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        own = cls.__dict__.get("__post_init__")
        if own is not None and not getattr(own, "_freezes", False):
            def __post_init__(self, *args, _own=own):
                _own(self, *args)
                freeze_fields(self)
            __post_init__._freezes = True
            __post_init__.__doc__ = own.__doc__
            cls.__post_init__ = __post_init__
        own_dict = cls.__dict__.get("to_dict")
        if own_dict is not None and not getattr(own_dict, "_jsonable", False):
            @functools.wraps(own_dict)  # the class's own signature and docstring (inspect follows __wrapped__)
            def to_dict(self, *args, _own=own_dict, **kwargs):
                return jsonable(_own(self, *args, **kwargs))  # read-only containers inside become plain JSON
            to_dict._jsonable = True
            cls.to_dict = to_dict

    def __post_init__(self):
        freeze_fields(self)

    def __getstate__(self):
        return {k: thaw(v) for k, v in self.__dict__.items()}

    def __setstate__(self, state):
        for k, v in state.items():
            object.__setattr__(self, k, freeze(v))

    def to_dict(self) -> dict:
        """The result as JSON-serialisable data (:func:`jsonable` of its fields).

        Returns
        -------
        dict
            One entry per field (the model it was computed for by name).
        """
        return {f.name: jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def _summary(self) -> Mapping[str, Any]:
        """The key numbers of the result for its repr and displays (field name -> value)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.repr}

    def __repr__(self) -> str:
        return short_repr(type(self).__name__, self._summary())

    def _display_document(self) -> dict:
        """The document the notebook displays render (title and key numbers)."""
        summary = {k.lstrip("_"): v for k, v in self._summary().items()}
        diagnostics = getattr(self, "diagnostics", None)
        if isinstance(diagnostics, Mapping):
            summary.update({f"diagnostics: {k}": v for k, v in diagnostics.items()
                            if isinstance(v, (numbers.Real, str)) and (not isinstance(v, str) or len(v) <= 60)})
        return {"title": type(self).__name__, "summary": jsonable(summary)}

    def _repr_markdown_(self) -> str:
        return render_result_markdown(self._display_document())

    def _repr_latex_(self) -> str:
        return render_result_latex(self._display_document())
