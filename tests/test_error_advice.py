"""Errors carry their advice as data (:class:`normalform.errors.Advice`), one wording per interface.

``str(error)`` gives the Python wording (functions, keywords); the command line prints the
command-line wording (flags, commands).  Nothing rewrites one into the other: the negative
controls give the CLI an error whose API wording it has never seen, and an error whose message
carries the old API sentence without an advice, and check that the CLI prints exactly what the
error carries.
"""

from __future__ import annotations

import pickle

import pytest

import normalform as nf
from normalform.cli import main
from normalform.continuation import continue_from_hopf
from normalform.errors import (Advice, ContinuationError, DefectivePairError, NormalFormError, NotAHopfPointError,
                               ParameterError, WrongSideError)

from conftest import MODELS

VDP = str(MODELS / "van_der_pol.toml")
WANG = str(MODELS / "wang_airfoil.py")
OLD_API_ADVICE = "Use normalform.hopf_points(system, parameter, bracket) to locate the Hopf point."


def _error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("normalform: error: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_advice_renders_per_interface():
    a = Advice(api="Pass hopf=None.", cli="Leave out --hopf.")
    assert (a.render(), a.render("api"), a.render("cli")) == ("Pass hopf=None.", "Pass hopf=None.", "Leave out --hopf.")
    assert Advice(api="Raise max_steps.").render("cli") == "Raise max_steps."  # no CLI wording: the API one
    with pytest.raises(ValueError, match="'api' or 'cli'"):
        a.render("gui")
    exc = NotAHopfPointError("mu = 0.5 is not a Hopf point.", advice=a)
    assert str(exc) == "mu = 0.5 is not a Hopf point. Pass hopf=None."
    assert exc.render("cli") == "mu = 0.5 is not a Hopf point. Leave out --hopf."
    assert str(NormalFormError("plain")) == "plain" and NormalFormError("plain").advice is None
    # KeyError-derived errors are neither quoted nor lose their advice
    assert str(ParameterError("no parameter 'q'.", advice=Advice("Use 'mu'.", "Use --parameter mu."))) == \
        "no parameter 'q'. Use 'mu'."
    # the advice survives pickling (errors cross process boundaries in sweeps)
    back = pickle.loads(pickle.dumps(ContinuationError("stopped.", None, advice=a)))
    assert back.advice == a and back.render("cli") == "stopped. Leave out --hopf."


def test_not_a_hopf_point_in_api_and_cli_terms(capsys):
    vdp = nf.load_model(VDP)
    with pytest.raises(NotAHopfPointError) as exc:
        continue_from_hopf(vdp, 0.5, to=1.0)
    api = str(exc.value)
    assert "is not a Hopf point" in api and "normalform.hopf_points(" in api and "--hopf" not in api
    assert main(["continue", VDP, "--to", "1", "--hopf", "0.5"]) == 2
    line = _error_line(capsys)
    assert "is not a Hopf point" in line
    assert "Leave out --hopf" in line and "--hopf-bracket LO HI" in line and "--equilibria --window LO HI" in line
    assert "normalform.hopf_points(" not in line and "hopf_points" not in line


def test_the_cli_prints_what_the_error_carries(capsys, monkeypatch):
    """Negative controls: no regex between the API and the CLI."""
    import normalform.cli._continue as handler

    def raise_(error):
        def fake(*args, **kwargs):
            raise error
        return fake

    # an API wording the CLI has never seen: the CLI wording still comes through, the API one does not
    monkeypatch.setattr(handler, "continue_from_hopf", raise_(NotAHopfPointError(
        "mu = 0.5 is not a Hopf point.",
        advice=Advice(api="Call normalform.find_hopf(model, 'mu') first.", cli="Give --hopf-bracket LO HI."))))
    assert main(["continue", VDP, "--to", "1"]) == 2
    line = _error_line(capsys)
    assert line.endswith("mu = 0.5 is not a Hopf point. Give --hopf-bracket LO HI.") and "find_hopf" not in line
    # the old API sentence inside a message without advice is printed as it is (the regex used to rewrite it)
    monkeypatch.setattr(handler, "continue_from_hopf", raise_(NotAHopfPointError(f"mu = 0.5. {OLD_API_ADVICE}")))
    assert main(["continue", VDP, "--to", "1"]) == 2
    assert _error_line(capsys).endswith(OLD_API_ADVICE)


def test_wrong_side_in_api_and_cli_terms(capsys):
    vdp = nf.load_model(VDP)  # supercritical: cycles for mu > 0 only
    with pytest.raises(WrongSideError) as exc:
        continue_from_hopf(vdp, to=-1.0)
    api = str(exc.value)
    assert "mu > 0" in api and "a target `to`" in api and "`window`" in api and "--to" not in api
    assert main(["continue", VDP, "--to", "-1"]) == 2
    line = _error_line(capsys)
    assert "mu > 0" in line and "--to on that side" in line and "--window LO HI" in line
    assert "`to`" not in line and "`window`" not in line and line.endswith("Nothing was written.")
    assert main(["report", VDP, "--continue-to", "-1"]) == 2
    line = _error_line(capsys)
    assert "--continue-to on that side" in line and "normalform continue MODEL --window LO HI" in line
    assert "`to`" not in line and "--to on" not in line


def test_defective_pair_advice_in_api_and_cli_terms(capsys):
    wang = nf.load_model(WANG)
    with pytest.raises(DefectivePairError) as exc:
        continue_from_hopf(wang, to=1.4)
    api = str(exc.value)
    assert "hopf_bracket=" in api and "normalform.hopf_points" in api and "--hopf" not in api and "--set" not in api
    assert main(["continue", WANG, "--to", "1.4"]) == 2
    line = _error_line(capsys)
    assert "non-semi-simple" in line and "--hopf VALUE" in line and "--hopf-bracket LO HI" in line
    assert "hopf_bracket=" not in line and "parameter_values=" not in line
