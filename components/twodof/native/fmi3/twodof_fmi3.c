/*
 * twodof_fmi3.c -- every FMI 3.0 function, for any twodof component: a Co-Simulation FMU
 * without event mode, as the FMI 2.0 layer (fmi2/twodof_fmi2.c) is an FMI 2.0 one.
 *
 * Both layers are thin: each function checks its arguments and the call sequence, then does
 * one thing with the instance (common/twodof_instance.c) or the model around it
 * (common/twodof_model.c), the same code for both standards. So an FMU and its FMI 3.0 twin
 * compute the same bits from the same inputs; the twin's instantiationToken is the FMI 2.0
 * GUID, and its FMU states are the FMI 2.0 ones (one layout, one check).
 *
 * What FMI 3.0 changes here:
 *   - variables are the layout of twodof.models.interface.fmi3_variables: the FMI 2.0 value
 *     references, Float64/Int32/Boolean, a complete uniform group of parameters P[i] (or
 *     P[i,j]) one array under the value reference of its first element. The generated
 *     twodof_fmi3_variables.h gives, per FMI 2.0 value reference, how many values the FMI 3.0
 *     variable there has (0: an element inside an array, no variable of its own); getters
 *     and setters take nValues and check it against the value references (fmi3Error if they
 *     disagree);
 *   - the independent variable `time` (TWODOF_FMI3_TIME_NAME: `independent_time` where the
 *     component has a `time` of its own; value reference TWODOF_FMI3_TIME_VR, after all
 *     others) reads as the instance's time (the start time, then the end of the last step);
 *   - fmi3EnterInitializationMode takes the start time (FMI 2.0's fmi2SetupExperiment);
 *     fmi3ExitInitializationMode enters Step Mode directly (eventModeUsed must be false);
 *   - fmi3DoStep reports through its out arguments: never an event, never the end of the
 *     simulation, never an early return; lastSuccessfulTime is the end of the step, or the
 *     time before it if the step failed;
 *   - the host's logger has no instance name and there is no host allocator: memory comes
 *     from calloc/free (no allocation in fmi3DoStep).
 *
 * Every other function of fmi3Functions.h is exported and answers honestly: fmi3Error for
 * what this FMU does not support (Model Exchange, Scheduled Execution, event mode, clocks,
 * configuration mode, derivatives, dependencies), with a message saying which capability
 * flag of the modelDescription is false; a getter or setter of a type the FMU has no
 * variable of succeeds for zero value references and is an error otherwise. Nothing
 * returns fmi3Fatal.
 *
 * Clocks: none. The sampled controllers (PD, CNF, preview, switching, the signal source)
 * could declare their period as a constant periodic input clock, but a clocked FMU needs a
 * host that runs Scheduled Execution or Co-Simulation event mode with fmi3SetClock: fmpy 0.3.32
 * simulates neither (its simulate_fmu has no Scheduled Execution loop and its event mode in
 * Co-Simulation never activates a clock), libcosim and ecos step FMI 3.0 FMUs as plain
 * Co-Simulation, and twodof's own master steps each component at its period already (the
 * controllers' defaultExperiment stepSize). A clock no host here can drive would make the
 * FMU harder to use and could not be tested; the period stays what it is in FMI 2.0, a
 * parameter the component checks, and each controller samples at the communication points.
 */
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "twodof_fmi3_variables.h"
#include "twodof_instance.h"

#define INST ((TwodofInstance *)instance)

/* States in which variables may be read: not before initialization mode (FMI 3.0, 4.2.4). */
#define READABLE (TWODOF_INITIALIZATION_MODE | TWODOF_STEP_COMPLETE | TWODOF_TERMINATED \
                  | TWODOF_ERROR)
#define SETTABLE (TWODOF_INSTANTIATED | TWODOF_INITIALIZATION_MODE | TWODOF_STEP_COMPLETE)
#define STATE_CALLS (TWODOF_ANY_STATE)

static const char *const CAUSALITY_NAMES[] = {
    "parameter", "calculatedParameter", "input", "output", "local"
};
static const char *const TYPE_NAMES[] = {"Float64", "Int32", "Boolean"};

