"""freeze and jsonable (normalform/_frozen.py) give the answers they gave before their fast paths.

The fast paths (exact-type checks for plain values, dicts and lists, ahead of the isinstance
checks against abstract classes) must not change any result: every value below goes through
the library's function and through the reference, the functions as they were before the fast
paths (kept here, recursing into themselves), and the two answers must match in value, in type
at every depth, in identity where the reference returns its argument, and for arrays in
read-only-ness.  A negative control shows the comparison catches a wrong fast path.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import math
import numbers
from types import MappingProxyType
from typing import Mapping

import numpy as np
import pytest
import sympy as sp

from normalform._frozen import _is_model, freeze, jsonable


# ---------------------------------------------------------------------- the reference (before the fast paths)
def ref_freeze(value):
    if isinstance(value, np.ndarray):
        if value.flags.writeable or value.base is not None:
            value = np.array(value, copy=True)
        value.setflags(write=False)
        return value
    if isinstance(value, (str, bytes, numbers.Number)) or value is None:
        return value
    if isinstance(value, (dict, MappingProxyType)):
        return MappingProxyType({k: ref_freeze(v) for k, v in value.items()})
    if isinstance(value, list) or type(value) is tuple:
        return tuple(ref_freeze(v) for v in value)
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return type(value)(*(ref_freeze(v) for v in value))
    if isinstance(value, (set, frozenset)):
        return frozenset(ref_freeze(v) for v in value)
    hook = getattr(type(value), "__freeze__", None)
    if hook is not None:
        return hook(value)
    return value


def ref_jsonable(value):
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real) and not hasattr(value, "free_symbols"):
        return float(value)
    if isinstance(value, complex):
        return [ref_jsonable(value.real), ref_jsonable(value.imag)]
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return [ref_jsonable(v) for v in value.tolist()] if value.ndim else ref_jsonable(value.item())
        if np.iscomplexobj(value):
            return ref_jsonable(np.stack([value.real, value.imag], axis=-1))
        return [ref_jsonable(v) for v in value.tolist()] if value.ndim else ref_jsonable(value.item())
    if isinstance(value, Mapping):
        return {str(k): ref_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [ref_jsonable(v) for v in value]
    if _is_model(value):
        return getattr(value, "name", type(value).__name__)
    to_dict = getattr(value, "to_dict", None)
    if callable(to_dict):
        return to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: ref_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, numbers.Complex) and not hasattr(value, "free_symbols"):
        return ref_jsonable(complex(value))
    if callable(value):
        return getattr(value, "__name__", type(value).__name__)
    return str(value)


# ---------------------------------------------------------------------- strict comparison
def same(a, b) -> bool:
    """Equal in value and in type at every depth (NaN equals NaN); arrays also in dtype and read-only-ness."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return (a.dtype == b.dtype and a.shape == b.shape and a.flags.writeable == b.flags.writeable
                and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, (dict, MappingProxyType)):
        return list(a) == list(b) and all(type(k) is type(j) for k, j in zip(a, b)) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, frozenset):
        return a == b
    return a == b


class Colour(enum.IntEnum):
    RED = 1


class Flavour(str, enum.Enum):
    SWEET = "sweet"


class MyFloat(float):
    pass


class MyList(list):
    pass


Pair = collections.namedtuple("Pair", "a b")


@dataclasses.dataclass
class Plain:
    x: float
    y: list


class HasToDict:
    def to_dict(self):
        return {"k": 1}


VALUES = [
    None, True, False, 0, -7, 2**70, 1.5, float("nan"), float("inf"), -0.0, 1 + 2j, "text", "", b"bytes",
    np.float64(2.5), np.float32(0.1), np.int64(3), np.bool_(True), np.complex128(1 - 1j), np.str_("s"),
    Colour.RED, Flavour.SWEET, MyFloat(3.25),
    sp.Integer(4), sp.Rational(1, 3), sp.Float("0.1", 17), sp.Symbol("k_a2") ** 2, sp.I,
    [1, 2.0, "x", None], (1, (2.0, [3])), MyList([1, 2]), Pair(1, [2.0]), {1, 2}, frozenset({"a"}),
    {"a": 1.0, 2: [3, {"b": None}], (1, 2): "t"}, collections.OrderedDict(z=1, a=2.0),
    collections.defaultdict(list, {"k": [1]}), MappingProxyType({"m": [1.5, {"n": 2}]}),
    np.arange(6.0).reshape(2, 3), np.array([1 + 2j, 3j]), np.array(4.0), np.array([1, "a"], dtype=object),
    np.arange(5)[1:4], Plain(1.0, [2, 3]), HasToDict(), len,
    {"nested": [{"deep": [np.float64(1.0), 2, True, None, {"x": (1.0,)}]}]},
]


@pytest.mark.parametrize("value", VALUES, ids=lambda v: type(v).__name__)
def test_jsonable_unchanged(value):
    assert same(jsonable(value), ref_jsonable(value))


@pytest.mark.parametrize("value", VALUES, ids=lambda v: type(v).__name__)
def test_freeze_unchanged(value):
    got, ref = freeze(value), ref_freeze(value)
    assert same(got, ref)
    assert (got is value) == (ref is value)  # returned as it is exactly when it was before


def test_freeze_read_only_array_not_copied_twice():
    a = freeze(np.arange(3.0))
    assert freeze(a) is a and ref_freeze(a) is a and not a.flags.writeable


def test_comparison_catches_a_wrong_fast_path():
    """Negative control: the answers a careless fast path would give differ under ``same``."""
    assert not same({1: 2.0}, {"1": 2.0})           # dict keys not converted to str
    assert not same([np.float64(1.0)], [1.0])        # a numpy scalar passed through
    assert not same(MyFloat(1.0), 1.0)               # a float subclass passed through
    assert not same([Colour.RED], [1])               # an IntEnum passed through
    assert not same((1, 2), [1, 2])                  # a tuple where a list was
    assert not same(np.arange(2.0), freeze(np.arange(2.0)))  # writeable vs read-only
    wrong = {str(k): v for k, v in {1: np.float64(2.0)}.items()}  # nested values not converted
    assert not same(wrong, ref_jsonable({1: np.float64(2.0)}))
