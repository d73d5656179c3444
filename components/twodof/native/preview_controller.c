/*
 * preview_controller.c -- discrete 2DOF optimal preview tracking controller (seed 001, She,
 * Xin & Ohyama, Fig. 1): the equations of twodof/models/preview.py (PreviewGains,
 * PreviewController) and of the slave twodof/fmu/slaves/twodof_preview_controller.py.
 *
 * At each sample i (period tau) with the measured angle y[i] and the previewed reference
 * r_q[i] = r[i + q]:
 *     e_R[i]   = r_q[i - q] - y[i]
 *     x_R[i+1] = A_R x_R[i] + B_R e_R[i]                 internal model phi_R (companion form)
 *     u_fb[i]  = C_K x_K[i] + D_K [y[i]; x_R[i]]         K2, one state
 *     x_K[i+1] = A_K x_K[i] + B_K [y[i]; x_R[i]]
 *     v[i]     = sum_j c_j r_q[i - j] - sum_k d_k v[i - k]    feedforward F on r_q
 *     u[i]     = u_fb[i] + v[i]
 * Samples of r before the first call count as zero. The output u[i] is held over [t, t + h).
 *
 * Floating point: the same operations as the Python model in the same order, without fused
 * multiply-adds (-ffp-contract=off). The Python model sums every inner product (feedforward
 * taps and denominator, the two rows of K2, the rows of A_R x_R) in a plain loop in index
 * order from the first product, as twodof_dot() does here, so both give the same bits on any
 * machine. That matters: A_R has its poles on the unit circle, so with y quantized (the
 * encoder makes both backends see the same counts) a rounding difference in x_R is never
 * damped out (tests/test_native_arm_preview.py compares the two to the bit).
 */
#include "preview_controller_interface.h"
#include "numerics.h"

#include <stdio.h>

#define L 4          /* internal-model order (preview.L) */
#define N_K (L + 1)  /* K2 acts on [y; x_R] */
#define N_TAPS 24    /* feedforward numerator taps (preview.N_TAPS) */
#define N_DEN 4      /* feedforward denominator coefficients (preview.N_DEN) */
#define TEXT 48

/* The r_q history holds max(N_TAPS, q + 1) samples; q <= N_TAPS - 1 by its declared range. */
#define N_HIST N_TAPS

typedef struct {
    /* the design, fixed at initialization (PreviewController.__init__) */
    double AR[L * L];        /* companion matrix of phi_R, row-major */
    double K2_A, K2_C;
    double BK[N_K], DK[N_K];
    double num[N_TAPS];      /* c_0 ... c_{N_TAPS-1} */
    double den[N_DEN];       /* d_1 ... d_N_DEN */
    int q;
    double tau;              /* sample period the design is for [s] */
    /* the state (PreviewController.get_state) */
    double r_hist[N_HIST];   /* r_q[i], r_q[i-1], ... */
    double v_hist[N_DEN];    /* v[i-1], v[i-2], ... */
    double x_R[L];
    double x_K;
} PreviewState;

/* Shift a history one place back (x[1:] = x[:-1]) and put the newest value in front. */
static void push(int n, double *x, double value)
{
    int i;
    for (i = n - 1; i > 0; i--) x[i] = x[i - 1];
    x[0] = value;
}

/*
 * math.isclose(a, b, rel_tol=rel_tol) with abs_tol = 0, as CPython computes it:
 * a == b, or |b - a| <= |rel_tol b| or |b - a| <= |rel_tol a|; never for an infinite a or b.
 */
static int isclose(double a, double b, double rel_tol)
{
    double diff;
    if (a == b) return 1;
    if (!twodof_isfinite(a) || !twodof_isfinite(b)) return 0;
    diff = b - a;
    if (diff < 0.0) diff = -diff;
    {
        double tb = rel_tol * b, ta = rel_tol * a;
        if (tb < 0.0) tb = -tb;
        if (ta < 0.0) ta = -ta;
        return diff <= tb || diff <= ta || diff <= 0.0;
    }
}

