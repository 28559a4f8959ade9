"""Renderers of report documents: a plain mapping (the JSON document) in, Markdown, LaTeX or JSON out.

:func:`normalform.build_report` collects everything about a model into a plain dictionary (the
JSON document, whose keys are stable); :func:`render` turns it into text.  Every rendering
prints the convention (:data:`normalform.CONVENTION`).  Nothing mathematical is imported here:
LaTeX math for expression strings comes from the ``typeset`` callable the caller passes
(:meth:`normalform.Report.to_latex` passes :func:`normalform.model.latex_of`).
"""

from __future__ import annotations

import json
from typing import Any, Callable, Mapping, Sequence

from ..errors import OptionError

__all__ = ["render", "render_markdown_hopf", "render_normal_form_markdown", "render_snf_markdown", "render_snf_tex",
           "tex_code", "tex_expr", "TEX_PREAMBLE", "TEX_COLUMNS", "check_failures", "Typeset"]

#: A typesetter: an expression string (SymPy syntax, read as data) to LaTeX math, or None to fall back to
#: typewriter text.
Typeset = Callable[[str], "str | None"]


# ---------------------------------------------------------------------- renderers
def _fmt(x: float, digits: int = 10) -> str:
    return f"{x:.{digits}g}"


def _cplx(pair: Sequence[float], digits: int = 8) -> str:
    re, im = pair
    if abs(im) < 1e-300:
        return _fmt(re, digits)
    return f"{_fmt(re, digits)} {'+' if im >= 0 else '-'} {_fmt(abs(im), digits)}i"


def render_markdown_hopf(h: Mapping[str, Any], states: Sequence[str]) -> str:
    """Markdown for one Hopf point's document ``h`` (``HopfPoint.to_dict()``; the results' notebook display)."""
    return "\n".join(_md_hopf(h, states))


def _md_hopf(h: Mapping[str, Any], states: Sequence[str]) -> list[str]:
    lines = []
    if h.get("kind") == "non-semi-simple":
        lines.append(f"**Non-semi-simple imaginary pair** at {h['parameter']} = {_fmt(h['value'], 16)}: "
                     f"λ = ±{_fmt(h['omega'], 16)} i is a double eigenvalue with one Jordan block; "
                     "the simple-Hopf normal form does not apply.")
        c = h["puiseux_coefficient"]
        lines.append(f"Near it the pair splits as λ ≈ iω ± sqrt(c ({h['parameter']} - {h['parameter']}_c)) "
                     f"with c = {_cplx(c, 10)}.")
    else:
        lines.append(f"**Hopf point** at {h['parameter']} = {_fmt(h['value'], 12)}")
        lines.append("")
        lines.append(f"- ω = {_fmt(h['omega'], 12)} rad/s ({_fmt(h['frequency_hz'], 8)} Hz)")
        lines.append(f"- dRe λ/d{h['parameter']} = {_fmt(h['transversality'], 8)} "
                     f"(dλ/d{h['parameter']} = {_cplx(h['eigenvalue_derivative'])})")
    lines.append("")
    lines.append("| state | equilibrium | q (right eigenvector) |" if "q" in h else "| state | equilibrium |")
    lines.append("|---|---|---|" if "q" in h else "|---|---|")
    for i, s in enumerate(states):
        row = f"| {s} | {_fmt(h['equilibrium'][s], 10)} |"
        if "q" in h:
            row += f" {_cplx(h['q'][i], 6)} |"
        lines.append(row)
    lines.append("")
    lines.append("Eigenvalues: " + ", ".join(_cplx(e, 8) for e in h["eigenvalues"]))
    for w in h.get("validity_warnings") or []:
        lines += ["", f"**Validity warning ({w['kind']}, relative distance {_fmt(w['distance'], 3)}):** {w['message']}"]
    return lines


