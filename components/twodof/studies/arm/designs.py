"""The arm study's named design ``arm_preview``, for a ``PreviewController``."""

from __future__ import annotations

from twodof.models.preview import N_DEN, N_TAPS

__all__ = ["arm_preview"]


def arm_preview(p: int = 4, q: int = 4, rho: float = 1.0, alpha: float = 6.25,
                beta: float = 52.1, injection: str = "DG_K1",
                parameter_set: str = "computed", K2: str = "printed") -> dict[str, float]:
    """Seed 001 K2, internal model and preview feedforward for the ``PreviewController`` FMU.

    Parameters
    ----------
    p, q : int
        Settling-time parameter and preview steps of Theorem 2.
    rho : float
        Weight of the control input in J (eq. 26).
    alpha, beta : float
        Plant (eq. 36) the feedforward is designed for [1/s], [1/s²].
    injection : {"DG_K1", "K1"}
        Feedforward added to the plant input: ``D_G K1 r`` (so that y = N_G K1 r, eq. 8) or
        ``K1 r``.
    parameter_set : {"computed", "printed"}
        ``computed``: K1 from Theorem 2 for this plant; ``printed``: the paper's K1 (p = q =
        4 only) with the printed G's ``D_G``.
    K2 : {"printed", "synthesized"}
        Feedback controller: the paper's, or the first-order K2 that
        :func:`twodof.studies.arm.k2_synthesis.synthesized_k2` computes for the sampled-data H∞
        problem of eq. (5) (about 2 s on first use). The computed K1 is designed with the
        local loop of this K2; the printed K1 belongs to the printed K2 only.

    Returns
    -------
    dict
        FMU parameter name → value.
    """
    from twodof.studies.arm import preview_design as pv

    if K2 == "printed":
        feedback = pv.K2_PRINTED
    elif K2 == "synthesized":
        from twodof.studies.arm.k2_synthesis import synthesized_k2

        feedback = synthesized_k2()
    else:
        raise ValueError(f"K2 must be 'printed' or 'synthesized', got {K2!r}")
    if parameter_set == "computed":
        design = pv.design_from_plant(p=p, q=q, rho=rho, alpha=alpha, beta=beta, K2=feedback)
        ff = pv.feedforward_filter(design, injection)
        phi = design.phi
    elif parameter_set == "printed":
        if (p, q) != (4, 4):
            raise ValueError("the printed K1 is for p = q = 4 only")
        if K2 != "printed":
            raise ValueError("the printed K1 belongs to the printed K2; use parameter_set = "
                             "'computed' with K2 = 'synthesized'")
        ff = pv.printed_feedforward_filter(injection)
        phi = pv.internal_model(pv.OMEGAS, pv.TAU)
    else:
        raise ValueError(f"parameter_set must be 'computed' or 'printed', got {parameter_set!r}")
    if len(ff.taps) > N_TAPS or len(ff.den) - 1 > N_DEN:
        raise ValueError(f"the feedforward needs {len(ff.taps)} taps and {len(ff.den) - 1} "
                         f"denominator coefficients; the FMU holds {N_TAPS} and "
                         f"{N_DEN}")
    values: dict[str, float] = {"tau": pv.TAU, "q": int(ff.q), "K2.A": float(feedback.A),
                                "K2.C": float(feedback.C)}
    for name, vector, size in (("phi", phi[1:], 4), ("K2.B", feedback.B, 5),
                               ("K2.D", feedback.D, 5),
                               ("ff.num", ff.taps, N_TAPS),
                               ("ff.den", ff.den[1:], N_DEN)):
        padded = [*map(float, vector), *[0.0] * (size - len(vector))]
        values.update({f"{name}[{i + 1}]": v for i, v in enumerate(padded)})
    return values