/* -- common functions --------------------------------------------------------------------- */

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    size_t i;
    if (instance == NULL || !twodof_allowed(INST, "fmi3SetDebugLogging", STATE_CALLS))
        return fmi3Error;
    if (nCategories == 0) {
        INST->log_enabled = loggingOn ? TWODOF_LOG_EVERYTHING : 0u;
        return fmi3OK;
    }
    if (categories == NULL)
        return (fmi3Status)twodof_error(INST, "%s: fmi3SetDebugLogging: categories is NULL",
                                        INST->name);
    for (i = 0; i < nCategories; i++) {
        if (categories[i] == NULL || !twodof_set_category(INST, categories[i], loggingOn))
            return (fmi3Status)twodof_error(INST, "%s: fmi3SetDebugLogging: unknown log "
                                            "category %s", INST->name,
                                            categories[i] ? categories[i] : "(null)");
    }
    return fmi3OK;
}

/* The common code's messages, through the host's FMI 3.0 logger (which has no name). */
static void log_fmi3(const TwodofInstance *inst, TwodofStatus status, const char *category,
                     const char *message)
{
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)inst->host.logger;
    logger(inst->host.environment, (fmi3Status)status, category, message);
}

/* Log through the host's logger before an instance exists (or when none can be made). */
static void log_without_instance(fmi3InstanceEnvironment environment,
                                 fmi3LogMessageCallback logMessage, const char *message)
{
    if (logMessage != NULL) logMessage(environment, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const TwodofInterface *itf = twodof_component.interface;
    char message[512];
    TwodofHost host;
    TwodofInstance *inst;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;  /* canReturnEarlyAfterIntermediateUpdate is false: never used */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;  /* providesIntermediateUpdate is false: never called */
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: missing instance name");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, itf->guid) != 0) {
        snprintf(message, sizeof message, "%s: fmi3InstantiateCoSimulation: wrong "
                 "instantiationToken %s; this %s binary has %s", instanceName,
                 instantiationToken ? instantiationToken : "(null)", itf->model_identifier,
                 itf->guid);
        log_without_instance(instanceEnvironment, logMessage, message);
        return NULL;
    }
    if (eventModeUsed) {
        snprintf(message, sizeof message, "%s: fmi3InstantiateCoSimulation: eventModeUsed is "
                 "true, but %s has no event mode (hasEventMode is false)", instanceName,
                 itf->model_identifier);
        log_without_instance(instanceEnvironment, logMessage, message);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        snprintf(message, sizeof message, "%s: fmi3InstantiateCoSimulation: %lu required "
                 "intermediate variables, but %s provides no intermediate update", instanceName,
                 (unsigned long)nRequiredIntermediateVariables, itf->model_identifier);
        log_without_instance(instanceEnvironment, logMessage, message);
        return NULL;
    }
    if (itf->n_variables != TWODOF_FMI3_N_VRS) {  /* a build of mismatched sources */
        snprintf(message, sizeof message, "%s: fmi3InstantiateCoSimulation: the FMI 3.0 table "
                 "has %d variables, %s has %lu", instanceName, TWODOF_FMI3_N_VRS,
                 itf->model_identifier, (unsigned long)itf->n_variables);
        log_without_instance(instanceEnvironment, logMessage, message);
        return NULL;
    }
    host.fmi_version = 3;
    host.log = log_fmi3;
    host.logger = (TwodofHostFunction)logMessage;
    host.environment = instanceEnvironment;
    host.allocate = NULL;  /* FMI 3.0 has no host allocator: calloc and free */
    host.release = NULL;
    inst = twodof_instance_new(&twodof_component, instanceName, &host, loggingOn);
    if (inst == NULL) {
        snprintf(message, sizeof message, "%s: fmi3InstantiateCoSimulation: out of memory",
                 instanceName);
        log_without_instance(instanceEnvironment, logMessage, message);
    }
    return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    char message[256];
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    snprintf(message, sizeof message, "%s: fmi3InstantiateModelExchange: %s is a "
             "Co-Simulation FMU (no Model Exchange)", instanceName ? instanceName : "",
             twodof_component.interface->model_identifier);
    log_without_instance(instanceEnvironment, logMessage, message);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
                                               fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    char message[256];
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    snprintf(message, sizeof message, "%s: fmi3InstantiateScheduledExecution: %s is a "
             "Co-Simulation FMU (no Scheduled Execution)", instanceName ? instanceName : "",
             twodof_component.interface->model_identifier);
    log_without_instance(instanceEnvironment, logMessage, message);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (instance != NULL) twodof_instance_free(INST);
}

