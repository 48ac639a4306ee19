"""The energy ledger with margins: runs in which every numerical term does sizeable work (issue 19).

In the default runs the artificial viscosity and the hourglass control do little work, so a wrong sign of their
ledger entries moved the balance by about as much as the tolerance (issue 19: a flipped viscous-work sign gave an
energy error of 1.41 % against a 1 % limit). Here the viscosity (alpha = 1), the hourglass control and the damage
each take a few per cent of the external work, and the tolerance of the balance is tight, so a flipped sign of
any ledger entry misses the balance by more than ten times the tolerance, and the tests say so explicitly from the
history arrays. The same for the FE solver's bulk viscosity.
"""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.driver.runner import simulate

# history series of the ledger: W = K + U + D + V + S (+ the balance error)
TERMS = ("kinetic", "elastic", "dissipated_damage", "dissipated_viscosity", "stabilisation_work")

RUNS = {
    # hourglass 20: at the default 1 (or 5) the hourglass work is below 0.1 % of W, too little for a margin
    # (measured at 1.5 L/c_e: viscosity 2.5 %, hourglass 1.0 %, damage 5.9 % of W; energy error 8e-5)
    "sph": ("sph-1d-201", {"solver.av_alpha": 1.0, "solver.hourglass": 20.0}, 1e-3,
            {"dissipated_viscosity": 0.015, "stabilisation_work": 0.005, "dissipated_damage": 0.03}),
    # bulk viscosity in tension too: in compression only it takes 0.7 % of W (measured here: viscosity 11.7 %,
    # damage 2.7 % of W; energy error 3.8e-4)
    "fe": ("fe-201", {"solver.bulk_viscosity": True, "solver.bulk_viscosity_in_tension": True}, 1.5e-3,
           {"dissipated_viscosity": 0.05, "dissipated_damage": 0.015}),
}
_RESULTS: dict = {}


def _run(name):
    if name not in _RESULTS:
        case, ov, _, _ = RUNS[name]
        res, _ = simulate(load_config(case, ov))
        assert res.summary["status"] == "complete"
        _RESULTS[name] = res
    return _RESULTS[name]


@pytest.mark.parametrize("name", RUNS)
def test_every_term_does_sizeable_work_and_the_balance_closes(name):
    """The balance closes to the tolerance (0.1 % SPH, 0.15 % FE, of the largest external work) while each
    numerical term and the damage take a sizeable fraction of the external work at the report time; the
    history's balance error is W - (K + U + D + V + S) of its own series.

    Catches: a ledger term that is left out or booked twice, a channel's work not booked, and (with the test
    below) any sign error in the ledger.
    """
    _, _, tol, fractions = RUNS[name]
    res = _run(name)
    s, h = res.summary, res.history
    assert s["energy_error"] < tol
    W = s["external_work"]
    assert W > 0
    for key, frac in fractions.items():
        assert s[key] > frac * W, (key, s[key] / W)
    wmax = np.abs(h["external_work"]).max()
    balance = h["external_work"] - sum(h[k] for k in TERMS)
    np.testing.assert_allclose(balance, h["balance_error"], rtol=0, atol=1e-9 * wmax)
    if name == "fe":
        assert np.all(h["stabilisation_work"] == 0)


@pytest.mark.parametrize("name", RUNS)
def test_a_flipped_ledger_sign_misses_the_balance_by_ten_tolerances(name):
    """For each ledger entry (kinetic, elastic, damage, viscosity, hourglass), the balance with that entry's sign
    flipped, e.g. W - (K + U + D - V + S), misses by more than 10x the tolerance over the run (relative to the
    largest external work, as ``energy_error``): a sign error in any of them fails the test above by an order of
    magnitude, not by 0.4 %.

    Catches: the margin shrinking back (a run in which a term does too little work to guard its own sign).
    """
    tol = RUNS[name][2]
    h = _run(name).history
    wmax = np.abs(h["external_work"]).max()
    for key in TERMS:
        if name == "fe" and key == "stabilisation_work":
            continue
        others = sum(h[k] for k in TERMS if k != key)
        flipped = h["external_work"] - (others - h[key])
        assert np.abs(flipped).max() / wmax > 10 * tol, key