def render(doc: Mapping[str, Any], fmt: str = "md", *, typeset: Typeset | None = None) -> str:
    """Render a report document as ``"json"``, ``"md"`` (Markdown) or ``"tex"`` (LaTeX).

    ``typeset`` turns a short expression string into LaTeX math (``"tex"`` only); without it
    expressions are typewriter text.  The documents come from :func:`normalform.build_report`
    (``Report.doc``) or from a saved JSON report.

    Parameters
    ----------
    doc : mapping
        The report document (plain data).
    fmt : {"md", "tex", "json"}, default "md"
        The output format.
    typeset : callable, optional
        ``str -> str or None``: LaTeX math for an expression string (for example
        :func:`normalform.model.latex_of`); None keeps expressions as typewriter text.

    Returns
    -------
    str
        The rendered text.

    Raises
    ------
    OptionError
        An unknown ``fmt``.

    Examples
    --------
    >>> from normalform.reporting import render
    >>> print(render({"model": "demo", "c1": [-0.125, 0.0]}, "json"))
    {
      "model": "demo",
      "c1": [
        -0.125,
        0.0
      ]
    }
    >>> render({}, "pdf")
    Traceback (most recent call last):
    ...
    normalform.errors.OptionError: unknown format 'pdf'; use 'json', 'md' or 'tex'.
    """
    if fmt == "json":
        return json.dumps(doc, indent=2)
    if fmt == "md":
        return _render_md(doc)
    if fmt == "tex":
        return _render_tex(doc, typeset)
    raise OptionError(f"unknown format {fmt!r}; use 'json', 'md' or 'tex'.")


def _render_md(doc: Mapping[str, Any]) -> str:
    states = doc["states"]
    out = [f"# normalform report: {doc['model']}", ""]
    if doc.get("description"):
        out += [doc["description"], ""]
    out += ["**Convention.** " + doc["convention"], ""]
    out += ["## Hopf point", ""]
    out += _md_hopf(doc["hopf"], states)
    if "hopf_points" in doc:
        out += ["", f"## All Hopf points in the bracket ({len(doc['hopf_points'])})", "",
                "| kind | parameter value | ω |", "|---|---|---|"]
        for h in doc["hopf_points"]:
            out.append(f"| {h['kind']} | {_fmt(h['value'], 12)} | {_fmt(h['omega'], 10)} |")
    if "normal_form" in doc:
        out += ["", *render_normal_form_markdown(doc)]
    if "simplest_normal_form" in doc:
        out += ["", "## Simplest normal form", "", doc["simplest_normal_form"]["status"]]
    if "continuation" in doc:
        out += ["", *_md_continuation(doc["continuation"])]
    out += ["", "## Parameters", "", "| name | value |", "|---|---|"]
    for k, v in doc["parameters"].items():
        out.append(f"| {k} | {v if v is None else _fmt(v, 12)} |")
    return "\n".join(out) + "\n"


_TEX_SPECIAL = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#", "%": r"\%",
    "_": r"\_", "^": r"\^{}", "~": r"\~{}", "<": r"\ensuremath{<}", ">": r"\ensuremath{>}", "|": r"\ensuremath{|}",
}


def _tex_escape(s: str) -> str:
    """Plain text for LaTeX: every special character escaped, non-ASCII replaced by '?'."""
    return "".join(_TEX_SPECIAL.get(ch, ch if ord(ch) < 128 else "?") for ch in str(s))


def tex_code(s: str, chunk: int = 24) -> str:
    """An expression as typewriter text that LaTeX may break across lines.

    Breaks are allowed at spaces and after ``*``, ``/``, ``(`` and ``,`` (and inside any run
    of ``chunk`` characters without one), so a long symbolic coefficient wraps inside its
    table cell instead of running off the page.
    """
    out, run = [], 0
    for ch in str(s):
        out.append(_TEX_SPECIAL.get(ch, ch if ord(ch) < 128 else "?"))
        run = 0 if ch == " " else run + 1
        if ch in "*/(," or run >= chunk:
            out.append(r"\allowbreak{}")
            run = 0
    return r"\texttt{" + "".join(out) + "}"


def tex_expr(s: str, short: int = 48, typeset: Typeset | None = None) -> str:
    """A SymPy expression string for a LaTeX table cell: typeset as math when short, else :func:`tex_code`."""
    if typeset is not None and len(str(s)) <= short:
        math = typeset(str(s))
        if math is not None:
            return f"${math}$"
    return tex_code(s)


#: The LaTeX preamble of every report: A4 with 2 cm margins (text width 17 cm), tables that
#: break across pages (longtable) and columns of wrapped text (array).  Only packages of
#: Debian's texlive-latex-base are used.
TEX_PREAMBLE = (r"\documentclass[10pt]{article}", r"\usepackage[a4paper,margin=2cm]{geometry}", r"\usepackage{amsmath}",
                r"\usepackage{array}", r"\usepackage{longtable}", r"\setlength{\parindent}{0pt}",
                r"\setlength{\parskip}{0.5\baselineskip}")
