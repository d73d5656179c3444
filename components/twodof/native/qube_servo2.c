/*
 * qube_servo2.c -- Quanser QUBE-Servo 2 with disc (seed 002, Table I, eqs. 18-24): the model
 * equations of twodof/models/qube.py (QubeServo2, QubeParameters) and of the slave
 * twodof/fmu/slaves/twodof_qube_servo2.py.
 *
 * With the armature inductance neglected the motor is second order, x = [theta, omega]:
 *     theta' = omega,   omega' = -a omega + b v_m,
 *     a = k_m k_t / (J_eq R_m),   b = k_t / (J_eq R_m),   J_eq = J_m + J_h + m_d r_d^2 / 2.
 * It is linear, so the held (clipped) voltage is integrated exactly by the ZOH stepper. The
 * layer clips v_m to [v_min, v_max] and quantizes theta by encoder_counts.
 */
#include "qube_servo2_interface.h"
#include "numerics.h"

typedef struct {
    TwodofZoh plant;  /* A, B, the state [theta, omega] and the cached (Phi, Gamma) */
} QubeState;

static int qube_setup(void *state, double *v, TwodofMessage *error)
{
    QubeState *s = (QubeState *)state;
    /* eqs. (21)-(22), evaluated in the order of QubeParameters.J_d / J_eq / pole / gain */
    double J_d = 0.5 * v[VR_m_d] * (v[VR_r_d] * v[VR_r_d]);
    double J_eq = v[VR_J_m] + v[VR_J_h] + J_d;
    double pole = v[VR_k_m] * v[VR_k_t] / (J_eq * v[VR_R_m]);
    double gain = v[VR_k_t] / (J_eq * v[VR_R_m]);
    const double A[4] = {0.0, 1.0, 0.0, -pole};
    const double B[2] = {0.0, gain};
    int status = twodof_zoh_init(&s->plant, 2, 1, A, B, NULL);  /* at rest */
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    v[VR_J_eq] = J_eq;
    v[VR_theta] = s->plant.x[0];
    v[VR_omega] = s->plant.x[1];
    return TWODOF_OK;
}

static int qube_step(void *state, double *v, const double *u, double t, double h,
                     TwodofMessage *error)
{
    QubeState *s = (QubeState *)state;
    int status = twodof_zoh_step(&s->plant, &u[IN_v_m], h);
    (void)t;
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    v[VR_theta] = s->plant.x[0];
    v[VR_omega] = s->plant.x[1];
    return TWODOF_OK;
}

/* A restored state: the plant of these parameters, a finite [theta, omega]. */
static int qube_check(const void *state, const void *fresh, TwodofMessage *error)
{
    return twodof_zoh_check(&((const QubeState *)state)->plant,
                            &((const QubeState *)fresh)->plant, "plant", error);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(QubeState), qube_setup, qube_step, qube_check, NULL
};
