/*
 * twodof_component.h -- the API between the shared FMI layer and one component.
 *
 * A native twodof FMU is three parts:
 *
 *   common/ + fmi2/ or fmi3/
 *                         the Co-Simulation layer, written once: common/ holds instance data,
 *                         the call-sequence state machine, logging, parameter and limit
 *                         checks, clipping of actuating inputs, quantization of measured
 *                         outputs, NaN/inf input checks, FMU state get/set/serialize, for both
 *                         FMI versions; fmi2/ and fmi3/ the entry points of FMI 2.0 and 3.0.
 *                         In the names below, "fmi2X" stands for the FMI 3.0 function too
 *                         (fmi2SetupExperiment: the start time of fmi3EnterInitializationMode);
 *   <component>_interface.h
 *                         GENERATED at build time by twodof.fmu.native_builder from the
 *                         component's Python interface table (INTERFACE in its module of
 *                         twodof.models, a twodof.models.interface.Interface): value
 *                         references VR_<name>, input indices IN_<name>, and the tables below
 *                         (never edit or commit it: C and Python cannot drift);
 *   <component>.c         the model equations only, through the API of this header.
 *
 * Writing a component
 * -------------------
 * 1. Include the generated header (it includes this one) and, if needed, numerics.h:
 *        #include "qube_servo2_interface.h"
 *        #include "numerics.h"
 * 2. Declare the model state as ONE plain struct: no pointers, fixed sizes (the layer copies
 *    it with memcpy for fmi2GetFMUstate and serializes its bytes). It starts all zero after
 *    fmi2Instantiate and fmi2Reset.
 * 3. Write three functions, and a fourth where needed (each returns TWODOF_OK, or
 *    twodof_fail(error, "...") on failure):
 *
 *    setup(state, values, error)
 *        Called by fmi2ExitInitializationMode once the layer has checked every parameter
 *        (range, finiteness), the limits of the actuating inputs and the resolutions. Read
 *        parameters from values[VR_<name>]; build the model in *state; write the calculated
 *        parameters (values[VR_<derived>]) and the EXACT initial values of outputs and locals
 *        whose start value does not hold (the Python slave's create_model + initial_values).
 *
 *    step(state, values, u, t, h, error)
 *        Advance the model over [t, t + h) with the inputs as applied: u[IN_<input>] is the
 *        input sampled at t, already checked finite and clipped to its limits (never read
 *        values[VR_<input>], which holds the unclipped value). Write the EXACT (unquantized)
 *        values at t + h of every output and local into values[VR_<name>] (the Python
 *        slave's advance). h > 0 and finite is guaranteed.
 *
 *    After setup and after every step the layer quantizes each quantized output: it moves the
 *    exact value you wrote to its "<name>_exact" local and replaces the output by
 *    resolution * round_half_even(exact / resolution). So write every quantized output in
 *    every step (and in setup), always the exact value.
 *
 *    check(state, fresh, error)
 *        Called by fmi2SetFMUstate and fmi2DeSerializeFMUstate for a state of an initialized
 *        instance, once the layer has checked its header, the types of its values and its
 *        parameters (as fmi2ExitInitializationMode does). fresh is what setup builds from
 *        those parameters. Accept the state only if it is one your code can have produced:
 *        everything setup derives from the parameters equal to fresh (bit for bit), flags 0
 *        or 1, every value the model computes with finite, any cache what a miss would
 *        recompute. The helpers below name the field in the message. A state is accepted or
 *        refused as a whole; nothing is repaired.
 *    start(state, values, t0, error)   (optional, NULL if not needed)
 *        Called by fmi2ExitInitializationMode right after setup with the start time of
 *        fmi2SetupExperiment: write outputs whose initial value depends on it.
 *    retune(state, values, error)   (optional: only for tunable parameters)
 *        Called after a host has set tunable parameters (variability="tunable") between
 *        steps (FMI 2.0 stepComplete, FMI 3.0 Step Mode) and the layer has accepted them:
 *        every parameter finite (unless allowed infinite) and in its range, the new values
 *        already in values[]. Bring the model state up to date (whatever setup derived from
 *        them), so that check() accepts the state afterwards. On failure the layer undoes
 *        the whole set (values and model state as before) and reports fmi2Error. A component
 *        that reads its tunable parameters from values[] at each step needs none. Since the
 *        component's descriptor below stays as it is, the hook goes into the generated table:
 *        declare the function and name it before including the generated header,
 *            #include "twodof_component.h"
 *            static int my_retune(void *state, double *values, TwodofMessage *error);
 *            #define TWODOF_RETUNE my_retune
 *            #include "my_component_interface.h"
 *        (without TWODOF_RETUNE the table's retune is NULL: a tunable set is only checked).
 *
 * 4. Define the one descriptor the layer links against:
 *        const TwodofComponent twodof_component = {
 *            &twodof_interface, sizeof(QubeState), qube_setup, qube_step, qube_check, NULL
 *        };
 * 5. Register the model identifier in COMPONENTS of twodof/models/components.py, with the
 *    module of twodof.models that holds the component's Python model and INTERFACE table
 *    (its pythonfmu slave is twodof/fmu/slaves/twodof_<snake>.py). This file's name follows
 *    from it (native_source: ArmRobotPlant -> arm_robot_plant.c), and so does
 *    NATIVE_COMPONENTS of twodof/fmu/native_builder.py.
 *    A component of your own, outside the package, is registered by the component.toml of
 *    its folder instead (twodof.fmu.registry; docs/add_component.md).
 *
 * Rules: C99, no dynamic allocation, no global mutable data (several instances run in one
 * process), no I/O. Error texts should be the ones the Python model raises, so both
 * backends log the same messages; twodof_format_real() prints a double as Python's repr().
 */
