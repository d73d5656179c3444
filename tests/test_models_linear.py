"""Tests for twodof.models.linear: expm, ZOH discretization and ZOHStepper.

scipy (and, where installed, mpmath at 50 digits) is the independent reference;
the module under test itself may only use numpy.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from twodof.models import linear
from twodof.models.linear import ZOHStepper, expm, zoh_discretize

U = 2.0**-53  # unit roundoff of float64

# Higham (2005) 1-norm thresholds: test both sides of every degree switch.
THETAS = (1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1,
          2.097847961257068e0, 5.371920351148152e0)
NORMS = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3,
         *(t * f for t in THETAS for f in (1 - 1e-9, 1 + 1e-9)))


def rel_err(X: np.ndarray, R: np.ndarray) -> float:
    """Normwise relative error of X against reference R in the 1-norm (absolute if R = 0)."""
    return float(np.linalg.norm(X - R, 1) / (np.linalg.norm(R, 1) or 1.0))


def random_matrix(rng: np.random.Generator, n: int, norm: float, shift: bool) -> np.ndarray:
    """Gaussian n×n matrix scaled to the given 1-norm.

    With ``shift`` the spectrum is first moved so its rightmost eigenvalue has
    real part 0, keeping e^M finite even at norm 1e3 (e^1000 would overflow);
    a shifted 1×1 matrix is simply [-norm].
    """
    if shift and n == 1:
        return np.array([[-norm]])
    G = rng.standard_normal((n, n))
    if shift:
        G -= np.linalg.eigvals(G).real.max() * np.eye(n)
    return G * (norm / np.linalg.norm(G, 1))


def kappa(M: np.ndarray) -> float:
    """Relative condition number of e^M (at least 1)."""
    if M.shape[0] == 1:
        return max(1.0, abs(M[0, 0]))  # d(e^x)/e^x · |x|
    return max(1.0, float(scipy.linalg.expm_cond(M)))


# --------------------------------------------------------------------------- expm


@pytest.mark.parametrize("n", range(1, 7))
@pytest.mark.parametrize("norm", NORMS)
def test_expm_matches_scipy_random(n: int, norm: float) -> None:
    rng = np.random.default_rng([n, round(norm * 1e6)])
    for shift in (True, False):
        if not shift and norm > 100.0:
            continue  # unshifted e^M overflows for norm ~1e3
        for _ in range(3):
            M = random_matrix(rng, n, norm, shift)
            E, R = expm(M), scipy.linalg.expm(M)
            # norm <= 1: no squaring, Padé degree <= 9 in both codes, a few ulps apart
            # (seen <= 7e-16). Beyond, a stable expm's forward error is ~c·u·κ; scipy 1.17's
            # own c reaches ~1e3 here (ours stays <= ~10, see the mpmath test).
            tol = 1e-14 if norm <= 1.0 else 1e3 * U * kappa(M)
            assert rel_err(E, R) <= tol, (shift, M)


def test_expm_against_high_precision() -> None:
    mpmath = pytest.importorskip("mpmath")
    rng = np.random.default_rng(2005)
    worst = 0.0
    with mpmath.workdps(50):
        for n in (2, 3, 4, 6):
            for norm in (0.5, 4.0, 10.0, 100.0, 1e3):
                for shift in (True, False):
                    if not shift and norm > 100.0:
                        continue
                    M = random_matrix(rng, n, norm, shift)
                    T = np.array(mpmath.expm(mpmath.matrix(M.tolist())).tolist(), dtype=float)
                    worst = max(worst, rel_err(expm(M), T) / (U * kappa(M)))
    # Backward-stable scaling and squaring: error <= c·u·κ with c small (seen ~10).
    assert worst <= 50.0


def test_expm_nilpotent_closed_form() -> None:
    N = np.array([[0.0, 2.0, -3.0], [0.0, 0.0, 5.0], [0.0, 0.0, 0.0]])
    closed = np.eye(3) + N + N @ N / 2.0  # exact: N^3 = 0, every entry a small integer
    # ‖N‖₁ = 8 needs one squaring of the degree-13 approximant; rounding only.
    np.testing.assert_allclose(expm(N), closed, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(expm(N), scipy.linalg.expm(N), rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("w", [1e-3, 0.5, 2.0, 2 * math.pi * 50 * 0.002, 37.0, 1e3])
def test_expm_rotation_closed_form(w: float) -> None:
    M = np.array([[0.0, -w], [w, 0.0]])
    c, s = math.cos(w), math.sin(w)
    closed = np.array([[c, -s], [s, c]])
    # Normal matrix with κ = |w|: seen <= 2·u·|w| against cos/sin.
    np.testing.assert_allclose(expm(M), closed, rtol=0, atol=10 * U * max(1.0, w))
    # scipy 1.17 itself is ~72·u·|w| off at w = 1e3; same 1e3·u·κ bound as the random test.
    np.testing.assert_allclose(expm(M), scipy.linalg.expm(M), rtol=0, atol=1e3 * U * max(1.0, w))


def test_expm_diagonal() -> None:
    d = np.array([-20.0, -3.0, 0.0, 0.5, 2.0, 7.0])
    E = expm(np.diag(d))
    assert np.array_equal(E, np.diag(np.diag(E)))  # diagonal in, exactly diagonal out
    # Entrywise scalar Padé + squarings; e^x has relative condition |x| (20 here): 20·|x|·u.
    rtol = 20 * U * np.abs(d).max()
    np.testing.assert_allclose(np.diag(E), np.exp(d), rtol=rtol)
    np.testing.assert_allclose(E, scipy.linalg.expm(np.diag(d)), rtol=rtol, atol=0)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_expm_zero_is_identity(n: int) -> None:
    assert np.array_equal(expm(np.zeros((n, n))), np.eye(n))  # r_3(0) = I exactly


def test_expm_empty_and_integer_input() -> None:
    assert expm(np.zeros((0, 0))).shape == (0, 0)
    E = expm([[0, 1], [0, 0]])  # array-like of ints is converted to float64
    assert E.dtype == np.float64
    assert np.array_equal(E, [[1.0, 1.0], [0.0, 1.0]])


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((2, 3)),
        np.zeros(3),
        np.zeros((2, 2, 2)),
        np.array([[1.0, np.nan], [0.0, 1.0]]),
        np.array([[np.inf, 0.0], [0.0, 1.0]]),
        np.eye(2) * 1j,
    ],
)
def test_expm_rejects_bad_input(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        expm(bad)


def test_pade_coefficients_match_higham_table() -> None:
    assert linear._PADE_B[3] == (120.0, 60.0, 12.0, 1.0)
    assert linear._PADE_B[13] == tuple(float(b) for b in (
        64764752532480000, 32382376266240000, 7771770303897600, 1187353796428800,
        129060195264000, 10559470521600, 670442572800, 33522128640, 1323241920,
        40840800, 960960, 16380, 182, 1))


# ------------------------------------------------------------------ zoh_discretize

A_MOTOR, B_MOTOR = 10.048, 239.25  # 1/s and rad/s² per V


def motor_closed_form(T: float) -> tuple[np.ndarray, np.ndarray]:
    """Φ, Γ of the DC motor in 50-digit decimal (the float formula for Γ₁ cancels)."""
    with localcontext() as ctx:
        ctx.prec = 50
        a, b, t = Decimal(A_MOTOR), Decimal(B_MOTOR), Decimal(T)
        e = (-a * t).exp()
        Phi = [[1, (1 - e) / a], [0, e]]
        Gamma = [[b * (t / a - (1 - e) / a**2)], [b * (1 - e) / a]]
        return (np.array([[float(v) for v in r] for r in Phi]),
                np.array([[float(v) for v in r] for r in Gamma]))


@pytest.mark.parametrize("T", [0.002, 0.5])
def test_zoh_dc_motor_closed_form(T: float) -> None:
    A = np.array([[0.0, 1.0], [0.0, -A_MOTOR]])
    B = np.array([0.0, B_MOTOR])  # 1-D B is one input column
    Phi, Gamma = zoh_discretize(A, B, T)
    Phi_ref, Gamma_ref = motor_closed_form(T)
    assert Phi.shape == (2, 2)
    assert Gamma.shape == (2, 1)
    # T = 0.5 needs 5 squarings of a norm-120 augmented matrix: seen <= 4e-15 per entry.
    np.testing.assert_allclose(Phi, Phi_ref, rtol=1e-14, atol=0)
    np.testing.assert_allclose(Gamma, Gamma_ref, rtol=1e-14, atol=0)


@pytest.mark.parametrize("T", [1e-3, 1e-2, 1e-1, 1.0])
def test_zoh_matches_cont2discrete(T: float) -> None:
    rng = np.random.default_rng(42)
    A = rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 2))
    Phi, Gamma = zoh_discretize(A, B, T)
    Ad, Bd, *_ = scipy.signal.cont2discrete(
        (A, B, np.eye(4), np.zeros((4, 2))), T, method="zoh")
    # Same augmented-matrix identity in both; low Padé degrees agree to a few ulps
    # (seen <= 6e-16), the degree-13 path at T = 1 differs by scipy's own error (<= 2e-13).
    tol = 1e-14 if T < 1.0 else 1e-12
    assert rel_err(Phi, Ad) <= tol
    assert rel_err(Gamma, Bd) <= tol


def test_zoh_integrator_is_exact() -> None:
    Phi, Gamma = zoh_discretize(np.zeros((1, 1)), np.array([[3.0]]), 0.25)
    assert np.array_equal(Phi, [[1.0]])  # e^0
    np.testing.assert_allclose(Gamma, [[0.75]], rtol=1e-15)  # ∫ 3 dτ = 3T, rounding only


@pytest.mark.parametrize("T", [0.0, -1e-3, math.nan, math.inf, -math.inf])
def test_zoh_rejects_bad_T(T: float) -> None:
    with pytest.raises(ValueError):
        zoh_discretize(np.eye(2), np.ones((2, 1)), T)


@pytest.mark.parametrize(
    ("A", "B"),
    [
        (np.zeros((2, 3)), np.ones((2, 1))),  # non-square A
        (np.eye(2), np.ones((3, 1))),  # B rows != n
        (np.eye(2), np.ones((2, 1, 1))),  # B 3-D
        (np.array([[np.nan, 0.0], [0.0, 1.0]]), np.ones((2, 1))),
        (np.eye(2), np.array([[np.inf], [0.0]])),
    ],
)
def test_zoh_rejects_bad_matrices(A: np.ndarray, B: np.ndarray) -> None:
    with pytest.raises(ValueError):
        zoh_discretize(A, B, 0.01)


# --------------------------------------------------------------------- ZOHStepper


def motor_stepper(x0: np.ndarray | None = None) -> ZOHStepper:
    A = np.array([[0.0, 1.0], [0.0, -A_MOTOR]])
    return ZOHStepper(A, [0.0, B_MOTOR], [1.0, 0.0], x0=x0)


def mimo_stepper() -> ZOHStepper:
    rng = np.random.default_rng(3)
    A = rng.standard_normal((4, 4)) - 2.0 * np.eye(4)
    return ZOHStepper(A, rng.standard_normal((4, 2)), rng.standard_normal((3, 4)),
                      rng.standard_normal((3, 2)), x0=rng.standard_normal(4))


@pytest.mark.parametrize(("make", "u"), [(motor_stepper, 12.0), (mimo_stepper, [0.7, -1.3])])
def test_stepper_semigroup(make, u) -> None:
    N, h = 250, 0.002
    many, one = make(), make()
    for _ in range(N):
        x_many = many.step(u, h)
    x_one = one.step(u, N * h)
    # Exact ZOH composes: Φ(h)^N = Φ(Nh); N steps add ~N·u rounding (250·1e-16 << 1e-12).
    np.testing.assert_allclose(x_many, x_one, rtol=1e-12, atol=1e-12 * np.abs(x_one).max())
    assert many.cached_step_sizes == (h,)


def test_stepper_step_matches_discretization() -> None:
    s = mimo_stepper()
    x0, u = s.state, np.array([0.3, 2.0])
    Phi, Gamma = zoh_discretize(s._A, s._B, 0.01)
    x1 = s.step(u, 0.01)
    # the update runs in index order (machine-independent, and what numerics.c does):
    # bit-identical to these sums, and within rounding of numpy's BLAS products
    by_hand = [sum((p * x for p, x in zip(row[1:], x0[1:], strict=True)), row[0] * x0[0])
               + sum((g * v for g, v in zip(grow[1:], u[1:], strict=True)), grow[0] * u[0])
               for row, grow in zip(Phi.tolist(), Gamma.tolist(), strict=True)]
    np.testing.assert_array_equal(x1, by_hand)
    np.testing.assert_allclose(x1, Phi @ x0 + Gamma @ u, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(s.state, x1)


def test_stepper_caches_one_entry_per_h(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    original = linear.zoh_discretize

    def counting(A, B, T):
        calls.append(T)
        return original(A, B, T)

    monkeypatch.setattr(linear, "zoh_discretize", counting)
    s = motor_stepper()
    for _ in range(100):
        s.step(1.0, 1e-3)
    assert calls == [1e-3]
    assert s.cached_step_sizes == (1e-3,)
    s.step(1.0, np.float64(1e-3))  # numpy scalar hits the same float key
    s.step(1.0, 5e-4)
    assert calls == [1e-3, 5e-4]
    for k in range(ZOHStepper.max_cached_steps + 3):
        s.step(1.0, 1e-4 * (k + 1))
    assert len(s.cached_step_sizes) == ZOHStepper.max_cached_steps  # bounded, oldest evicted


def test_stepper_output_and_feedthrough() -> None:
    s = mimo_stepper()
    u = np.array([1.5, -0.5])
    s.step(u, 0.05)
    x = s.state
    np.testing.assert_array_equal(s.output(), s._C @ x)
    np.testing.assert_allclose(s.output(u), s._C @ x + s._D @ u, rtol=1e-15)  # one rounding
    assert s.output().shape == (3,)


def test_stepper_siso_scalar_input_and_dc_motor_response() -> None:
    s = motor_stepper()
    assert (s.n_states, s.n_inputs, s.n_outputs) == (2, 1, 1)
    x = s.step(np.float64(6.0), 0.5)
    Phi_ref, Gamma_ref = motor_closed_form(0.5)
    # From rest, x(T) = Γ u; same per-entry accuracy as the closed-form test.
    np.testing.assert_allclose(x, 6.0 * Gamma_ref[:, 0], rtol=1e-14)
    np.testing.assert_array_equal(s.output(), [x[0]])
    # Zero input: pure free response Φ x, Φ accurate to ~1e-14 per entry as above.
    np.testing.assert_allclose(s.step([0.0], 0.5), Phi_ref @ x, rtol=1e-14)


def test_stepper_state_copy_set_state_and_reset() -> None:
    x0 = np.array([0.1, -2.0])
    s = motor_stepper(x0=x0)
    x0[:] = 99.0  # caller's array is not aliased
    assert np.array_equal(s.state, [0.1, -2.0])
    st = s.state
    st[0] = 5.0
    assert np.array_equal(s.state, [0.1, -2.0])
    x = s.step(1.0, 0.01)
    x[:] = 0.0  # returned state is a copy too
    assert not np.array_equal(s.state, x)
    s.set_state([1.0, 2.0])
    assert np.array_equal(s.state, [1.0, 2.0])
    s.reset()
    assert np.array_equal(s.state, [0.1, -2.0])
    s.reset([3.0, 4.0])
    assert np.array_equal(s.state, [3.0, 4.0])
    assert s.cached_step_sizes == (0.01,)  # reset keeps the cache
    assert not ZOHStepper(np.eye(3), np.ones(3), np.eye(3)).state.any()  # default x0 = 0


def test_stepper_does_not_touch_caller_matrices() -> None:
    A = np.array([[0.0, 1.0], [0.0, -1.0]])
    s = ZOHStepper(A, [0.0, 1.0], [1.0, 0.0])
    assert A.flags.writeable  # the stepper froze its own copy, not the caller's
    A[0, 1] = 100.0
    np.testing.assert_array_equal(s._A, [[0.0, 1.0], [0.0, -1.0]])


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_stepper_rejects_bad_h(h: float) -> None:
    s = motor_stepper(x0=np.array([1.0, 0.0]))
    with pytest.raises(ValueError):
        s.step(1.0, h)
    assert np.array_equal(s.state, [1.0, 0.0])
    assert s.cached_step_sizes == ()


@pytest.mark.parametrize("u", [[1.0, 2.0], np.ones((1, 1)), 3.0])
def test_stepper_rejects_bad_input_shape(u) -> None:
    s = mimo_stepper() if np.ndim(u) == 0 else motor_stepper()
    x = s.state
    with pytest.raises(ValueError):
        s.step(u, 0.01)
    assert np.array_equal(s.state, x)  # a rejected step leaves the state alone
    with pytest.raises(ValueError):
        s.output(u)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"A": np.zeros((2, 3)), "B": np.ones(2), "C": np.ones(2)},  # non-square A
        {"A": np.eye(2), "B": np.ones(3), "C": np.ones(2)},  # B rows
        {"A": np.eye(2), "B": np.ones(2), "C": np.ones(3)},  # C columns
        {"A": np.eye(2), "B": np.ones(2), "C": np.ones(2), "D": np.ones((1, 2))},
        {"A": np.eye(2), "B": np.ones(2), "C": np.ones(2), "x0": np.ones(3)},
        {"A": np.eye(2) * np.nan, "B": np.ones(2), "C": np.ones(2)},
        {"A": np.eye(2), "B": np.ones(2), "C": np.ones(2), "x0": [np.nan, 0.0]},
    ],
)
def test_stepper_rejects_bad_construction(kwargs) -> None:
    with pytest.raises(ValueError):
        ZOHStepper(**kwargs)


def test_stepper_rejects_bad_set_state() -> None:
    s = motor_stepper()
    for bad in (np.ones(3), [np.inf, 0.0]):
        with pytest.raises(ValueError):
            s.set_state(bad)
