/*
 * tick_loop.h -- the co-simulation master's inner loop in C (twodof.cosim.kernel).
 *
 * The Python master (twodof/cosim/master.py) keeps everything but the ticks: the checks, the
 * instances, the block boundaries (divergence limits, timeouts, sinks, Ctrl-C). For a block
 * of ticks [begin, end) it hands this kernel plain arrays and the FMUs' own fmi2SetReal,
 * fmi2DoStep and fmi2GetReal entry points (for an FMI 3.0 slot fmi3SetFloat64, fmi3DoStep
 * and fmi3GetFloat64, with their own signatures), and the kernel does per tick exactly what the
 * Python loop (Master._run_ticks_python) does, in the same order and with the same
 * floating-point operations:
 *
 *   t = t0 + k h;  values[0 .. n_sources) = sources row k;
 *   for each deferred slot whose step ended at k: its pending outputs -> values;
 *   record row k = values;
 *   the due slots (k mod stride == 0), in slot order:
 *     Gauss-Seidel: per slot set inputs, doStep(t, period), get outputs;
 *     Jacobi:       set all inputs, then step all, then get all.
 *   An input is values[src], or scale * values[src] + offset for a scaled link.
 *
 * Any FMU works (native, third-party, pythonfmu, FMI 2.0 or 3.0, mixed in one loop): only
 * its function pointers are called. An FMI 3.0 step that sets terminateSimulation or
 * earlyReturn stops the run (return code 3).
 * No allocation, no global state; several loops may run at once on different data.
 */
#ifndef TWODOF_TICK_LOOP_H
#define TWODOF_TICK_LOOP_H

#include <stdbool.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef int (*TwodofSetReal)(void *component, const unsigned int *vr, size_t n,
                             const double *value);
typedef int (*TwodofDoStep)(void *component, double t, double h, int no_set_prior_state);
typedef int (*TwodofGetReal)(void *component, const unsigned int *vr, size_t n,
                             double *value);
/* FMI 3.0: fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64 (fmi3Boolean is C99 bool) */
typedef int (*TwodofSetFloat64)(void *instance, const unsigned int *vr, size_t n_vr,
                                const double *value, size_t n_values);
typedef int (*TwodofDoStep3)(void *instance, double t, double h,
                             bool no_set_prior_state, bool *event_handling_needed,
                             bool *terminate_simulation, bool *early_return,
                             double *last_successful_time);
typedef int (*TwodofGetFloat64)(void *instance, const unsigned int *vr, size_t n_vr,
                                double *value, size_t n_values);

/* Which call failed (TwodofTickLoop.failed_call). */
enum { TWODOF_CALL_SET_REAL = 0, TWODOF_CALL_DO_STEP = 1, TWODOF_CALL_GET_REAL = 2,
       TWODOF_CALL_TERMINATE = 3,    /* fmi3DoStep set terminateSimulation */
       TWODOF_CALL_EARLY_RETURN = 4  /* fmi3DoStep set earlyReturn */ };

/* One FMU instance of the loop: the Python _Slot as plain data. */
typedef struct {
    void *component;                 /* the fmi2Component or fmi3Instance */
    int fmi3;                        /* 0: FMI 2.0 (the first three), 1: FMI 3.0 (the rest) */
    TwodofSetReal set_real;
    TwodofDoStep do_step;
    TwodofGetReal get_real;
    TwodofSetFloat64 set_float64;
    TwodofDoStep3 do_step3;
    TwodofGetFloat64 get_float64;
    long long stride;                /* period in base steps, >= 1 */
    double period;                   /* stride h [s] */
    long long n_in;                  /* connected inputs */
    const unsigned int *in_vr;       /* their value references */
    double *in_buf;                  /* room for n_in values */
    long long n_links;               /* unscaled links: in_buf[dst] = values[src] */
    const long long *link_dst, *link_src;
    long long n_scaled;              /* scaled: in_buf[dst] = scale values[src] + offset */
    const long long *scaled_dst, *scaled_src;
    const double *scale, *offset;
    long long n_out;                 /* outputs read per step */
    const unsigned int *out_vr;
    double *read;                    /* where fmi2GetReal writes: values + first or pending */
    long long first;                 /* column of the first output in values */
    int deferred;                    /* outputs published when the step ends (pending) */
    double *pending;                 /* n_out values, if deferred */
} TwodofTickSlot;

/* The loop: slots in execution order and the shared arrays. */
typedef struct {
    long long n_slots;
    TwodofTickSlot *slots;
    int jacobi;                      /* 0: Gauss-Seidel, 1: Jacobi */
    long long n_columns;
    double *values;                  /* the current value of every recorded column */
    long long n_sources;
    const double *sources;           /* rows x n_sources, row-major; row r is tick r + base */
    double *record;                  /* rows x n_columns, row-major; row r is tick r + base */
    long long record_base;           /* base: the tick of row 0 of sources and record */
    double t0, h;
    double budget;                   /* wall-clock seconds this call may take; < 0: no limit */
    /* set by twodof_tick_run */
    long long tick;                  /* last tick whose row is recorded (-1: none yet) */
    long long failed_slot;           /* index of the failed slot, or -1 */
    int failed_call;                 /* TWODOF_CALL_* */
    int failed_status;               /* the fmi2Status (fmi3Status) it returned */
} TwodofTickLoop;

/* Run ticks [begin, end). Returns 0; 1 when a call returned a status above fmi2Warning
 * (failed_slot, failed_call, failed_status and tick say which, where and when); 2 when
 * the budget ran out (checked after every tick, on a monotonic clock, only if budget >= 0;
 * tick is the last tick done); or 3 when an FMI 3.0 step set terminateSimulation or
 * earlyReturn with a status up to fmi3Discard (failed_slot and tick say where,
 * failed_call is TWODOF_CALL_TERMINATE or TWODOF_CALL_EARLY_RETURN). */
int twodof_tick_run(TwodofTickLoop *loop, long long begin, long long end);

/* The layout version of the structs above; the Python side checks it after loading. */
int twodof_tick_abi(void);

#ifdef __cplusplus
}
#endif

#endif /* TWODOF_TICK_LOOP_H */