/* -- initialization, termination, reset ----------------------------------------------------- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    char text[32];
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (instance == NULL
        || !twodof_allowed(INST, "fmi3EnterInitializationMode", TWODOF_INSTANTIATED))
        return fmi3Error;
    if ((startTime - startTime) != 0.0)  /* NaN or +-inf */
        return (fmi3Status)twodof_error(INST, "%s: fmi3EnterInitializationMode: startTime = %s "
                                        "s is not finite", INST->name,
                                        twodof_format_real(text, sizeof text, startTime));
    INST->live->time = startTime;
    INST->live->phase = TWODOF_INITIALIZATION_MODE;
    return fmi3OK;
}

/* Without event mode, Co-Simulation goes from initialization straight into Step Mode. */
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    if (instance == NULL
        || !twodof_allowed(INST, "fmi3ExitInitializationMode", TWODOF_INITIALIZATION_MODE))
        return fmi3Error;
    return (fmi3Status)twodof_exit_initialization(INST);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    if (instance == NULL || !twodof_allowed(INST, "fmi3Terminate", TWODOF_STEP_COMPLETE))
        return fmi3Error;
    INST->live->phase = TWODOF_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    if (instance == NULL || !twodof_allowed(INST, "fmi3Reset", STATE_CALLS)) return fmi3Error;
    twodof_instance_reset(INST);
    return fmi3OK;
}

/* -- getting and setting variables -------------------------------------------------------- */

/* The value reference of the FMI 3.0 array whose elements include FMI 2.0 reference vr. */
static size_t array_of(size_t vr)
{
    while (vr > 0 && twodof_fmi3_layout[vr].size == 0) vr--;
    return vr;
}

/* The number of values of the FMI 3.0 variable vr of the given type (the time is a Float64
 * of one value), or 0 after logging why vr names none (fmi3Error follows). */
static size_t variable_values(TwodofInstance *inst, const char *function, fmi3ValueReference vr,
                              TwodofType type)
{
    const TwodofInterface *itf = inst->component->interface;
    size_t owner;
    if (vr == TWODOF_FMI3_TIME_VR) {
        if (type == TWODOF_REAL) return 1;
        twodof_error(inst, "%s: %s: variable %s (value reference %u) is Float64, not %s",
                     inst->name, function, TWODOF_FMI3_TIME_NAME, (unsigned)vr,
                     TYPE_NAMES[type]);
        return 0;
    }
    if (vr >= itf->n_variables) {
        twodof_error(inst, "%s: %s: no variable with value reference %lu (valid value "
                     "references: 0 to %lu)", inst->name, function, (unsigned long)vr,
                     (unsigned long)TWODOF_FMI3_TIME_VR);
        return 0;
    }
    if (twodof_fmi3_layout[vr].size == 0) {
        owner = array_of(vr);
        twodof_error(inst, "%s: %s: no variable with value reference %u: it is element %lu of "
                     "the array %s (value reference %lu)", inst->name, function, (unsigned)vr,
                     (unsigned long)(vr - owner + 1), twodof_fmi3_layout[owner].name,
                     (unsigned long)owner);
        return 0;
    }
    if (itf->variables[vr].type != type) {
        twodof_error(inst, "%s: %s: variable %s (value reference %u) is %s, not %s",
                     inst->name, function, twodof_fmi3_layout[vr].name, (unsigned)vr,
                     TYPE_NAMES[itf->variables[vr].type], TYPE_NAMES[type]);
        return 0;
    }
    return twodof_fmi3_layout[vr].size;
}

