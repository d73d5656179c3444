/*
 * twodof_fmi2.c -- every FMI 2.0 Co-Simulation function, for any twodof component.
 *
 * Each function checks its arguments and the call sequence, then does one thing with the
 * instance (common/twodof_instance.c) or the model around it (common/twodof_model.c), which
 * the FMI 3.0 layer (fmi3/twodof_fmi3.c) shares unchanged. The component itself is the one
 * descriptor `twodof_component` of the FMU (see twodof_component.h). The common code returns
 * TwodofStatus, whose values are those of fmi2Status: the casts below change no value.
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "twodof_instance.h"

#define INST ((TwodofInstance *)c)

/* The common code's errors as fmi2Status (TwodofStatus has the values of fmi2Status). */
#define FMI2_ERROR(...) ((fmi2Status)twodof_error(__VA_ARGS__))
#define FMI2_REFUSE(...) ((fmi2Status)twodof_refuse(__VA_ARGS__))

/* States in which variables may be read: not before initialization mode (FMI 2.0, 4.2.4). */
#define READABLE (TWODOF_INITIALIZATION_MODE | TWODOF_STEP_COMPLETE | TWODOF_TERMINATED \
                  | TWODOF_ERROR)
#define SETTABLE (TWODOF_INSTANTIATED | TWODOF_INITIALIZATION_MODE | TWODOF_STEP_COMPLETE)
#define STATE_CALLS (TWODOF_ANY_STATE)

static const char *const CAUSALITY_NAMES[] = {
    "parameter", "calculatedParameter", "input", "output", "local"
};
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

/* -- common functions --------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    size_t i;
    if (c == NULL || !twodof_allowed(INST, "fmi2SetDebugLogging", STATE_CALLS)) return fmi2Error;
    if (nCategories == 0) {
        INST->log_enabled = loggingOn ? TWODOF_LOG_EVERYTHING : 0u;
        return fmi2OK;
    }
    if (categories == NULL)
        return FMI2_ERROR(INST, "%s: fmi2SetDebugLogging: categories is NULL", INST->name);
    for (i = 0; i < nCategories; i++) {
        if (categories[i] == NULL || !twodof_set_category(INST, categories[i], loggingOn))
            return FMI2_ERROR(INST, "%s: fmi2SetDebugLogging: unknown log category %s",
                                INST->name, categories[i] ? categories[i] : "(null)");
    }
    return fmi2OK;
}

/* Log through the host's logger before an instance exists. */
static void log_without_instance(const fmi2CallbackFunctions *functions, fmi2String name,
                                 const char *message)
{
    if (functions->logger != NULL)
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          message);
}

/* The common code's messages, through the host's FMI 2.0 logger. */
static void log_fmi2(const TwodofInstance *inst, TwodofStatus status, const char *category,
                     const char *message)
{
    fmi2CallbackLogger logger = (fmi2CallbackLogger)inst->host.logger;
    logger(inst->host.environment, inst->name, (fmi2Status)status, category, message);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    const TwodofInterface *itf = twodof_component.interface;
    char message[512];
    TwodofHost host;
    TwodofInstance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_without_instance(functions, "", "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(message, sizeof message, "%s: fmi2Instantiate: %s is a Co-Simulation FMU "
                 "(no Model Exchange)", instanceName, itf->model_identifier);
        log_without_instance(functions, instanceName, message);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, itf->guid) != 0) {
        snprintf(message, sizeof message, "%s: fmi2Instantiate: wrong GUID %s; this %s binary "
                 "has GUID %s", instanceName, fmuGUID ? fmuGUID : "(null)",
                 itf->model_identifier, itf->guid);
        log_without_instance(functions, instanceName, message);
        return NULL;
    }
    host.fmi_version = 2;
    host.log = log_fmi2;
    host.logger = (TwodofHostFunction)functions->logger;
    host.environment = functions->componentEnvironment;
    host.allocate = functions->allocateMemory;
    host.release = functions->freeMemory;
    inst = twodof_instance_new(&twodof_component, instanceName, &host, loggingOn);
    if (inst == NULL) {
        snprintf(message, sizeof message, "%s: fmi2Instantiate: out of memory", instanceName);
        log_without_instance(functions, instanceName, message);
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) twodof_instance_free(INST);
}

