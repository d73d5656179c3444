/*
 * belt_servo_plant.c -- belt-driven servomechanism (seed 000, Chen & Tsai): the model equations of
 * twodof/models/belt.py (BeltParameters, BeltServoPlant, belt_from_code) and of the slave
 * twodof/fmu/slaves/twodof_belt_servo_plant.py.
 *
 * The drive is current controlled (torque K_t i); the load torque d acts on the load:
 *   rigid (belt 0), x = [theta, omega]:
 *       theta' = omega,   J omega' = K_t i - B omega - d,   J = J_m + J_l, B = B_m + B_l;
 *   two-mass (belt 1 tight, 2 loose, 3 custom), x = [theta_m, omega_m, theta_l, omega_l]:
 *       J_m omega_m' = K_t i - B_m omega_m - k (theta_m - theta_l) - c (omega_m - omega_l)
 *       J_l omega_l' =       - B_l omega_l + k (theta_m - theta_l) + c (omega_m - omega_l) - d.
 * Linear, so the held inputs [i, d] are integrated exactly by the ZOH stepper. The layer clips
 * i to [i_min, i_max] and quantizes theta by encoder_counts; the speed output omega is the
 * difference of the quantized angles over the step (the exact speed when encoder_counts = 0).
 *
 * Floating point: A and B are formed with the operations of BeltParameters.state_space(), in
 * its order. Phi and Gamma come from numerics.c (the exponential of the augmented matrix)
 * and the step Phi x + Gamma u is summed in index order: the twins of
 * twodof/models/linear.py, which uses no BLAS either. That matters here, because the
 * rigid-body mode integrates the angle and would carry any rounding difference along; both
 * backends give the same bits (tests/test_native_belt_switching.py, tests/test_backends.py).
 */
#include "belt_servo_plant_interface.h"

#include <stdio.h>

#include "numerics.h"

/* Stiffness of the tight and loose belts [N.m/rad] and their damping [N.m.s/rad]
 * (belt._TIGHT_STIFFNESS, _LOOSE_STIFFNESS, _BELT_DAMPING). */
#define TIGHT_STIFFNESS 454.0
#define LOOSE_STIFFNESS 163.0
#define BELT_DAMPING 0.22

typedef struct {
    int rigid;          /* 1: the one-mass model (belt 0) */
    double resolution;  /* encoder step [rad] (2 pi / encoder_counts), 0: exact */
    TwodofZoh plant;    /* A, B, the state and the cached (Phi, Gamma) */
} BeltState;

/* BeltParameters.__post_init__: every field finite (k_belt may be inf) and >= 0; K_t, J_m,
 * J_l and k_belt > 0. The layer's range checks make these unreachable from the FMU; they
 * are kept so that the model fails as the Python one would. */
static int check_parameters(const double *p, TwodofMessage *error)
{
    static const char *const names[7] = {"K_t", "J_m", "J_l", "B_m", "B_l", "k_belt",
                                         "c_belt"};
    static const int positive[4] = {0, 1, 2, 5};   /* K_t, J_m, J_l, k_belt */
    char text[TWODOF_MESSAGE_SIZE], value[32];
    int i;
    for (i = 0; i < 7; i++) {
        double x = p[i];
        if (twodof_isnan(x) || x < 0.0 || (!twodof_isfinite(x) && i != 5)) {
            snprintf(text, sizeof text, "belt parameter %s must be finite and >= 0, got %s",
                     names[i], twodof_format_real(value, sizeof value, x));
            return twodof_fail(error, text);
        }
    }
    for (i = 0; i < 4; i++) {
        int j = positive[i];
        if (p[j] <= 0.0) {
            snprintf(text, sizeof text, "belt parameter %s must be > 0, got %s", names[j],
                     twodof_format_real(value, sizeof value, p[j]));
            return twodof_fail(error, text);
        }
    }
    return TWODOF_OK;
}

