/*
 * cnf_controller.c -- discrete reduced-order 2DOF composite nonlinear feedback law (seed 002,
 * eqs. 10-17, 31, the feedforward applied once): the equations of twodof/models/cnf.py
 * (CNFGains, CNFController) and of the slave twodof/fmu/slaves/twodof_cnf_controller.py.
 *
 *     x_hat = [y, x_v + L_R y]                            estimate of [theta, omega]
 *     r_f   = G_f(s) r,  G_f(s) = (T_z s + 1)/(T_p s + 1)  filtered reference
 *     rho   = -beta exp(-alpha alpha_0 |r - y|),  alpha_0 = 1/|r - y| at each new command
 *     u     = -K x_hat + R_s r_f + rho K_n (x_hat - R_d r_f) = u_x + u_ff + u_n
 *     x_v'  = F x_v + G sat(u) + H y                          reduced-order observer
 *
 * The sample period T is the communication step h. The observer is advanced from t_{k-1} to
 * t_k when y_k arrives: sat(u_{k-1}) held over the period (zero-order hold) and y ramping
 * linearly from y_{k-1} to y_k (first-order hold):
 *     x_v,k = phi x_v,k-1 + gamma0 (G sat(u_{k-1}) + H y_{k-1}) + gamma1 H (y_k - y_{k-1})/T,
 *     phi = e^{F T},  gamma0 = int_0^T e^{F s} ds = (e^{F T} - 1)/F,
 *     gamma1 = int_0^T e^{F (T - s)} s ds = (e^{F T} - 1 - F T)/F^2.
 * The set-point filter state is advanced by the exact ZOH of its pole, a_f = e^{-T/T_p}.
 *
 * Every expression is evaluated in the order Python evaluates it (left to right, the same
 * parenthesization), with exp/expm1 of the same C library Python's math module calls, so on
 * one platform both backends give the same bits. The model state starts all zero; alpha0 = 1
 * is set by setup (CNFController.__init__).
 */
#include "cnf_controller_interface.h"

#include <math.h>
#include <stdio.h>

#include "numerics.h"

typedef struct {
    double x_v;        /* observer state, omega_hat = x_v + L_R y [rad/s] */
    double x_f;        /* set-point filter state [rad] */
    double u_applied;  /* sat(u) of the previous sample, held over the period [V] */
    double y_prev;     /* y of the previous sample [rad] */
    double r_prev;     /* r of the previous sample [rad] */
    double T_prev;     /* period that started at the previous sample [s] */
    double alpha0;     /* 1/|r - y| at the last new step command [1/rad] */
    int started;       /* 0 until the first sample */
} CnfState;

/* The coefficients as CNFGains reads them (field order = the order of its checks). */
enum { K1, K2, RS, KN1, KN2, RD1, RD2, BETA, ALPHA, L_R, F, G, H, TZ, TP, U_MIN, U_MAX, N_GAINS };

static const char *const GAIN_FIELDS[N_GAINS] = {
    "K1", "K2", "Rs", "Kn1", "Kn2", "Rd1", "Rd2", "beta", "alpha", "L_R", "F", "G", "H", "Tz",
    "Tp", "u_min", "u_max"
};

static void read_gains(const double *v, double *g)
{
    g[K1] = v[VR_K_1_];
    g[K2] = v[VR_K_2_];
    g[RS] = v[VR_Rs];
    g[KN1] = v[VR_Kn_1_];
    g[KN2] = v[VR_Kn_2_];
    g[RD1] = v[VR_Rd_1_];
    g[RD2] = v[VR_Rd_2_];
    g[BETA] = v[VR_beta];
    g[ALPHA] = v[VR_alpha];
    g[L_R] = v[VR_L_R];
    g[F] = v[VR_observer_F];
    g[G] = v[VR_observer_G];
    g[H] = v[VR_observer_H];
    g[TZ] = v[VR_filter_Tz];
    g[TP] = v[VR_filter_Tp];
    g[U_MIN] = v[VR_u_min];
    g[U_MAX] = v[VR_u_max];
}