#: Column types of the coefficient tables (widths sum to less than the 17 cm text width).
TEX_COLUMNS = r"@{}>{\raggedright\arraybackslash}p{2.3cm}>{\raggedright\arraybackslash}p{4.2cm}" \
              r">{\raggedright\arraybackslash}p{9.5cm}@{}"


def _tex_num(x: float, digits: int = 10) -> str:
    s = f"{x:.{digits}g}"
    if "e" in s:
        m, e = s.split("e")
        return f"{m} \\times 10^{{{int(e)}}}"
    return s


def _tex_cplx(pair: Sequence[float], digits: int = 8) -> str:
    re, im = pair
    if abs(im) < 1e-300:
        return f"${_tex_num(re, digits)}$"
    return f"${_tex_num(re, digits)} {'+' if im >= 0 else '-'} {_tex_num(abs(im), digits)}\\,i$"


def _render_tex(doc: Mapping[str, Any], typeset: Typeset | None = None) -> str:
    h = doc["hopf"]
    out = [
        *TEX_PREAMBLE, r"\begin{document}", r"\raggedright",
        rf"\section*{{normalform report: {_tex_escape(doc['model'])}}}",
        r"\paragraph{Convention.} {\raggedright " + tex_code(doc["convention"]) + r"\par}",
        r"\subsection*{Hopf point}",
    ]
    par = _tex_escape(h["parameter"])
    if h.get("kind") == "non-semi-simple":
        out.append(rf"Non-semi-simple imaginary pair at ${par} = {_tex_num(h['value'], 16)}$: "
                   rf"$\lambda = \pm {_tex_num(h['omega'], 16)}\,i$ is a double eigenvalue with one Jordan block; "
                   r"the simple-Hopf normal form does not apply.")
    else:
        out += [r"\begin{align*}",
                rf"{par}_c &= {_tex_num(h['value'], 12)}, \\",
                rf"\omega &= {_tex_num(h['omega'], 12)}, \\",
                rf"\frac{{d\,\mathrm{{Re}}\,\lambda}}{{d{par}}} &= {_tex_num(h['transversality'], 8)}.",
                r"\end{align*}"]
    q = h.get("q")
    out += [r"\begin{longtable}{@{}lll@{}}", r"state & equilibrium & " + ("$q$ (right eigenvector)" if q else "")
            + r" \\ \hline"]
    for i, s in enumerate(doc["states"]):
        out.append(rf"{_tex_escape(s)} & ${_tex_num(h['equilibrium'][s], 10)}$ & " + (_tex_cplx(q[i], 6) if q else "")
                   + r" \\")
    out += [r"\end{longtable}", "", "Eigenvalues: " + ", ".join(_tex_cplx(e, 8) for e in h["eigenvalues"]) + "."]
    if "normal_form" in doc:
        out += ["", *_render_normal_form_tex(doc, typeset)]
    if "continuation" in doc:
        lines = _md_continuation(doc["continuation"])[2:]
        out += ["", r"\subsection*{Continuation}", _tex_escape(lines[0])]
        items = [ln[2:] for ln in lines[1:] if ln.startswith("- ")]
        out += [_tex_escape(ln) for ln in lines[1:] if not ln.startswith("- ")]
        if items:
            out += [r"\begin{itemize}", *(r"\item[--] " + _tex_escape(it) for it in items), r"\end{itemize}"]
    out.append(r"\end{document}")
    return "\n".join(out) + "\n"


def _md_continuation(c: Mapping[str, Any]) -> list[str]:
    """The ``continuation`` entry (``--continue-to``): branch range, status and folds."""
    lo, hi = c["range"]
    out = ["## Periodic-orbit continuation", "",
           f"Branch from the Hopf point over {c['parameter']} in [{_fmt(lo, 8)}, {_fmt(hi, 8)}] "
           f"(status {c['status']}, NTST = {c['ntst']}, NCOL = {c['ncol']})."]
    if not c["folds"]:
        out.append("No fold of cycles on this part of the branch.")
    for f in c["folds"]:
        amps = ", ".join(f"{s} {_fmt(v, 5)}" for s, v in f["amplitude"].items())
        out.append(f"- fold of cycles at {c['parameter']} = {_fmt(f['value'], 8)}, period {_fmt(f['period'], 6)} "
                   f"(half peak-to-peak: {amps})")
    return out


