/*
 * dc_motor_deg.c -- a DC motor position servo as an FMI 2.0 Co-Simulation slave.
 *
 * Written the way a third-party vendor might ship a plant: one self-contained C99 file
 * against the standard FMI 2.0 headers, outputs in degrees and rpm rather than SI units.
 *
 *   states:  theta [rad] shaft angle, omega [rad/s] shaft speed
 *   input:   V [V], saturated to +-V_max before use
 *   model:   theta' = omega,  omega' = (K sat(V) - omega) / tau
 *   outputs: angle [deg] = theta 180/pi + offset,  speed [rpm] = omega 30/pi
 *
 * fmi2DoStep integrates exactly for the input held constant over the step, so the result
 * does not depend on the communication step size. Every misuse returns fmi2Error with a
 * message through the logger (category "logStatusError"); nothing returns fmi2Fatal.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#define MODEL_GUID "{79e80c7f-4f31-45b9-87fe-2b38b8d5655a}"

#define PI 3.14159265358979323846
#define RAD_TO_DEG (180.0 / PI)
#define DEG_TO_RAD (PI / 180.0)
#define RADS_TO_RPM (30.0 / PI)

/* ---- variables: value references as in modelDescription.xml ------------------------- */

enum { VR_V, VR_ANGLE, VR_SPEED, VR_K, VR_TAU, VR_VMAX, VR_OFFSET, VR_THETA0, N_VR };

static const char *const VAR_NAMES[N_VR] = {
    "V", "angle", "speed", "K", "tau", "V_max", "offset", "theta0"};

/* start values (outputs have none: they are calculated from the state) */
static const double START[N_VR] = {0.0, 0.0, 0.0, 15.0, 0.05, 10.0, 12.5, 0.0};

/* ---- the instance ------------------------------------------------------------------- */

/* the FMI 2.0 Co-Simulation state machine, reduced to what this slave distinguishes */
typedef enum { PHASE_INSTANTIATED, PHASE_INIT, PHASE_STEPPING, PHASE_TERMINATED } Phase;

typedef struct {
    fmi2CallbackFunctions cb; /* a copy: the environment's struct need not outlive us */
    char *name;               /* instance name, allocated with cb.allocateMemory */
    Phase phase;
    double time;              /* the current communication point */
    double value[N_VR];       /* input and parameters, indexed by value reference */
    double theta, omega;      /* the state [rad], [rad/s] */
} Instance;

/* Send a message to the environment's logger. The message is formatted here, into a buffer
 * on the stack (no allocation), and passed without arguments; it never contains '%'. */
static void log_message(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status,
                        const char *category, const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    if (cb == NULL || cb->logger == NULL) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    for (char *p = buf; *p; ++p)
        if (*p == '%') *p = '?';
    cb->logger(cb->componentEnvironment, name ? name : "dc_motor_deg", status, category, buf);
}

/* Log an error about instance m and return fmi2Error; errors are always logged. */
#define FAIL(m, ...) \
    (log_message(&(m)->cb, (m)->name, fmi2Error, "logStatusError", __VA_ARGS__), fmi2Error)

/* Back to the state right after fmi2Instantiate: start values, theta0, zero speed. */
static void reset_instance(Instance *m)
{
    memcpy(m->value, START, sizeof m->value);
    m->phase = PHASE_INSTANTIATED;
    m->time = 0.0;
    m->theta = m->value[VR_THETA0] * DEG_TO_RAD;
    m->omega = 0.0;
}

