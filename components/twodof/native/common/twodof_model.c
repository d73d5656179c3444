/*
 * twodof_model.c -- what twodof/fmu/slave.py does around a model, for every native component:
 * parameter checks, limits of actuating inputs, resolutions, clipping, quantization and the
 * NaN/inf input check, with the Python slave's messages word for word; and the check of an
 * FMU state that comes back (twodof_check_state).
 */
#include "twodof_instance.h"

#include <stdio.h>
#include <string.h>

#include "numerics.h"

#define TEXT 64

/* A value of variable var as the Python slave prints it (repr, int, True/False). */
static char *format_value(const TwodofVariable *var, double v, char *buf, size_t size)
{
    if (var->type == TWODOF_INTEGER) snprintf(buf, size, "%lld", (long long)v);
    else if (var->type == TWODOF_BOOLEAN) snprintf(buf, size, "%s", v != 0.0 ? "True" : "False");
    else twodof_format_real(buf, size, v);
    return buf;
}

char *twodof_format_value(const TwodofInstance *inst, size_t vr, char *buf, size_t size)
{
    return format_value(&inst->component->interface->variables[vr], inst->values[vr], buf,
                        size);
}

/* -- ExitInitializationMode ----------------------------------------------------------------- */

/* Every parameter finite (unless allowed infinite) and inside its declared range. */
static int check_parameters(const TwodofInstance *inst, const double *values,
                            TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    char value[TEXT];
    size_t vr;
    for (vr = 0; vr < itf->n_variables; vr++) {
        const TwodofVariable *var = &itf->variables[vr];
        double v = values[vr];
        if (var->causality != TWODOF_PARAMETER) continue;
        format_value(var, v, value, sizeof value);
        if (var->type == TWODOF_REAL
            && (twodof_isnan(v) || (!twodof_isfinite(v) && !var->allow_infinite))) {
            snprintf(error->text, sizeof error->text, "parameter %s = %s is not finite",
                     var->name, value);
            return TWODOF_FAILED;
        }
        if (!(var->minimum <= v && v <= var->maximum)) {
            snprintf(error->text, sizeof error->text, "parameter %s = %s is outside its range %s",
                     var->name, value, var->range_text);
            return TWODOF_FAILED;
        }
    }
    return TWODOF_OK;
}

/* The limits of each actuating input form an interval (saturation.check_limits). */
static int check_limits(const TwodofInstance *inst, const double *values, TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    char lo[TEXT], hi[TEXT];
    size_t i;
    for (i = 0; i < itf->n_inputs; i++) {
        const TwodofInput *in = &itf->inputs[i];
        double lower, upper;
        if (in->lower_vr < 0) continue;
        lower = values[in->lower_vr];
        upper = values[in->upper_vr];
        twodof_format_real(lo, sizeof lo, lower);
        twodof_format_real(hi, sizeof hi, upper);
        if (twodof_isnan(lower) || twodof_isnan(upper)) {
            snprintf(error->text, sizeof error->text, "limits of %s must not be NaN, got [%s, %s]",
                     in->name, lo, hi);
            return TWODOF_FAILED;
        }
        if (lower > upper) {
            snprintf(error->text, sizeof error->text,
                     "limits of %s are inverted: %s_min = %s > %s_max = %s", in->name, in->name,
                     lo, in->name, hi);
            return TWODOF_FAILED;
        }
    }
    return TWODOF_OK;
}

/* The quantization step of each quantized output, from its resolution parameter. */
static int resolve_resolutions(const TwodofInstance *inst, const double *values,
                               double *resolutions, TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    char value[TEXT];
    size_t i;
    for (i = 0; i < itf->n_quantizers; i++) {
        const TwodofQuantizer *q = &itf->quantizers[i];
        double v = values[q->resolution_vr];
        double resolution = v;
        twodof_format_real(value, sizeof value, v);
        if (q->per_revolution
            && twodof_counts_resolution(v, TWODOF_TWO_PI, &resolution) != 0) {
            snprintf(error->text, sizeof error->text,
                     "counts must be a finite number >= 0, got %s", value);
            return TWODOF_FAILED;
        }
        if (resolution < 0.0) {
            snprintf(error->text, sizeof error->text, "parameter %s = %s must be >= 0",
                     itf->variables[q->resolution_vr].name, value);
            return TWODOF_FAILED;
        }
        resolutions[i] = resolution;
    }
    return TWODOF_OK;
}