/* -- initialization, termination, reset ----------------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL || !twodof_allowed(INST, "fmi2SetupExperiment", TWODOF_INSTANTIATED))
        return fmi2Error;
    INST->live->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    if (c == NULL || !twodof_allowed(INST, "fmi2EnterInitializationMode", TWODOF_INSTANTIATED))
        return fmi2Error;
    INST->live->phase = TWODOF_INITIALIZATION_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    if (c == NULL
        || !twodof_allowed(INST, "fmi2ExitInitializationMode", TWODOF_INITIALIZATION_MODE))
        return fmi2Error;
    return (fmi2Status)twodof_exit_initialization(INST);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    if (c == NULL || !twodof_allowed(INST, "fmi2Terminate", TWODOF_STEP_COMPLETE))
        return fmi2Error;
    INST->live->phase = TWODOF_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c == NULL || !twodof_allowed(INST, "fmi2Reset", STATE_CALLS)) return fmi2Error;
    twodof_instance_reset(INST);
    return fmi2OK;
}

/* -- getting and setting variables -------------------------------------------------------- */

/* 1 if vr names a variable of the given type; otherwise log why not (fmi2Error follows). */
static int valid_reference(TwodofInstance *inst, const char *function, fmi2ValueReference vr,
                           TwodofType type)
{
    const TwodofInterface *itf = inst->component->interface;
    if (vr >= itf->n_variables) {
        twodof_error(inst, "%s: %s: no variable with value reference %lu (valid value "
                     "references: 0 to %lu)", inst->name, function, (unsigned long)vr,
                     (unsigned long)itf->n_variables - 1);
        return 0;
    }
    if (itf->variables[vr].type != type) {
        twodof_error(inst, "%s: %s: variable %s (value reference %u) is %s, not %s",
                     inst->name, function, itf->variables[vr].name, (unsigned)vr,
                     TYPE_NAMES[itf->variables[vr].type], TYPE_NAMES[type]);
        return 0;
    }
    return 1;
}

/* Common checks of fmi2GetXXX: call sequence, arrays, every reference valid. */
static int can_get(TwodofInstance *inst, const char *function, const fmi2ValueReference vr[],
                   size_t nvr, const void *value, TwodofType type)
{
    size_t i;
    if (!twodof_allowed(inst, function, READABLE)) return 0;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        twodof_error(inst, "%s: %s: NULL array", inst->name, function);
        return 0;
    }
    for (i = 0; i < nvr; i++)
        if (!valid_reference(inst, function, vr[i], type)) return 0;
    return 1;
}

/* Whether variable vr may be set now: inputs always, parameters until initialization ends. */
static int settable(TwodofInstance *inst, const char *function, fmi2ValueReference vr)
{
    const TwodofVariable *var = &inst->component->interface->variables[vr];
    if (var->causality == TWODOF_INPUT) return 1;
    if (var->causality == TWODOF_PARAMETER) {
        if (inst->live->phase != TWODOF_STEP_COMPLETE || var->tunable) return 1;
        twodof_error(inst, "%s: %s: parameter %s is fixed after initialization", inst->name,
                     function, var->name);
        return 0;
    }
    twodof_error(inst, "%s: %s: variable %s is %s and cannot be set", inst->name, function,
                 var->name, CAUSALITY_NAMES[var->causality]);
    return 0;
}

