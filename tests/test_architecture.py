"""The package's architecture, computed from the source: no import cycle, no function-level import of
the package, a pure reporting layer, and a cheap ``import normalform`` / ``normalform --help``.

Every rule is computed from the AST of every module (not from a list kept by hand), and each
checker has a negative control on a small synthetic package that breaks the rule.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "normalform"

#: what the reporting layer may import: the standard library, and of the package only these
REPORTING_MAY_IMPORT = {"normalform.errors", "normalform.convention"}
#: subpackages whose modules are not all private: the command line (its modules are private, but it is
#: no namespace of the library) and the shipped data (a reader over data files)
PUBLIC_MODULES_ALLOWED = {"cli", "datasets"}
HEAVY = ("sympy", "scipy", "matplotlib")


# ---------------------------------------------------------------------- reading the package
def sources(package_dir: Path, name: str) -> dict[str, tuple[str, bool]]:
    """module name -> (source, is_package) for every ``.py`` file under ``package_dir``."""
    out = {}
    for path in sorted(package_dir.rglob("*.py")):
        rel = path.relative_to(package_dir).with_suffix("")
        parts = [name, *rel.parts]
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path.read_text(encoding="utf-8"), is_pkg)
    return out


def _absolute(module: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(module: str, source: str, is_pkg: bool, root: str):
    """``(target, lineno, in_function)`` for every import of a module of ``root`` in ``source``.

    ``from pkg import name`` yields ``pkg.name`` too (it may be a submodule); a caller that
    checks existence filters the targets against the known modules.
    """
    tree = ast.parse(source)
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for a in child.names:
                    if a.name == root or a.name.startswith(root + "."):
                        found.append((a.name, child.lineno, in_function))
            elif isinstance(child, ast.ImportFrom):
                target = _absolute(module, is_pkg, child)
                if target == root or target.startswith(root + "."):
                    found.append((target, child.lineno, in_function))
                    for a in child.names:
                        found.append((f"{target}.{a.name}", child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return found


def import_graph(mods: dict[str, tuple[str, bool]], root: str) -> dict[str, set[str]]:
    """Module-level import edges between modules of ``root``.

    Importing ``a.b.c`` runs ``a/__init__`` and ``a/b/__init__`` first, so an edge goes to every
    package on the way, except the importer's own ancestors (already being initialised: the
    usual package-imports-its-submodules pattern is not a cycle).
    """
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, (src, is_pkg) in mods.items():
        own = {".".join(m.split(".")[:k]) for k in range(1, len(m.split(".")) + (0 if not is_pkg else 1))}
        for target, _, in_function in imports(m, src, is_pkg, root):
            if in_function or target not in mods:
                continue
            parts = target.split(".")
            for k in range(1, len(parts) + 1):
                t = ".".join(parts[:k])
                if t in mods and t not in own and t != m:
                    graph[m].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                out.append(sorted(comp))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(graph) + 100))
    try:
        for v in sorted(graph):
            if v not in index:
                strong(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


def function_level_imports(mods: dict[str, tuple[str, bool]], root: str) -> list[str]:
    """``module:line target`` of every import of the package inside a function or method body."""
    out = []
    for m, (src, is_pkg) in mods.items():
        seen = set()
        for target, line, in_function in imports(m, src, is_pkg, root):
            if in_function and line not in seen:
                seen.add(line)
                out.append(f"{m}:{line} imports {target}")
    return out


def impure_reporting(mods: dict[str, tuple[str, bool]], root: str, layer: str, allowed: set[str]) -> list[str]:
    """Imports of the ``layer`` modules outside the standard library and ``allowed`` (any depth)."""
    out = []
    for m, (src, is_pkg) in mods.items():
        if not (m == layer or m.startswith(layer + ".")):
            continue
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                target = _absolute(m, is_pkg, node)
                names = [target]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top == "__future__" or (top in sys.stdlib_module_names and top != root):
                    continue
                if top == root and (name in allowed or name == layer or name.startswith(layer + ".")):
                    continue
                out.append(f"{m}:{node.lineno} imports {name}")
    return out


# ---------------------------------------------------------------------- the package
@pytest.fixture(scope="module")
def package():
    return sources(PACKAGE, "normalform")


def public_modules(package_dir: Path, exempt=frozenset()) -> dict[str, list[str]]:
    """subpackage -> its modules without a leading underscore (besides ``__init__``), at any depth,
    for every subpackage of ``package_dir`` not in ``exempt``.  A small public namespace over private
    modules (issue 16): what a user imports is the subpackage's ``__all__``."""
    out = {}
    for init in sorted(package_dir.glob("*/__init__.py")):
        sub = init.parent
        if sub.name.startswith("_") or sub.name in exempt:
            continue
        public = sorted(str(p.relative_to(sub)) for p in sub.rglob("*.py")
                        if p.name != "__init__.py" and not any(part.startswith("_") for part in p.relative_to(sub).parts))
        out[sub.name] = public
    return out


