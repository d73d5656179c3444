"""Seed 001: the whole design chain for one K2, so that the printed and a synthesized K2 compare.

For each K2: its sampled-data norms (eq. 5 and condition (4), unscaled and with the best
diagonal scaling), the spectral radius over the α/β box (frozen parameters), the local loop
``G(λ)``, Theorem 2's ``K1`` and the J values, and the linear sampled-data loop of Fig. 5
at the nominal and the heaviest plant (transient error, residual error, peak voltage).
Everything is computed; :func:`compare_k2` is what the tests and the README read.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from twodof.studies.arm import preview_analysis as pa
from twodof.studies.arm import preview_design as pv
from twodof.studies.arm.k2_synthesis import synthesized_k2
from twodof.studies.arm.sampled_data import (
    NormResult,
    generalized_plant,
    intersample_norm,
    lifted_norm,
    scaled_small_gain,
)

__all__ = ["K2Figures", "LoopFigures", "compare_k2", "k2_figures", "loop_figures"]

#: Plants of the closed-loop comparison: name → (α [1/s], β [1/s²]).
PLANTS = {"nominal": (pv.ALPHA_NOMINAL, pv.BETA_NOMINAL), "heaviest": pv.HEAVIEST}
#: End of the transient of Fig. 5 [s]: errors before it are "transient", after it "residual".
TRANSIENT_END = 2.0
#: Length of the linear-loop simulation [s] (the scenarios' stop time).
DURATION = 10.0


@dataclass(frozen=True)
class LoopFigures:
    """The linear sampled-data loop of Fig. 5 (preview from ``t = −qτ``, no saturation).

    Attributes
    ----------
    transient_error : float
        ``max |r − y|`` at the sampling points before :data:`TRANSIENT_END` [rad].
    residual_error : float
        The same after it [rad].
    peak_voltage : float
        ``max |u|`` over the run [V].
    """

    transient_error: float
    residual_error: float
    peak_voltage: float


@dataclass(frozen=True)
class K2Figures:
    """Every figure of the seed-001 chain for one K2.

    Attributes
    ----------
    name : str
        Label (``"printed"``, ``"synthesized"``).
    K2 : pv.K2Realization
        The controller.
    full : NormResult
        ``‖P_S ∗ K2‖∞`` (eq. 5; the paper's target < 1).
    robust : NormResult
        Condition (4), ``‖w → v‖`` (< 1 proves robust stability for time-varying α, β).
    scaled : NormResult
        Condition (4) with the best ``D = diag{d, 1}`` (also sufficient).
    scaling : float
        That ``d`` [-].
    radius_nominal : float
        Spectral radius of the sampled loop at the nominal plant.
    radius_box : float
        Largest spectral radius on the 21 × 21 grid of the α/β box (frozen parameters).
    worst_plant : (float, float)
        ``(α, β)`` where it occurs.
    N_G, D_G : ndarray
        Local loop ``G = N_G/D_G`` (λ-ascending, ``D_G[0] = 1``).
    K1 : pv.Feedforward
        Theorem 2's ``K1`` (p = q = 4, ρ = 1).
    J_M : float
        Minimum-settling-time index (p = q = 4 design).
    J_min : dict
        ``(p, q)`` → J_min for (4, 0) and (4, 4).
    loops : dict
        Plant name (:data:`PLANTS`) → :class:`LoopFigures`.
    """

    name: str
    K2: pv.K2Realization
    full: NormResult
    robust: NormResult
    scaled: NormResult
    scaling: float
    radius_nominal: float
    radius_box: float
    worst_plant: tuple[float, float]
    N_G: np.ndarray
    D_G: np.ndarray
    K1: pv.Feedforward
    J_M: float
    J_min: dict[tuple[int, int], float]
    loops: dict[str, LoopFigures]


def loop_figures(K2: pv.K2Realization, alpha: float, beta: float,
                 design: pv.PreviewDesign) -> LoopFigures:
    """Simulate the linear loop of Fig. 5 with ``F = D_G K1`` (the FMU's injection).

    Parameters
    ----------
    K2 : pv.K2Realization
        Feedback controller.
    alpha, beta : float
        Plant simulated [1/s], [1/s²].
    design : pv.PreviewDesign
        The feedforward design (for the nominal plant and this K2).

    Returns
    -------
    LoopFigures
    """
    ff = pv.feedforward_filter(design, "DG_K1")
    n = round(DURATION / pv.TAU) + 1
    r = pv.reference_samples(n + ff.q)
    loop = pa.simulate_linear_loop(alpha, beta, r, ff, K2=K2, start=-ff.q)
    early = loop.t < TRANSIENT_END
    return LoopFigures(transient_error=float(np.max(np.abs(loop.e[early]))),
                       residual_error=float(np.max(np.abs(loop.e[~early]))),
                       peak_voltage=float(np.max(np.abs(loop.u))))


def k2_figures(name: str, K2: pv.K2Realization, grid: int = 21) -> K2Figures:
    """Run the seed-001 chain for one K2.

    Parameters
    ----------
    name : str
        Label.
    K2 : pv.K2Realization
        Feedback controller on ``[y; x_R]``.
    grid : int
        Points per axis of the α/β box.

    Returns
    -------
    K2Figures
    """
    full_plant, robust_plant = generalized_plant("full"), generalized_plant("robust")
    full = lifted_norm(full_plant, K2, intersample=intersample_norm(full_plant))
    robust = lifted_norm(robust_plant, K2, intersample=intersample_norm(robust_plant))
    scaled, d = scaled_small_gain(K2)
    alphas, betas, radius = pa.spectral_radius_grid(grid, K2=K2)
    i, j = np.unravel_index(int(np.argmax(radius)), radius.shape)
    designs = {(p, q): pv.design_from_plant(p, q, K2=K2) for p, q in ((4, 0), (4, 4))}
    main = designs[4, 4]
    loops = {plant: loop_figures(K2, a, b, main) for plant, (a, b) in PLANTS.items()}
    return K2Figures(name=name, K2=K2, full=full, robust=robust, scaled=scaled, scaling=d,
                     radius_nominal=pa.spectral_radius(pv.ALPHA_NOMINAL, pv.BETA_NOMINAL, K2),
                     radius_box=float(radius[i, j]),
                     worst_plant=(float(alphas[i]), float(betas[j])), N_G=main.N_G,
                     D_G=main.D_G, K1=main.K1, J_M=float(main.J_M),
                     J_min={key: float(d_.J_min) for key, d_ in designs.items()}, loops=loops)


def compare_k2(controllers: Mapping[str, pv.K2Realization] | None = None
               ) -> dict[str, K2Figures]:
    """:func:`k2_figures` for several K2; default the printed and the synthesized one.

    Parameters
    ----------
    controllers : mapping of str to pv.K2Realization, optional
        Label → controller.

    Returns
    -------
    dict of str to K2Figures
    """
    if controllers is None:
        controllers = {"printed": pv.K2_PRINTED, "synthesized": synthesized_k2()}
    return {name: k2_figures(name, K2) for name, K2 in controllers.items()}
