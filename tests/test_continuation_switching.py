"""Branch switching at a period doubling: the period-doubled cycles of the Rossler system.

Reference: direct simulation (scipy solve_ivp, DOP853, rtol 1e-11) of the attracting cycle
between the first and the second period doubling, where it has period 2T; the Poincare
section y = 0 (x < 0) shows its two alternating returns.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import normalform as nf
from normalform.continuation import continue_from_hopf, continue_from_period_doubling
from normalform.errors import OptionError
from normalform.model import system_kernels
from normalform.equilibria._hopf_point import parameter_vector

MODELS = Path(__file__).resolve().parent.parent / "models"


@pytest.fixture(scope="module")
def rossler():
    return nf.load_model(MODELS / "rossler.toml")


@pytest.fixture(scope="module")
def branches(rossler):
    b = continue_from_hopf(rossler, to=0.2, ds_max=1.0)
    b2 = continue_from_period_doubling(b, window=(0.0, 0.2), ds_max=1.0, values=[0.13])
    return b, b2


def _section_returns(system, a, x0, t_end, n_keep):
    """Times and x of the crossings of y = 0 with y decreasing (x < 0 side), after a transient."""
    k = system_kernels(system)
    pv = parameter_vector(system, {"a": a})
    f = lambda t, x: k.f(x, pv)  # noqa: E731
    ev = lambda t, x: x[1]  # noqa: E731
    ev.direction = -1
    sol = solve_ivp(f, (0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-12, events=ev)
    t, y = sol.t_events[0], sol.y_events[0]
    keep = y[:, 0] < 0
    return t[keep][-n_keep:], y[keep][-n_keep:]


def test_period_doubled_branch_has_twice_the_period(branches):
    b, b2 = branches
    pd = b.special("PD")[0]
    assert b2.special_points[0].kind == "PD" and b2.parent is pd and b2.hopf is None
    assert b2.values[0] == pytest.approx(pd.value, abs=1e-12)
    assert b2.periods[0] == pytest.approx(2 * pd.period, rel=1e-12)
    # the new branch leaves the doubled orbit: its periods are near 2T, not T
    near = np.abs(b2.values - pd.value) < 0.005
    assert near.sum() >= 2
    np.testing.assert_allclose(b2.periods[near] / (2 * pd.period), 1.0, atol=2e-3)
    assert b2.status == "complete" and b2.values[-1] == pytest.approx(0.2)
    # it is stable until it period-doubles again (the cascade), at a larger a
    pd2 = [s for s in b2.special("PD") if s.index > 0]  # the first is the start
    assert len(pd2) >= 1 and pd2[0].value > pd.value + 0.01
    i = pd2[0].index
    assert b2.stable[1:i - 1].all() and not b2.stable[i + 1]


def test_period_two_cycle_checked_by_simulation(rossler, branches):
    _, b2 = branches
    uz = b2.special("UZ")
    assert len(uz) == 1 and uz[0].value == pytest.approx(0.13, abs=1e-12)
    i = uz[0].index
    assert b2.stable[i]
    T2 = uz[0].period
    x0 = b2.orbits[i](0.0)[:, 0] * 1.01  # off the computed orbit: the attractor pulls it in
    t, y = _section_returns(rossler, 0.13, x0, 30 * T2, 9)
    returns = np.diff(t)
    # two alternating returns (period-two cycle): every second return takes 2T
    np.testing.assert_allclose(returns[:-1] + returns[1:], T2, rtol=1e-7)
    assert abs(returns[0] - returns[1]) > 1e-3 * T2
    assert abs(y[-1, 0] - y[-3, 0]) < 1e-7 and abs(y[-1, 0] - y[-2, 0]) > 0.1
    # negative control: the period-one orbit at the same a (the unstable continuation of the
    # first branch) does not match the simulated returns
    assert abs(returns[-1] - T2 / 2) > 1e-3


def test_switching_needs_a_period_doubling(rossler):
    b = continue_from_hopf(rossler, to=0.05, ds_max=1.0)
    with pytest.raises(OptionError, match="no period-doubling point"):
        continue_from_period_doubling(b, to=0.1)
