/*
 * arm_robot_plant.c -- arm robot with a proportional position minor loop (seed 001, She, Xin &
 * Ohyama, eq. 36): the model equations of twodof/models/arm.py (ArmParameters, ArmRobotPlant,
 * encoder_resolution) and of the slave twodof/fmu/slaves/twodof_arm_robot_plant.py.
 *
 * From the voltage command u [V] to the arm angle y [rad], x = [y, y']:
 *     x' = [[0, 1], [-beta, -alpha]] x + [0, beta]^T u_eff,   u_eff = dead_zone(u_applied),
 * where u_applied is the command clipped to [u_min, u_max] (done by the layer). Both
 * nonlinearities act on the held command, so the linear part is integrated exactly by the
 * ZOH stepper. The encoder sits on the motor shaft behind the gear; the slave quantizes y
 * itself (the interface declares no resolution for y, so the layer does not): y is rounded
 * to 2 pi / (cycles decoding gear_ratio), y_exact keeps the unrounded angle.
 *
 * Floating point: the quantizer is saturation.quantize to the bit (resolution times y /
 * resolution rounded half to even). The ZOH matrices and the product Phi x + Gamma u come
 * from numerics.c, the twins of twodof/models/linear.py's index-order expm, solve and step,
 * so the angle is the same to the bit as in the Python model on every machine.
 */
#include "arm_robot_plant_interface.h"
#include "numerics.h"

#include <stdio.h>

#define TEXT 48

typedef struct {
    TwodofZoh plant;       /* A, B, the state [y, y'] and the cached (Phi, Gamma) */
    double dead_zone;      /* half-width of the dead zone [V] */
    double resolution;     /* encoder quantum of the arm angle [rad]; 0 = exact */
    double u_effective;    /* voltage held over the last step, after the dead zone [V] */
} ArmState;

/*
 * arm.encoder_resolution(cycles, gear_ratio, decoding): 2 pi / (cycles decoding gear_ratio),
 * or 0 for decoding 0. The product is formed left to right as in Python, (cycles * decoding)
 * * gear_ratio, with the integer decoding converted exactly to a double, and 2.0 * math.pi is
 * the double TWODOF_TWO_PI. Same checks, same order, same texts as the Python function.
 */
static int encoder_resolution(double cycles, double gear_ratio, int decoding, double *out,
                              TwodofMessage *error)
{
    char a[TEXT], b[TEXT];
    double product;
    if (decoding != 0 && decoding != 1 && decoding != 2 && decoding != 4) {
        snprintf(error->text, sizeof error->text,
                 "decoding must be 0 (exact), 1, 2 or 4, got %d", decoding);
        return TWODOF_FAILED;
    }
    if (!(cycles > 0.0 && gear_ratio > 0.0 && twodof_isfinite(cycles * gear_ratio))) {
        snprintf(error->text, sizeof error->text, "cycles and gear_ratio must be > 0, got %s, %s",
                 twodof_format_real(a, sizeof a, cycles),
                 twodof_format_real(b, sizeof b, gear_ratio));
        return TWODOF_FAILED;
    }
    if (decoding == 0) {
        *out = 0.0;
        return TWODOF_OK;
    }
    product = cycles * (double)decoding * gear_ratio;
    /* the product of two tiny positive numbers may underflow to 0: Python's float division
       then raises instead of returning inf */
    if (product == 0.0) return twodof_fail(error, "float division by zero");
    *out = TWODOF_TWO_PI / product;
    return TWODOF_OK;
}

/* ArmParameters.__post_init__ (the layer's range and finiteness checks already imply it). */
static int check_parameters(double alpha, double beta, double dead_zone, TwodofMessage *error)
{
    char a[TEXT];
    if (!(twodof_isfinite(alpha) && alpha > 0.0)) {
        snprintf(error->text, sizeof error->text,
                 "arm parameter alpha must be finite and > 0, got %s",
                 twodof_format_real(a, sizeof a, alpha));
        return TWODOF_FAILED;
    }
    if (!(twodof_isfinite(beta) && beta > 0.0)) {
        snprintf(error->text, sizeof error->text,
                 "arm parameter beta must be finite and > 0, got %s",
                 twodof_format_real(a, sizeof a, beta));
        return TWODOF_FAILED;
    }
    if (!(twodof_isfinite(dead_zone) && dead_zone >= 0.0)) {
        snprintf(error->text, sizeof error->text, "dead_zone must be finite and >= 0, got %s",
                 twodof_format_real(a, sizeof a, dead_zone));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

/* The slave's _outputs(): y rounded to the encoder quantum, and the exact values. */
static int arm_outputs(const ArmState *s, double *v, TwodofMessage *error)
{
    double y = s->plant.x[0];
    int status = twodof_quantize(y, s->resolution, &v[VR_y]);
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    v[VR_y_exact] = y;
    v[VR_speed] = s->plant.x[1];
    v[VR_u_effective] = s->u_effective;
    return TWODOF_OK;
}

static int arm_setup(void *state, double *v, TwodofMessage *error)
{
    ArmState *s = (ArmState *)state;
    double alpha = v[VR_alpha], beta = v[VR_beta];
    int status;
    /* create_model: the encoder first, then the plant (the order of the Python checks) */
    if (encoder_resolution(v[VR_encoder_cycles], v[VR_gear_ratio], (int)v[VR_decoding],
                           &s->resolution, error) != TWODOF_OK
        || check_parameters(alpha, beta, v[VR_dead_zone], error) != TWODOF_OK)
        return TWODOF_FAILED;
    {
        /* ArmParameters.state_space(): A = [[0, 1], [-beta, -alpha]], B = [0, beta]^T */
        const double A[4] = {0.0, 1.0, -beta, -alpha};
        const double B[2] = {0.0, beta};
        status = twodof_zoh_init(&s->plant, 2, 1, A, B, NULL);  /* at rest */
    }
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    s->dead_zone = v[VR_dead_zone];
    s->u_effective = 0.0;
    return arm_outputs(s, v, error);  /* initial_values(): at rest */
}

static int arm_step(void *state, double *v, const double *u, double t, double h,
                    TwodofMessage *error)
{
    ArmState *s = (ArmState *)state;
    int status;
    (void)t;
    s->u_effective = twodof_dead_zone(u[IN_u], s->dead_zone);
    status = twodof_zoh_step(&s->plant, &s->u_effective, h);
    if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    return arm_outputs(s, v, error);
}

/* A restored state: plant, dead zone and encoder of these parameters, a finite state. */
static int arm_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const ArmState *s = (const ArmState *)state, *f = (const ArmState *)fresh;
    if (twodof_zoh_check(&s->plant, &f->plant, "plant", error) != TWODOF_OK
        || twodof_check_same(error, "dead_zone", &s->dead_zone, &f->dead_zone, 1) != TWODOF_OK
        || twodof_check_same(error, "resolution", &s->resolution, &f->resolution, 1)
               != TWODOF_OK)
        return TWODOF_FAILED;
    return twodof_check_finite(error, "u_effective", &s->u_effective, 1);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(ArmState), arm_setup, arm_step, arm_check, NULL
};