/* Whether variable vr may be set now: inputs always, parameters until initialization ends. */
static int settable(TwodofInstance *inst, const char *function, fmi3ValueReference vr)
{
    const TwodofVariable *var;
    if (vr == TWODOF_FMI3_TIME_VR) {
        twodof_error(inst, "%s: %s: variable %s is the independent variable and cannot be "
                     "set", inst->name, function, TWODOF_FMI3_TIME_NAME);
        return 0;
    }
    var = &inst->component->interface->variables[vr];
    if (var->causality == TWODOF_INPUT) return 1;
    if (var->causality == TWODOF_PARAMETER) {
        if (inst->live->phase != TWODOF_STEP_COMPLETE || var->tunable) return 1;
        twodof_error(inst, "%s: %s: parameter %s is fixed after initialization", inst->name,
                     function, twodof_fmi3_layout[vr].name);
        return 0;
    }
    twodof_error(inst, "%s: %s: variable %s is %s and cannot be set", inst->name, function,
                 twodof_fmi3_layout[vr].name, CAUSALITY_NAMES[var->causality]);
    return 0;
}

/* Common checks of the getters and setters: call sequence, arrays, every reference valid
 * (and settable), nValues the sum of the variables' sizes. Nothing is read or written
 * unless every check passes. */
static int can_access(TwodofInstance *inst, const char *function, unsigned states,
                      const fmi3ValueReference vr[], size_t nvr, const void *values,
                      size_t nValues, TwodofType type, int set)
{
    size_t i, n, total = 0;
    if (!twodof_allowed(inst, function, states)) return 0;
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        twodof_error(inst, "%s: %s: NULL array", inst->name, function);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        n = variable_values(inst, function, vr[i], type);
        if (n == 0 || (set && !settable(inst, function, vr[i]))) return 0;
        total += n;
    }
    if (total != nValues) {
        twodof_error(inst, "%s: %s: nValues = %lu, but the value references give %lu",
                     inst->name, function, (unsigned long)nValues, (unsigned long)total);
        return 0;
    }
    return 1;
}

/* The value at FMI 2.0 reference k (the time after all others). */
static double value_at(const TwodofInstance *inst, size_t k)
{
    return k == TWODOF_FMI3_TIME_VR ? inst->live->time : inst->values[k];
}

/* Number of values of the (checked) variable vr. */
static size_t values_of(fmi3ValueReference vr)
{
    return vr == TWODOF_FMI3_TIME_VR ? 1u : twodof_fmi3_layout[vr].size;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    size_t i, j, k = 0;
    if (instance == NULL
        || !can_access(INST, "fmi3GetFloat64", READABLE, valueReferences, nValueReferences,
                       values, nValues, TWODOF_REAL, 0))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        for (j = 0; j < values_of(valueReferences[i]); j++)
            values[k++] = value_at(INST, valueReferences[i] + j);
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    size_t i, j, k = 0;
    if (instance == NULL
        || !can_access(INST, "fmi3GetInt32", READABLE, valueReferences, nValueReferences,
                       values, nValues, TWODOF_INTEGER, 0))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        for (j = 0; j < values_of(valueReferences[i]); j++)
            values[k++] = (fmi3Int32)INST->values[valueReferences[i] + j];
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    size_t i, j, k = 0;
    if (instance == NULL
        || !can_access(INST, "fmi3GetBoolean", READABLE, valueReferences, nValueReferences,
                       values, nValues, TWODOF_BOOLEAN, 0))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        for (j = 0; j < values_of(valueReferences[i]); j++)
            values[k++] = INST->values[valueReferences[i] + j] != 0.0 ? fmi3True : fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    size_t i, j, k = 0;
    int retune;
    if (instance == NULL
        || !can_access(INST, "fmi3SetFloat64", SETTABLE, valueReferences, nValueReferences,
                       values, nValues, TWODOF_REAL, 1))
        return fmi3Error;
    retune = twodof_retune_begin(INST, valueReferences, nValueReferences);
    for (i = 0; i < nValueReferences; i++)
        for (j = 0; j < values_of(valueReferences[i]); j++)
            INST->values[valueReferences[i] + j] = values[k++];
    return retune ? (fmi3Status)twodof_retune(INST, "fmi3SetFloat64") : fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    size_t i, j, k = 0;
    int retune;
    if (instance == NULL
        || !can_access(INST, "fmi3SetInt32", SETTABLE, valueReferences, nValueReferences,
                       values, nValues, TWODOF_INTEGER, 1))
        return fmi3Error;
    retune = twodof_retune_begin(INST, valueReferences, nValueReferences);
    for (i = 0; i < nValueReferences; i++)
        for (j = 0; j < values_of(valueReferences[i]); j++)
            INST->values[valueReferences[i] + j] = (double)values[k++];
    return retune ? (fmi3Status)twodof_retune(INST, "fmi3SetInt32") : fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    size_t i, j, k = 0;
    int retune;
    if (instance == NULL
        || !can_access(INST, "fmi3SetBoolean", SETTABLE, valueReferences, nValueReferences,
                       values, nValues, TWODOF_BOOLEAN, 1))
        return fmi3Error;
    retune = twodof_retune_begin(INST, valueReferences, nValueReferences);
    for (i = 0; i < nValueReferences; i++)
        for (j = 0; j < values_of(valueReferences[i]); j++)
            INST->values[valueReferences[i] + j] = values[k++] ? 1.0 : 0.0;
    return retune ? (fmi3Status)twodof_retune(INST, "fmi3SetBoolean") : fmi3OK;
}