def test_subpackages_have_only_private_modules():
    found = public_modules(PACKAGE, PUBLIC_MODULES_ALLOWED)
    assert {"identify", "sweep", "model", "forms", "continuation", "control"} <= set(found)  # really read
    bad = {k: v for k, v in found.items() if v}
    assert not bad, f"public modules in subpackages (rename them _name.py, export through __all__): {bad}"


def test_the_package_has_no_import_cycle(package):
    graph = import_graph(package, "normalform")
    assert sum(len(v) for v in graph.values()) > 100  # the graph was really read
    found = cycles(graph)
    assert not found, "import cycles (strongly connected components): " + "; ".join(
        " <-> ".join(c) for c in found)


def test_no_function_body_imports_the_package(package):
    found = function_level_imports(package, "normalform")
    assert not found, "function-level imports of normalform modules:\n" + "\n".join(found)


def test_reporting_imports_nothing_mathematical(package):
    assert any(m.startswith("normalform.reporting.") for m in package)
    found = impure_reporting(package, "normalform", "normalform.reporting", REPORTING_MAY_IMPORT)
    assert not found, "normalform.reporting must import only the standard library, errors and convention:\n" + \
        "\n".join(found)


_PROBE = "import sys; {code}; print(' '.join(m for m in {heavy!r} if m in sys.modules))"