def _cval(v) -> str:
    return _cplx(v, 8) if isinstance(v, (list, tuple)) else _fmt(v, 8)


def render_normal_form_markdown(doc: Mapping[str, Any]) -> list[str]:
    """Markdown lines of the normal-form entries (``normal_form``, ``lyapunov``, ``criticality``, ``lco``)."""
    nf = doc["normal_form"]
    if nf.get("kind") == "simplest":
        classical = {**doc, "normal_form": doc["classical_normal_form"]}
        return render_normal_form_markdown(classical) + [""] + render_snf_markdown(doc)
    out = ["## Normal form", ""]
    if "status" in nf:
        return out + [nf["status"]]
    sym = ", ".join(nf["symbolic"]) or "none"
    out += [
        f"Classical Hopf normal form, order {nf['order']} ({'exact' if nf['exact'] else 'floating-point'} "
        f"coefficients; symbolic parameters: {sym}; mu = {nf['mu']}):",
        "",
        "$$ \\dot w = \\lambda(\\mu)\\, w + \\sum_{j\\ge1} c_j(\\mu)\\, w|w|^{2j} $$",
        "",
        "| coefficient | expression | value at defaults |",
        "|---|---|---|",
    ]
    for e in nf["eigenvalue"]:
        out.append(f"| λ, μ^{e['mu_power']} | `{e['expr']}` | {_cval(e['value'])} |")
    for e in nf["coefficients"]:
        out.append(f"| c{e['j']}, μ^{e['mu_power']} | `{e['expr']}` | {_cval(e['value'])} |")
    for k, e in doc.get("lyapunov", {}).items():
        out.append(f"| {k} = Re c{k[1:]}/ω | `{e['expr']}` | {_fmt(e['value'], 8)} |")
    out += ["", f"**Criticality:** {doc.get('criticality_note', doc.get('criticality'))}",
            f"(invariance residual of the center manifold: {nf['invariance_residual']:.2g})"]
    out += _md_checks(doc.get("checks") or {})
    lco = doc.get("lco")
    if lco and "side" in lco:
        expo = lco.get("amplitude_exponent", 0.5)
        law = (f"sqrt(|{nf['parameter']} - {nf['parameter']}_c|)" if expo == 0.5
               else f"|{nf['parameter']} - {nf['parameter']}_c|^(1/{round(1 / expo)})")
        out += ["", f"**LCO:** {'stable' if lco['stable'] else 'unstable'}, exists for {nf['parameter']} "
                f"{'>' if lco['side'] == 'above' else '<'} {nf['parameter']}_c; first-harmonic amplitude "
                f"≈ coefficient × {law}:", "",
                "| state | amplitude coefficient |", "|---|---|"]
        for s, v in lco["amplitude_coefficient"].items():
            out.append(f"| {s} | {_fmt(v, 8)} |")
    elif lco:
        out += ["", f"**LCO:** {lco['status']}"]
    out += ["", "Convention: " + nf["convention"]]
    return out


def _md_checks(checks: Mapping[str, Any]) -> list[str]:
    """The ``checks`` entry: certificate against the model's f and the invariant-formula cross-check."""
    out = []
    cert = checks.get("certificate")
    if cert:
        if cert.get("observed_order") is None:
            got = cert.get("note", "")
        else:
            got = (f"residual ~ eps^{cert['observed_order']:.2f} for eps in [{_fmt(min(cert['eps']), 3)}, "
                   f"{_fmt(max(cert['eps']), 3)}], expected eps^{cert['expected_order']}")
        out.append(f"- certificate (invariance equation with the model's own f): {got}: "
                   f"{'ok' if cert['ok'] else 'FAILED'}")
    inv = checks.get("invariant_formulas")
    if inv:
        if inv.get("ok") is None:
            out.append(f"- invariant formulas: {inv.get('status', 'not computed')}")
        else:
            diffs = f"c1 relative difference {inv['c1_rel_diff']:.2g} (tolerance {inv['tolerance']:.2g})"
            if inv.get("c2_rel_diff") is not None:
                diffs += f", c2 {inv['c2_rel_diff']:.2g} (tolerance {inv['c2_tolerance']:.2g})"
            out.append(f"- cross-check by Kuznetsov's invariant formulas: {diffs}: {'ok' if inv['ok'] else 'DISAGREE'}")
    return ["", "**Checks:**", *out] if out else []