/* A type this FMU has no variable of: zero value references are no access, others an error. */
static fmi3Status no_such_type(fmi3Instance instance, const char *function, unsigned states,
                               const char *type, const fmi3ValueReference vr[], size_t nvr)
{
    if (instance == NULL || !twodof_allowed(INST, function, states)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)twodof_error(INST, "%s: %s: no %s variable with value reference %u",
                                    INST->name, function, type, vr ? (unsigned)vr[0] : 0u);
}

#define NO_GETTER(TYPE, CTYPE)                                                                \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, CTYPE values[], size_t nValues)         \
    {                                                                                         \
        (void)values;                                                                         \
        (void)nValues;                                                                        \
        return no_such_type(instance, "fmi3Get" #TYPE, READABLE, #TYPE, valueReferences,      \
                            nValueReferences);                                                \
    }
#define NO_SETTER(TYPE, CTYPE)                                                                \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const CTYPE values[], size_t nValues)   \
    {                                                                                         \
        (void)values;                                                                         \
        (void)nValues;                                                                        \
        return no_such_type(instance, "fmi3Set" #TYPE, SETTABLE, #TYPE, valueReferences,      \
                            nValueReferences);                                                \
    }

NO_GETTER(Float32, fmi3Float32)
NO_GETTER(Int8, fmi3Int8)
NO_GETTER(UInt8, fmi3UInt8)
NO_GETTER(Int16, fmi3Int16)
NO_GETTER(UInt16, fmi3UInt16)
NO_GETTER(UInt32, fmi3UInt32)
NO_GETTER(Int64, fmi3Int64)
NO_GETTER(UInt64, fmi3UInt64)
NO_GETTER(String, fmi3String)
NO_SETTER(Float32, fmi3Float32)
NO_SETTER(Int8, fmi3Int8)
NO_SETTER(UInt8, fmi3UInt8)
NO_SETTER(Int16, fmi3Int16)
NO_SETTER(UInt16, fmi3UInt16)
NO_SETTER(UInt32, fmi3UInt32)
NO_SETTER(Int64, fmi3Int64)
NO_SETTER(UInt64, fmi3UInt64)
NO_SETTER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_such_type(instance, "fmi3GetBinary", READABLE, "Binary", valueReferences,
                        nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_such_type(instance, "fmi3SetBinary", SETTABLE, "Binary", valueReferences,
                        nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)values;
    return no_such_type(instance, "fmi3GetClock", READABLE, "Clock", valueReferences,
                        nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)values;
    return no_such_type(instance, "fmi3SetClock", SETTABLE, "Clock", valueReferences,
                        nValueReferences);
}

/* -- FMU state ---------------------------------------------------------------------------- */

/* As in FMI 2.0: a state argument that is not a state of this FMU, or missing, is refused
 * (fmi3Error, and nothing changes, not the call-sequence state either). */

