/*
 * twodof_instance.c -- instance memory, snapshots, logging and the call-sequence checks.
 */
#include "twodof_instance.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LOG_MESSAGE_SIZE 1024

static size_t round16(size_t n)
{
    return (n + 15u) & ~(size_t)15u;
}

/* Offset of the model state in a snapshot: after header, values and resolutions. */
static size_t model_offset(size_t n_values, size_t n_quantizers)
{
    return round16(sizeof(TwodofSnapshot) + sizeof(double) * (n_values + n_quantizers));
}

size_t twodof_snapshot_size(const TwodofComponent *component)
{
    const TwodofInterface *itf = component->interface;
    return model_offset(itf->n_variables, itf->n_quantizers) + round16(component->state_size);
}

void twodof_snapshot_parts(TwodofSnapshot *snap, double **values, double **resolutions,
                           void **model)
{
    unsigned char *base = (unsigned char *)snap;
    *values = (double *)(base + sizeof(TwodofSnapshot));
    *resolutions = *values + snap->n_values;
    *model = base + model_offset((size_t)snap->n_values, (size_t)snap->n_quantizers);
}

/* -- memory ------------------------------------------------------------------------------- */

/* canNotUseMemoryManagementFunctions="true": a host may pass no allocator; use libc then. */
static void *system_allocate(size_t count, size_t size)
{
    return calloc(count, size);
}

static void system_release(void *p)
{
    free(p);
}

/* The header of a fresh snapshot of this component (values etc. are set by the caller). */
static void snapshot_header(const TwodofComponent *component, TwodofSnapshot *snap)
{
    const TwodofInterface *itf = component->interface;
    memset(snap, 0, sizeof *snap);
    snap->magic = TWODOF_STATE_MAGIC;
    snap->version = TWODOF_STATE_VERSION;
    snap->size = (uint64_t)twodof_snapshot_size(component);
    strncpy(snap->guid, itf->guid, sizeof snap->guid - 1);
    snap->n_values = (uint64_t)itf->n_variables;
    snap->n_quantizers = (uint64_t)itf->n_quantizers;
    snap->model_size = (uint64_t)component->state_size;
    snap->phase = TWODOF_INSTANTIATED;
}

TwodofInstance *twodof_instance_new(const TwodofComponent *component, const char *name,
                                    const TwodofHost *host, int logging_on)
{
    const TwodofInterface *itf = component->interface;
    void *(*allocate)(size_t, size_t) = system_allocate;
    void (*release)(void *) = system_release;
    size_t head = round16(sizeof(TwodofInstance));
    size_t snap = twodof_snapshot_size(component);
    size_t inputs = round16(sizeof(double) * (itf->n_inputs + 1));
    /* the live state, then a candidate and a fresh one for twodof_check_state */
    size_t states = 3 * snap;
    size_t total = head + states + inputs + strlen(name) + 1;
    unsigned char *block;
    TwodofInstance *inst;
    if (host->allocate != NULL && host->release != NULL) {
        allocate = host->allocate;
        release = host->release;
    }
    block = (unsigned char *)allocate(1, total);
    if (block == NULL) return NULL;
    memset(block, 0, total);
    inst = (TwodofInstance *)block;
    inst->component = component;
    inst->host = *host;
    inst->host.allocate = allocate;
    inst->host.release = release;
    /* errors are always reported; the debug categories follow loggingOn */
    inst->log_enabled = logging_on ? TWODOF_LOG_EVERYTHING : (TWODOF_LOG_ERROR | TWODOF_LOG_FATAL);
    inst->live = (TwodofSnapshot *)(block + head);
    inst->candidate = (TwodofSnapshot *)(block + head + snap);
    inst->fresh = (TwodofSnapshot *)(block + head + 2 * snap);
    snapshot_header(component, inst->fresh);  /* only its layout is used */
    inst->applied = (double *)(block + head + states);
    memcpy(block + head + states + inputs, name, strlen(name) + 1);
    inst->name = (const char *)(block + head + states + inputs);
    twodof_instance_reset(inst);
    return inst;
}

void twodof_instance_free(TwodofInstance *inst)
{
    inst->host.release(inst);
}

void twodof_instance_reset(TwodofInstance *inst)
{
    const TwodofInterface *itf = inst->component->interface;
    size_t i;
    memset(inst->live, 0, twodof_snapshot_size(inst->component));
    snapshot_header(inst->component, inst->live);
    twodof_snapshot_parts(inst->live, &inst->values, &inst->resolutions, &inst->model);
    for (i = 0; i < itf->n_variables; i++) inst->values[i] = itf->variables[i].start;
}

