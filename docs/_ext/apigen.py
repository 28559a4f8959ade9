"""Generate the API reference pages at build time from the packages' ``__all__`` lists.

The reference follows the code: the namespaces documented are ``normalform`` itself, every public
subpackage (a directory of ``normalform`` whose name has no leading underscore and that defines
``__all__``) and the public plain modules of the package's published layout (``PLAIN_MODULES``,
the issue-16 names that may be single files).  Every object is documented once, under the first
namespace that exports it (``normalform.X`` before ``normalform.sub.X``); later namespaces link to
that page.  Nothing refers to a private module path.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import shutil
from pathlib import Path

ROOT_PACKAGE = "normalform"
# public modules of the published layout that may be plain files rather than packages
PLAIN_MODULES = ("model", "equilibria", "manifold", "forms", "continuation", "cbc", "identify", "control",
                 "sweep", "datasets", "reporting", "cli", "errors", "oracles")


def public_namespaces(root: str = ROOT_PACKAGE) -> list[str]:
    """``[root, root.sub, ...]``: the root and its public subpackages/modules that define ``__all__``."""
    pkg = importlib.import_module(root)
    names = [root]
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        if not info.ispkg and info.name not in PLAIN_MODULES:
            continue
        mod = importlib.import_module(f"{root}.{info.name}")
        if getattr(mod, "__all__", None):
            names.append(mod.__name__)
    return names


def _kind(obj) -> str:
    if inspect.ismodule(obj):
        return "module"
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if callable(obj):
        return "function"
    return "data"


def _title(text: str, ch: str = "=") -> str:
    return f"{text}\n{ch * len(text)}\n"


def generate(outdir: Path, root: str = ROOT_PACKAGE) -> list[str]:
    """Write ``outdir/<namespace>.rst`` and ``outdir/obj/<namespace>.<name>.rst``; return the namespaces."""
    if outdir.exists():
        shutil.rmtree(outdir)
    (outdir / "obj").mkdir(parents=True)
    documented: dict[int, str] = {}  # id(obj) -> full name of the page that documents it
    namespaces = public_namespaces(root)
    for ns in namespaces:
        mod = importlib.import_module(ns)
        own, linked = [], []
        for name in mod.__all__:
            obj = getattr(mod, name)
            key = id(obj)
            # data (strings, numbers, dicts) is documented where it is exported, every time
            if _kind(obj) not in ("data", "module") and key in documented:
                linked.append((name, documented[key]))
                continue
            full = f"{ns}.{name}"
            if _kind(obj) != "data":
                documented[key] = full
            own.append((name, full, _kind(obj)))
            _write_object_page(outdir, ns, name, full, _kind(obj), obj.__name__ in namespaces
                               if inspect.ismodule(obj) else False)
        lines = [_title(ns), f".. automodule:: {ns}\n   :no-members:\n"]
        if own:
            lines += [".. currentmodule:: " + ns + "\n", ".. autosummary::\n   :nosignatures:\n"]
            lines += [f"   {name}" for name, _, _ in own]
            lines += ["", ".. toctree::\n   :hidden:\n"] + [f"   obj/{full}" for _, full, _ in own] + [""]
        if linked:
            lines += ["Also exported here (documented under the name shown):\n"]
            lines += [f"- ``{ns}.{name}``: :py:obj:`{target}`" for name, target in linked] + [""]
        (outdir / f"{ns}.rst").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return namespaces


def _write_object_page(outdir: Path, ns: str, name: str, full: str, kind: str, is_namespace: bool = False) -> None:
    if kind == "module":
        # a subpackage exported by its parent: its namespace page documents it (an automodule here
        # would describe the module twice); a plain module without a namespace page is documented here
        if is_namespace:
            body = [_title(full), f"The namespace :doc:`{full} <../{full}>` (its page lists every public name)."]
        else:
            body = [_title(full), f".. automodule:: {full}\n   :members:"]
        (outdir / "obj" / f"{full}.rst").write_text("\n".join(body) + "\n", encoding="utf-8")
        return
    directive = {"class": "autoclass", "exception": "autoexception", "function": "autofunction",
                 "data": "autodata"}[kind]
    body = [_title(full), f".. currentmodule:: {ns}\n", f".. {directive}:: {name}"]
    if kind in ("class", "exception"):
        body.append("   :members:\n   :show-inheritance:")
    elif kind == "data":
        body.append("   :no-value:")
    (outdir / "obj" / f"{full}.rst").write_text("\n".join(body) + "\n", encoding="utf-8")