/*
 * CNFGains.__post_init__, in its order and with its messages. The layer has already checked
 * finiteness and the declared ranges (F <= -1e-12, T_p >= 1e-12, T_z, beta, alpha >= 0), so
 * of these only inverted actuator limits can fail in practice; the others are kept so the
 * component says what the Python model says for any values it is given.
 */
static int check_gains(const double *g, TwodofMessage *error)
{
    char a[32], b[32];
    int i;
    for (i = 0; i < N_GAINS; i++) {
        if (twodof_isnan(g[i]) || (!twodof_isfinite(g[i]) && i != U_MIN && i != U_MAX)) {
            snprintf(error->text, sizeof error->text, "CNF coefficient %s must be finite, got %s",
                     GAIN_FIELDS[i], twodof_format_real(a, sizeof a, g[i]));
            return TWODOF_FAILED;
        }
    }
    if (!(g[F] < 0.0)) {
        snprintf(error->text, sizeof error->text,
                 "observer coefficient F = %s must be < 0 (stable observer)",
                 twodof_format_real(a, sizeof a, g[F]));
        return TWODOF_FAILED;
    }
    if (!(g[TP] > 0.0) || g[TZ] < 0.0) {
        snprintf(error->text, sizeof error->text,
                 "set-point filter needs Tp > 0 and Tz >= 0, got Tz = %s, Tp = %s",
                 twodof_format_real(a, sizeof a, g[TZ]), twodof_format_real(b, sizeof b, g[TP]));
        return TWODOF_FAILED;
    }
    if (g[BETA] < 0.0 || g[ALPHA] < 0.0) {
        snprintf(error->text, sizeof error->text, "beta and alpha must be >= 0, got %s, %s",
                 twodof_format_real(a, sizeof a, g[BETA]),
                 twodof_format_real(b, sizeof b, g[ALPHA]));
        return TWODOF_FAILED;
    }
    /* saturation.check_limits(u_min, u_max, "u"); NaN is caught above already */
    if (g[U_MIN] > g[U_MAX]) {
        snprintf(error->text, sizeof error->text,
                 "limits of u are inverted: u_min = %s > u_max = %s",
                 twodof_format_real(a, sizeof a, g[U_MIN]),
                 twodof_format_real(b, sizeof b, g[U_MAX]));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

static int cnf_setup(void *state, double *v, TwodofMessage *error)
{
    CnfState *s = (CnfState *)state;
    double g[N_GAINS];
    read_gains(v, g);
    if (check_gains(g, error) != TWODOF_OK) return TWODOF_FAILED;
    /* CNFController.__init__; the outputs and locals keep their start values (the slave has
     * no initial_values), which the layer has put into v */
    s->x_v = 0.0;
    s->x_f = 0.0;
    s->u_applied = 0.0;
    s->y_prev = 0.0;
    s->r_prev = 0.0;
    s->T_prev = 0.0;
    s->alpha0 = 1.0;
    s->started = 0;
    return TWODOF_OK;
}

/*
 * CNFController.coefficients(T): phi, gamma0, gamma1 of the observer and the filter pole a_f.
 * gamma1 = (e^x - 1 - x)/F^2 with x = F T cancels for small |x|: expm1(x) - x ~ x^2/2 keeps
 * a relative error of about 2 eps/|x|, so below |x| = 1e-5 the series T^2 (1/2 + x/6) is used,
 * whose truncation error (about x^2/12 relative) is below 1e-11 there. The branch and both
 * formulas are Python's, so both backends switch at the same T. (Python caches the four
 * numbers per T; here they are recomputed each step, which gives the same bits.)
 */
static void coefficients(double Fc, double Tp, double T, double *phi, double *gamma0,
                         double *gamma1, double *a_f)
{
    double ft = Fc * T;
    *phi = exp(ft);
    *gamma0 = expm1(ft) / Fc;
    if (fabs(ft) < 1e-5)
        *gamma1 = T * T * (0.5 + ft / 6.0);
    else
        *gamma1 = (expm1(ft) - ft) / (Fc * Fc);
    *a_f = exp(-T / Tp);
}

static int cnf_step(void *state, double *v, const double *u, double t, double h,
                    TwodofMessage *error)
{
    CnfState *s = (CnfState *)state;
    double g[N_GAINS];
    double r = u[IN_r], y = u[IN_y];
    double ratio, r_f, omega_hat, rho, dx1, dx2, u_x, u_ff, u_n, out;
    (void)t;
    (void)error;
    read_gains(v, g);
    if (s->started) {
        double phi, gamma0, gamma1, a_f, slope;
        coefficients(g[F], g[TP], s->T_prev, &phi, &gamma0, &gamma1, &a_f);
        slope = (y - s->y_prev) / s->T_prev;
        /* Python: phi*x_v + gamma0*(G*u + H*y_prev) + gamma1*H*slope, left to right */
        s->x_v = phi * s->x_v + gamma0 * (g[G] * s->u_applied + g[H] * s->y_prev)
                 + gamma1 * g[H] * slope;
        s->x_f = a_f * s->x_f + (1.0 - a_f) * s->r_prev;
    } else {
        /* at rest, wherever it is: zero speed estimate */
        s->x_v = -g[L_R] * y;
    }
    if (!s->started || r != s->r_prev) {
        /* a new step command: normalize the error so that rho starts at -beta e^{-alpha} */
        double e = fabs(r - y);
        s->alpha0 = e > 0.0 ? 1.0 / e : 1.0;
    }
    ratio = g[TZ] / g[TP];
    r_f = ratio * r + (1.0 - ratio) * s->x_f;
    omega_hat = s->x_v + g[L_R] * y;
    /* -beta * exp(-alpha * alpha0 * |r - y|): (-beta) and (-alpha) first, as Python's unary
     * minus binds tighter than *; negation is exact, so only the product order matters */
    rho = -g[BETA] * exp(-g[ALPHA] * s->alpha0 * fabs(r - y));
    dx1 = y - g[RD1] * r_f;
    dx2 = omega_hat - g[RD2] * r_f;
    u_x = -(g[K1] * y + g[K2] * omega_hat);
    u_ff = g[RS] * r_f;
    u_n = rho * (g[KN1] * dx1 + g[KN2] * dx2);
    out = u_x + u_ff + u_n;
    s->u_applied = twodof_saturate(out, g[U_MIN], g[U_MAX]);
    s->y_prev = y;
    s->r_prev = r;
    s->T_prev = h;
    s->started = 1;
    v[VR_u] = out;
    v[VR_omega_hat] = omega_hat;
    v[VR_r_f] = r_f;
    v[VR_rho] = rho;
    v[VR_alpha0] = s->alpha0;
    v[VR_u_x] = u_x;
    v[VR_u_ff] = u_ff;
    v[VR_u_n] = u_n;
    return TWODOF_OK;
}

/* A restored state: finite observer, filter and memories; after a sample a period > 0. */
static int cnf_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const CnfState *s = (const CnfState *)state;
    const double memories[7] = {s->x_v, s->x_f, s->u_applied, s->y_prev, s->r_prev, s->T_prev,
                                s->alpha0};
    static const char *const names[7] = {"x_v", "x_f", "u_applied", "y_prev", "r_prev",
                                         "T_prev", "alpha0"};
    char value[32];
    int i;
    (void)fresh;
    for (i = 0; i < 7; i++)
        if (twodof_check_finite(error, names[i], &memories[i], 1) != TWODOF_OK)
            return TWODOF_FAILED;
    if (twodof_check_flag(error, "started", s->started) != TWODOF_OK) return TWODOF_FAILED;
    if (s->started && !(s->T_prev > 0.0)) {
        snprintf(error->text, sizeof error->text, "model state T_prev = %s is not a period",
                 twodof_format_real(value, sizeof value, s->T_prev));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(CnfState), cnf_setup, cnf_step, cnf_check, NULL
};
