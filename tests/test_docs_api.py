"""The API reference generator (docs/_ext/apigen.py) follows the packages' ``__all__`` lists.

It is run on a throw-away package: public subpackages are picked up without configuration, private
ones are not, every exported name gets exactly one page, and a name exported twice is linked, not
documented twice.  Then on normalform itself: every name of ``normalform.__all__`` has its page.
No Sphinx needed (the generator only writes reST).
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import apigen  # noqa: E402


@pytest.fixture
def fake_package(tmp_path, monkeypatch):
    pkg = tmp_path / "fakepkg_docs"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "_private").mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent('''
        """A fake package."""
        from .sub import g
        def f():
            """f."""
        VALUE = 3
        __all__ = ["f", "g", "VALUE"]
    '''))
    (pkg / "sub" / "__init__.py").write_text(textwrap.dedent('''
        """Sub."""
        def g():
            """g."""
        class H:
            """H."""
        __all__ = ["g", "H"]
    '''))
    (pkg / "_private" / "__init__.py").write_text('"""Private."""\ndef p():\n    """p."""\n__all__ = ["p"]\n')
    (pkg / "helpers.py").write_text('"""A plain module outside the published layout."""\n__all__ = ["x"]\nx = 1\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "fakepkg_docs"
    for name in [m for m in sys.modules if m.startswith("fakepkg_docs")]:
        del sys.modules[name]


def test_generator_follows_all_lists(fake_package, tmp_path):
    out = tmp_path / "generated"
    namespaces = apigen.generate(out, root=fake_package)
    assert namespaces == ["fakepkg_docs", "fakepkg_docs.sub"]   # no _private, no plain helpers module
    pages = sorted(p.name for p in (out / "obj").iterdir())
    assert pages == ["fakepkg_docs.VALUE.rst", "fakepkg_docs.f.rst", "fakepkg_docs.g.rst", "fakepkg_docs.sub.H.rst"]
    sub = (out / "fakepkg_docs.sub.rst").read_text()
    assert ":py:obj:`fakepkg_docs.g`" in sub          # g is documented once, under the shorter name
    assert "obj/fakepkg_docs.sub.H" in sub
    assert ".. autoclass:: H" in (out / "obj" / "fakepkg_docs.sub.H.rst").read_text()


def test_generator_covers_every_public_name_of_normalform(tmp_path):
    import normalform

    out = tmp_path / "generated"
    namespaces = apigen.generate(out)
    assert namespaces[0] == "normalform"
    pages = {p.stem for p in (out / "obj").iterdir()}
    assert {f"normalform.{name}" for name in normalform.__all__} <= pages
    for ns in namespaces[1:]:
        text = (out / f"{ns}.rst").read_text()
        mod = sys.modules[ns]
        for name in mod.__all__:
            assert f"{ns}.{name}" in pages or f"- ``{ns}.{name}``: :py:obj:`" in text, (ns, name)