/* Whether FMUState, handed in by the host, is a state block of this FMU (header and size). */
static int own_state(TwodofInstance *inst, fmi3FMUState FMUState)
{
    return FMUState != NULL
           && twodof_snapshot_matches(inst, (const TwodofSnapshot *)FMUState,
                                      (size_t)inst->live->size);
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    size_t size;
    if (instance == NULL || !twodof_allowed(INST, "fmi3GetFMUState", STATE_CALLS))
        return fmi3Error;
    if (FMUState == NULL)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3GetFMUState: FMUState is NULL",
                                         INST->name);
    size = (size_t)INST->live->size;
    if (*FMUState == NULL) {
        *FMUState = INST->host.allocate(1, size);
        if (*FMUState == NULL)
            return (fmi3Status)twodof_error(INST, "%s: fmi3GetFMUState: out of memory",
                                            INST->name);
    } else if (!own_state(INST, *FMUState)) {
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3GetFMUState: *FMUState is not a state "
                                         "of this FMU", INST->name);
    }
    memcpy(*FMUState, INST->live, size);
    return fmi3OK;
}

/* The whole instance state comes back, the call-sequence state included, once it has passed
 * every check of twodof_check_state; a refused state changes nothing. */
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    const TwodofSnapshot *snap = (const TwodofSnapshot *)FMUState;
    TwodofMessage why;
    if (instance == NULL || !twodof_allowed(INST, "fmi3SetFMUState", STATE_CALLS))
        return fmi3Error;
    if (snap == NULL)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SetFMUState: FMUState is NULL",
                                         INST->name);
    if (twodof_check_state(INST, snap, (size_t)snap->size, &why) != TWODOF_OK)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SetFMUState: state refused: %s",
                                         INST->name, why.text);
    memcpy(INST->live, INST->candidate, (size_t)INST->live->size);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    if (instance == NULL || !twodof_allowed(INST, "fmi3FreeFMUState", STATE_CALLS))
        return fmi3Error;
    if (FMUState == NULL || *FMUState == NULL) return fmi3OK;
    INST->host.release(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    if (instance == NULL || !twodof_allowed(INST, "fmi3SerializedFMUStateSize", STATE_CALLS))
        return fmi3Error;
    if (FMUState == NULL || size == NULL)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SerializedFMUStateSize: NULL argument",
                                         INST->name);
    if (!own_state(INST, FMUState))
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SerializedFMUStateSize: FMUState is "
                                         "not a state of this FMU", INST->name);
    *size = (size_t)((const TwodofSnapshot *)FMUState)->size;
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    const TwodofSnapshot *snap = (const TwodofSnapshot *)FMUState;
    if (instance == NULL || !twodof_allowed(INST, "fmi3SerializeFMUState", STATE_CALLS))
        return fmi3Error;
    if (snap == NULL || serializedState == NULL)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SerializeFMUState: NULL argument",
                                         INST->name);
    if (!own_state(INST, FMUState))
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SerializeFMUState: FMUState is not a "
                                         "state of this FMU", INST->name);
    if (size < (size_t)snap->size)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3SerializeFMUState: buffer of %lu "
                                         "bytes, the state needs %lu", INST->name,
                                         (unsigned long)size, (unsigned long)snap->size);
    memcpy(serializedState, snap, (size_t)snap->size);
    return fmi3OK;
}