/* Move each quantized output's exact value to its local and quantize the output. */
static int quantize_outputs(TwodofInstance *inst, TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    size_t i;
    for (i = 0; i < itf->n_quantizers; i++) {
        const TwodofQuantizer *q = &itf->quantizers[i];
        double exact = inst->values[q->output_vr];
        int status = twodof_quantize(exact, inst->resolutions[i], &inst->values[q->output_vr]);
        inst->values[q->exact_vr] = exact;
        if (status != TWODOF_NUM_OK) return twodof_fail(error, twodof_numerics_message(status));
    }
    return TWODOF_OK;
}

/* The applied value of each actuating input: the input clipped to its limits. */
static double clipped(const TwodofInstance *inst, const TwodofInput *in)
{
    double u = inst->values[in->vr];
    if (in->lower_vr < 0) return u;
    return twodof_saturate(u, inst->values[in->lower_vr], inst->values[in->upper_vr]);
}

TwodofStatus twodof_exit_initialization(TwodofInstance *inst)
{
    const TwodofComponent *c = inst->component;
    const TwodofInterface *itf = c->interface;
    TwodofMessage error;
    size_t i;
    error.text[0] = '\0';
    if (check_parameters(inst, inst->values, &error) != TWODOF_OK
        || check_limits(inst, inst->values, &error) != TWODOF_OK
        || resolve_resolutions(inst, inst->values, inst->resolutions, &error) != TWODOF_OK
        || c->setup(inst->model, inst->values, &error) != TWODOF_OK
        || (c->start != NULL
            && c->start(inst->model, inst->values, inst->live->time, &error) != TWODOF_OK)
        || quantize_outputs(inst, &error) != TWODOF_OK)
        return twodof_error(inst, "%s: initialization failed: %s", inst->name, error.text);
    for (i = 0; i < itf->n_inputs; i++) {
        const TwodofInput *in = &itf->inputs[i];
        if (in->applied_vr >= 0) inst->values[in->applied_vr] = clipped(inst, in);
    }
    inst->live->phase = TWODOF_STEP_COMPLETE;
    return TWODOF_STATUS_OK;
}

/* -- DoStep -------------------------------------------------------------------------------- */

TwodofStatus twodof_do_step(TwodofInstance *inst, double t, double h)
{
    const TwodofComponent *c = inst->component;
    const TwodofInterface *itf = c->interface;
    TwodofMessage error;
    char time[TEXT], value[TEXT];
    size_t i;
    if (!(h > 0.0 && twodof_isfinite(h))) {
        twodof_format_real(value, sizeof value, h);
        return twodof_error(inst, "%s: doStep at t = %s s failed: communication step size %s "
                            "must be > 0 and finite", inst->name,
                            twodof_format_real(time, sizeof time, t), value);
    }
    for (i = 0; i < itf->n_inputs; i++) {
        const TwodofInput *in = &itf->inputs[i];
        if (!twodof_isfinite(inst->values[in->vr])) {
            twodof_format_real(time, sizeof time, t);
            return twodof_error(inst, "%s: doStep at t = %s s failed: input %s = %s at t = %s s "
                                "is not finite", inst->name, time, in->name,
                                twodof_format_real(value, sizeof value, inst->values[in->vr]),
                                time);
        }
        inst->applied[i] = clipped(inst, in);
        if (in->applied_vr >= 0) inst->values[in->applied_vr] = inst->applied[i];
    }
    error.text[0] = '\0';
    if (c->step(inst->model, inst->values, inst->applied, t, h, &error) != TWODOF_OK
        || quantize_outputs(inst, &error) != TWODOF_OK)
        return twodof_error(inst, "%s: doStep at t = %s s failed: %s", inst->name,
                            twodof_format_real(time, sizeof time, t), error.text);
    inst->live->time = t + h;
    return TWODOF_STATUS_OK;
}