static int belt_setup(void *state, double *v, TwodofMessage *error)
{
    BeltState *s = (BeltState *)state;
    char text[TWODOF_MESSAGE_SIZE];
    double A[16], B[8], p[7];
    int n, status, code = (int)v[VR_belt];
    double K_t = v[VR_K_t], J_m = v[VR_J_m], J_l = v[VR_J_l], B_m = v[VR_B_m], B_l = v[VR_B_l];
    double k, c;

    /* belt_from_code: 0 nominal (rigid), 1 tight, 2 loose with the default damping; 3 custom
     * with the FMU's k_belt and c_belt */
    switch (code) {
    case 0: k = INFINITY; break;  /* the rigid limit k -> inf (math.h constant only) */
    case 1: k = TIGHT_STIFFNESS; break;
    case 2: k = LOOSE_STIFFNESS; break;
    case 3: k = v[VR_k_belt]; break;
    default:
        snprintf(text, sizeof text, "belt must be one of {'nominal': 0, 'tight': 1, "
                 "'loose': 2, 'custom': 3}, got %d", code);
        return twodof_fail(error, text);
    }
    c = code == 3 ? v[VR_c_belt] : BELT_DAMPING;
    p[0] = K_t; p[1] = J_m; p[2] = J_l; p[3] = B_m; p[4] = B_l; p[5] = k; p[6] = c;
    if (check_parameters(p, error) != TWODOF_OK) return TWODOF_FAILED;
    s->rigid = !twodof_isfinite(k);  /* BeltParameters.rigid: math.isinf(k_belt) */

    /* BeltParameters.state_space(), element by element in the same operations */
    if (s->rigid) {
        double J = J_m + J_l, Bv = B_m + B_l;
        n = 2;
        A[0] = 0.0; A[1] = 1.0;
        A[2] = 0.0; A[3] = -Bv / J;
        B[0] = 0.0; B[1] = 0.0;
        B[2] = K_t / J; B[3] = -1.0 / J;
    } else {
        n = 4;
        A[0] = 0.0;      A[1] = 1.0;                  A[2] = 0.0;       A[3] = 0.0;
        A[4] = -k / J_m; A[5] = -(B_m + c) / J_m;     A[6] = k / J_m;   A[7] = c / J_m;
        A[8] = 0.0;      A[9] = 0.0;                  A[10] = 0.0;      A[11] = 1.0;
        A[12] = k / J_l; A[13] = c / J_l;             A[14] = -k / J_l; A[15] = -(B_l + c) / J_l;
        B[0] = 0.0;       B[1] = 0.0;
        B[2] = K_t / J_m; B[3] = 0.0;
        B[4] = 0.0;       B[5] = 0.0;
        B[6] = 0.0;       B[7] = -1.0 / J_l;
    }
    status = twodof_zoh_init(&s->plant, n, 2, A, B, NULL);  /* at rest */
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));

    /* the slave's resolution of theta: counts_resolution(encoder_counts) = 2 pi / counts
     * (the layer has checked it already and quantizes theta with the same number) */
    if (twodof_counts_resolution(v[VR_encoder_counts], TWODOF_TWO_PI, &s->resolution) != 0) {
        char value[32];
        snprintf(text, sizeof text, "counts must be a finite number >= 0, got %s",
                 twodof_format_real(value, sizeof value, v[VR_encoder_counts]));
        return twodof_fail(error, text);
    }

    v[VR_theta] = s->plant.x[0];
    v[VR_omega] = s->plant.x[1];
    v[VR_omega_exact] = s->plant.x[1];
    v[VR_omega_load] = s->plant.x[s->rigid ? 1 : 3];
    return TWODOF_OK;
}

static int belt_step(void *state, double *v, const double *u, double t, double h,
                     TwodofMessage *error)
{
    BeltState *s = (BeltState *)state;
    double input[2], before, after, speed;
    int status;
    (void)t;
    before = s->plant.x[0];
    input[0] = u[IN_i];
    input[1] = u[IN_tau_load];
    status = twodof_zoh_step(&s->plant, input, h);
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    after = s->plant.x[0];
    if (s->resolution != 0.0) {
        /* (quantize(after) - quantize(before)) / h: the encoder's count difference over the
         * step, quantize(after) first (it is the one that can fail: before was quantized
         * at the end of the previous step) */
        double q_after, q_before;
        status = twodof_quantize(after, s->resolution, &q_after);
        if (status == TWODOF_NUM_OK) status = twodof_quantize(before, s->resolution, &q_before);
        if (status != TWODOF_NUM_OK)
            return twodof_fail(error, twodof_numerics_message(status));
        speed = (q_after - q_before) / h;
    } else {
        speed = s->plant.x[1];
    }
    v[VR_theta] = after;     /* exact: the layer quantizes it */
    v[VR_omega] = speed;
    v[VR_omega_exact] = s->plant.x[1];
    v[VR_omega_load] = s->plant.x[s->rigid ? 1 : 3];
    return TWODOF_OK;
}

/* A restored state: the belt variant, encoder and plant of these parameters. */
static int belt_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const BeltState *s = (const BeltState *)state, *f = (const BeltState *)fresh;
    if (twodof_check_same_int(error, "rigid", s->rigid, f->rigid) != TWODOF_OK
        || twodof_check_same(error, "resolution", &s->resolution, &f->resolution, 1)
               != TWODOF_OK)
        return TWODOF_FAILED;
    return twodof_zoh_check(&s->plant, &f->plant, "plant", error);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(BeltState), belt_setup, belt_step, belt_check, NULL
};