/* ---- common functions: version, logging, creation and destruction ------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *m = (Instance *)c;
    size_t i;
    (void)loggingOn; /* the only category, errors, is always logged */
    if (m == NULL) return fmi2Error;
    for (i = 0; i < nCategories; ++i)
        if (categories[i] == NULL || strcmp(categories[i], "logStatusError") != 0)
            return FAIL(m, "fmi2SetDebugLogging: unknown log category '%s'",
                        categories[i] ? categories[i] : "(null)");
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance *m;
    size_t len;
    (void)fmuResourceLocation; /* the model has no resources */
    (void)visible;
    (void)loggingOn;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL; /* no way to allocate (nor to report) */
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_message(functions, NULL, fmi2Error, "logStatusError",
                    "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_message(functions, instanceName, fmi2Error, "logStatusError",
                    "fmi2Instantiate: dc_motor_deg supports Co-Simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_message(functions, instanceName, fmi2Error, "logStatusError",
                    "fmi2Instantiate: GUID '%s' does not match '%s' of this binary",
                    fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    m = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    len = strlen(instanceName);
    if (m != NULL) m->name = (char *)functions->allocateMemory(len + 1, 1);
    if (m == NULL || m->name == NULL) {
        if (m != NULL) functions->freeMemory(m);
        log_message(functions, instanceName, fmi2Error, "logStatusError",
                    "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(m->name, instanceName, len + 1);
    m->cb = *functions;
    reset_instance(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *m = (Instance *)c;
    fmi2CallbackFreeMemory release;
    if (m == NULL) return;
    release = m->cb.freeMemory;
    release(m->name);
    release(m);
}

/* ---- initialization, termination, reset --------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *m = (Instance *)c;
    (void)toleranceDefined; /* exact integration: no tolerance to honour */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (m == NULL) return fmi2Error;
    if (m->phase != PHASE_INSTANTIATED)
        return FAIL(m, "fmi2SetupExperiment: only allowed right after fmi2Instantiate");
    if (!isfinite(startTime)) return FAIL(m, "fmi2SetupExperiment: start time is not finite");
    m->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (m == NULL) return fmi2Error;
    if (m->phase != PHASE_INSTANTIATED)
        return FAIL(m, "fmi2EnterInitializationMode: only allowed after fmi2Instantiate");
    m->phase = PHASE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (m == NULL) return fmi2Error;
    if (m->phase != PHASE_INIT)
        return FAIL(m, "fmi2ExitInitializationMode: not in initialization mode");
    m->theta = m->value[VR_THETA0] * DEG_TO_RAD; /* the state starts at rest at theta0 */
    m->omega = 0.0;
    m->phase = PHASE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (m == NULL) return fmi2Error;
    if (m->phase != PHASE_STEPPING && m->phase != PHASE_INIT)
        return FAIL(m, "fmi2Terminate: the slave was not initialized");
    m->phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (m == NULL) return fmi2Error;
    reset_instance(m);
    return fmi2OK;
}

/* ---- getting and setting values ----------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return FAIL(m, "fmi2GetReal: null array");
    for (i = 0; i < nvr; ++i) {
        switch (vr[i]) {
        case VR_ANGLE: value[i] = m->theta * RAD_TO_DEG + m->value[VR_OFFSET]; break;
        case VR_SPEED: value[i] = m->omega * RADS_TO_RPM; break;
        case VR_V: case VR_K: case VR_TAU: case VR_VMAX: case VR_OFFSET: case VR_THETA0:
            value[i] = m->value[vr[i]];
            break;
        default: return FAIL(m, "fmi2GetReal: unknown value reference %u", vr[i]);
        }
    }
    return fmi2OK;
}

/* Why x may not be assigned to variable vr now, or NULL if it may. */
static const char *check_set_real(const Instance *m, fmi2ValueReference vr, double x)
{
    if (vr >= N_VR) return "unknown value reference";
    if (vr == VR_ANGLE || vr == VR_SPEED) return "an output cannot be set";
    if (!isfinite(x)) return "the value is not finite";
    if (m->phase == PHASE_TERMINATED) return "the slave is terminated";
    if (vr != VR_V && m->phase == PHASE_STEPPING)
        return "a fixed parameter cannot be set after initialization";
    if (vr == VR_TAU && !(x > 0.0)) return "tau must be positive";
    if (vr == VR_VMAX && !(x > 0.0)) return "V_max must be positive";
    return NULL;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return FAIL(m, "fmi2SetReal: null array");
    /* check everything first: a rejected call leaves the instance unchanged */
    for (i = 0; i < nvr; ++i) {
        const char *why = check_set_real(m, vr[i], value[i]);
        if (why != NULL)
            return FAIL(m, "fmi2SetReal: cannot set %s (value reference %u) to %g: %s",
                        vr[i] < N_VR ? VAR_NAMES[vr[i]] : "?", vr[i], value[i], why);
    }
    for (i = 0; i < nvr; ++i) {
        m->value[vr[i]] = value[i];
        if (vr[i] == VR_THETA0) m->theta = value[i] * DEG_TO_RAD;
    }
    return fmi2OK;
}

/* The model has Real variables only: any other value reference is unknown. */
#define NO_VARIABLES_OF_TYPE(fn)                                                      \
    Instance *m = (Instance *)c;                                                      \
    (void)vr;                                                                         \
    (void)value;                                                                      \
    if (m == NULL) return fmi2Error;                                                  \
    if (nvr == 0) return fmi2OK;                                                      \
    return FAIL(m, fn ": unknown value reference %u (the model has no variables of this type)", \
                vr ? vr[0] : 0u)

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) { NO_VARIABLES_OF_TYPE("fmi2GetInteger"); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) { NO_VARIABLES_OF_TYPE("fmi2GetBoolean"); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) { NO_VARIABLES_OF_TYPE("fmi2GetString"); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) { NO_VARIABLES_OF_TYPE("fmi2SetInteger"); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) { NO_VARIABLES_OF_TYPE("fmi2SetBoolean"); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) { NO_VARIABLES_OF_TYPE("fmi2SetString"); }

/* ---- unsupported capabilities (all declared false in modelDescription.xml) ---------- */

#define UNSUPPORTED(fn, why)                                    \
    Instance *m = (Instance *)c;                                \
    if (m == NULL) return fmi2Error;                            \
    return FAIL(m, fn ": not supported (" why ")")

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{ (void)FMUstate; UNSUPPORTED("fmi2GetFMUstate", "canGetAndSetFMUstate=false"); }

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{ (void)FMUstate; UNSUPPORTED("fmi2SetFMUstate", "canGetAndSetFMUstate=false"); }

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK; /* the standard: ignored */
    UNSUPPORTED("fmi2FreeFMUstate", "canGetAndSetFMUstate=false");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{ (void)FMUstate; (void)size; UNSUPPORTED("fmi2SerializedFMUstateSize", "canSerializeFMUstate=false"); }

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    (void)FMUstate; (void)serializedState; (void)size;
    UNSUPPORTED("fmi2SerializeFMUstate", "canSerializeFMUstate=false");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    (void)serializedState; (void)size; (void)FMUstate;
    UNSUPPORTED("fmi2DeSerializeFMUstate", "canSerializeFMUstate=false");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown;
    (void)dvKnown; (void)dvUnknown;
    UNSUPPORTED("fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives", "canInterpolateInputs=false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi2Status fmi2CancelStep(fmi2Component c)
{ UNSUPPORTED("fmi2CancelStep", "fmi2DoStep never returns fmi2Pending"); }

/* ---- stepping ----------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *m = (Instance *)c;
    const double h = communicationStepSize;
    double u, omega_ss, one_minus_e;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m == NULL) return fmi2Error;
    if (m->phase != PHASE_STEPPING)
        return FAIL(m, "fmi2DoStep: the slave is not initialized (or already terminated)");
    if (!(h > 0.0) || !isfinite(h))
        return FAIL(m, "fmi2DoStep: the step size %g is not positive and finite", h);
    if (!isfinite(currentCommunicationPoint) ||
        fabs(currentCommunicationPoint - m->time) > 1e-9 * (1.0 + fabs(m->time)))
        return FAIL(m, "fmi2DoStep: communication point %.17g is not the slave's time %.17g",
                    currentCommunicationPoint, m->time);

    /* the input, saturated to +-V_max, is held constant over the step */
    u = m->value[VR_V];
    if (u > m->value[VR_VMAX]) u = m->value[VR_VMAX];
    if (u < -m->value[VR_VMAX]) u = -m->value[VR_VMAX];

    /* exact solution over [t, t+h]: with e = exp(-h/tau),
     *   omega+ = omega_ss + (omega - omega_ss) e
     *   theta+ = theta + omega_ss h + (omega - omega_ss) tau (1 - e)
     * 1 - e = -expm1(-h/tau) keeps its accuracy for h << tau */
    omega_ss = m->value[VR_K] * u;
    one_minus_e = -expm1(-h / m->value[VR_TAU]);
    m->theta += omega_ss * h + (m->omega - omega_ss) * m->value[VR_TAU] * one_minus_e;
    m->omega += (omega_ss - m->omega) * one_minus_e;
    m->time = currentCommunicationPoint + h;
    return fmi2OK;
}

/* ---- status inquiry: nothing is asynchronous, so only the last time is meaningful --- */

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return c == NULL ? fmi2Error : fmi2Discard; /* fmi2DoStep never returns fmi2Pending */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *m = (Instance *)c;
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return c == NULL ? fmi2Error : fmi2Discard; /* no integer status is defined */
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the slave never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return c == NULL ? fmi2Error : fmi2Discard; /* fmi2PendingStatus: nothing is pending */
}