/* Common checks of fmi2SetXXX; nothing is written unless every reference passes. */
static int can_set(TwodofInstance *inst, const char *function, const fmi2ValueReference vr[],
                   size_t nvr, const void *value, TwodofType type)
{
    size_t i;
    if (!twodof_allowed(inst, function, SETTABLE)) return 0;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        twodof_error(inst, "%s: %s: NULL array", inst->name, function);
        return 0;
    }
    for (i = 0; i < nvr; i++)
        if (!valid_reference(inst, function, vr[i], type) || !settable(inst, function, vr[i]))
            return 0;
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    size_t i;
    if (c == NULL || !can_get(INST, "fmi2GetReal", vr, nvr, value, TWODOF_REAL))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = INST->values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    size_t i;
    if (c == NULL || !can_get(INST, "fmi2GetInteger", vr, nvr, value, TWODOF_INTEGER))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = (fmi2Integer)INST->values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    size_t i;
    if (c == NULL || !can_get(INST, "fmi2GetBoolean", vr, nvr, value, TWODOF_BOOLEAN))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = INST->values[vr[i]] != 0.0 ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)value;
    if (c == NULL || !twodof_allowed(INST, "fmi2GetString", READABLE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return FMI2_ERROR(INST, "%s: fmi2GetString: no String variable with value reference %u",
                        INST->name, vr ? (unsigned)vr[0] : 0u);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    size_t i;
    int retune;
    if (c == NULL || !can_set(INST, "fmi2SetReal", vr, nvr, value, TWODOF_REAL))
        return fmi2Error;
    retune = twodof_retune_begin(INST, vr, nvr);
    for (i = 0; i < nvr; i++) INST->values[vr[i]] = value[i];
    return retune ? (fmi2Status)twodof_retune(INST, "fmi2SetReal") : fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    size_t i;
    int retune;
    if (c == NULL || !can_set(INST, "fmi2SetInteger", vr, nvr, value, TWODOF_INTEGER))
        return fmi2Error;
    retune = twodof_retune_begin(INST, vr, nvr);
    for (i = 0; i < nvr; i++) INST->values[vr[i]] = (double)value[i];
    return retune ? (fmi2Status)twodof_retune(INST, "fmi2SetInteger") : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    size_t i;
    int retune;
    if (c == NULL || !can_set(INST, "fmi2SetBoolean", vr, nvr, value, TWODOF_BOOLEAN))
        return fmi2Error;
    retune = twodof_retune_begin(INST, vr, nvr);
    for (i = 0; i < nvr; i++) INST->values[vr[i]] = value[i] ? 1.0 : 0.0;
    return retune ? (fmi2Status)twodof_retune(INST, "fmi2SetBoolean") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)value;
    if (c == NULL || !twodof_allowed(INST, "fmi2SetString", SETTABLE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return FMI2_ERROR(INST, "%s: fmi2SetString: no String variable with value reference %u",
                        INST->name, vr ? (unsigned)vr[0] : 0u);
}

/* -- FMU state ---------------------------------------------------------------------------- */

/* A state argument that is not a state of this FMU, or missing, is refused: fmi2Error, and
 * nothing changes (not the call-sequence state either; see twodof_instance.h). */

/* Whether FMUstate, handed in by the host, is a state block of this FMU (header and size). */
static int own_state(TwodofInstance *inst, fmi2FMUstate FMUstate)
{
    return FMUstate != NULL
           && twodof_snapshot_matches(inst, (const TwodofSnapshot *)FMUstate,
                                      (size_t)inst->live->size);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    size_t size;
    if (c == NULL || !twodof_allowed(INST, "fmi2GetFMUstate", STATE_CALLS)) return fmi2Error;
    if (FMUstate == NULL)
        return FMI2_REFUSE(INST, "%s: fmi2GetFMUstate: FMUstate is NULL", INST->name);
    size = (size_t)INST->live->size;
    if (*FMUstate == NULL) {
        *FMUstate = INST->host.allocate(1, size);
        if (*FMUstate == NULL)
            return FMI2_ERROR(INST, "%s: fmi2GetFMUstate: out of memory", INST->name);
    } else if (!own_state(INST, *FMUstate)) {
        return FMI2_REFUSE(INST, "%s: fmi2GetFMUstate: *FMUstate is not a state of this FMU",
                             INST->name);
    }
    memcpy(*FMUstate, INST->live, size);
    return fmi2OK;
}

/* The whole instance state comes back, the call-sequence state included (a state saved in
 * step mode resumes stepping, as the Python slave restores its "initialized" flag), once it
 * has passed every check of twodof_check_state; a refused state changes nothing. */
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    const TwodofSnapshot *snap = (const TwodofSnapshot *)FMUstate;
    TwodofMessage why;
    if (c == NULL || !twodof_allowed(INST, "fmi2SetFMUstate", STATE_CALLS)) return fmi2Error;
    if (snap == NULL)
        return FMI2_REFUSE(INST, "%s: fmi2SetFMUstate: FMUstate is NULL", INST->name);
    if (twodof_check_state(INST, snap, (size_t)snap->size, &why) != TWODOF_OK)
        return FMI2_REFUSE(INST, "%s: fmi2SetFMUstate: state refused: %s", INST->name,
                             why.text);
    memcpy(INST->live, INST->candidate, (size_t)INST->live->size);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    if (c == NULL || !twodof_allowed(INST, "fmi2FreeFMUstate", STATE_CALLS)) return fmi2Error;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    INST->host.release(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    if (c == NULL || !twodof_allowed(INST, "fmi2SerializedFMUstateSize", STATE_CALLS))
        return fmi2Error;
    if (FMUstate == NULL || size == NULL)
        return FMI2_REFUSE(INST, "%s: fmi2SerializedFMUstateSize: NULL argument", INST->name);
    if (!own_state(INST, FMUstate))
        return FMI2_REFUSE(INST, "%s: fmi2SerializedFMUstateSize: FMUstate is not a state of "
                             "this FMU", INST->name);
    *size = (size_t)((const TwodofSnapshot *)FMUstate)->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    const TwodofSnapshot *snap = (const TwodofSnapshot *)FMUstate;
    if (c == NULL || !twodof_allowed(INST, "fmi2SerializeFMUstate", STATE_CALLS))
        return fmi2Error;
    if (snap == NULL || serializedState == NULL)
        return FMI2_REFUSE(INST, "%s: fmi2SerializeFMUstate: NULL argument", INST->name);
    if (!own_state(INST, FMUstate))
        return FMI2_REFUSE(INST, "%s: fmi2SerializeFMUstate: FMUstate is not a state of this "
                             "FMU", INST->name);
    if (size < (size_t)snap->size)
        return FMI2_REFUSE(INST, "%s: fmi2SerializeFMUstate: buffer of %lu bytes, the state "
                             "needs %lu", INST->name, (unsigned long)size,
                             (unsigned long)snap->size);
    memcpy(serializedState, snap, (size_t)snap->size);
    return fmi2OK;
}

/* The bytes become a state only once they pass every check of twodof_check_state (the same
 * as fmi2SetFMUstate makes): a refused state changes nothing, *FMUstate included. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    TwodofMessage why;
    void *copy;
    if (c == NULL || !twodof_allowed(INST, "fmi2DeSerializeFMUstate", STATE_CALLS))
        return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL)
        return FMI2_REFUSE(INST, "%s: fmi2DeSerializeFMUstate: NULL argument", INST->name);
    if (twodof_check_state(INST, serializedState, size, &why) != TWODOF_OK)
        return FMI2_REFUSE(INST, "%s: fmi2DeSerializeFMUstate: not a serialized state of this "
                             "FMU: %s", INST->name, why.text);
    /* as fmi2GetFMUstate: a state given on entry is overwritten, else a new one is made */
    if (*FMUstate != NULL) {
        if (!own_state(INST, *FMUstate))
            return FMI2_REFUSE(INST, "%s: fmi2DeSerializeFMUstate: *FMUstate is not a state "
                                 "of this FMU", INST->name);
        copy = *FMUstate;
    } else {
        copy = INST->host.allocate(1, size);
        if (copy == NULL)
            return FMI2_ERROR(INST, "%s: fmi2DeSerializeFMUstate: out of memory", INST->name);
    }
    memcpy(copy, INST->candidate, size);
    *FMUstate = copy;
    return fmi2OK;
}

/* -- what this FMU does not provide --------------------------------------------------------- */

static fmi2Status not_supported(fmi2Component c, const char *function, const char *why)
{
    if (c == NULL) return fmi2Error;
    return FMI2_ERROR(INST, "%s: %s is not supported (%s)", INST->name, function, why);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return not_supported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative "
                         "is false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return not_supported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return not_supported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

/* -- stepping ------------------------------------------------------------------------------ */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL || !twodof_allowed(INST, "fmi2DoStep", TWODOF_STEP_COMPLETE)) return fmi2Error;
    return (fmi2Status)twodof_do_step(INST, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return not_supported(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending");
}

/* The status queries: only the last successful time and "terminated" have an answer. */
static fmi2Status no_status(fmi2Component c, const char *function)
{
    if (c == NULL) return fmi2Error;
    twodof_log(INST, TWODOF_STATUS_DISCARD, "%s: %s: this status is not available (fmi2DoStep "
               "completes synchronously)", INST->name, function);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (c == NULL || value == NULL || s != fmi2LastSuccessfulTime)
        return no_status(c, "fmi2GetRealStatus");
    *value = INST->live->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c == NULL || value == NULL || s != fmi2Terminated)
        return no_status(c, "fmi2GetBooleanStatus");
    *value = fmi2False;  /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStringStatus");
}