def _loaded(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", _PROBE.format(code=code, heavy=HEAVY)], capture_output=True,
                         text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_import_normalform_is_cheap():
    assert _loaded("import normalform") == []
    # the names resolve on first use; then the heavy modules are there (the probe can see them)
    assert "sympy" in _loaded("import normalform; normalform.System")


def test_help_imports_nothing_mathematical():
    code = ("import runpy, contextlib, io; sys.argv = ['normalform', '--help']\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try: runpy.run_module('normalform', run_name='__main__')\n"
            "    except SystemExit: pass")
    assert _loaded(code) == []
    error = ("import contextlib, io; from normalform.cli import main\n"
             "with contextlib.redirect_stderr(io.StringIO()): code = main(['report', '--order', 'x', 'm.toml'])\n"
             "assert code == 2")
    assert _loaded(error) == []


def test_public_names_are_defined_in_private_modules():
    """Every name of a subpackage's ``__all__`` comes from one of its private modules (or ``errors``)."""
    import importlib

    for sub, _ in public_modules(PACKAGE, PUBLIC_MODULES_ALLOWED).items():
        mod = importlib.import_module(f"normalform.{sub}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            if isinstance(obj, type) or callable(obj):
                defined_in = getattr(obj, "__module__", "")
                assert defined_in == "normalform.errors" or defined_in.split(".")[-1].startswith("_"), (sub, name)
    # the continuation's internals stay out of its namespace (issue 16's trimming)
    assert not {"resolve_hopf", "parameter_window", "Collocation", "SPECIAL_KINDS", "CURVE_POINT_KINDS"} & \
        set(importlib.import_module("normalform.continuation").__all__)


# ---------------------------------------------------------------------- negative controls
def test_public_module_finder_flags_a_synthetic_module(tmp_path):
    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    for name in ("__init__.py", "_private.py", "arclength.py"):
        (tmp_path / "pkg" / "sub" / name).write_text("")
    assert public_modules(tmp_path / "pkg") == {"sub": ["arclength.py"]}


def _synthetic(tmp_path: Path, files: dict[str, str]) -> dict[str, tuple[str, bool]]:
    for rel, text in files.items():
        (tmp_path / "pkg" / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "pkg" / rel).write_text(text)
    return sources(tmp_path / "pkg", "pkg")


def test_cycle_finder_flags_a_synthetic_cycle(tmp_path):
    mods = _synthetic(tmp_path, {
        "__init__.py": "",
        "a.py": "from .b import x\n",
        "b.py": "from .sub.c import y\nx = 1\n",
        "sub/__init__.py": "",
        "sub/c.py": "from ..a import z\ny = 2\n",
        "d.py": "from .a import z\n",  # outside the cycle
        "e.py": "def f():\n    from .d import z\n",  # function-level: not an edge
    })
    graph = import_graph(mods, "pkg")
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]
    # a package importing its own submodules is not a cycle; a package's __init__ pulled in by another is
    mods = _synthetic(tmp_path / "2", {"__init__.py": "from .a import z\n", "a.py": "from . import b\nz = 1\n",
                                       "b.py": "", "q/__init__.py": "from ..r import w\n", "r.py": "from .q import v\n"})
    assert cycles(import_graph(mods, "pkg")) == [["pkg.q", "pkg.r"]]


def test_function_level_detector_flags_a_synthetic_module(tmp_path):
    mods = _synthetic(tmp_path, {
        "__init__.py": "",
        "ok.py": "import json\nfrom .other import x\n\ndef f():\n    import matplotlib.pyplot as plt\n",
        "bad.py": "class K:\n    def m(self):\n        from .ok import x\n        return x\n",
        "other.py": "x = 1\n",
    })
    # the method's import is flagged; the module-level one and the optional third-party one are not
    assert function_level_imports(mods, "pkg") == ["pkg.bad:3 imports pkg.ok"]


def test_private_module_check_flags_a_public_module(tmp_path):
    _synthetic(tmp_path, {
        "__init__.py": "",
        "good/__init__.py": "from ._impl import f\n__all__ = ['f']\n",
        "good/_impl.py": "def f():\n    pass\n",
        "bad/__init__.py": "from .impl import g\n",
        "bad/impl.py": "def g():\n    pass\n",
        "bad/_deep/helpers.py": "",  # inside a private folder: private
        "mixed/__init__.py": "",
        "mixed/sub/open.py": "",  # a public module one level down
        "_hidden/visible.py": "",  # a private subpackage is not a namespace
        "_hidden/__init__.py": "",
    })
    found = public_modules(tmp_path / "pkg")
    assert found == {"bad": ["impl.py"], "good": [], "mixed": ["sub/open.py"]}
    assert public_modules(tmp_path / "pkg", {"bad", "mixed"}) == {"good": []}


def test_purity_check_flags_a_mathematical_import(tmp_path):
    mods = _synthetic(tmp_path, {
        "__init__.py": "",
        "errors.py": "",
        "reporting/__init__.py": "import json\nfrom ..errors import E\nfrom ._r import render\n",
        "reporting/_r.py": "def render(doc):\n    import sympy\n    return sympy.latex(doc)\n",
    })
    found = impure_reporting(mods, "pkg", "pkg.reporting", {"pkg.errors"})
    assert found == ["pkg.reporting._r:2 imports sympy"]
