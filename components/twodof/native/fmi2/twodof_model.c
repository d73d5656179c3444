/*
 * twodof_model.c -- what twodof/fmu/slave.py does around a model, for every native component:
 * parameter checks, limits of actuating inputs, resolutions, clipping, quantization and the
 * NaN/inf input check, with the Python slave's messages word for word.
 */
#include "twodof_instance.h"

#include <stdio.h>
#include <string.h>

#include "numerics.h"

#define TEXT 64

char *twodof_format_value(const TwodofInstance *inst, size_t vr, char *buf, size_t size)
{
    const TwodofVariable *var = &inst->component->interface->variables[vr];
    double v = inst->values[vr];
    if (var->type == TWODOF_INTEGER) snprintf(buf, size, "%lld", (long long)v);
    else if (var->type == TWODOF_BOOLEAN) snprintf(buf, size, "%s", v != 0.0 ? "True" : "False");
    else twodof_format_real(buf, size, v);
    return buf;
}

/* -- fmi2ExitInitializationMode ------------------------------------------------------------- */

/* Every parameter finite (unless allowed infinite) and inside its declared range. */
static int check_parameters(TwodofInstance *inst, TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    char value[TEXT];
    size_t vr;
    for (vr = 0; vr < itf->n_variables; vr++) {
        const TwodofVariable *var = &itf->variables[vr];
        double v = inst->values[vr];
        if (var->causality != TWODOF_PARAMETER) continue;
        twodof_format_value(inst, vr, value, sizeof value);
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
static int check_limits(TwodofInstance *inst, TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    char lo[TEXT], hi[TEXT];
    size_t i;
    for (i = 0; i < itf->n_inputs; i++) {
        const TwodofInput *in = &itf->inputs[i];
        double lower, upper;
        if (in->lower_vr < 0) continue;
        lower = inst->values[in->lower_vr];
        upper = inst->values[in->upper_vr];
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
static int resolve_resolutions(TwodofInstance *inst, TwodofMessage *error)
{
    const TwodofInterface *itf = inst->component->interface;
    char value[TEXT];
    size_t i;
    for (i = 0; i < itf->n_quantizers; i++) {
        const TwodofQuantizer *q = &itf->quantizers[i];
        double v = inst->values[q->resolution_vr];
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
        inst->resolutions[i] = resolution;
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

fmi2Status twodof_exit_initialization(TwodofInstance *inst)
{
    const TwodofComponent *c = inst->component;
    const TwodofInterface *itf = c->interface;
    TwodofMessage error;
    size_t i;
    error.text[0] = '\0';
    if (check_parameters(inst, &error) != TWODOF_OK || check_limits(inst, &error) != TWODOF_OK
        || resolve_resolutions(inst, &error) != TWODOF_OK
        || c->setup(inst->model, inst->values, &error) != TWODOF_OK
        || quantize_outputs(inst, &error) != TWODOF_OK)
        return twodof_error(inst, "%s: initialization failed: %s", inst->name, error.text);
    for (i = 0; i < itf->n_inputs; i++) {
        const TwodofInput *in = &itf->inputs[i];
        if (in->applied_vr >= 0) inst->values[in->applied_vr] = clipped(inst, in);
    }
    inst->live->phase = TWODOF_STEP_COMPLETE;
    return fmi2OK;
}

/* -- fmi2DoStep ---------------------------------------------------------------------------- */

fmi2Status twodof_do_step(TwodofInstance *inst, double t, double h)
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
    return fmi2OK;
}
