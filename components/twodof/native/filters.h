/*
 * filters.h -- a proper SISO transfer function run as a discrete filter by the bilinear
 * (Tustin) rule, as twodof/models/filters.py (proper_coefficients, TustinFilter) does it.
 *
 * The continuous G(s) = (b_0 s^n + ... + b_n) / (a_0 s^n + ... + a_n) is realized in
 * controllable canonical form (A, B, C, D) and discretized in that state-space form:
 *
 *     M = I - A T/2,  A_d = M^-1 (I + A T/2),  B_d = M^-1 B T,  C_d = C M^-1,
 *     D_d = D + (C M^-1 B) T/2,
 *
 * at the sample period T of each update. Plain data (no pointers, fixed sizes), so a filter
 * can live in a component's model state. Orders up to TWODOF_FILTER_MAX_ORDER.
 */
#ifndef TWODOF_FILTERS_H
#define TWODOF_FILTERS_H

#include "twodof_component.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest order n of a filter (after leading zeros are stripped): 5 coefficients. */
#define TWODOF_FILTER_MAX_ORDER 4

/** Room for a filter's name in error messages ("K", "C", "psi"), terminator included. */
#define TWODOF_FILTER_NAME_SIZE 16

#define TWODOF_FILTER_NN (TWODOF_FILTER_MAX_ORDER * TWODOF_FILTER_MAX_ORDER)

/** One Tustin filter: its continuous realization, the discrete matrices of one period, state. */
typedef struct {
    char name[TWODOF_FILTER_NAME_SIZE];     /* prefix of the error messages */
    int order;                              /* n: number of states */
    /* controllable canonical form; B is the unit vector e_0 */
    double A[TWODOF_FILTER_NN];             /* n x n, row-major */
    double B[TWODOF_FILTER_MAX_ORDER];
    double C[TWODOF_FILTER_MAX_ORDER];
    double D;
    /* (A_d, B_d, C_d, D_d) of the most recent sample period; valid only if cached != 0.
     * A miss recomputes the same numbers, so results do not depend on this cache. */
    int cached;
    double T;
    double Ad[TWODOF_FILTER_NN];
    double Bd[TWODOF_FILTER_MAX_ORDER];
    double Cd[TWODOF_FILTER_MAX_ORDER];
    double Dd;
    double x[TWODOF_FILTER_MAX_ORDER];      /* state, zero at rest */
    double output;                          /* output of the last update */
} TwodofTustin;

/**
 * Set up f at rest from num (n_num coefficients) over den (n_den coefficients), descending
 * powers of s, leading zeros allowed (proper_coefficients). Fails with the Python texts
 * "<name>: coefficients must be finite", "<name>: the denominator is zero" and
 * "<name>: improper transfer function (numerator degree p > denominator degree q)", and with
 * "<name>: order q is above the native limit of 4" beyond TWODOF_FILTER_MAX_ORDER.
 */
int twodof_tustin_init(TwodofTustin *f, const char *name, int n_num, const double *num,
                       int n_den, const double *den, TwodofMessage *error);

/**
 * Output at this sample for input u, then advance the state by one period T
 * (TustinFilter.update): *y = C_d x + D_d u; x <- A_d x + B_d u. Fails with
 * "<name>: sample period must be > 0, got T" or "Singular matrix" (numpy's text, when
 * I - A T/2 is singular: den has a root at s = 2/T).
 */
int twodof_tustin_update(TwodofTustin *f, double u, double T, double *y, TwodofMessage *error);

/**
 * Whether f, from a restored model state, is one that fresh (set up from the same parameters
 * by twodof_tustin_init) can have become: the same name, order, A, B, C and D, the cached
 * matrices those of its period (as a miss recomputes them), a finite state and output.
 */
int twodof_tustin_check(const TwodofTustin *f, const TwodofTustin *fresh, TwodofMessage *error);

#ifdef __cplusplus
}
#endif

#endif /* TWODOF_FILTERS_H */
