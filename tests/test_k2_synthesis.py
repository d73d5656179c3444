"""Seed 001: K2 synthesized for the sampled-data H∞ problem, at full order and at first order.

Tier: pure numerics. Each synthesized controller is checked by a method that did not
produce it: the exact lifted norm by bisection (`lifted_norm`) and fast sampling, which
converges to it from below (``tests/test_sampled_data.py``).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from twodof.studies.arm import k2_synthesis as ks
from twodof.studies.arm import preview_design as pv
from twodof.studies.arm import sampled_data as sd


@pytest.fixture(scope="module")
def plant() -> sd.SampledDataPlant:
    return sd.generalized_plant("full")


@pytest.fixture(scope="module")
def first_order() -> ks.K2Synthesis:
    return ks.synthesize_first_order()


@pytest.fixture(scope="module")
def full_order(plant) -> list[ks.FullOrderLevel]:
    return ks.full_order_levels(plant)


def test_full_order_levels_converge_from_above_as_the_regularization_vanishes(full_order):
    gammas = [level.gamma for level in full_order]
    # ε = 1e-3 … 1e-6: every regularization only adds to the norm, so the levels fall
    # towards the singular problem's optimum (measured 2.013, 1.273, 1.2526, 1.2524)
    assert all(a > b for a, b in itertools.pairwise(gammas)), gammas
    assert gammas[-2] - gammas[-1] < 1e-3 * gammas[-1]
    assert 1.2 < gammas[-1] < 1.3
    for level in full_order:
        # the controller sb10dd returned passed the check at its level (ε = 1e-3 leaves
        # a real gap, the others are tight) and is of full order (the 6 states of P_e)
        assert level.achieved < level.gamma
        assert level.order == 6


def test_the_full_order_controller_meets_its_level_on_the_sampled_data_loop(plant, full_order):
    best = full_order[-1]
    exact = sd.lifted_norm(plant, best.controller, rtol=1e-9).gamma
    assert exact == pytest.approx(best.achieved, rel=1e-6)
    # fast sampling (an independent discretization) converges to it; for this near-flat
    # optimum from above (measured 9.0e-6 relative at N = 80)
    errors = [abs(sd.lifted_norm(plant, best.controller, "fast", N).gamma - exact) / exact
              for N in (20, 40, 80)]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 5e-5, errors


def test_first_order_reaches_the_full_order_optimum_theorem_1s_order(first_order, full_order):
    printed = sd.lifted_norm(sd.generalized_plant("full"), pv.K2_PRINTED).gamma
    assert first_order.start_gamma == pytest.approx(printed, rel=1e-8)
    assert first_order.start_gamma == pytest.approx(2.1208, abs=1e-4)
    # the synthesis lowers ‖P_S ∗ K2‖ from 2.121 to 1.2523 …
    assert first_order.gamma < 0.6 * first_order.start_gamma
    # … which is the full-order level within 1e-4 (relative): no controller of any order
    # does measurably better, as Theorem 1's order n_P − 1 = 1 promises. The first-order
    # figure may sit a little below the ε = 1e-6 level, which is an upper bound.
    assert abs(first_order.gamma - full_order[-1].gamma) < 1e-4 * full_order[-1].gamma
    # γ < 1 is out of reach with the paper's weights: 25 % above it
    assert first_order.gamma > 1.25


def test_the_synthesized_norm_is_confirmed_by_fast_sampling(plant, first_order):
    # the optimum's gain is nearly flat from 0 to ~200 rad/s; fast sampling converges to
    # the exact figure from above here (1.25249 at N = 10, 1.25242 at N = 80)
    errors = [abs(sd.lifted_norm(plant, first_order.K2, "fast", N).gamma - first_order.gamma)
              / first_order.gamma for N in (20, 40, 80)]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 5e-5, errors


def test_the_synthesized_k2_keeps_the_structure_of_the_printed_one(first_order):
    K2 = first_order.K2
    assert K2.C == pv.K2_PRINTED.C  # the realization is normalized to the start's C
    assert len(K2.B) == len(K2.D) == 5
    # stable controller pole, close to the printed −0.7548 (so M = D_2K stays outside
    # the unit circle for Theorem 2)
    assert -1 < K2.A < -0.5


def test_several_starts_find_the_same_minimum():
    runs = ks.multistart(n_starts=3, spread=0.005, seed=0)
    assert len(runs) == 3  # three stabilizing starts found
    gammas = np.array([r.gamma for r in runs])
    assert np.all(gammas < np.array([r.start_gamma for r in runs]))
    assert gammas.max() - gammas.min() < 1e-3 * gammas.min(), gammas


def test_channel_breakdown_bounds_the_full_norm(first_order):
    parts = ks.channel_breakdown(first_order.K2)
    blocks = [parts[k] for k in ("v", "v_u", "v_P", "v_R")]
    # the stacked output's norm lies between its largest block and the root sum of squares
    assert max(blocks) <= parts["full"] * (1 + 1e-6)
    assert parts["full"] <= math.sqrt(sum(b * b for b in blocks)) * (1 + 1e-6)
    assert parts["full"] == pytest.approx(first_order.gamma, rel=1e-6)
    # at the optimum condition (4)'s block and the internal-model block are balanced
    assert parts["v"] > 1.2 and parts["v_R"] > 1.2


def test_the_scaled_small_gain_test_proves_robust_stability_for_the_synthesized_k2(first_order):
    # Γ is diagonal: ‖D (w → v) D⁻¹‖ < 1 for one D = diag{d, 1} proves stability for all
    # time-varying α(t), β(t) in the box. The printed K2 fails it (1.143), the synthesized
    # one passes (0.936); unscaled, condition (4) is above 1 for both.
    printed, _ = sd.scaled_small_gain(pv.K2_PRINTED)
    synthesized, d = sd.scaled_small_gain(first_order.K2)
    assert printed.gamma > 1.1
    assert synthesized.gamma < 0.95
    robust = sd.generalized_plant("robust")
    assert sd.lifted_norm(robust, first_order.K2).gamma > 1.2
    scaled = sd.lifted_norm(sd._scaled(robust, d), first_order.K2, "fast", 80).gamma
    assert scaled < 0.95  # the fast-sampling check agrees


def test_a_lower_internal_model_weight_makes_gamma_below_1_reachable():
    points = ks.weight_tradeoff((1.0, 0.01))
    full = [p.full_order for p in points]
    # measured 1.2524 and 0.9034: the paper's Q_R = I is what keeps γ above 1
    assert full[0] > 1.25 and full[1] < 0.95
    for p in points:
        # ‖P_S ∗ K‖ bounds its own block w → v (condition 4)
        assert p.full_order_condition4 <= p.full_order * (1 + 1e-6)
        assert p.first_order_condition4 <= p.first_order * (1 + 1e-6)
        # a first-order controller never beats the full-order level by more than the
        # level's own regularization slack
        assert p.first_order >= p.full_order * (1 - 1e-3)
    # with Q_R = 0.01·I the first-order search (started from the Q_R = I result) descends
    # well below the Q_R = I optimum; it reached the full-order 0.9034 in our runs with
    # single-threaded BLAS and stopped in a local minimum at 1.042 once with threaded BLAS
    # (rounding changes SLSQP's path), so only the descent is asserted
    assert points[1].first_order < 0.9 * points[0].first_order


def test_synthesis_refuses_a_start_that_does_not_stabilize():
    unstable = pv.K2Realization(A=0.0, B=np.zeros(5), C=1.0, D=np.zeros(5))
    with pytest.raises(sd.SampledDataError, match="does not stabilize"):
        ks.synthesize_first_order(start=unstable)
    with pytest.raises(sd.SampledDataError, match="epsilon must be > 0"):
        ks.full_order_level(epsilon=0.0)
