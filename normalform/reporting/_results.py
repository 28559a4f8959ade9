"""Notebook displays of single results: a result's display document in, Markdown or LaTeX out.

A display document is a plain mapping ``{"title": str, "summary": {name: value}}`` whose
values are JSON data (numbers, ``[re, im]`` pairs for complex numbers, strings, lists); the
result classes build it from their ``to_dict()``.  Nothing mathematical is imported here.
"""

from __future__ import annotations

from typing import Any, Mapping

from ._render import _tex_escape, _tex_num, tex_code

__all__ = ["render_result_markdown", "render_result_latex"]


def _is_pair(v: Any) -> bool:
    return (isinstance(v, (list, tuple)) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                 for x in v))


def _md_value(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.10g}"
    if _is_pair(v):
        re, im = v
        return f"{re:.10g}" if im == 0 else f"{re:.10g} {'+' if im >= 0 else '-'} {abs(im):.10g}i"
    if isinstance(v, (list, tuple)):
        return f"({len(v)} values)" if len(v) > 4 else ", ".join(_md_value(x) for x in v)
    if isinstance(v, Mapping):
        return f"({len(v)} entries)"
    s = str(v).replace("|", "\\|")
    return f"`{s}`" if len(s) <= 80 else f"`{s[:77]}...`"


def render_result_markdown(doc: Mapping[str, Any]) -> str:
    """Markdown for one result's display document (its ``_repr_markdown_``).

    Parameters
    ----------
    doc : mapping with ``"title"`` and ``"summary"`` (name -> JSON value)

    Returns
    -------
    str
        A bold title and a two-column table of the key numbers.
    """
    lines = [f"**{doc['title']}**", "", "| quantity | value |", "|---|---|"]
    lines += [f"| {k} | {_md_value(v)} |" for k, v in doc.get("summary", {}).items()]
    return "\n".join(lines) + "\n"


def _tex_value(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return tex_code(str(v))
    if isinstance(v, int):
        return f"${v}$"
    if isinstance(v, float):
        return f"${_tex_num(v)}$"
    if _is_pair(v):
        re, im = v
        if im == 0:
            return f"${_tex_num(float(re))}$"
        return f"${_tex_num(float(re))} {'+' if im >= 0 else '-'} {_tex_num(abs(float(im)))}\\,i$"
    if isinstance(v, (list, tuple)):
        return f"({len(v)} values)" if len(v) > 4 else ", ".join(_tex_value(x) for x in v)
    if isinstance(v, Mapping):
        return f"({len(v)} entries)"
    s = str(v)
    return tex_code(s if len(s) <= 80 else s[:77] + "...")


def render_result_latex(doc: Mapping[str, Any]) -> str:
    """LaTeX for one result's display document (its ``_repr_latex_``; compiles in the report preamble).

    Parameters
    ----------
    doc : mapping with ``"title"`` and ``"summary"`` (name -> JSON value)

    Returns
    -------
    str
        A bold title and a ``tabular`` of the key numbers (no document wrapper).
    """
    lines = [r"\textbf{" + _tex_escape(doc["title"]) + r"}\\", r"\begin{tabular}{ll}"]
    lines += [f"{_tex_escape(k)} & {_tex_value(v)} \\\\" for k, v in doc.get("summary", {}).items()]
    lines.append(r"\end{tabular}")
    return "\n".join(lines) + "\n"
