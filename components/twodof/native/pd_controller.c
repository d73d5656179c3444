/*
 * pd_controller.c -- discrete set-point-weighted PD controller (seed 002, eqs. 33-34): the
 * equations of twodof/models/pd.py (PDController) and of the slave
 * twodof/fmu/slaves/twodof_pd_controller.py.
 *
 *     u_k = Kp (b r_k - y_k) + Kd v_k,
 *     v_k = alpha v_{k-1} + beta (e_k - e_{k-1}),   e = c r - y,
 *     alpha = (2 - omega_f T) / (2 + omega_f T),   beta = 2 omega_f / (2 + omega_f T),
 * the filtered derivative s omega_f / (s + omega_f) discretized by Tustin at the sample
 * period T, which is the communication step h. The loop is at rest before the first sample:
 * the first step sets e_{k-1} = e_k (no derivative kick).
 */
#include "pd_controller_interface.h"

typedef struct {
    double e_prev;   /* derivative-channel error of the previous sample [rad] */
    double v_prev;   /* filtered derivative of the previous sample [rad/s] */
    int started;     /* 0 until the first sample */
} PdState;

static int pd_setup(void *state, double *v, TwodofMessage *error)
{
    /* u and ydot_f keep their start values until the first sample; nothing to build */
    (void)state;
    (void)v;
    (void)error;
    return TWODOF_OK;
}

static int pd_step(void *state, double *v, const double *u, double t, double h,
                   TwodofMessage *error)
{
    PdState *s = (PdState *)state;
    double w = v[VR_omega_f];
    double r = u[IN_r], y = u[IN_y];
    double e = v[VR_c] * r - y;
    double alpha, beta, d;
    (void)t;
    (void)error;
    if (!s->started) {
        s->e_prev = e;
        s->started = 1;
    }
    alpha = (2.0 - w * h) / (2.0 + w * h);
    beta = 2.0 * w / (2.0 + w * h);
    d = alpha * s->v_prev + beta * (e - s->e_prev);
    s->e_prev = e;
    s->v_prev = d;
    v[VR_u] = v[VR_Kp] * (v[VR_b] * r - y) + v[VR_Kd] * d;
    v[VR_ydot_f] = d;
    return TWODOF_OK;
}

/* A restored state: finite memories of the last sample, started 0 or 1. */
static int pd_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const PdState *s = (const PdState *)state;
    (void)fresh;
    if (twodof_check_finite(error, "e_prev", &s->e_prev, 1) != TWODOF_OK
        || twodof_check_finite(error, "v_prev", &s->v_prev, 1) != TWODOF_OK)
        return TWODOF_FAILED;
    return twodof_check_flag(error, "started", s->started);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(PdState), pd_setup, pd_step, pd_check, NULL
};