def check_failures(doc: Mapping[str, Any]) -> list[str]:
    """Messages for every failed check of a report document (empty when all passed).

    The CLI exits non-zero when this is not empty: a certificate that fails, or two independent
    paths that disagree, mean the printed coefficients cannot be trusted.

    Parameters
    ----------
    doc : mapping
        A report document (its ``checks`` entry is read).

    Returns
    -------
    list of str
        One message per failed check.

    Examples
    --------
    >>> from normalform.reporting import check_failures
    >>> check_failures({"checks": {"certificate": {"ok": True}}})
    []
    >>> doc = {"checks": {"certificate": {"ok": False, "observed_order": 3.0, "expected_order": 4}}}
    >>> print(*check_failures(doc))  # doctest: +ELLIPSIS
    the certificate failed: ... scales like eps^3.00, expected eps^4 (...)
    """
    out = []
    checks = doc.get("checks") or {}
    cert = checks.get("certificate")
    if cert and cert.get("ok") is False:
        order = cert.get("observed_order")
        out.append("the certificate failed: the invariance residual with the model's own f scales like "
                   f"eps^{order:.2f}, expected eps^{cert['expected_order']} (a wrong expansion, coefficient or "
                   "equilibrium)" if order is not None else f"the certificate failed: {cert.get('note', '')}")
    inv = checks.get("invariant_formulas")
    if inv and inv.get("ok") is False:
        diffs = f"c1 by {inv['c1_rel_diff']:.3g} (tolerance {inv['tolerance']:.3g})"
        if inv.get("c2_rel_diff") is not None:
            diffs += f", c2 by {inv['c2_rel_diff']:.3g} (tolerance {inv['c2_tolerance']:.3g})"
        out.append("the center-manifold normal form (normalform.normal_form) and Kuznetsov's invariant formulas "
                   f"(normalform.invariant_coefficients) disagree: {diffs}, relative differences")
    return out


def _render_normal_form_tex(doc: Mapping[str, Any], typeset: Typeset | None = None) -> list[str]:
    nf = doc["normal_form"]
    if nf.get("kind") == "simplest":
        classical = {**doc, "normal_form": doc["classical_normal_form"]}
        return _render_normal_form_tex(classical, typeset) + [""] + render_snf_tex(doc, typeset)
    out = [r"\subsection*{Normal form}"]
    if "status" in nf:
        return out + [_tex_escape(nf["status"])]
    sym = ", ".join(nf["symbolic"]) or "none"
    out += [r"\[ \dot w = \lambda(\mu)\, w + \sum_{j\ge 1} c_j(\mu)\, w|w|^{2j},\qquad \mu = "
            + _tex_escape(nf["mu"]) + r" \]",
            f"Classical Hopf normal form, order {nf['order']} ({'exact' if nf['exact'] else 'floating-point'} "
            f"coefficients; symbolic parameters: {_tex_escape(sym)}). Expressions as in the JSON report "
            r"(SymPy syntax, \texttt{I} = $\sqrt{-1}$).",
            r"\begin{longtable}{" + TEX_COLUMNS + "}",
            r"coefficient & value at defaults & expression \\ \hline \endhead"]
    rows = [(f"$\\lambda$, $\\mu^{{{e['mu_power']}}}$", e) for e in nf["eigenvalue"]]
    rows += [(f"$c_{{{e['j']}}}$, $\\mu^{{{e['mu_power']}}}$", e) for e in nf["coefficients"]]
    for name, e in rows:
        v = e["value"]
        val = _tex_cplx(v, 8) if isinstance(v, (list, tuple)) else f"${_tex_num(v, 8)}$"
        out.append(f"{name} & {val} & {tex_expr(e['expr'], typeset=typeset)} \\\\[3pt]")
    for k, e in doc.get("lyapunov", {}).items():
        out.append(f"$l_{{{k[1:]}}}$ & ${_tex_num(e['value'], 8)}$ & {tex_expr(e['expr'], typeset=typeset)} \\\\[3pt]")
    out += [r"\end{longtable}", "", "Criticality: " + _tex_escape(doc.get("criticality_note", ""))]
    out += ["", *(_tex_escape(line) + r" \\" for line in _md_checks(doc.get("checks") or {})[2:])]
    return out


