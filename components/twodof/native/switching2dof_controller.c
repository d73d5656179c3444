/*
 * switching2dof_controller.c -- the sampled switching 2DOF speed controller of seed 000
 * (Figs. 5-7): the equations of twodof/models/switching.py (SwitchingGains,
 * Switching2DOFController) and of the slave twodof/fmu/slaves/twodof_switching2dof_controller.py.
 *
 * K the internal controller, C = C_P + C_I / s the external PI controller,
 * psi = omega_psi / (s + omega_psi), P_n = Kt_n / (J_n s + B_n) the nominal model:
 *     sdof                    u = K (r - y)
 *     double_loop             u_ref = C (r - y)
 *     reference_feedforward   u_ref = C (r - y_ref)
 *     dynamic_switching       u_ref = C (r - y_ref - psi (y - y_ref))
 *     (the three TDOF)        y_ref = P_n u_ref,   u = u_ref + K (y_ref - y)
 * K, C and psi are discretized by Tustin at the sample period T = h (filters.c); P_n exactly
 * for its held input (zero-order hold), so y_ref at t_k is the nominal response to u_ref held
 * up to t_k and C and P_n form no algebraic loop. One sample per fmi2DoStep: the inputs are
 * sampled at t and u_k is held over [t, t + h).
 *
 * Floating point: the law is evaluated in the order of Switching2DOFController.update; the
 * Tustin filters reproduce numpy's products to the bit (filters.c); P_n's scalar ZOH is the
 * closed form of _NominalModel with libm's exp and expm1, as Python's math module uses them.
 */
#include "switching2dof_controller_interface.h"

#include <math.h>
#include <stdio.h>

#include "filters.h"
#include "numerics.h"

#define K_LENGTH 5  /* switching.K_LENGTH: coefficients of each K parameter vector */

typedef struct {
    int structure;      /* 0 sdof, 1 double_loop, 2 reference_feedforward, 3 switching */
    TwodofTustin K, C, psi;
    /* the nominal model P_n = Kt/(J s + B) (switching._NominalModel): its output y_ref, its
     * coefficients and the step they were computed for */
    double pn_Kt, pn_J, pn_B, pn_y, pn_T, pn_phi, pn_gamma;
    int pn_have;
    double u, u_ref, y_ref, u_fb, e;  /* the last values (Switching2DOFController attributes) */
} SwitchingState;

/* "(a, b, c)": a tuple of floats as Python prints it (for the finiteness message). */
static void format_tuple(char *buf, size_t size, int n, const double *x)
{
    char value[32];
    size_t k = 0;
    int i;
    buf[k++] = '(';
    for (i = 0; i < n && k < size; i++) {
        k += (size_t)snprintf(buf + k, size - k, "%s%s", i ? ", " : "",
                              twodof_format_real(value, sizeof value, x[i]));
    }
    if (k + 2 <= size) {
        buf[k++] = ')';
        buf[k] = '\0';
    } else {
        buf[size - 1] = '\0';
    }
}

/*
 * SwitchingGains.__post_init__. Non-finite values and the omega_psi and structure checks are
 * caught earlier by the layer's range checks (kept for a faithful model); Kt_n = 0 is the one
 * failure an FMU user can reach.
 */
static int check_gains(const double *num, const double *den, const double *scalars,
                       int structure, TwodofMessage *error)
{
    static const char *const names[6] = {"C_P", "C_I", "Kt_n", "J_n", "B_n", "omega_psi"};
    char text[TWODOF_MESSAGE_SIZE], value[256];
    int i;
    const double *vectors[2];
    vectors[0] = num;
    vectors[1] = den;
    for (i = 0; i < 2; i++) {
        int j;
        for (j = 0; j < K_LENGTH; j++) {
            if (!twodof_isfinite(vectors[i][j])) {
                format_tuple(value, sizeof value, K_LENGTH, vectors[i]);
                snprintf(text, sizeof text, "switching-controller %s must be finite, got %s",
                         i ? "K_den" : "K_num", value);
                return twodof_fail(error, text);
            }
        }
    }
    for (i = 0; i < 6; i++) {
        if (!twodof_isfinite(scalars[i])) {
            snprintf(text, sizeof text, "switching-controller %s must be finite, got %s",
                     names[i], twodof_format_real(value, sizeof value, scalars[i]));
            return twodof_fail(error, text);
        }
    }
    /* scalars: C_P, C_I, Kt_n, J_n, B_n, omega_psi */
    if (scalars[3] <= 0.0 || scalars[2] == 0.0 || scalars[4] < 0.0)
        return twodof_fail(error, "nominal model needs J_n > 0, Kt_n != 0 and B_n >= 0");
    if (scalars[5] <= 0.0) {
        snprintf(text, sizeof text, "omega_psi must be > 0, got %s",
                 twodof_format_real(value, sizeof value, scalars[5]));
        return twodof_fail(error, text);
    }
    if (structure < 0 || structure > 3) {
        snprintf(text, sizeof text, "structure must be one of {'sdof': 0, 'double_loop': 1, "
                 "'reference_feedforward': 2, 'dynamic_switching': 3}, got %d", structure);
        return twodof_fail(error, text);
    }
    return TWODOF_OK;
}