static int preview_setup(void *state, double *v, TwodofMessage *error)
{
    PreviewState *s = (PreviewState *)state;
    const double *phi = &v[VR_phi_1_];
    int i, ok = 1, q = (int)v[VR_q];
    /* PreviewGains.__post_init__: every coefficient finite, q >= 0 (the vector sizes are
       fixed here). The layer's checks of finiteness and of q's range [0, N_TAPS - 1] come
       first, so these only guard the model. */
    for (i = 0; i < L; i++) ok = ok && twodof_isfinite(phi[i]);
    ok = ok && twodof_isfinite(v[VR_K2_A]) && twodof_isfinite(v[VR_K2_C]);
    for (i = 0; i < N_K; i++)
        ok = ok && twodof_isfinite(v[VR_K2_B_1_ + i]) && twodof_isfinite(v[VR_K2_D_1_ + i]);
    for (i = 0; i < N_TAPS; i++) ok = ok && twodof_isfinite(v[VR_ff_num_1_ + i]);
    for (i = 0; i < N_DEN; i++) ok = ok && twodof_isfinite(v[VR_ff_den_1_ + i]);
    if (!ok) return twodof_fail(error, "preview-controller coefficients must be finite");
    if (q < 0) {
        snprintf(error->text, sizeof error->text, "q must be an integer >= 0, got %d", q);
        return TWODOF_FAILED;
    }
    if (q >= N_HIST) {  /* outside the declared range: the history here has N_HIST samples */
        snprintf(error->text, sizeof error->text, "q must be <= %d, got %d", N_HIST - 1, q);
        return TWODOF_FAILED;
    }

    /* A_R: ones on the superdiagonal, last row -phi_L ... -phi_1 (negated exactly) */
    for (i = 0; i < L * L; i++) s->AR[i] = 0.0;
    for (i = 0; i < L - 1; i++) s->AR[i * L + i + 1] = 1.0;
    for (i = 0; i < L; i++) s->AR[(L - 1) * L + i] = -phi[L - 1 - i];
    s->K2_A = v[VR_K2_A];
    s->K2_C = v[VR_K2_C];
    for (i = 0; i < N_K; i++) {
        s->BK[i] = v[VR_K2_B_1_ + i];
        s->DK[i] = v[VR_K2_D_1_ + i];
    }
    for (i = 0; i < N_TAPS; i++) s->num[i] = v[VR_ff_num_1_ + i];
    for (i = 0; i < N_DEN; i++) s->den[i] = v[VR_ff_den_1_ + i];
    s->q = q;
    s->tau = v[VR_tau];
    /* the histories and states start at zero (the state struct starts all zero), and so do
       u, u_fb, u_ff and e_R: their start values hold */
    for (i = 0; i < N_HIST; i++) s->r_hist[i] = 0.0;
    for (i = 0; i < N_DEN; i++) s->v_hist[i] = 0.0;
    for (i = 0; i < L; i++) s->x_R[i] = 0.0;
    s->x_K = 0.0;
    return TWODOF_OK;
}

static int preview_step(void *state, double *v, const double *u, double t, double h,
                        TwodofMessage *error)
{
    PreviewState *s = (PreviewState *)state;
    double r = u[IN_r], y = u[IN_y];
    double inputs[N_K], x_R[L], ff, u_fb, e_R;
    int i;
    (void)t;
    /* the slave's step-size check, before the model moves */
    if (!isclose(h, s->tau, 1e-9)) {
        char a[TEXT], b[TEXT];
        snprintf(error->text, sizeof error->text, "designed for tau = %s s but stepped with %s s",
                 twodof_format_real(a, sizeof a, s->tau), twodof_format_real(b, sizeof b, h));
        return TWODOF_FAILED;
    }

    /* PreviewController.step */
    push(N_HIST, s->r_hist, r);
    ff = twodof_dot(N_TAPS, s->num, s->r_hist);
    ff -= twodof_dot(N_DEN, s->den, s->v_hist);
    push(N_DEN, s->v_hist, ff);
    inputs[0] = y;
    for (i = 0; i < L; i++) inputs[i + 1] = s->x_R[i];
    u_fb = s->K2_C * s->x_K + twodof_dot(N_K, s->DK, inputs);
    s->x_K = s->K2_A * s->x_K + twodof_dot(N_K, s->BK, inputs);
    e_R = s->r_hist[s->q] - y;
    for (i = 0; i < L; i++) x_R[i] = twodof_dot(L, &s->AR[i * L], s->x_R);
    x_R[L - 1] += e_R;
    for (i = 0; i < L; i++) s->x_R[i] = x_R[i];

    v[VR_u] = u_fb + ff;
    v[VR_u_fb] = u_fb;
    v[VR_u_ff] = ff;
    v[VR_e_R] = e_R;
    return TWODOF_OK;
}

/* A restored state: the design of these parameters, finite histories and states. */
static int preview_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const PreviewState *s = (const PreviewState *)state, *f = (const PreviewState *)fresh;
    if (twodof_check_same(error, "AR", s->AR, f->AR, L * L) != TWODOF_OK
        || twodof_check_same(error, "K2_A", &s->K2_A, &f->K2_A, 1) != TWODOF_OK
        || twodof_check_same(error, "K2_C", &s->K2_C, &f->K2_C, 1) != TWODOF_OK
        || twodof_check_same(error, "BK", s->BK, f->BK, N_K) != TWODOF_OK
        || twodof_check_same(error, "DK", s->DK, f->DK, N_K) != TWODOF_OK
        || twodof_check_same(error, "num", s->num, f->num, N_TAPS) != TWODOF_OK
        || twodof_check_same(error, "den", s->den, f->den, N_DEN) != TWODOF_OK
        || twodof_check_same_int(error, "q", s->q, f->q) != TWODOF_OK
        || twodof_check_same(error, "tau", &s->tau, &f->tau, 1) != TWODOF_OK)
        return TWODOF_FAILED;
    if (twodof_check_finite(error, "r_hist", s->r_hist, N_HIST) != TWODOF_OK
        || twodof_check_finite(error, "v_hist", s->v_hist, N_DEN) != TWODOF_OK
        || twodof_check_finite(error, "x_R", s->x_R, L) != TWODOF_OK)
        return TWODOF_FAILED;
    return twodof_check_finite(error, "x_K", &s->x_K, 1);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(PreviewState), preview_setup, preview_step, preview_check, NULL
};
