/*
 * fault_injector.c -- the fault-injection test FMU: the equations of twodof/models/fault.py
 * (FaultPlan, FaultInjector) and of the slave twodof/fmu/slaves/twodof_fault_injector.py.
 *
 * y after step k is the input u sampled at step k, except at the planned steps (counted from
 * 0, -1 = never): step sleep_at_step first sleeps sleep_seconds (a hanging model), step
 * fail_at_step fails (fmi2Error, with the Python text), step nan_at_step outputs NaN. A
 * failing step changes nothing: its index is not counted and y keeps its value.
 */
#if defined(_WIN32)
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#else
/* nanosleep is POSIX, not C99: ask for it before the first system header */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <time.h>
#endif

#include "fault_injector_interface.h"

#include <math.h>
#include <stdio.h>

#include "numerics.h"

typedef struct {
    double step_index;  /* steps completed so far (an integer) */
    double y;           /* the output after the last step */
} FaultState;

/* Longest sleep in one system call [s]: Sleep takes a DWORD of milliseconds. */
#define SLEEP_CHUNK 1.0e6

/*
 * time.sleep(seconds), seconds finite and >= 0. Python converts the duration to int64
 * nanoseconds (rounded up) first and raises this OverflowError when it does not fit; the
 * same text is returned here so that both backends fail alike.
 */
static int sleep_seconds(double seconds, TwodofMessage *error)
{
    if (!(ceil(seconds * 1e9) < 9223372036854775808.0))
        return twodof_fail(error, "timestamp out of range for platform time_t");
    while (seconds > 0.0) {
        double chunk = seconds < SLEEP_CHUNK ? seconds : SLEEP_CHUNK;
#if defined(_WIN32)
        Sleep((DWORD)ceil(chunk * 1e3));
#else
        struct timespec request, remaining;
        long nanoseconds = (long)ceil((chunk - floor(chunk)) * 1e9);
        request.tv_sec = (time_t)floor(chunk);
        if (nanoseconds > 999999999L) nanoseconds = 999999999L;
        request.tv_nsec = nanoseconds;
        /* a signal interrupts nanosleep; go on sleeping the rest, as Python does (PEP 475) */
        while (nanosleep(&request, &remaining) != 0 && errno == EINTR) request = remaining;
#endif
        seconds -= chunk;
    }
    return TWODOF_OK;
}

static int fault_setup(void *state, double *v, TwodofMessage *error)
{
    FaultState *s = (FaultState *)state;
    char text[32];
    double seconds = v[VR_sleep_seconds];
    /* FaultPlan.__post_init__ (the layer's range and finiteness checks already ensure it) */
    if (!(twodof_isfinite(seconds) && seconds >= 0.0)) {
        snprintf(error->text, sizeof error->text,
                 "sleep_seconds must be finite and >= 0, got %s",
                 twodof_format_real(text, sizeof text, seconds));
        return TWODOF_FAILED;
    }
    s->step_index = 0.0;
    s->y = 0.0;
    return TWODOF_OK;
}

static int fault_step(void *state, double *v, const double *u, double t, double h,
                      TwodofMessage *error)
{
    FaultState *s = (FaultState *)state;
    double k = s->step_index;
    (void)t;
    (void)h;
    /* the plan's steps are Integer parameters: exact integers in v */
    if (k == v[VR_sleep_at_step] && sleep_seconds(v[VR_sleep_seconds], error) != TWODOF_OK)
        return TWODOF_FAILED;
    if (k == v[VR_fail_at_step]) {
        snprintf(error->text, sizeof error->text, "injected failure at step %lld", (long long)k);
        return TWODOF_FAILED;
    }
    s->y = k == v[VR_nan_at_step] ? NAN : u[IN_u];
    s->step_index = k + 1.0;
    v[VR_y] = s->y;
    return TWODOF_OK;
}

/* A restored state: a whole number of steps done; y is anything (NaN on its NaN step). */
static int fault_check(const void *state, const void *fresh, TwodofMessage *error)
{
    const FaultState *s = (const FaultState *)state;
    char value[32];
    (void)fresh;
    if (twodof_check_finite(error, "step_index", &s->step_index, 1) != TWODOF_OK)
        return TWODOF_FAILED;
    if (!(s->step_index >= 0.0 && floor(s->step_index) == s->step_index)) {
        snprintf(error->text, sizeof error->text,
                 "model state step_index = %s is not a number of steps",
                 twodof_format_real(value, sizeof value, s->step_index));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

const TwodofComponent twodof_component = {
    &twodof_interface, sizeof(FaultState), fault_setup, fault_step, fault_check, NULL
};