static int switching_setup(void *state, double *v, TwodofMessage *error)
{
    SwitchingState *s = (SwitchingState *)state;
    static const int num_vr[K_LENGTH] = {VR_K_num_1_, VR_K_num_2_, VR_K_num_3_, VR_K_num_4_,
                                         VR_K_num_5_};
    static const int den_vr[K_LENGTH] = {VR_K_den_1_, VR_K_den_2_, VR_K_den_3_, VR_K_den_4_,
                                         VR_K_den_5_};
    double num[K_LENGTH], den[K_LENGTH], scalars[6], c_num[2], c_den[2], p_num[1], p_den[2];
    int i, structure = (int)v[VR_structure];
    for (i = 0; i < K_LENGTH; i++) {
        num[i] = v[num_vr[i]];
        den[i] = v[den_vr[i]];
    }
    scalars[0] = v[VR_C_P];
    scalars[1] = v[VR_C_I];
    scalars[2] = v[VR_Kt_n];
    scalars[3] = v[VR_J_n];
    scalars[4] = v[VR_B_n];
    scalars[5] = v[VR_omega_psi];
    if (check_gains(num, den, scalars, structure, error) != TWODOF_OK) return TWODOF_FAILED;
    s->structure = structure;

    /* Switching2DOFController.__init__, in its order: K, C, psi, then P_n */
    if (twodof_tustin_init(&s->K, "K", K_LENGTH, num, K_LENGTH, den, error) != TWODOF_OK)
        return TWODOF_FAILED;
    c_num[0] = v[VR_C_P];
    c_num[1] = v[VR_C_I];
    c_den[0] = 1.0;
    c_den[1] = 0.0;
    if (twodof_tustin_init(&s->C, "C", 2, c_num, 2, c_den, error) != TWODOF_OK)
        return TWODOF_FAILED;
    p_num[0] = v[VR_omega_psi];
    p_den[0] = 1.0;
    p_den[1] = v[VR_omega_psi];
    if (twodof_tustin_init(&s->psi, "psi", 1, p_num, 2, p_den, error) != TWODOF_OK)
        return TWODOF_FAILED;

    /* P_n starts at rest (y_ref = 0); its coefficients are computed at the first sample */
    s->pn_Kt = v[VR_Kt_n];
    s->pn_J = v[VR_J_n];
    s->pn_B = v[VR_B_n];
    /* u, u_ref, y_ref, u_fb and e keep their start values (0) until the first sample */
    return TWODOF_OK;
}

/*
 * _NominalModel.step: y = phi y + gamma u with phi = exp(a T), a = -B/J, and
 * gamma = (expm1(a T)/a, or T for a = 0) * Kt / J, evaluated left to right as in Python.
 */
static void nominal_coefficients(const SwitchingState *s, double T, double *phi,
                                 double *gamma)
{
    double a = -s->pn_B / s->pn_J;
    *phi = exp(a * T);
    *gamma = (a != 0.0 ? expm1(a * T) / a : T) * s->pn_Kt / s->pn_J;
}

static void nominal_step(SwitchingState *s, double u, double T)
{
    if (!s->pn_have || s->pn_T != T) {
        nominal_coefficients(s, T, &s->pn_phi, &s->pn_gamma);
        s->pn_T = T;
        s->pn_have = 1;
    }
    s->pn_y = s->pn_phi * s->pn_y + s->pn_gamma * u;
}

