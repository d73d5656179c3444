"""Tier 1: the seed 002 CNF design computed from Table I, against the printed values.

Each printed number is compared at its printed precision (rounded to the same digits).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twodof.design.cnf_design import design_cnf


@pytest.fixture(scope="module")
def design():
    return design_cnf()


def test_state_feedback_and_feedforward_match_eq_26_27(design) -> None:
    assert np.round(design.K, 4).tolist() == [6.0606, 0.0834]
    assert round(design.Rs, 4) == 6.0606
    np.testing.assert_allclose(np.sort_complex(design.poles), [-15 - 35j, -15 + 35j],
                               atol=1e-9)  # pole placement is exact up to rounding


def test_damping_and_natural_frequency_of_eq_25(design) -> None:
    assert round(design.damping, 4) == 0.3939
    assert round(design.natural_frequency, 2) == 38.08
    # erratum: the imaginary part is w_n sqrt(1 - zeta^2), not w_n sqrt(zeta^2 + 1)
    zeta, wn = design.damping, design.natural_frequency
    assert wn * math.sqrt(1 - zeta**2) == pytest.approx(35.0, rel=1e-12)
    assert wn * math.sqrt(1 + zeta**2) == pytest.approx(40.93, abs=0.01)


def test_lyapunov_solution_and_nonlinear_gain_match_eq_29_30(design) -> None:
    assert np.round(design.P, 4).tolist() == [[24.5718, 0.0052], [0.0052, 0.0168]]
    assert np.round(design.Kn, 4).tolist() == [1.2375, 4.0288]
    Acl = design.A - design.B @ design.K[None, :]
    residual = Acl.T @ design.P + design.P @ Acl + np.diag([15.0, 1.0])
    assert np.max(np.abs(residual)) < 1e-10  # the Lyapunov equation itself holds
    assert np.all(np.linalg.eigvalsh(design.P) > 0)
    # the invariant zero quoted in Sec. III.D: -Kn[0]/Kn[1] = -0.3072
    assert round(-design.Kn[0] / design.Kn[1], 4) == -0.3072


def test_reduced_order_observer_matches_eq_31(design) -> None:
    assert round(design.F, 4) == -160.0485
    assert round(design.G, 4) == 239.2509
    assert round(design.H) == -24007
    assert design.L_R == 150.0


def test_design_rejects_an_unstable_observer() -> None:
    with pytest.raises(ValueError, match="unstable observer"):
        design_cnf(L_R=-20.0)
