"""``--set NAME=VALUE`` has one parser and one meaning (the exact value written) in every CLI subcommand.

Each case replaces the analysis the subcommand hands its parameter values to (its binding in the CLI
module) by a recorder, so the test sees exactly what the CLI passes on.  The exact value of
``54.1223`` is the rational 541223/10000; a float parse would give 54.12230000000000274...
"""

from __future__ import annotations

import pytest
import sympy as sp

import normalform.cli._continue
import normalform.cli._curve
import normalform.cli._equilibria
import normalform.cli._identify
import normalform.cli._report
from normalform import datasets
from normalform.cli import main

from conftest import MODELS

RIG = str(MODELS / "flutter_rig.py")
FREE_DECAY = str(datasets.path("flutter_rig", "free_decay_model1.csv"))
EXACT = sp.Rational(541223, 10000)


class _Stop(Exception):
    pass


def _recorder(seen):
    def fake(*args, **kwargs):
        given = kwargs.get("parameter_values") or {}
        # passed as parameter values, or applied to the model (System.with_defaults)
        seen.append(given["k_a"] if "k_a" in given else args[0].defaults["k_a"])
        raise _Stop

    return fake


@pytest.mark.parametrize("module, name, argv", [
    (normalform.cli._report, "build_report", ["report", RIG]),
    (normalform.cli._continue, "continue_from_hopf", ["continue", RIG, "--to", "60"]),
    (normalform.cli._curve, "continue_hopf_curve", ["curve", "hopf", RIG, "--second", "c_a", "--to", "1"]),
    (normalform.cli._equilibria, "continue_equilibria", ["continue", RIG, "--equilibria", "--to", "60"]),
    (normalform.cli._identify, "fit_free_decay", ["identify", "linear", RIG, FREE_DECAY]),
], ids=["report", "continue", "curve", "equilibria", "identify"])
def test_set_gives_the_exact_value(monkeypatch, module, name, argv):
    seen = []
    monkeypatch.setattr(module, name, _recorder(seen))
    main([*argv, "--set", "k_a=54.1223"])
    assert len(seen) == 1, "the analysis was not reached"
    (value,) = seen
    # sp.Rational of a float is its binary value (54.1223000000000027...), so only an exact parse passes
    assert sp.Rational(value) == EXACT
    assert sp.Rational(54.1223) != EXACT  # the check can fail: a float parse would not pass it
    assert float(value) == 54.1223


def test_set_rejects_non_numbers_in_every_subcommand(capsys):
    """Negative control: the same parser refuses a non-number everywhere, before any work."""
    for argv in (["report", RIG], ["continue", RIG, "--to", "60"], ["continue", RIG, "--equilibria", "--to", "60"],
                 ["curve", "hopf", RIG, "--second", "c_a", "--to", "1"], ["identify", "linear", RIG, FREE_DECAY]):
        assert main([*argv, "--set", "k_a=abc"]) == 2, argv
        assert "--set" in capsys.readouterr().err