/* The bytes become a state only once they pass every check of twodof_check_state (the same
 * as fmi3SetFMUState makes): a refused state changes nothing, *FMUState included. */
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    TwodofMessage why;
    void *copy;
    if (instance == NULL || !twodof_allowed(INST, "fmi3DeserializeFMUState", STATE_CALLS))
        return fmi3Error;
    if (serializedState == NULL || FMUState == NULL)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3DeserializeFMUState: NULL argument",
                                         INST->name);
    if (twodof_check_state(INST, serializedState, size, &why) != TWODOF_OK)
        return (fmi3Status)twodof_refuse(INST, "%s: fmi3DeserializeFMUState: not a serialized "
                                         "state of this FMU: %s", INST->name, why.text);
    /* as fmi3GetFMUState: a state given on entry is overwritten, else a new one is made */
    if (*FMUState != NULL) {
        if (!own_state(INST, *FMUState))
            return (fmi3Status)twodof_refuse(INST, "%s: fmi3DeserializeFMUState: *FMUState is "
                                             "not a state of this FMU", INST->name);
        copy = *FMUState;
    } else {
        copy = INST->host.allocate(1, size);
        if (copy == NULL)
            return (fmi3Status)twodof_error(INST, "%s: fmi3DeserializeFMUState: out of memory",
                                            INST->name);
    }
    memcpy(copy, INST->candidate, size);
    *FMUState = copy;
    return fmi3OK;
}

/* -- stepping ------------------------------------------------------------------------------ */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    TwodofStatus status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance == NULL || !twodof_allowed(INST, "fmi3DoStep", TWODOF_STEP_COMPLETE))
        return fmi3Error;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL
        || lastSuccessfulTime == NULL)
        return (fmi3Status)twodof_error(INST, "%s: fmi3DoStep: NULL out argument", INST->name);
    status = twodof_do_step(INST, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;  /* no event mode, no clocks */
    *terminateSimulation = fmi3False;  /* the FMU never asks to end the simulation */
    *earlyReturn = fmi3False;          /* every step completes */
    *lastSuccessfulTime = INST->live->time;  /* t + h, or t if the step failed */
    return (fmi3Status)status;
}

/* -- what this FMU does not provide --------------------------------------------------------- */

static fmi3Status not_supported(fmi3Instance instance, const char *function, const char *why)
{
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)twodof_error(INST, "%s: %s is not supported (%s)", INST->name, function,
                                    why);
}

#define NO_EVENT_MODE "hasEventMode is false"
#define NO_CLOCKS "the FMU has no clocks"
#define NO_ME "a Co-Simulation FMU, no Model Exchange"

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    return not_supported(instance, "fmi3EnterEventMode", NO_EVENT_MODE);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return not_supported(instance, "fmi3EnterStepMode", NO_EVENT_MODE
                         ": fmi3ExitInitializationMode enters Step Mode");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return not_supported(instance, "fmi3EvaluateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    return not_supported(instance, "fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return not_supported(instance, "fmi3GetNumberOfVariableDependencies",
                         "providesPerElementDependencies is false");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return not_supported(instance, "fmi3GetVariableDependencies",
                         "providesPerElementDependencies is false");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return not_supported(instance, "fmi3GetDirectionalDerivative",
                         "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return not_supported(instance, "fmi3GetAdjointDerivative",
                         "providesAdjointDerivatives is false");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return not_supported(instance, "fmi3GetOutputDerivatives",
                         "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return not_supported(instance, "fmi3EnterConfigurationMode",
                         "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return not_supported(instance, "fmi3ExitConfigurationMode",
                         "the FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return not_supported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    return not_supported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return not_supported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_supported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return not_supported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_supported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return not_supported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_supported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return not_supported(instance, "fmi3ActivateModelPartition", "no Scheduled Execution");
}

/* Model Exchange: an instance of this FMU is never a Model Exchange one. */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return not_supported(instance, "fmi3EnterContinuousTimeMode", NO_ME);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return not_supported(instance, "fmi3CompletedIntegratorStep", NO_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return not_supported(instance, "fmi3SetTime", NO_ME);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return not_supported(instance, "fmi3SetContinuousStates", NO_ME);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives; (void)nContinuousStates;
    return not_supported(instance, "fmi3GetContinuousStateDerivatives", NO_ME);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    (void)eventIndicators; (void)nEventIndicators;
    return not_supported(instance, "fmi3GetEventIndicators", NO_ME);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return not_supported(instance, "fmi3GetContinuousStates", NO_ME);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals; (void)nContinuousStates;
    return not_supported(instance, "fmi3GetNominalsOfContinuousStates", NO_ME);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return not_supported(instance, "fmi3GetNumberOfEventIndicators", NO_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return not_supported(instance, "fmi3GetNumberOfContinuousStates", NO_ME);
}
