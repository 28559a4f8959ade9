"""Reporting: report documents (plain mappings) in, Markdown, LaTeX and JSON text out."""

from ._render import Report, TEX_PREAMBLE, build_report, check_failures, render, tex_code

__all__ = ["Report", "build_report", "render", "tex_code", "TEX_PREAMBLE", "check_failures"]
