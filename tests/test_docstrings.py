"""Every public object has a complete numpydoc docstring (checked with ``numpydoc.validate``).

The public namespace is found at run time: ``normalform.__all__`` and the ``__all__`` of every
subpackage of ``normalform`` (found with ``pkgutil``, so the walk follows the package layout),
plus the modules in ``EXTRA_MODULES`` while they are still plain modules.  Objects are grouped
by *area*, the first component of their defining module below ``normalform`` (``linear``,
``manifold``, ..., ``identify``, ``control``); run one area with ``-k``, e.g.
``pytest tests/test_docstrings.py -k "linear or manifold"``.

Rules
-----
* functions and classes: a one-line summary that starts with a capital letter and ends with a
  period (SS01, SS02, SS03, SS06); every parameter of the signature documented and nothing
  else (PR01, PR02); a Returns section for functions that return something (RT01); an
  Examples section (EX01).  The fields of a dataclass are its constructor's parameters; a
  class may document them under Parameters or Attributes.
* exception classes: the summary rule only (no Examples needed); constants (strings, tuples)
  carry no docstring of their own and are skipped.
* public methods and properties of those classes: the summary rule, and PR01/PR02 for methods.

A failing area prints one line per object with its codes.  The negative control at the end
shows that an undocumented parameter and a missing Examples section are reported.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import pkgutil
from functools import cached_property

import pytest

import numpydoc.validate as numpydoc_validate  # in the test extra: the check must not skip itself away
from numpydoc.docscrape import get_doc_object

import normalform  # noqa: E402

SUMMARY = ("GL08", "SS01", "SS02", "SS03", "SS06")  # GL08: no docstring at all
PARAMETERS = ("PR01", "PR02")
FUNCTION_CODES = SUMMARY + PARAMETERS + ("RT01", "EX01")
EXCEPTION_CODES = SUMMARY
METHOD_CODES = SUMMARY + PARAMETERS
PROPERTY_CODES = SUMMARY
# plain modules whose __all__ is public today (they become subpackages in the new layout)
EXTRA_MODULES = ("normalform.oracles",)


class _Validator(numpydoc_validate.Validator):
    """Count a class's ``Attributes`` as documenting its constructor (dataclass fields)."""

    def __init__(self, obj_name=None, doc_object=None):
        super().__init__(doc_object)

    @property
    def doc_all_parameters(self):
        sections = ["Parameters", "Other Parameters"]
        if inspect.isclass(self.obj):
            sections.append("Attributes")
        return self._doc_parameters(sections)


def _doc_errors(obj, codes) -> list[str]:
    doc = get_doc_object(obj, config={"show_class_members": False})
    result = numpydoc_validate.validate(None, validator_cls=_Validator, doc_object=doc)
    return [code for code, _ in result["errors"] if code in codes]


def _public_modules():
    yield normalform
    for info in pkgutil.iter_modules(normalform.__path__, "normalform."):
        if info.ispkg and not info.name.rsplit(".", 1)[1].startswith("_"):
            yield importlib.import_module(info.name)
    for name in EXTRA_MODULES:
        try:
            spec = importlib.util.find_spec(name)
        except ModuleNotFoundError:
            spec = None
        if spec is not None and spec.submodule_search_locations is None:
            yield importlib.import_module(name)


def _area(obj) -> str:
    parts = getattr(obj, "__module__", "normalform").split(".")
    return parts[1] if len(parts) > 1 else "normalform"


def _members(cls):
    """Public methods and properties defined by ``cls`` (or a normalform base class)."""
    seen = set()
    for klass in cls.__mro__:
        if klass is not cls and not getattr(klass, "__module__", "").startswith("normalform"):
            continue
        for name, raw in vars(klass).items():
            if name.startswith("_") or name in seen:
                continue
            seen.add(name)
            if isinstance(raw, (property, cached_property)):
                yield name, (raw.fget if isinstance(raw, property) else raw.func), PROPERTY_CODES
            elif isinstance(raw, (classmethod, staticmethod)):
                yield name, raw.__func__, METHOD_CODES
            elif inspect.isfunction(raw):
                yield name, raw, METHOD_CODES


def collect() -> dict[str, list[tuple[str, object, tuple[str, ...]]]]:
    """Area -> list of (qualified name, object, codes to check)."""
    areas: dict[str, list] = {}
    seen: set[int] = set()
    for module in _public_modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if id(obj) in seen or not (inspect.isclass(obj) or callable(obj)):
                continue  # constants have no docstring of their own (lru_cache wrappers are callable)
            seen.add(id(obj))
            qual = f"{obj.__module__}.{obj.__qualname__}"
            entries = areas.setdefault(_area(obj), [])
            if inspect.isclass(obj) and issubclass(obj, BaseException):
                entries.append((qual, obj, EXCEPTION_CODES))
                continue
            entries.append((qual, obj, FUNCTION_CODES))
            if inspect.isclass(obj):
                for mname, member, codes in _members(obj):
                    entries.append((f"{qual}.{mname}", member, codes))
    return areas


AREAS = collect()


@pytest.mark.parametrize("area", sorted(AREAS))
def test_public_docstrings_complete(area):
    failures = []
    for qual, obj, codes in AREAS[area]:
        errors = _doc_errors(obj, codes)
        if errors:
            failures.append(f"{qual}: {' '.join(errors)}")
    assert not failures, f"{len(failures)} incomplete docstrings in area {area!r}:\n" + "\n".join(failures)


def test_walk_finds_the_pipeline():
    """The walk sees the core pipeline, the subpackages and their methods (so the test is not vacuous)."""
    names = {qual.rsplit(".", 1)[-1] for entries in AREAS.values() for qual, _, _ in entries}
    for expected in ("System", "hopf_point", "center_manifold", "normal_form", "continue_from_hopf",
                     "cbc_sweep", "forced_hopf_symbolic", "from_equations"):
        assert expected in names
    assert {"continuation", "identify", "control", "sweep"} <= {
        m.__name__.rsplit(".", 1)[-1] for m in _public_modules()}


# ---------------------------------------------------------------------- negative control
def _undocumented(model, tol=1e-9):
    """Compute something from the model.

    Parameters
    ----------
    model : System
        The model.

    Returns
    -------
    float
        The result.
    """
    return tol


class _Result:
    """A result.

    Attributes
    ----------
    value : float
        The value.
    """

    def __init__(self, value, extra):
        self.value = value

    def scaled(self, factor):
        """Return the value times ``factor``."""
        return self.value * factor


def test_negative_control_reports_missing_parameter_and_examples():
    errors = _doc_errors(_undocumented, FUNCTION_CODES)
    assert "PR01" in errors  # tol undocumented
    assert "EX01" in errors  # no Examples
    assert "RT01" not in errors
    assert set(_doc_errors(_Result, FUNCTION_CODES)) >= {"PR01", "EX01"}  # extra undocumented
    members = dict((name, (obj, codes)) for name, obj, codes in _members(_Result))
    assert "PR01" in _doc_errors(*members["scaled"])
