/*
 * filters.c -- Tustin (bilinear) discretization of proper SISO transfer functions, as
 * twodof/models/filters.py: the same normalization of the coefficients, the same
 * controllable canonical form and the same state-space formulas, evaluated in the same order.
 *
 * Floating point: element-wise operations are the same IEEE operations in the same order as
 * the Python filter's (built with -ffp-contract=off: no fused multiply-adds). The Python
 * filter forms its products and its inverse with the index-order helpers of
 * twodof/models/linear.py (ordered_dot, multiply, solve), never with the BLAS, and these
 * are their C twins in numerics.c; so the two backends agree to the bit on every machine
 * (tests/test_native_belt_switching.py checks the controllers bit for bit). That matters for
 * a filter with an integrator (K has a pole at s = 0): it never damps a rounding difference.
 */
#include "filters.h"

#include <stdio.h>
#include <string.h>

#include "numerics.h"

#define MAXN TWODOF_FILTER_MAX_ORDER
#define NN TWODOF_FILTER_NN

/* The filter's name, always terminated (longer names are cut). */
static void set_name(TwodofTustin *f, const char *name)
{
    size_t i;
    for (i = 0; i + 1 < sizeof f->name && name[i] != '\0'; i++) f->name[i] = name[i];
    f->name[i] = '\0';
}

static int all_finite(int count, const double *v)
{
    int i;
    for (i = 0; i < count; i++)
        if (!twodof_isfinite(v[i])) return 0;
    return 1;
}

int twodof_tustin_init(TwodofTustin *f, const char *name, int n_num, const double *num,
                       int n_den, const double *den, TwodofMessage *error)
{
    char text[TWODOF_MESSAGE_SIZE];
    double a[MAXN + 1] = {0.0}, b[MAXN + 1] = {0.0}, a0;
    int i, j, first_a = -1, first_b = -1, na, nb, pad, n;
    memset(f, 0, sizeof *f);
    set_name(f, name);

    /* proper_coefficients: finite; strip leading zeros of den (must leave something) and of
     * num (all zero: the one coefficient 0); proper; pad num on the left; den monic */
    if (!all_finite(n_num, num) || !all_finite(n_den, den)) {
        snprintf(text, sizeof text, "%s: coefficients must be finite", f->name);
        return twodof_fail(error, text);
    }
    for (i = 0; i < n_den; i++) {
        if (den[i] != 0.0) {
            first_a = i;
            break;
        }
    }
    if (first_a < 0) {
        snprintf(text, sizeof text, "%s: the denominator is zero", f->name);
        return twodof_fail(error, text);
    }
    for (i = 0; i < n_num; i++) {
        if (num[i] != 0.0) {
            first_b = i;
            break;
        }
    }
    na = n_den - first_a;
    nb = first_b < 0 ? 1 : n_num - first_b;
    if (nb > na) {
        snprintf(text, sizeof text, "%s: improper transfer function (numerator degree %d > "
                 "denominator degree %d)", f->name, nb - 1, na - 1);
        return twodof_fail(error, text);
    }
    if (na - 1 > MAXN) {
        snprintf(text, sizeof text, "%s: order %d is above the native limit of %d", f->name,
                 na - 1, MAXN);
        return twodof_fail(error, text);
    }
    a0 = den[first_a];
    pad = na - nb;
    for (i = 0; i < na; i++) {
        /* the padded numerator divided by a0 (0.0 / a0 for the padding, as numpy divides
         * the zeros too: the sign of a zero follows a0) */
        double bi = (i < pad || first_b < 0) ? 0.0 : num[first_b + i - pad];
        b[i] = bi / a0;
        a[i] = den[first_a + i] / a0;
    }

    /* controllable canonical form: A[0, :] = -a[1:], ones below the diagonal, B = e_0,
     * C = b[1:] - b[0] a[1:], D = b[0] */
    n = na - 1;
    f->order = n;
    f->D = b[0];
    for (j = 0; j < n; j++) {
        f->A[j] = -a[1 + j];
        f->C[j] = b[1 + j] - b[0] * a[1 + j];
    }
    for (i = 1; i < n; i++) f->A[i * n + (i - 1)] = 1.0;
    if (n > 0) f->B[0] = 1.0;
    return TWODOF_OK;
}

/*
 * The Tustin matrices of period T into f's cache (TustinFilter.discrete): I -+ A T/2
 * element by element, Minv = solve(M, I), A_d = Minv (I + A T/2), B_d = (Minv B) T,
 * C_d = C Minv, D_d = D + (C_d . B) T / 2, each sum in index order.
 */
