r"""Seed 001, Section 3: synthesis of the feedback controller K2 for the sampled-data H∞ problem.

The problem is the one of eq. (5): find a discrete ``K2`` on ``[y; x_R]`` that stabilizes the
sampled-data generalized plant ``P_S`` of eq. (6) and makes ``‖P_S ∗ K2‖∞`` small (the paper
asks for < 1). By Steps 1–3 (:mod:`twodof.studies.arm.sampled_data`) this is the discrete H∞
problem for the equivalent plant ``P_e(γ)``, whose matrices depend on the level γ.

Full order: a γ-iteration on slycot's ``sb10dd``
------------------------------------------------
:func:`full_order_level` bisects on γ; at each level it rebuilds ``P_e(γ)``, asks
``sb10dd`` (SLICOT's discrete H∞ controller formulae) for a controller and **checks it**:
the closed loop with ``P_e(γ)`` must be Schur stable with ``‖P_e(γ) ∗ K‖∞ < γ``
(``sb10dd`` returns controllers for some levels that fail this check, so its own verdict is
not used). The problem is singular: ``x_R`` is measured exactly (``D21 = 0``), so the
standard rank conditions fail. It is regularized by a measurement noise ``ε·n`` on every
measured output and a control penalty ``ε·u``; each only adds to the closed-loop norm, so the
level found at ``ε`` is an **upper bound** of the full-order optimum and converges to it as
``ε → 0`` (:data:`FULL_ORDER_EPSILONS`; the tests check the convergence). The first-order
result can never be below the full-order optimum, which makes the pair a bracket.

First order: frequency-grid epigraph with exact-lifting re-centering
--------------------------------------------------------------------
Theorem 1 gives a K2 of order ``n_P − 1 = 1``. Among the routes the issue names, the LMI route
of the paper's ref. [8] needs an SDP solver outside the chosen dependencies, and a fixed-order
constraint makes it non-convex anyway; the structured (non-smooth) route is taken.
:func:`synthesize_first_order` minimizes the sampled-data norm over the eleven free
parameters of ``x_K⁺ = a x_K + b·[y; x_R]``, ``u = c x_K + d·[y; x_R]`` (``c`` is fixed
at the start's value: scaling ``x_K`` changes ``b`` and ``c`` but not the controller):

1. Fix the level ``γ₀`` at the current controller's exact sampled-data norm and build
   ``P_e(γ₀)``.
2. Minimize ``t`` subject to ``σ_max(T(e^{jθ_k})) ≤ t`` on a grid of frequencies
   ``θ_k`` (log-spaced on ``[10⁻⁴, π]`` rad/sample plus every peak found so far) and a
   spectral radius ≤ 1 − margin, by SLSQP. The epigraph turns the non-smooth max into
   smooth constraints, which is why this converges where a direct Nelder–Mead or BFGS on
   ``‖·‖∞`` stalls (tried: BFGS stopped at 1.37, Nelder–Mead needed ~60 s to reach 1.28).
3. Evaluate the result **exactly** (:func:`~twodof.studies.arm.sampled_data.lifted_norm`,
   bisection on γ with ``ab13dd`` checked on a grid), add its peak to the grid and repeat
   from 1. Each run is confined to a trust region (every parameter moves by at most
   ``r·max(|x₀|, 1)``): ``r = 1`` at first, quartered after a run that does not lower the
   exact norm (a grid miss or lost stability), doubled after one that does. The search
   ends when a run gains less than ``rtol`` or two runs in a row fail after a success.

The reported γ is always the exact lifted norm, never the grid value. Several starts
(:func:`multistart`: the printed K2 and random stabilizing perturbations of it) show whether
the minimum found is local.

Findings (computed here; the tests pin them)
--------------------------------------------
* **Paper's weights** (Q_u = 1, Q_P = diag{1, 0}, Q_R = I_4): the printed K2 gives
  ``‖P_S ∗ K2‖ = 2.1208``. The first-order optimum is **1.2524** (every start of
  :func:`multistart` ends there), and the regularized full-order levels converge to the same
  value (2.013, 1.273, 1.2526, 1.2524 at ε = 10⁻³ … 10⁻⁶): the first-order controller is
  as good as any, which is what Theorem 1's order promises. So γ < 1 is **not reachable
  with these weights by any controller**: the optimum is 25 % above 1. At the optimum the
  condition-(4) block (1.250) and the internal-model block ``v_R = x_R`` (1.218) are
  balanced (:func:`channel_breakdown`): lowering one raises the other.
* **Why**: the weight on ``x_R``. With ``Q_R = q·I`` (:func:`weight_tradeoff`) the
  full-order optimum falls to 1.048 (q = 0.1), 0.903 (0.01), 0.798 (10⁻³) and 0.720
  (10⁻⁴); the first-order search, started from the previous weight's result, followed it to
  within 10⁻⁵ at every weight in our runs (single-threaded BLAS), so condition (4) < 1 and
  even ``‖P_S ∗ K2‖ < 1`` are reachable by a first-order K2 once ``q ≤ 0.01``. The problem
  is non-convex at fixed order: with threaded BLAS the rounding changed SLSQP's path once
  and the search stopped in a local minimum (1.042 at q = 0.01); started from the printed
  K2 it stops in local minima for ``q ≤ 10⁻³``.
* **Robust stability** of the synthesized K2: condition (4) itself is 1.250 (printed:
  1.565), not < 1; but Γ is diagonal, and with ``D = diag{0.253, 1}`` the scaled test gives
  0.936 < 1, which proves stability for all time-varying α(t), β(t) in the box. The
  printed K2's best scaled value is 1.143, so for it no such proof exists.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import NamedTuple

import numpy as np
import slycot  # type: ignore[import-untyped]
from scipy.optimize import minimize

from twodof.design.frequency import discrete_hinf_norm, max_singular_values
from twodof.studies.arm.preview_design import K2_PRINTED, K2Realization
from twodof.studies.arm.sampled_data import (
    DiscretePlant,
    SampledDataError,
    SampledDataPlant,
    close_loop,
    equivalent_plant,
    generalized_plant,
    intersample_norm,
    lifted_norm,
    matrix_spectral_radius,
    select_channels,
)

__all__ = [
    "FULL_ORDER_EPSILONS",
    "FullOrderLevel",
    "K2Synthesis",
    "WeightPoint",
    "channel_breakdown",
    "full_order_level",
    "full_order_levels",
    "multistart",
    "synthesize_first_order",
    "synthesized_k2",
    "weight_tradeoff",
]

#: Regularization levels of the full-order γ-iteration (measurement noise and control
#: penalty ε); below ~1e-7 the Riccati solutions of ``sb10dd`` lose accuracy.
FULL_ORDER_EPSILONS = (1e-3, 1e-4, 1e-5, 1e-6)


class FullOrderLevel(NamedTuple):
    """The smallest level of the regularized full-order problem that passed the check.

    Attributes
    ----------
    epsilon : float
        Regularization ε [-].
    gamma : float
        Level γ at which ``sb10dd``'s controller stabilizes ``P_e(γ)`` with norm < γ [-].
    achieved : float
        ``‖P_e(γ) ∗ K‖∞`` of that controller [-] (≤ gamma).
    controller : tuple of ndarray
        ``(A_K, B_K, C_K, D_K)``, order ``n_K`` = the states of ``P_e``.
    """

    epsilon: float
    gamma: float
    achieved: float
    controller: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

    @property
    def order(self) -> int:
        """Controller states."""
        return int(self.controller[0].shape[0])


class K2Synthesis(NamedTuple):
    """A first-order K2 found by :func:`synthesize_first_order`.

    Attributes
    ----------
    K2 : K2Realization
        The controller (``C`` equal to the start's).
    gamma : float
        Its exact sampled-data norm ``‖P_S ∗ K2‖∞`` [-].
    omega : float
        Peak frequency [rad/s] (lifted, in ``[0, π/τ]``).
    start_gamma : float
        The start's norm [-].
    rounds : int
        SLSQP runs (re-centerings of ``P_e(γ₀)``) used.
    history : tuple of float
        Exact norm after each run, the start's first [-] (a failed run repeats the value).
    """

    K2: K2Realization
    gamma: float
    omega: float
    start_gamma: float
    rounds: int
    history: tuple[float, ...]


# --------------------------------------------------------------------------- full order


def _regularized(P: DiscretePlant, eps: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Add noise ``ε`` on every measurement and an output ``ε u`` to ``P``.

    Inputs ``[w; n; u]``, outputs ``[z; ε u; y_m]``.
    """
    nx, nw, nu, nm, nz = P.A.shape[0], P.n_w, P.n_u, P.n_m, P.n_z
    B = np.hstack([P.B[:, :nw], np.zeros((nx, nm)), P.B[:, nw:]])
    C = np.vstack([P.C[:nz], np.zeros((nu, nx)), P.C[nz:]])
    D = np.zeros((nz + nu + nm, nw + nm + nu))
    D[:nz, :nw] = P.D[:nz, :nw]
    D[:nz, nw + nm:] = P.D[:nz, nw:]
    D[nz:nz + nu, nw + nm:] = eps * np.eye(nu)
    D[nz + nu:, :nw] = P.D[nz:, :nw]
    D[nz + nu:, nw:nw + nm] = eps * np.eye(nm)
    return P.A, B, C, D


def _checked_controller(plant: SampledDataPlant, gamma: float, eps: float
                        ) -> tuple[float, tuple[np.ndarray, ...]] | None:
    """``sb10dd``'s controller at level γ if it passes the check on ``P_e(γ)``, else None."""
    try:
        P = equivalent_plant(plant, gamma)
    except SampledDataError:
        return None
    A, B, C, D = _regularized(P, eps)
    try:
        _, Ak, Bk, Ck, Dk, *_ = slycot.sb10dd(A.shape[0], B.shape[1], C.shape[0], P.n_u,
                                             P.n_m, gamma, A, B, C, D)
    except (ValueError, ArithmeticError, slycot.exceptions.SlycotError):
        return None
    K = (Ak, Bk, Ck, Dk)
    Acl, Bcl, Ccl, Dcl = close_loop(P, K)
    if matrix_spectral_radius(Acl) >= 1.0:
        return None
    achieved = discrete_hinf_norm(Acl, Bcl, Ccl, Dcl, plant.tau)[0]
    return (achieved, K) if achieved < gamma else None


def full_order_level(plant: SampledDataPlant | None = None, epsilon: float = 1e-6,
                     gamma_max: float = 20.0, rtol: float = 1e-5) -> FullOrderLevel:
    """Smallest γ of the ε-regularized full-order discrete H∞ problem for ``P_e(γ)``.

    A scan of 48 log-spaced levels from just above ``‖D̂11‖`` to ``gamma_max`` finds the
    first level that passes the check; bisection between it and the level before.

    Parameters
    ----------
    plant : SampledDataPlant, optional
        Default :func:`~twodof.studies.arm.sampled_data.generalized_plant` ``("full")``.
    epsilon : float
        Regularization ε > 0.
    gamma_max : float
        Largest level scanned [-].
    rtol : float
        Relative accuracy of γ.

    Returns
    -------
    FullOrderLevel

    Raises
    ------
    SampledDataError
        If no level up to ``gamma_max`` passes.
    """
    if not epsilon > 0:
        raise SampledDataError(f"epsilon must be > 0, got {epsilon}")
    plant = generalized_plant("full") if plant is None else plant
    lo = 1.001 * max(intersample_norm(plant), 1e-6)
    levels = np.geomspace(lo, gamma_max, 48)
    found = None
    for k, g in enumerate(levels):
        found = _checked_controller(plant, float(g), epsilon)
        if found is not None:
            hi, lo = float(g), float(levels[k - 1]) if k else lo
            break
    if found is None:
        raise SampledDataError(f"no level up to gamma_max = {gamma_max} admits a full-order "
                               f"controller at epsilon = {epsilon}")
    while hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        trial = _checked_controller(plant, mid, epsilon)
        if trial is None:
            lo = mid
        else:
            hi, found = mid, trial
    achieved, K = found
    return FullOrderLevel(epsilon=float(epsilon), gamma=hi, achieved=float(achieved),
                          controller=K)  # type: ignore[arg-type]


def full_order_levels(plant: SampledDataPlant | None = None,
                      epsilons: Sequence[float] = FULL_ORDER_EPSILONS) -> list[FullOrderLevel]:
    """:func:`full_order_level` for each ε (decreasing ε: the levels converge from above).

    Parameters
    ----------
    plant : SampledDataPlant, optional
        Default the full channel of eq. (5).
    epsilons : sequence of float
        Regularization levels.

    Returns
    -------
    list of FullOrderLevel
    """
    plant = generalized_plant("full") if plant is None else plant
    return [full_order_level(plant, float(e)) for e in epsilons]


# --------------------------------------------------------------------------- first order


def _pack(K2: K2Realization) -> np.ndarray:
    return np.concatenate([[float(K2.A)], np.asarray(K2.B, float), np.asarray(K2.D, float)])


def _unpack(x: np.ndarray, c: float, n_in: int) -> K2Realization:
    return K2Realization(A=float(x[0]), B=np.array(x[1:1 + n_in]), C=c,
                         D=np.array(x[1 + n_in:1 + 2 * n_in]))



def synthesize_first_order(plant: SampledDataPlant | None = None,
                           start: K2Realization = K2_PRINTED, grid: int = 300,
                           max_rounds: int = 20, rtol: float = 1e-5,
                           radius_margin: float = 1e-3) -> K2Synthesis:
    """Minimize the sampled-data norm ``‖P_S ∗ K2‖∞`` over first-order K2 (module docstring).

    Parameters
    ----------
    plant : SampledDataPlant, optional
        Generalized plant; default the full channel of eq. (5) with the paper's weights.
    start : K2Realization
        A controller that stabilizes the sampled loop; default the printed K2.
    grid : int
        Log-spaced frequencies of the epigraph on ``[10⁻⁴, π]`` rad/sample.
    max_rounds : int
        Re-centerings of ``P_e(γ₀)`` (SLSQP runs), at most.
    rtol : float
        Stop when the exact norm changes by less than this (relative).
    radius_margin : float
        The closed loop's spectral radius is kept ≤ 1 − margin.

    Returns
    -------
    K2Synthesis

    Raises
    ------
    SampledDataError
        If the start does not stabilize the sampled loop.
    """
    plant = generalized_plant("full") if plant is None else plant
    n_in = len(np.atleast_1d(start.B))
    c = float(start.C)
    d11 = intersample_norm(plant)
    first = lifted_norm(plant, start, "exact", rtol=1e-9, intersample=d11)
    if not math.isfinite(first.gamma):
        raise SampledDataError("the start K2 does not stabilize the sampled loop")
    x = _pack(start)
    scale = np.maximum(np.abs(x), 1.0)
    theta = np.geomspace(1e-4, math.pi, int(grid))
    best = first
    rounds = 0
    history = [float(first.gamma)]
    radius = 1.0  # trust region: each parameter moves by at most radius·max(|x0|, 1)
    failures = 0  # failed runs since the last success
    while rounds < max_rounds and radius > 1e-4:
        if failures >= 2 and len(set(history)) > 1:
            break  # two failed runs after a success: converged
        rounds += 1
        P = equivalent_plant(plant, best.gamma)
        theta = np.unique(np.append(theta, min(best.omega * plant.tau, math.pi)))

        def loop(zeta: np.ndarray, P: DiscretePlant = P
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
            return close_loop(P, _unpack(zeta[:-1] * scale, c, n_in))

        def peaks(zeta: np.ndarray, grid_theta: np.ndarray = theta) -> np.ndarray:
            return zeta[-1] - max_singular_values(*loop(zeta), grid_theta)

        def stable(zeta: np.ndarray) -> float:
            return 1.0 - radius_margin - matrix_spectral_radius(loop(zeta)[0])

        z0 = np.append(x / scale, best.gamma)
        bounds = [(v - radius, v + radius) for v in z0[:-1]] + [(0.0, None)]
        result = minimize(lambda z: z[-1], z0, jac=lambda z: np.eye(len(z))[-1],
                          method="SLSQP", bounds=bounds,
                          options={"maxiter": 300, "ftol": 1e-12},
                          constraints=[{"type": "ineq", "fun": peaks},
                                       {"type": "ineq", "fun": stable}])
        trial_x = result.x[:-1] * scale
        trial = lifted_norm(plant, _unpack(trial_x, c, n_in), "exact", rtol=1e-9,
                            intersample=d11)
        history.append(float(min(trial.gamma, best.gamma)))
        if not trial.gamma < best.gamma:
            radius /= 4  # the step failed (a grid miss or a lost stability): shrink
            failures += 1
            continue
        failures = 0
        improvement = best.gamma - trial.gamma
        x, best = trial_x, trial
        if improvement < rtol * best.gamma:
            break
        radius = min(2 * radius, 1.0)
    return K2Synthesis(K2=_unpack(x, c, n_in), gamma=float(best.gamma),
                       omega=float(best.omega), start_gamma=float(first.gamma),
                       rounds=rounds, history=tuple(history))


def multistart(plant: SampledDataPlant | None = None, n_starts: int = 6,
               spread: float = 0.05, seed: int = 0,
               start: K2Realization = K2_PRINTED) -> list[K2Synthesis]:
    """:func:`synthesize_first_order` from ``start`` and from random perturbations of it.

    Each perturbed start multiplies every parameter by ``1 + spread·N(0, 1)`` and is kept
    only if it stabilizes the sampled loop (up to 50 draws per start).

    Parameters
    ----------
    plant : SampledDataPlant, optional
        Default the full channel of eq. (5).
    n_starts : int
        Starts in all (the first is ``start`` itself).
    spread : float
        Relative standard deviation of the perturbations.
    seed : int
        Seed of ``numpy.random.default_rng``.
    start : K2Realization
        The stabilizing controller perturbed.

    Returns
    -------
    list of K2Synthesis
        One per start, in the order drawn.
    """
    plant = generalized_plant("full") if plant is None else plant
    rng = np.random.default_rng(seed)
    n_in = len(np.atleast_1d(start.B))
    x0 = _pack(start)
    starts = [start]
    for _ in range(50 * max(n_starts - 1, 0)):
        if len(starts) >= n_starts:
            break
        trial = _unpack(x0 * (1 + spread * rng.standard_normal(len(x0))), float(start.C), n_in)
        if math.isfinite(lifted_norm(plant, trial, "fast", 1).gamma):
            starts.append(trial)
    return [synthesize_first_order(plant, s) for s in starts]


def channel_breakdown(K2: K2Realization | Sequence[np.ndarray],
                      **plant_options: object) -> dict[str, float]:
    """Sampled-data norm of each output block of eq. (5) alone, for one controller.

    Parameters
    ----------
    K2 : K2Realization or (A_K, B_K, C_K, D_K)
        Controller.
    **plant_options
        Passed to :func:`~twodof.studies.arm.sampled_data.generalized_plant`.

    Returns
    -------
    dict
        ``"v"``, ``"v_u"``, ``"v_P"`` (continuous blocks with ``v_R`` dropped), ``"v_R"``
        (``x_R`` alone) and ``"full"`` → norm [-].
    """
    full = generalized_plant("full", **plant_options)  # type: ignore[arg-type]
    n_v = full.B1.shape[1]
    no_r = replace(full, C_R=np.zeros((0, full.L)))
    blocks = {"v": list(range(n_v)), "v_u": [n_v], "v_P": [n_v + 1]}
    out = {name: lifted_norm(select_channels(no_r, z=rows), K2, "exact", rtol=1e-7).gamma
           for name, rows in blocks.items()}
    only_r = replace(full, C1=np.zeros((0, full.n)), D12=np.zeros((0, full.m)))
    out["v_R"] = lifted_norm(only_r, K2, "exact", rtol=1e-7).gamma
    out["full"] = lifted_norm(full, K2, "exact", rtol=1e-7).gamma
    return out


class WeightPoint(NamedTuple):
    """The optimum at one internal-model weight ``Q_R = q·I`` (:func:`weight_tradeoff`).

    Attributes
    ----------
    q : float
        Weight on ``x_R`` [-].
    full_order : float
        Full-order level at ε = 10⁻⁶ (``‖P_S ∗ K‖∞``) [-].
    full_order_condition4 : float
        Condition (4) of that full-order controller [-].
    first_order : float
        :func:`synthesize_first_order`, started from the previous weight's result (the
        printed K2 for the first weight) [-].
    first_order_condition4 : float
        Condition (4) of that first-order controller [-].
    """

    q: float
    full_order: float
    full_order_condition4: float
    first_order: float
    first_order_condition4: float


def weight_tradeoff(qs: Sequence[float] = (1.0, 0.1, 0.01, 1e-3, 1e-4),
                    **plant_options: object) -> list[WeightPoint]:
    """How far ``γ`` falls when the internal-model weight ``Q_R = q·I`` is lowered.

    Parameters
    ----------
    qs : sequence of float
        Weights ``q > 0`` (q = 1 is the paper's ``Q_R = I``).
    **plant_options
        Passed to :func:`~twodof.studies.arm.sampled_data.generalized_plant` (not ``Q_R``).

    Returns
    -------
    list of WeightPoint
    """
    robust = generalized_plant("robust", **plant_options)  # type: ignore[arg-type]
    d11 = intersample_norm(robust)
    points = []
    start = K2_PRINTED
    for q in qs:
        plant = generalized_plant("full", Q_R=float(q) * np.eye(robust.L),
                                  **plant_options)  # type: ignore[arg-type]
        level = full_order_level(plant, 1e-6)
        first = synthesize_first_order(plant, start=start)
        start = first.K2
        points.append(WeightPoint(
            q=float(q), full_order=level.gamma,
            full_order_condition4=lifted_norm(robust, level.controller,
                                              intersample=d11).gamma,
            first_order=first.gamma,
            first_order_condition4=lifted_norm(robust, first.K2, intersample=d11).gamma))
    return points


@functools.lru_cache(maxsize=1)
def synthesized_k2() -> K2Realization:
    """Return the first-order K2 synthesized for the paper's problem from the printed start.

    Computed on first use (about 2 s) and kept for the process.

    Returns
    -------
    K2Realization
    """
    return synthesize_first_order().K2
