/*
 * numerics.h -- small numerics shared by the native components.
 *
 * The same algorithms as the Python reference (twodof/models/linear.py, saturation.py), so the
 * two backends agree to rounding: the matrix exponential by Higham's scaling and squaring with
 * the same Pade degrees (3, 5, 7, 9, 13), the same theta bounds and the same choice of the
 * scaling power; the linear solve by LU with partial pivoting; the exact zero-order hold by
 * the exponential of the augmented matrix [[A, B], [0, 0]] T.
 *
 * Matrices are dense row-major double arrays. Sizes are fixed at compile time
 * (TWODOF_MAX_ORDER), so nothing here allocates; nothing uses libm either, so the sources
 * build with any C99 compiler and link against libc only.
 */
#ifndef TWODOF_NUMERICS_H
#define TWODOF_NUMERICS_H

#include "twodof_component.h" /* TwodofMessage, for twodof_zoh_check */

#ifdef __cplusplus
extern "C" {
#endif

/** Largest matrix the exponential handles: n + m of a ZOH system (states + inputs). */
#define TWODOF_MAX_ORDER 8

/** Step sizes whose discrete matrices a TwodofZoh keeps (most recent ones). */
#define TWODOF_ZOH_CACHE 2

/** 2 pi, exactly the double 2.0 * math.pi of Python. */
#define TWODOF_TWO_PI 6.283185307179586

/** Status codes of the routines below; twodof_numerics_message() gives their text. */
enum {
    TWODOF_NUM_OK = 0,
    TWODOF_NUM_SIZE,        /* matrix larger than TWODOF_MAX_ORDER */
    TWODOF_NUM_NONFINITE,   /* expm of a matrix with a NaN or inf entry */
    TWODOF_NUM_SINGULAR,    /* zero pivot in the LU factorization */
    TWODOF_NUM_A_NONFINITE, /* state matrix A has a NaN or inf entry */
    TWODOF_NUM_B_NONFINITE, /* input matrix B has a NaN or inf entry */
    TWODOF_NUM_X_NONFINITE, /* initial state has a NaN or inf entry */
    TWODOF_NUM_NAN_TO_INT,  /* quantize(NaN) */
    TWODOF_NUM_INF_TO_INT   /* quantize(+-inf), or x / resolution overflows */
};

/** The message the Python reference raises for a status code ("" for TWODOF_NUM_OK). */
const char *twodof_numerics_message(int status);

/* -- scalars ------------------------------------------------------------------------------ */

/** 1 if x is neither NaN nor infinite (no libm, no fast-math assumptions). */
int twodof_isfinite(double x);

/** 1 if x is NaN. */
int twodof_isnan(double x);

/** Clip u to [lower, upper] (lower <= upper); a NaN u stays NaN (saturation.saturate). */
double twodof_saturate(double u, double lower, double upper);

/** Remove a symmetric dead zone of half-width width >= 0 (saturation.dead_zone). */
double twodof_dead_zone(double x, double width);

/** Round to the nearest integer, ties to even, as Python's round() (finite x). */
double twodof_round_half_even(double x);

/**
 * Mid-tread quantizer: *out = resolution * round(x / resolution); resolution 0 returns x
 * (saturation.quantize). Fails like Python's round() on a NaN or infinite quotient.
 */
int twodof_quantize(double x, double resolution, double *out);

/**
 * span / counts, or 0 for counts == 0 (saturation.counts_resolution); returns 0, or -1 if
 * counts is negative or not finite (the caller words the message: it names the value).
 */
int twodof_counts_resolution(double counts, double span, double *out);

/* -- matrices ---------------------------------------------------------------------------- */

/**
 * a . b over n entries, summed in index order from a[0] b[0] (0 for n <= 0), each product
 * rounded, then added (twodof.models.linear.ordered_dot): the same bits on every machine.
 */
double twodof_dot(int n, const double *a, const double *b);

/** C = A B for n x n row-major matrices, each entry summed over k in index order
 * (twodof.models.linear.multiply); C must not alias A or B. */
void twodof_multiply(int n, const double *A, const double *B, double *C);

/**
 * X = P^-1 Q for n x n row-major P and Q (twodof.models.linear.solve: LU with partial
 * pivoting, reciprocal pivots and diagonals, index order). P is overwritten by its LU
 * factors. Returns TWODOF_NUM_OK, or TWODOF_NUM_SINGULAR for a zero pivot.
 */
int twodof_solve(int n, double *P, const double *Q, double *X);

/**
 * E = e^M for the n x n row-major matrix M (n <= TWODOF_MAX_ORDER); E may not alias M.
 * Higham (2005) scaling and squaring, as twodof.models.linear.expm.
 */
int twodof_expm(int n, const double *M, double *E);

/**
 * Exact zero-order-hold discretization of dx/dt = A x + B u over T > 0:
 * Phi = e^{A T} (n x n), Gamma = int_0^T e^{A s} ds B (n x m), from the exponential of the
 * augmented matrix (linear.zoh_discretize). A is n x n, B n x m, all row-major.
 */
int twodof_zoh_discretize(int n, int m, const double *A, const double *B, double T,
                          double *Phi, double *Gamma);

/** One cached discretization. */
typedef struct {
    double h;               /* step size [s]; valid only if used != 0 */
    int used;
    double Phi[TWODOF_MAX_ORDER * TWODOF_MAX_ORDER];
    double Gamma[TWODOF_MAX_ORDER * TWODOF_MAX_ORDER];
} TwodofZohEntry;

/**
 * A continuous LTI system dx/dt = A x + B u advanced exactly under held inputs
 * (linear.ZOHStepper): plain data, so it can live in a component's model state.
 * (Phi, Gamma) are cached for the TWODOF_ZOH_CACHE most recent step sizes; the results do
 * not depend on the cache (a miss recomputes the same numbers).
 */
typedef struct {
    int n, m;
    double A[TWODOF_MAX_ORDER * TWODOF_MAX_ORDER];   /* n x n, row-major */
    double B[TWODOF_MAX_ORDER * TWODOF_MAX_ORDER];   /* n x m, row-major */
    double x[TWODOF_MAX_ORDER];                      /* state */
    int next;                                        /* cache slot to fill on a miss */
    TwodofZohEntry cache[TWODOF_ZOH_CACHE];
} TwodofZoh;

/** Set up z for A (n x n), B (n x m) and initial state x0 (NULL: zeros); checks finiteness. */
int twodof_zoh_init(TwodofZoh *z, int n, int m, const double *A, const double *B,
                    const double *x0);

/** x <- Phi(h) x + Gamma(h) u, with u (m values) held over the step of h [s] > 0. */
int twodof_zoh_step(TwodofZoh *z, const double *u, double h);

/**
 * Whether z, from a restored model state, is one that fresh (set up from the same parameters
 * by twodof_zoh_init) can have become: the same n, m, A and B, a finite state and a cache that
 * holds what a miss would recompute. TWODOF_OK, or a message naming name (e.g. "plant").
 */
int twodof_zoh_check(const TwodofZoh *z, const TwodofZoh *fresh, const char *name,
                     TwodofMessage *error);

#ifdef __cplusplus
}
#endif

#endif /* TWODOF_NUMERICS_H */