static int switching_step(void *state, double *v, const double *u, double t, double h,
                          TwodofMessage *error)
{
    SwitchingState *s = (SwitchingState *)state;
    double r = u[IN_r], y = u[IN_y];
    (void)t;
    if (s->structure == 0) {
        /* sdof: u = K (r - y); u_ref and y_ref stay 0 */
        double e = r - y, u_fb;
        if (twodof_tustin_update(&s->K, e, h, &u_fb, error) != TWODOF_OK) return TWODOF_FAILED;
        s->e = e;
        s->u_fb = u_fb;
        s->u = u_fb;
    } else {
        double y_ref = s->pn_y, e, u_ref, u_fb;
        if (s->structure == 1) {
            e = r - y;
        } else if (s->structure == 2) {
            e = r - y_ref;
        } else {
            /* r - y_ref - psi(y - y_ref), left to right: (r - y_ref) - psi */
            double filtered;
            if (twodof_tustin_update(&s->psi, y - y_ref, h, &filtered, error) != TWODOF_OK)
                return TWODOF_FAILED;
            e = r - y_ref - filtered;
        }
        if (twodof_tustin_update(&s->C, e, h, &u_ref, error) != TWODOF_OK
            || twodof_tustin_update(&s->K, y_ref - y, h, &u_fb, error) != TWODOF_OK)
            return TWODOF_FAILED;
        s->u_fb = u_fb;
        nominal_step(s, u_ref, h);  /* y_ref of the next sample */
        s->e = e;
        s->u_ref = u_ref;
        s->y_ref = y_ref;
        s->u = u_ref + u_fb;
    }
    v[VR_u] = s->u;
    v[VR_u_ref] = s->u_ref;
    v[VR_y_ref] = s->y_ref;
    v[VR_u_fb] = s->u_fb;
    v[VR_e] = s->e;
    return TWODOF_OK;
}

/* A restored state: structure, filters and nominal model of these parameters, the nominal
 * coefficients those of their step, finite states and last values. */
static int switching_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const SwitchingState *s = (const SwitchingState *)state;
    const SwitchingState *f = (const SwitchingState *)fresh;
    const double last[6] = {s->pn_y, s->u, s->u_ref, s->y_ref, s->u_fb, s->e};
    static const char *const names[6] = {"pn_y", "u", "u_ref", "y_ref", "u_fb", "e"};
    int i;
    if (twodof_check_same_int(error, "structure", s->structure, f->structure) != TWODOF_OK
        || twodof_tustin_check(&s->K, &f->K, error) != TWODOF_OK
        || twodof_tustin_check(&s->C, &f->C, error) != TWODOF_OK
        || twodof_tustin_check(&s->psi, &f->psi, error) != TWODOF_OK
        || twodof_check_same(error, "pn_Kt", &s->pn_Kt, &f->pn_Kt, 1) != TWODOF_OK
        || twodof_check_same(error, "pn_J", &s->pn_J, &f->pn_J, 1) != TWODOF_OK
        || twodof_check_same(error, "pn_B", &s->pn_B, &f->pn_B, 1) != TWODOF_OK
        || twodof_check_flag(error, "pn_have", s->pn_have) != TWODOF_OK)
        return TWODOF_FAILED;
    if (s->pn_have) {
        double phi, gamma;
        char value[32];
        if (!(twodof_isfinite(s->pn_T) && s->pn_T > 0.0)) {
            snprintf(error->text, sizeof error->text, "model state pn_T = %s is not a step",
                     twodof_format_real(value, sizeof value, s->pn_T));
            return TWODOF_FAILED;
        }
        nominal_coefficients(s, s->pn_T, &phi, &gamma);
        if (twodof_check_same(error, "pn_phi", &s->pn_phi, &phi, 1) != TWODOF_OK
            || twodof_check_same(error, "pn_gamma", &s->pn_gamma, &gamma, 1) != TWODOF_OK)
            return TWODOF_FAILED;
    }
    for (i = 0; i < 6; i++)
        if (twodof_check_finite(error, names[i], &last[i], 1) != TWODOF_OK) return TWODOF_FAILED;
    return TWODOF_OK;
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(SwitchingState), switching_setup, switching_step, switching_check,
    NULL
};