/* -- tunable parameters set between steps --------------------------------------------------- */

int twodof_retune_begin(TwodofInstance *inst, const unsigned int *vr, size_t nvr)
{
    size_t i;
    if (inst->live->phase != TWODOF_STEP_COMPLETE) return 0;
    for (i = 0; i < nvr; i++) {
        if (inst->component->interface->variables[vr[i]].causality == TWODOF_PARAMETER) {
            memcpy(inst->candidate, inst->live, (size_t)inst->live->size);
            return 1;
        }
    }
    return 0;
}

TwodofStatus twodof_retune(TwodofInstance *inst, const char *function)
{
    TwodofRetuneFunction retune = inst->component->interface->retune;
    TwodofMessage error;
    const char *what = "";
    error.text[0] = '\0';
    if (check_parameters(inst, inst->values, &error) != TWODOF_OK) {
        what = "nothing is set: ";
    } else if (retune != NULL && retune(inst->model, inst->values, &error) != TWODOF_OK) {
        what = "retune failed, nothing is set: ";
    } else {
        return TWODOF_STATUS_OK;
    }
    memcpy(inst->live, inst->candidate, (size_t)inst->live->size);
    return twodof_error(inst, "%s: %s: %s%s", inst->name, function, what, error.text);
}

/* -- SetFMUstate, DeSerializeFMUstate -------------------------------------------------------- */

/* A GUID read from a state, printable whatever the bytes are. */
static void printable_guid(const char *guid, size_t size, char *out, size_t out_size)
{
    size_t i;
    for (i = 0; i < size && i + 1 < out_size && guid[i] != '\0'; i++)
        out[i] = (guid[i] >= 0x20 && guid[i] < 0x7f) ? guid[i] : '?';
    out[i] = '\0';
}