# ---------------------------------------------------------------------- simplest normal form
def _val(v) -> str:
    if isinstance(v, list):
        return f"{v[0]:.6g} {'+' if v[1] >= 0 else '-'} {abs(v[1]):.6g}i"
    return f"{v:.8g}"


def render_snf_markdown(doc: Mapping[str, Any]) -> list[str]:
    """Markdown lines of the ``normal_form`` entry of kind ``"simplest"``."""
    nf = doc["normal_form"]
    sym = ", ".join(nf["symbolic"]) or "none"
    out = ["## Simplest normal form", "",
           f"Order {nf['order']} ({'exact' if nf['exact'] else 'floating-point'}; symbolic: {sym}; "
           f"mu = {nf['mu']} = {nf['parameter_rescaling']['expr']}); {nf['source']}.", "",
           f"`{nf['complex_form']}`", "",
           f"- dR/dτ = `{nf['polar_form']['dR/dtau']}`",
           f"- dθ/dτ = `{nf['polar_form']['dtheta/dtau']}`", "",
           "| coefficient | expression | value at defaults |", "|---|---|---|",
           f"| σ (a_1101) | `{nf['sigma']['expr']}` | {_val(nf['sigma']['value'])} |",
           f"| a = l1 | `{nf['a']['expr']}` | {_val(nf['a']['value'])} |"]
    for e in nf["b"]:
        out.append(f"| b, {nf['b_variable']}^{e['power']} | `{e['expr']}` | {_val(e['value'])} |")
    for e in nf["parameter_rescaling"]["p"]:
        out.append(f"| p_{e['power']} | `{e['expr']}` | {_val(e['value'])} |")
    out += ["", f"LCO amplitude R(v) = `{nf['lco']['amplitude']}`; {nf['b_top_note']}.",
            f"Transformation: {len(nf['transformation']['h'])} terms of h, {len(nf['transformation']['T'])} of T; "
            f"certificate residual {nf['certificate']['residual']:.2g}.", "", f"Convention: {nf['convention']}"]
    return out


def render_snf_tex(doc: Mapping[str, Any], typeset: Typeset | None = None) -> list[str]:
    """LaTeX lines of the ``normal_form`` entry of kind ``"simplest"`` (long expressions wrap)."""
    nf = doc["normal_form"]
    rows = [(r"$dR/d\tau$", nf["polar_form"]["dR/dtau"]), (r"$d\theta/d\tau$", nf["polar_form"]["dtheta/dtau"]),
            (r"$\mu$", nf["parameter_rescaling"]["expr"])]
    out = [r"\subsection*{Simplest normal form}",
           f"Order {nf['order']} ({'exact' if nf['exact'] else 'floating-point'}; symbolic: "
           f"{_tex_escape(', '.join(nf['symbolic']) or 'none')}); {_tex_escape(nf['source'])}.",
           r"\begin{longtable}{" + TEX_COLUMNS + "}",
           r"quantity & value at defaults & expression \\ \hline \endhead"]
    out += [f"{name} & & {tex_expr(expr, typeset=typeset)} \\\\[3pt]" for name, expr in rows]
    coeffs = [(r"$\sigma$", nf["sigma"]), (r"$a = l_1$", nf["a"])]
    coeffs += [(f"$b$, ${_tex_escape(nf['b_variable'])}^{{{e['power']}}}$", e) for e in nf["b"]]
    coeffs += [(f"$p_{{{e['power']}}}$", e) for e in nf["parameter_rescaling"]["p"]]
    for name, e in coeffs:
        out.append(f"{name} & {_tex_escape(_val(e['value']))} & {tex_expr(e['expr'], typeset=typeset)} \\\\[3pt]")
    out += [r"\end{longtable}",
            f"Certificate residual ${nf['certificate']['residual']:.2g}$.", "",
            r"{\raggedright Convention: " + tex_code(nf["convention"]) + r"\par}", ""]
    return out