#ifndef TWODOF_COMPONENT_H
#define TWODOF_COMPONENT_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* -- the interface table (filled in by the generated header) -------------------------------- */

/** FMI base type of a variable; every value is stored as a double in the values array. */
typedef enum { TWODOF_REAL = 0, TWODOF_INTEGER = 1, TWODOF_BOOLEAN = 2 } TwodofType;

/** FMI causality of a variable (the order of Interface.variables()). */
typedef enum {
    TWODOF_PARAMETER = 0,
    TWODOF_CALCULATED_PARAMETER = 1,
    TWODOF_INPUT = 2,
    TWODOF_OUTPUT = 3,
    TWODOF_LOCAL = 4
} TwodofCausality;

/** One variable; its value reference is its index in TwodofInterface.variables. */
typedef struct {
    const char *name;        /* FMI name, e.g. "R_m" or "K.num[1]" */
    TwodofType type;
    TwodofCausality causality;
    double start;            /* start value (Boolean: 0 or 1) */
    double minimum;          /* declared range of a parameter; -INFINITY / INFINITY if none */
    double maximum;
    int allow_infinite;      /* a Real parameter may be +-inf (NaN never) */
    int tunable;             /* a parameter a host may set between steps (retune) */
    const char *range_text;  /* "[lo, hi]" exactly as the Python slave prints the range */
} TwodofVariable;

/** One input, in declaration order (its index is IN_<name>). */
typedef struct {
    const char *name;
    int vr;                  /* the input variable */
    int lower_vr;            /* limit parameters of an actuating input, -1 if none */
    int upper_vr;
    int applied_vr;          /* output holding the applied (clipped) value, -1 if none */
} TwodofInput;

/** One quantized output: output = resolution * round(exact / resolution). */
typedef struct {
    const char *name;
    int output_vr;
    int exact_vr;            /* the local "<name>_exact" */
    int resolution_vr;       /* the resolution parameter */
    int per_revolution;      /* the parameter holds counts per revolution, not a step */
} TwodofQuantizer;

struct TwodofMessageTag;

/** Optional: tunable parameters were set between steps (see retune above). */
typedef int (*TwodofRetuneFunction)(void *state, double *values,
                                    struct TwodofMessageTag *error);

/** Everything the generated header says about a component. */
typedef struct {
    const char *model_identifier;
    const char *guid;
    size_t n_variables;
    const TwodofVariable *variables;
    size_t n_inputs;
    const TwodofInput *inputs;
    size_t n_quantizers;
    const TwodofQuantizer *quantizers;
    TwodofRetuneFunction retune;  /* TWODOF_RETUNE of the component's file, or NULL */
} TwodofInterface;

/* -- the component ------------------------------------------------------------------------- */

#define TWODOF_OK 0
#define TWODOF_FAILED 1
#define TWODOF_MESSAGE_SIZE 512

/** Error text of a failed setup or step (logged by the layer after its own prefix). */
typedef struct TwodofMessageTag {
    char text[TWODOF_MESSAGE_SIZE];
} TwodofMessage;

/** Build the model from checked parameters; write derived values and initial outputs. */
typedef int (*TwodofSetupFunction)(void *state, double *values, TwodofMessage *error);

/** Advance over [t, t + h) with applied inputs u; write exact outputs and locals at t + h. */
typedef int (*TwodofStepFunction)(void *state, double *values, const double *u, double t,
                                  double h, TwodofMessage *error);

/** Whether a restored model state is one the component can have produced (fresh: setup's). */
typedef int (*TwodofCheckFunction)(const void *state, const void *fresh, TwodofMessage *error);

/**
 * Optional: write the outputs at the experiment's start time t0 (fmi2SetupExperiment), after
 * setup (a signal source's first output is its value at t0). NULL for most components.
 */
typedef int (*TwodofStartFunction)(void *state, double *values, double t0,
                                   TwodofMessage *error);

typedef struct {
    const TwodofInterface *interface;
    size_t state_size;       /* sizeof the component's model-state struct */
    TwodofSetupFunction setup;
    TwodofStepFunction step;
    TwodofCheckFunction check;
    TwodofStartFunction start;  /* NULL: the outputs setup writes hold at any start time */
} TwodofComponent;

/** The one component of this FMU, defined in <component>.c. */
extern const TwodofComponent twodof_component;

/* -- helpers for components (implemented in common/twodof_format.c) ----------------------- */

/** Copy text into *error and return TWODOF_FAILED. */
int twodof_fail(TwodofMessage *error, const char *text);

/**
 * Write x as Python's repr(float) does ("0.002", "1e-05", "inf", "nan", "-0.0", "2048.0"),
 * so that messages match the Python backend. Returns buf. size >= 32 always suffices.
 */
char *twodof_format_real(char *buf, size_t size, double x);

/*
 * Checks of a restored model state, for check(): each returns TWODOF_OK, or fails with a
 * message naming the field ("model state x_v = nan is not finite").
 */

/** The n doubles at x are all finite. */
int twodof_check_finite(TwodofMessage *error, const char *field, const double *x, size_t n);

/** The n doubles at x are bit for bit the n doubles at fresh (what setup derives). */
int twodof_check_same(TwodofMessage *error, const char *field, const double *x,
                      const double *fresh, size_t n);

/** The integer value equals fresh (what setup derives). */
int twodof_check_same_int(TwodofMessage *error, const char *field, int value, int fresh);

/** The flag is 0 or 1. */
int twodof_check_flag(TwodofMessage *error, const char *field, int flag);

#ifdef __cplusplus
}
#endif

#endif /* TWODOF_COMPONENT_H */
