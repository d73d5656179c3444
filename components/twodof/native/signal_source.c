/*
 * signal_source.c -- a reference signal y = r(t + lead): the shapes of
 * twodof/models/signal_source.py (step, s-curve, sum of sines with fade-in, table linear or
 * held, constant) and the slave twodof/fmu/slaves/twodof_signal_source.py.
 *
 * The output after a step [t, t + h) is r(t + h + lead); at initialization it is
 * r(t0 + lead), t0 the start time of fmi2SetupExperiment. Switches (a step, the end of an
 * s-curve, the start of the sines, a held breakpoint) count from time - 1e-9 max(1, |time|)
 * on, as in Python. The model holds no state beyond the last output.
 */
#include "signal_source_interface.h"

#include <math.h>
#include <stdio.h>

#include "numerics.h"

enum { KIND_STEP = 1, KIND_S_CURVE = 2, KIND_SINES = 3, KIND_TABLE = 4, KIND_CONSTANT = 5 };

#define SWITCH_RTOL 1e-9
#define PI 3.14159265358979311600

typedef struct {
    double y;  /* the output after the last step (or at the start) */
} SourceState;

static double switch_tolerance(double time)
{
    double size = fabs(time);
    return SWITCH_RTOL * (size > 1.0 ? size : 1.0);
}

static int at_or_after(double t, double time)
{
    return t >= time - switch_tolerance(time);
}

static double s_curve(const double *v, double t)
{
    double tau = (t - v[VR_time]) / v[VR_duration];
    if (tau < 0.0) tau = 0.0;
    if (tau > 1.0) tau = 1.0;
    if (at_or_after(t, v[VR_time] + v[VR_duration])) tau = 1.0;
    return v[VR_initial]
           + v[VR_amplitude] * (tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau)));
}

static double sines(const double *v, double t)
{
    double elapsed = t - v[VR_time], total = 0.0;
    int i, n = (int)v[VR_n_sines];
    for (i = 0; i < n; i++)
        total += v[VR_amplitudes_1_ + i]
                 * sin(2.0 * PI * v[VR_frequencies_1_ + i] * elapsed + v[VR_phases_1_ + i]);
    if (v[VR_fade_in] > 0.0) {
        double tau = elapsed / v[VR_fade_in];
        if (tau < 0.0) tau = 0.0;
        if (tau > 1.0) tau = 1.0;
        total *= 0.5 * (1.0 - cos(PI * tau));
    }
    return v[VR_offset] + (at_or_after(t, v[VR_time]) ? total : 0.0);
}

/* numpy.interp over the first n breakpoints, or the held value (searchsorted on the
 * breakpoints less their tolerance) */
static double table(const double *v, double t)
{
    const double *at = &v[VR_times_1_], *of = &v[VR_values_1_];
    int j, n = (int)v[VR_n_points];
    if (v[VR_hold] != 0.0) {
        int index = 0;
        for (j = 0; j < n; j++)
            if (at[j] - switch_tolerance(at[j]) <= t) index = j;
        return of[index];
    }
    if (t <= at[0]) return of[0];
    if (t >= at[n - 1]) return of[n - 1];
    for (j = 0; j + 1 < n && !(t < at[j + 1]); j++) {
    }
    if (t == at[j]) return of[j];
    return (of[j + 1] - of[j]) / (at[j + 1] - at[j]) * (t - at[j]) + of[j];
}

static double signal(const double *v, double t)
{
    switch ((int)v[VR_kind]) {
    case KIND_STEP:
        return at_or_after(t, v[VR_time]) ? v[VR_initial] + v[VR_amplitude] : v[VR_initial];
    case KIND_S_CURVE:
        return s_curve(v, t);
    case KIND_SINES:
        return sines(v, t);
    case KIND_TABLE:
        return table(v, t);
    default:
        return v[VR_value];
    }
}

/* the checks of SignalSource.__init__ that the declared ranges do not already make */
static int source_setup(void *state, double *v, TwodofMessage *error)
{
    SourceState *s = (SourceState *)state;
    char a[32], b[32];
    int i;
    if (v[VR_kind] == KIND_TABLE)
        for (i = 1; i < (int)v[VR_n_points]; i++)
            if (!(v[VR_times_1_ + i] > v[VR_times_1_ + i - 1])) {
                snprintf(error->text, sizeof error->text,
                         "times must be strictly increasing: times[%d] = %s <= times[%d] = %s",
                         i + 1, twodof_format_real(a, sizeof a, v[VR_times_1_ + i]), i,
                         twodof_format_real(b, sizeof b, v[VR_times_1_ + i - 1]));
                return TWODOF_FAILED;
            }
    s->y = 0.0;
    v[VR_y] = 0.0;
    return TWODOF_OK;
}

static int source_start(void *state, double *v, double t0, TwodofMessage *error)
{
    SourceState *s = (SourceState *)state;
    (void)error;
    s->y = signal(v, t0 + v[VR_lead]);
    v[VR_y] = s->y;
    return TWODOF_OK;
}

static int source_step(void *state, double *v, const double *u, double t, double h,
                       TwodofMessage *error)
{
    SourceState *s = (SourceState *)state;
    (void)u;
    (void)error;
    s->y = signal(v, t + h + v[VR_lead]);
    v[VR_y] = s->y;
    return TWODOF_OK;
}

static int source_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const SourceState *s = (const SourceState *)state;
    (void)fresh;
    return twodof_check_finite(error, "y", &s->y, 1);
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(SourceState), source_setup, source_step, source_check,
    source_start
};