static int discrete(TwodofTustin *f, double T, TwodofMessage *error)
{
    char text[TWODOF_MESSAGE_SIZE], value[32];
    double M[NN], N[NN], I[NN], Minv[NN], Ad[NN], Bd[MAXN], Cd[MAXN], column[MAXN], Dd, half;
    int i, j, n = f->order;
    if (f->cached && f->T == T) return TWODOF_OK;
    if (!(twodof_isfinite(T) && T > 0.0)) {
        snprintf(text, sizeof text, "%s: sample period must be > 0, got %s", f->name,
                 twodof_format_real(value, sizeof value, T));
        return twodof_fail(error, text);
    }
    half = T / 2.0;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            double eye = i == j ? 1.0 : 0.0;
            I[i * n + j] = eye;
            M[i * n + j] = eye - f->A[i * n + j] * half;      /* ident - A * (T / 2.0) */
            N[i * n + j] = eye + f->A[i * n + j] * half;      /* ident + A * (T / 2.0) */
        }
    }
    if (n > 0 && twodof_solve(n, M, I, Minv) != TWODOF_NUM_OK)
        return twodof_fail(error, twodof_numerics_message(TWODOF_NUM_SINGULAR));
    twodof_multiply(n, Minv, N, Ad);
    for (i = 0; i < n; i++) Bd[i] = twodof_dot(n, &Minv[i * n], f->B) * T;
    for (j = 0; j < n; j++) {
        for (i = 0; i < n; i++) column[i] = Minv[i * n + j];
        Cd[j] = twodof_dot(n, f->C, column);
    }
    Dd = n > 0 ? f->D + twodof_dot(n, Cd, f->B) * T / 2.0 : f->D;
    memcpy(f->Ad, Ad, sizeof(double) * (size_t)(n * n));
    memcpy(f->Bd, Bd, sizeof(double) * (size_t)n);
    memcpy(f->Cd, Cd, sizeof(double) * (size_t)n);
    f->Dd = Dd;
    f->T = T;
    f->cached = 1;
    return TWODOF_OK;
}

int twodof_tustin_update(TwodofTustin *f, double u, double T, double *y, TwodofMessage *error)
{
    double x[MAXN], out;
    int i, n = f->order;
    if (discrete(f, T, error) != TWODOF_OK) return TWODOF_FAILED;
    /* y = Cd . x + Dd u, from the state before the update (direct feedthrough) */
    out = twodof_dot(n, f->Cd, f->x) + f->Dd * u;
    /* x = Ad x + Bd u, row by row */
    for (i = 0; i < n; i++) x[i] = twodof_dot(n, &f->Ad[i * n], f->x) + f->Bd[i] * u;
    memcpy(f->x, x, sizeof(double) * (size_t)n);
    f->output = out;
    *y = out;
    return TWODOF_OK;
}

int twodof_tustin_check(const TwodofTustin *f, const TwodofTustin *fresh, TwodofMessage *error)
{
    char field[64];
    const char *name = fresh->name;
    int n = fresh->order;
    if (memcmp(f->name, fresh->name, sizeof f->name) != 0) {
        snprintf(error->text, sizeof error->text, "model state: filter %s has another name",
                 name);
        return TWODOF_FAILED;
    }
    snprintf(field, sizeof field, "%s.order", name);
    if (twodof_check_same_int(error, field, f->order, n) != TWODOF_OK) return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.A", name);
    if (twodof_check_same(error, field, f->A, fresh->A, (size_t)(n * n)) != TWODOF_OK)
        return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.B", name);
    if (twodof_check_same(error, field, f->B, fresh->B, (size_t)n) != TWODOF_OK)
        return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.C", name);
    if (twodof_check_same(error, field, f->C, fresh->C, (size_t)n) != TWODOF_OK)
        return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.D", name);
    if (twodof_check_same(error, field, &f->D, &fresh->D, 1) != TWODOF_OK) return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.cached", name);
    if (twodof_check_flag(error, field, f->cached) != TWODOF_OK) return TWODOF_FAILED;
    if (f->cached) {
        /* the matrices of the cached period, recomputed as a miss would */
        TwodofTustin again = *f;
        char value[32];
        again.cached = 0;
        if (discrete(&again, f->T, error) != TWODOF_OK) {
            snprintf(error->text, sizeof error->text, "model state %s.T = %s is no period this "
                     "filter can run at", name, twodof_format_real(value, sizeof value, f->T));
            return TWODOF_FAILED;
        }
        snprintf(field, sizeof field, "%s.Ad", name);
        if (twodof_check_same(error, field, f->Ad, again.Ad, (size_t)(n * n)) != TWODOF_OK)
            return TWODOF_FAILED;
        snprintf(field, sizeof field, "%s.Bd", name);
        if (twodof_check_same(error, field, f->Bd, again.Bd, (size_t)n) != TWODOF_OK)
            return TWODOF_FAILED;
        snprintf(field, sizeof field, "%s.Cd", name);
        if (twodof_check_same(error, field, f->Cd, again.Cd, (size_t)n) != TWODOF_OK)
            return TWODOF_FAILED;
        snprintf(field, sizeof field, "%s.Dd", name);
        if (twodof_check_same(error, field, &f->Dd, &again.Dd, 1) != TWODOF_OK)
            return TWODOF_FAILED;
    }
    snprintf(field, sizeof field, "%s.x", name);
    if (twodof_check_finite(error, field, f->x, (size_t)n) != TWODOF_OK) return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.output", name);
    return twodof_check_finite(error, field, &f->output, 1);
}
