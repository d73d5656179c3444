/*
 * tick_loop.c -- the co-simulation master's inner loop in C; see tick_loop.h.
 *
 * Built for the machine it runs on with the same toolchain as the native FMUs (zig cc,
 * -std=c99 -O2 -ffp-contract=off), so t0 + k h and scale v + offset round as in Python.
 */
#if !defined(_WIN32)
#define _POSIX_C_SOURCE 199309L  /* clock_gettime */
#endif

#include "tick_loop.h"

#if defined(_WIN32)
#include <windows.h>
#define TWODOF_EXPORT __declspec(dllexport)
#else
#include <time.h>
#define TWODOF_EXPORT __attribute__((visibility("default")))
#endif

#define TWODOF_TICK_ABI 4

/* Seconds on a monotonic clock (only differences are used). */
static double seconds_now(void)
{
#if defined(_WIN32)
    LARGE_INTEGER count, frequency;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&frequency);
    return (double)count.QuadPart / (double)frequency.QuadPart;
#else
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
#endif
}

TWODOF_EXPORT int twodof_tick_abi(void)
{
    return TWODOF_TICK_ABI;
}

static int fail(TwodofTickLoop *loop, long long slot, int call, int status)
{
    loop->failed_slot = slot;
    loop->failed_call = call;
    loop->failed_status = status;
    return 1;
}

/* Copy the slot's connected values into its input buffer and set them. */
static int push_inputs(TwodofTickLoop *loop, long long index)
{
    const TwodofTickSlot *s = &loop->slots[index];
    const double *values = loop->values;
    long long i;
    int status;
    if (!s->n_in) return 0;
    for (i = 0; i < s->n_links; i++) s->in_buf[s->link_dst[i]] = values[s->link_src[i]];
    for (i = 0; i < s->n_scaled; i++)
        s->in_buf[s->scaled_dst[i]] = s->scale[i] * values[s->scaled_src[i]] + s->offset[i];
    status = s->fmi3
        ? s->set_float64(s->component, s->in_vr, (size_t)s->n_in, s->in_buf, (size_t)s->n_in)
        : s->set_real(s->component, s->in_vr, (size_t)s->n_in, s->in_buf);
    return status > 1 ? fail(loop, index, TWODOF_CALL_SET_REAL, status) : 0;
}

/* 0: stepped; 1: failed; 3: an FMI 3.0 step stopped the run. */
static int do_step(TwodofTickLoop *loop, long long index, double t)
{
    const TwodofTickSlot *s = &loop->slots[index];
    bool event = false, terminate = false, early = false;
    double last = t;
    int status;
    if (!s->fmi3) {
        status = s->do_step(s->component, t, s->period, 1);
        return status > 1 ? fail(loop, index, TWODOF_CALL_DO_STEP, status) : 0;
    }
    status = s->do_step3(s->component, t, s->period, true, &event, &terminate, &early, &last);
    if (status <= 2 && (terminate || early)) {
        fail(loop, index, terminate ? TWODOF_CALL_TERMINATE : TWODOF_CALL_EARLY_RETURN,
             status);
        return 3;
    }
    return status > 1 ? fail(loop, index, TWODOF_CALL_DO_STEP, status) : 0;
}

/* Read the slot's outputs into its block of values (or its pending buffer). */
static int pull_outputs(TwodofTickLoop *loop, long long index)
{
    const TwodofTickSlot *s = &loop->slots[index];
    int status;
    if (!s->n_out) return 0;
    status = s->fmi3
        ? s->get_float64(s->component, s->out_vr, (size_t)s->n_out, s->read, (size_t)s->n_out)
        : s->get_real(s->component, s->out_vr, (size_t)s->n_out, s->read);
    return status > 1 ? fail(loop, index, TWODOF_CALL_GET_REAL, status) : 0;
}

TWODOF_EXPORT int twodof_tick_run(TwodofTickLoop *loop, long long begin, long long end)
{
    long long k, i, j;
    int code;
    double *values = loop->values;
    double start = loop->budget >= 0.0 ? seconds_now() : 0.0;
    loop->failed_slot = -1;
    for (k = begin; k < end; k++) {
        double t = loop->t0 + (double)k * loop->h;
        double *row = loop->record + (k - loop->record_base) * loop->n_columns;
        const double *source = loop->sources + (k - loop->record_base) * loop->n_sources;
        for (j = 0; j < loop->n_sources; j++) values[j] = source[j];
        for (i = 0; i < loop->n_slots; i++) {   /* steps that end at t_k publish now */
            const TwodofTickSlot *s = &loop->slots[i];
            if (s->deferred && s->n_out && k && !(k % s->stride))
                for (j = 0; j < s->n_out; j++) values[s->first + j] = s->pending[j];
        }
        for (j = 0; j < loop->n_columns; j++) row[j] = values[j];
        loop->tick = k;
        if (loop->jacobi) {
            for (i = 0; i < loop->n_slots; i++)
                if (!(k % loop->slots[i].stride) && push_inputs(loop, i)) return 1;
            for (i = 0; i < loop->n_slots; i++)
                if (!(k % loop->slots[i].stride) && (code = do_step(loop, i, t))) return code;
            for (i = 0; i < loop->n_slots; i++)
                if (!(k % loop->slots[i].stride) && pull_outputs(loop, i)) return 1;
        } else {
            for (i = 0; i < loop->n_slots; i++) {
                if (k % loop->slots[i].stride) continue;
                if (push_inputs(loop, i)) return 1;
                if ((code = do_step(loop, i, t))) return code;
                if (pull_outputs(loop, i)) return 1;
            }
        }
        if (loop->budget >= 0.0 && seconds_now() - start > loop->budget) return 2;
    }
    return 0;
}