int twodof_snapshot_matches(const TwodofInstance *inst, const TwodofSnapshot *snap,
                            size_t size)
{
    const TwodofSnapshot *live = inst->live;
    if (size < sizeof(TwodofSnapshot)) return 0;
    return snap->magic == TWODOF_STATE_MAGIC && snap->version == TWODOF_STATE_VERSION
           && snap->size == live->size && (size_t)snap->size == size
           && memcmp(snap->guid, live->guid, sizeof snap->guid) == 0
           && snap->n_values == live->n_values && snap->n_quantizers == live->n_quantizers
           && snap->model_size == live->model_size
           && (snap->phase & TWODOF_ANY_STATE) != 0 && (snap->phase & (snap->phase - 1)) == 0;
}

/* -- logging ------------------------------------------------------------------------------- */

static const char *const CATEGORY_NAMES[] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"
};

/* The category bit of a message with this status (pythonfmu's naming: logStatus<Status>). */
static unsigned category_of(TwodofStatus status)
{
    switch (status) {
    case TWODOF_STATUS_WARNING: return TWODOF_LOG_WARNING;
    case TWODOF_STATUS_DISCARD: return TWODOF_LOG_DISCARD;
    case TWODOF_STATUS_ERROR: return TWODOF_LOG_ERROR;
    case TWODOF_STATUS_FATAL: return TWODOF_LOG_FATAL;
    default: return TWODOF_LOG_ALL;
    }
}

static const char *category_name(unsigned bit)
{
    unsigned i;
    for (i = 0; i < 5; i++)
        if (bit == (1u << i)) return CATEGORY_NAMES[i];
    return "logAll";
}

static void vlog(const TwodofInstance *inst, TwodofStatus status, const char *format,
                 va_list args)
{
    char message[LOG_MESSAGE_SIZE];
    unsigned category = category_of(status);
    if (inst->host.log == NULL || inst->host.logger == NULL
        || !(inst->log_enabled & (category | TWODOF_LOG_ALL)))
        return;
    vsnprintf(message, sizeof message, format, args);
    /* the message goes as it is: hosts such as fmpy do not expand a format string */
    inst->host.log(inst, status, category_name(category), message);
}

void twodof_log(const TwodofInstance *inst, TwodofStatus status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(inst, status, format, args);
    va_end(args);
}

TwodofStatus twodof_error(TwodofInstance *inst, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(inst, TWODOF_STATUS_ERROR, format, args);
    va_end(args);
    inst->live->phase = TWODOF_ERROR;
    return TWODOF_STATUS_ERROR;
}

TwodofStatus twodof_refuse(TwodofInstance *inst, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(inst, TWODOF_STATUS_ERROR, format, args);
    va_end(args);
    return TWODOF_STATUS_ERROR;
}

int twodof_set_category(TwodofInstance *inst, const char *name, int on)
{
    unsigned i;
    for (i = 0; i < 5; i++) {
        if (strcmp(name, CATEGORY_NAMES[i]) == 0) {
            if (on) inst->log_enabled |= 1u << i;
            else inst->log_enabled &= ~(1u << i);
            return 1;
        }
    }
    return 0;
}

/* -- call sequence ------------------------------------------------------------------------- */

/* The state's name in the standard of the instance's layer (FMI 3.0 calls it Step Mode). */
static const char *phase_name(const TwodofInstance *inst, unsigned phase)
{
    switch (phase) {
    case TWODOF_INSTANTIATED: return "Instantiated";
    case TWODOF_INITIALIZATION_MODE: return "InitializationMode";
    case TWODOF_STEP_COMPLETE: return inst->host.fmi_version == 3 ? "StepMode" : "StepComplete";
    case TWODOF_TERMINATED: return "Terminated";
    case TWODOF_ERROR: return "Error";
    default: return "unknown";
    }
}

int twodof_allowed(TwodofInstance *inst, const char *function, unsigned mask)
{
    if (inst->live->phase & mask) return 1;
    twodof_error(inst, "%s: %s must not be called in state %s (FMI %d.0 call sequence)",
                 inst->name, function, phase_name(inst, inst->live->phase),
                 inst->host.fmi_version);
    return 0;
}
