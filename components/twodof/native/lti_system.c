/*
 * lti_system.c -- the sampled LTI system of every FMU `twodof export` writes: the equations of
 * twodof/models/lti_controller.py (LTIController), in the same order, bit for bit.
 *
 * At each sample, with u already clipped to its limits by the shared layer:
 *     w_j  = dead_zone(u_j, <u_j>_dead_zone)
 *     v_i  = C_i . x + D_i . w,     y_i = sat(v_i, <y_i>_min, <y_i>_max)
 *     x+_i = A_i . x + B_i . w
 *     back-calculation: x+_i += L_i . (y - v);  conditional: x+_i = x_i for a held
 *     (integrating) state while some y_i != v_i.
 * The output y is held over [t, t + T); the locals x[i] are x+. Each dot product is summed
 * in index order (twodof_dot = ordered_dot). Only a step of the period T is taken.
 *
 * The dimensions and value references come from the generated header
 * (twodof.fmu.lti_fmu.lti_defines): LTI_NX, LTI_NU, LTI_NY, LTI_AW (0 none, 1
 * back-calculation, 2 conditional), LTI_HOLD (the held states), LTI_VR_* (first value
 * reference of each block, row-major; per input 3 parameters min, max, dead zone, then per
 * output 3: min, max, resolution). No allocation: the state is LTI_NX doubles.
 */
#include <stdio.h>

#include "lti_system_interface.h"
#include "numerics.h"

#define TEXT 32
#define LTI_NX1 (LTI_NX > 0 ? LTI_NX : 1) /* C99 has no empty arrays */

typedef struct {
    double x[LTI_NX1];  /* the state x_k */
} LtiState;

static const int lti_hold[LTI_NX1] = LTI_HOLD;

/* math.isclose(a, b, rel_tol) with abs_tol = 0, as CPython computes it. */
static int isclose(double a, double b, double rel_tol)
{
    double diff, ta, tb;
    if (a == b) return 1;
    if (!twodof_isfinite(a) || !twodof_isfinite(b)) return 0;
    diff = b - a;
    if (diff < 0.0) diff = -diff;
    tb = rel_tol * b;
    ta = rel_tol * a;
    if (tb < 0.0) tb = -tb;
    if (ta < 0.0) ta = -ta;
    return diff <= tb || diff <= ta || diff <= 0.0;
}

/* w = the inputs after the dead zones */
static void dead_zones(const double *v, const double *u, double *w)
{
    int j;
    for (j = 0; j < LTI_NU; j++)
        w[j] = twodof_dead_zone(u[j], v[LTI_VR_SIGNALS + 3 * j + 2]);
}

/* out_v = C x + D w, out_y = out_v clipped to the output limits */
static void outputs(const double *v, const double *x, const double *w, double *out_v,
                    double *out_y)
{
    int i;
    for (i = 0; i < LTI_NY; i++) {
        int limits = LTI_VR_SIGNALS + 3 * LTI_NU + 3 * i;
        out_v[i] = twodof_dot(LTI_NX, &v[LTI_VR_C + LTI_NX * i], x)
                   + twodof_dot(LTI_NU, &v[LTI_VR_D + LTI_NU * i], w);
        out_y[i] = twodof_saturate(out_v[i], v[limits], v[limits + 1]);
    }
}

static void show(double *v, const LtiState *s, const double *y)
{
    int i;
    for (i = 0; i < LTI_NY; i++) v[LTI_VR_Y + i] = y[i];
    for (i = 0; i < LTI_NX; i++) v[LTI_VR_X + i] = s->x[i];
}

/* x = x0; the outputs at x0 and the inputs' start values (LTIController.__init__) */
static int lti_setup(void *state, double *v, TwodofMessage *error)
{
    LtiState *s = (LtiState *)state;
    double u[LTI_NU], w[LTI_NU], out_v[LTI_NY], out_y[LTI_NY];
    int i;
    (void)error;
    for (i = 0; i < LTI_NX; i++) s->x[i] = v[LTI_VR_X0 + i];
    for (i = 0; i < LTI_NU; i++) {
        const TwodofInput *in = &twodof_interface.inputs[i];
        u[i] = twodof_saturate(twodof_variables[in->vr].start, v[in->lower_vr],
                               v[in->upper_vr]);
    }
    dead_zones(v, u, w);
    outputs(v, s->x, w, out_v, out_y);
    show(v, s, out_y);
    return TWODOF_OK;
}

static int lti_step(void *state, double *v, const double *u, double t, double h,
                    TwodofMessage *error)
{
    LtiState *s = (LtiState *)state;
    double w[LTI_NU], out_v[LTI_NY], out_y[LTI_NY], next[LTI_NX1];
    int i;
    (void)t;
    if (!isclose(h, v[LTI_VR_T], 1e-9)) {
        char a[TEXT], b[TEXT];
        snprintf(error->text, sizeof error->text,
                 "this FMU steps only at its period T = %s s, not by %s s",
                 twodof_format_real(a, sizeof a, v[LTI_VR_T]),
                 twodof_format_real(b, sizeof b, h));
        return TWODOF_FAILED;
    }
    dead_zones(v, u, w);
    outputs(v, s->x, w, out_v, out_y);
    for (i = 0; i < LTI_NX; i++)
        next[i] = twodof_dot(LTI_NX, &v[LTI_VR_A + LTI_NX * i], s->x)
                  + twodof_dot(LTI_NU, &v[LTI_VR_B + LTI_NU * i], w);
#if LTI_AW == 1
    {
        double excess[LTI_NY];
        for (i = 0; i < LTI_NY; i++) excess[i] = out_y[i] - out_v[i];
        for (i = 0; i < LTI_NX; i++)
            next[i] = next[i] + twodof_dot(LTI_NY, &v[LTI_VR_L + LTI_NY * i], excess);
    }
#elif LTI_AW == 2
    {
        int saturated = 0;
        for (i = 0; i < LTI_NY; i++) saturated |= out_y[i] != out_v[i];
        if (saturated)
            for (i = 0; i < LTI_NX; i++)
                if (lti_hold[i]) next[i] = s->x[i];
    }
#endif
    for (i = 0; i < LTI_NX; i++) s->x[i] = next[i];
    (void)lti_hold;
    show(v, s, out_y);
    return TWODOF_OK;
}

/* A restored state: finite. */
static int lti_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const LtiState *s = (const LtiState *)state;
    (void)fresh;
    return twodof_check_finite(error, "x", s->x, LTI_NX);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(LtiState), lti_setup, lti_step, lti_check, NULL
};