/* The header of a state: this FMU's format, GUID, sizes and layout, a known phase. */
static int check_header(const TwodofInstance *inst, const TwodofSnapshot *head, size_t size,
                        TwodofMessage *why)
{
    const TwodofComponent *c = inst->component;
    const TwodofInterface *itf = c->interface;
    size_t expected = twodof_snapshot_size(c);
    char text[TEXT], guid[sizeof head->guid];
    if (head->magic != TWODOF_STATE_MAGIC) {
        snprintf(why->text, sizeof why->text, "%lu bytes without the twodof state tag "
                 "(magic number 0x%08lx), a state of %s has %lu", (unsigned long)size,
                 (unsigned long)head->magic, itf->model_identifier, (unsigned long)expected);
        return TWODOF_FAILED;
    }
    if (head->version != TWODOF_STATE_VERSION) {
        snprintf(why->text, sizeof why->text, "state format version %lu; this %s reads "
                 "version %u", (unsigned long)head->version, itf->model_identifier,
                 TWODOF_STATE_VERSION);
        return TWODOF_FAILED;
    }
    if (memcmp(head->guid, inst->live->guid, sizeof head->guid) != 0) {
        printable_guid(head->guid, sizeof head->guid, guid, sizeof guid);
        snprintf(why->text, sizeof why->text, "a state of another FMU or build (GUID %s); this "
                 "%s has GUID %s", guid, itf->model_identifier, itf->guid);
        return TWODOF_FAILED;
    }
    if (size != expected || head->size != (uint64_t)size) {
        snprintf(why->text, sizeof why->text, "%lu bytes (header: %llu), a state of %s has %lu",
                 (unsigned long)size, (unsigned long long)head->size, itf->model_identifier,
                 (unsigned long)expected);
        return TWODOF_FAILED;
    }
    if (head->n_values != itf->n_variables || head->n_quantizers != itf->n_quantizers
        || head->model_size != c->state_size || head->reserved != 0) {
        snprintf(why->text, sizeof why->text, "a layout of %llu variables, %llu quantizers and "
                 "%llu model bytes; %s has %lu, %lu and %lu", (unsigned long long)head->n_values,
                 (unsigned long long)head->n_quantizers, (unsigned long long)head->model_size,
                 itf->model_identifier, (unsigned long)itf->n_variables,
                 (unsigned long)itf->n_quantizers, (unsigned long)c->state_size);
        return TWODOF_FAILED;
    }
    if ((head->phase & TWODOF_ANY_STATE) == 0 || (head->phase & ~TWODOF_ANY_STATE) != 0
        || (head->phase & (head->phase - 1)) != 0) {
        snprintf(why->text, sizeof why->text, "unknown instance state 0x%lx",
                 (unsigned long)head->phase);
        return TWODOF_FAILED;
    }
    if (!twodof_isfinite(head->time)) {
        snprintf(why->text, sizeof why->text, "time = %s s is not finite",
                 twodof_format_real(text, sizeof text, head->time));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

/* Every value of its variable's type, as SetInteger/SetBoolean (FMI 3.0: SetInt32) can write it. */
static int check_types(const TwodofInterface *itf, const double *values, TwodofMessage *why)
{
    char text[TEXT];
    size_t vr;
    for (vr = 0; vr < itf->n_variables; vr++) {
        const TwodofVariable *var = &itf->variables[vr];
        double v = values[vr];
        if (var->type == TWODOF_INTEGER
            && !(v >= -2147483648.0 && v <= 2147483647.0 && (double)(long long)v == v)) {
            snprintf(why->text, sizeof why->text, "variable %s = %s is not an Integer value",
                     var->name, twodof_format_real(text, sizeof text, v));
            return TWODOF_FAILED;
        }
        if (var->type == TWODOF_BOOLEAN && v != 0.0 && v != 1.0) {
            snprintf(why->text, sizeof why->text, "variable %s = %s is not a Boolean value",
                     var->name, twodof_format_real(text, sizeof text, v));
            return TWODOF_FAILED;
        }
    }
    return TWODOF_OK;
}

/* Not yet initialized: only parameters and inputs can differ from their start values, and
 * neither a resolution nor the model state is set yet. */
static int check_uninitialized(const TwodofInstance *inst, const double *values,
                               const double *resolutions, const unsigned char *model,
                               TwodofMessage *why)
{
    const TwodofComponent *c = inst->component;
    const TwodofInterface *itf = c->interface;
    const double zero = 0.0;
    char text[TEXT], start[TEXT];
    size_t i;
    for (i = 0; i < itf->n_variables; i++) {
        const TwodofVariable *var = &itf->variables[i];
        if (var->causality == TWODOF_PARAMETER || var->causality == TWODOF_INPUT) continue;
        if (memcmp(&values[i], &var->start, sizeof zero) != 0) {
            snprintf(why->text, sizeof why->text, "%s %s = %s before initialization, where it "
                     "has its start value %s", var->causality == TWODOF_OUTPUT ? "output"
                     : var->causality == TWODOF_LOCAL ? "local" : "calculated parameter",
                     var->name, format_value(var, values[i], text, sizeof text),
                     format_value(var, var->start, start, sizeof start));
            return TWODOF_FAILED;
        }
    }
    for (i = 0; i < itf->n_quantizers; i++) {
        if (memcmp(&resolutions[i], &zero, sizeof zero) != 0) {
            snprintf(why->text, sizeof why->text, "resolution of %s = %s before initialization",
                     itf->quantizers[i].name,
                     twodof_format_real(text, sizeof text, resolutions[i]));
            return TWODOF_FAILED;
        }
    }
    for (i = 0; i < c->state_size; i++)
        if (model[i] != 0) return twodof_fail(why, "a model state before initialization");
    return TWODOF_OK;
}

/* Initialized: the parameters pass ExitInitializationMode's checks, and resolutions,
 * calculated parameters and the model state are what they give. */
static int check_initialized(TwodofInstance *inst, const double *values,
                             const double *resolutions, const void *model, TwodofMessage *why)
{
    const TwodofComponent *c = inst->component;
    const TwodofInterface *itf = c->interface;
    double *fresh_values, *fresh_resolutions;
    void *fresh_model;
    char text[TEXT], expected[TEXT];
    size_t i;
    twodof_snapshot_parts(inst->fresh, &fresh_values, &fresh_resolutions, &fresh_model);
    if (check_parameters(inst, values, why) != TWODOF_OK
        || check_limits(inst, values, why) != TWODOF_OK
        || resolve_resolutions(inst, values, fresh_resolutions, why) != TWODOF_OK)
        return TWODOF_FAILED;
    for (i = 0; i < itf->n_quantizers; i++) {
        if (memcmp(&resolutions[i], &fresh_resolutions[i], sizeof resolutions[i]) != 0) {
            snprintf(why->text, sizeof why->text, "resolution of %s = %s, the parameters give %s",
                     itf->quantizers[i].name,
                     twodof_format_real(text, sizeof text, resolutions[i]),
                     twodof_format_real(expected, sizeof expected, fresh_resolutions[i]));
            return TWODOF_FAILED;
        }
    }
    /* the model these parameters give, as ExitInitializationMode builds it */
    memcpy(fresh_values, values, sizeof(double) * itf->n_variables);
    memset(fresh_model, 0, c->state_size);
    if (c->setup(fresh_model, fresh_values, why) != TWODOF_OK) return TWODOF_FAILED;
    for (i = 0; i < itf->n_variables; i++) {
        const TwodofVariable *var = &itf->variables[i];
        if (var->causality != TWODOF_CALCULATED_PARAMETER
            || memcmp(&values[i], &fresh_values[i], sizeof values[i]) == 0)
            continue;
        snprintf(why->text, sizeof why->text, "calculated parameter %s = %s, the parameters "
                 "give %s", var->name, format_value(var, values[i], text, sizeof text),
                 format_value(var, fresh_values[i], expected, sizeof expected));
        return TWODOF_FAILED;
    }
    return c->check(model, fresh_model, why);
}

int twodof_check_state(TwodofInstance *inst, const void *bytes, size_t size,
                       TwodofMessage *why)
{
    const TwodofComponent *c = inst->component;
    TwodofSnapshot head;
    double *values, *resolutions;
    void *model;
    why->text[0] = '\0';
    if (size < sizeof head) {
        snprintf(why->text, sizeof why->text, "%lu bytes, a state of %s has %lu",
                 (unsigned long)size, c->interface->model_identifier,
                 (unsigned long)twodof_snapshot_size(c));
        return TWODOF_FAILED;
    }
    memcpy(&head, bytes, sizeof head);  /* the bytes may be unaligned */
    if (check_header(inst, &head, size, why) != TWODOF_OK) return TWODOF_FAILED;
    memcpy(inst->candidate, bytes, size);
    twodof_snapshot_parts(inst->candidate, &values, &resolutions, &model);
    if (check_types(c->interface, values, why) != TWODOF_OK) return TWODOF_FAILED;
    switch (head.phase) {
    case TWODOF_INSTANTIATED:
    case TWODOF_INITIALIZATION_MODE:
        return check_uninitialized(inst, values, resolutions, (const unsigned char *)model, why);
    case TWODOF_STEP_COMPLETE:
    case TWODOF_TERMINATED:
        return check_initialized(inst, values, resolutions, model, why);
    default:
        /* the error state: nothing but getters, SetFMUstate and Reset follow, and
         * they take the values as they are */
        return TWODOF_OK;
    }
}
