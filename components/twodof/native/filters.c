/*
 * filters.c -- Tustin (bilinear) discretization of proper SISO transfer functions, as
 * twodof/models/filters.py: the same normalization of the coefficients, the same
 * controllable canonical form and the same state-space formulas, evaluated in the same order.
 *
 * Floating point. Element-wise operations are the same IEEE operations in the same order as
 * numpy's, so they round identically (built with -ffp-contract=off: no fused multiply-adds
 * the source does not ask for). The matrix products, the dot products and the inverse are
 * numpy's BLAS/LAPACK calls in the Python model (OpenBLAS), whose x86-64 kernels fuse
 * multiply-adds and block their sums. A plain loop summing in index order differs from them
 * by an ulp here and there, and in a filter with an integrator (K has a pole at s = 0) such
 * differences are never damped out. So each of them is evaluated here in the order and with
 * the fused multiply-adds of the kernel OpenBLAS runs for that shape. The orders were found
 * by comparing bit patterns with numpy 2.4.6 / OpenBLAS 0.3.31 on x86-64 (DYNAMIC_ARCH, the
 * SkylakeX kernels chosen at run time): each product rule below is the only one of all
 * evaluation orders of up to 4 products that matches, the inverse matched on 1200
 * random matrices (tests/test_native_belt_switching.py checks the controller against the
 * Python model to the bit):
 *
 *   x @ y      (n,)               fma chain from 0 in index order (ddot below 16 entries);
 *   A @ B      (n, n) @ (n, n)    per entry an fma chain from 0 over k (dgemm);
 *   A @ x      (n, n) @ (n,)      n = 2: fma(a0, x0, a1 x1); n = 3: fma(a2, x2, fma(a0, x0,
 *                                 a1 x1)); n = 4: (a0 x0 + a2 x2) + (a1 x1 + a3 x3) (dgemv_t);
 *   c @ M      (n,) @ (n, n)      n <= 3: fma chain in index order; n = 4: fma(c3, m3,
 *                                 fma(c2, m2, fma(c0, m0, c1 m1))) (dgemv_n);
 *   inv(M)     (n, n)             dgesv(M, I): OpenBLAS's left-looking getf2, then getrs with
 *                                 fused updates and reciprocal diagonals.
 *
 * The fused multiply-add is computed exactly in software (fma_exact): C99 fma() is libm, and
 * the targets' baseline x86-64 has no FMA instruction. On another BLAS (a generic or non-x86
 * kernel) numpy itself rounds differently; then the two backends differ by ulps again.
 */
#include "filters.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "numerics.h"

#define MAXN TWODOF_FILTER_MAX_ORDER
#define NN TWODOF_FILTER_NN

/* -- an exact fused multiply-add ------------------------------------------------------------ */

/* Veltkamp's split of a into hi + lo, each of at most 26 significant bits (exact). */
static void split(double a, double *hi, double *lo)
{
    double c = 134217729.0 * a;  /* 2^27 + 1 */
    double big = c - a;
    *hi = c - big;
    *lo = a - *hi;
}

/* p + e = a b exactly, p = RN(a b) (Dekker; no underflow or overflow, see fma_exact). */
static void two_product(double a, double b, double *p, double *e)
{
    double ah, al, bh, bl;
    *p = a * b;
    split(a, &ah, &al);
    split(b, &bh, &bl);
    *e = ((ah * bh - *p) + ah * bl + al * bh) + al * bl;
}

/* s + e = a + b exactly, s = RN(a + b) (Knuth). */
static void two_sum(double a, double b, double *s, double *e)
{
    double bv;
    *s = a + b;
    bv = *s - a;
    *e = (a - (*s - bv)) + (b - bv);
}

/* a + b rounded to odd: exact if representable, else the neighbour with an odd last bit. */
static double add_round_odd(double a, double b)
{
    double s, e;
    uint64_t bits;
    two_sum(a, b, &s, &e);
    if (e == 0.0) return s;
    memcpy(&bits, &s, sizeof bits);
    if (bits & 1u) return s;
    /* s is even: the exact sum lies between s and its neighbour towards e, which is odd
     * (s != 0 here: a rounded-to-nearest sum is 0 only when it is exact) */
    if ((e > 0.0) == (s > 0.0)) bits += 1u;
    else bits -= 1u;
    memcpy(&s, &bits, sizeof s);
    return s;
}

static double magnitude(double x)
{
    return x < 0.0 ? -x : x;
}

/*
 * RN(a b + c), rounded once, as an FMA instruction computes it: Boldo and Melquiond's
 * emulation ("Emulation of FMA and correctly rounded sums: proved algorithms using rounding
 * to odd", IEEE Trans. Computers 57(4), 2008): the exact product as a pair, an exact sum
 * with c, the two low parts added rounded to odd, the total rounded to nearest. Exact
 * whenever the product's low part neither underflows nor overflows, i.e. for |a|, |b| below
 * 2^995 and |a b| zero or above 2^-960 (every number these filters meet); outside that
 * range, and for non-finite operands, it is the unfused a * b + c.
 */
static double fma_exact(double a, double b, double c)
{
    double uh, ul, th, tl, v, p = a * b;
    if (!twodof_isfinite(p) || !twodof_isfinite(c) || magnitude(a) > 0x1p995
        || magnitude(b) > 0x1p995 || magnitude(c) > 0x1p1000
        || (p != 0.0 && magnitude(p) < 0x1p-960))
        return p + c;
    if (a == 0.0 || b == 0.0) return p + c;    /* exact product: one rounding, signed zeros */
    two_product(a, b, &uh, &ul);
    two_sum(c, uh, &th, &tl);
    v = add_round_odd(tl, ul);
    return v == 0.0 ? th : th + v;
}

/* -- numpy's products and inverse for n <= 4 (see the header comment) ---------------------- */

/* x @ y over n entries: ddot's fma chain from 0. */
static double np_dot(int n, const double *x, const double *y)
{
    double s = 0.0;
    int k;
    for (k = 0; k < n; k++) s = fma_exact(x[k], y[k], s);
    return s;
}

/* Row a (n entries) of A @ x for a square n x n A, n <= 4. */
static double np_matvec_row(int n, const double *a, const double *x)
{
    switch (n) {
    case 0: return 0.0;
    case 1: return a[0] * x[0];
    case 2: return fma_exact(a[0], x[0], a[1] * x[1]);
    case 3: return fma_exact(a[2], x[2], fma_exact(a[0], x[0], a[1] * x[1]));
    default: return (a[0] * x[0] + a[2] * x[2]) + (a[1] * x[1] + a[3] * x[3]);
    }
}

/* Entry j of c @ M for a square n x n row-major M, n <= 4. */
static double np_vecmat(int n, const double *c, const double *M, int j)
{
    if (n == 4)
        return fma_exact(c[3], M[12 + j],
                         fma_exact(c[2], M[8 + j], fma_exact(c[0], M[j], c[1] * M[4 + j])));
    {
        double s = 0.0;
        int k;
        for (k = 0; k < n; k++) s = fma_exact(c[k], M[k * n + j], s);
        return s;
    }
}

/* C = A @ B, n x n: dgemm's fma chain from 0 over k for every entry. */
static void np_matmul(int n, const double *A, const double *B, double *C)
{
    int i, j, k;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            double s = 0.0;
            for (k = 0; k < n; k++) s = fma_exact(A[i * n + k], B[k * n + j], s);
            C[i * n + j] = s;
        }
    }
}

/*
 * X = M^-1 (n <= 4; M, row-major, is overwritten by its LU factors), as numpy.linalg.inv
 * solves M X = I with OpenBLAS's dgesv.
 *
 * getf2, left-looking, one column j at a time: the earlier row interchanges are applied to
 * the column; its entries above the diagonal are A_ij - (L_i0 U_0j + ...) with the sum an fma
 * chain from 0 (ddot), those on and below it likewise (dgemv: for at most 3 rows its tail
 * loop, an fma chain subtracted once); the pivot is the first entry of largest magnitude;
 * rows j and p are swapped in the columns 0..j; the multipliers are scaled by 1 / pivot. A
 * zero pivot is numpy's LinAlgError "Singular matrix".
 *
 * getrs on each column of I: the row interchanges, then the two triangular solves in the
 * row blocks of OpenBLAS's trsm kernels (one block for n = 1, 2, 4; 2 + 1 rows for n = 3):
 * within a block y_k <- fma(-y_i, L_ki, y_k) and, from the bottom, x_i = y_i (1 / U_ii),
 * x_k <- fma(-x_i, U_ki, x_k); rows of a later block are first reduced by one fused sum.
 */
static int np_inverse(int n, double *M, double *X)
{
    int i, j, k, c;
    int pivot[MAXN];
    double inverse[MAXN];
    for (j = 0; j < n; j++) {
        int p = j;
        double best;
        for (i = 0; i < j; i++) {                /* earlier interchanges, on column j */
            if (pivot[i] != i) {
                double tmp = M[i * n + j];
                M[i * n + j] = M[pivot[i] * n + j];
                M[pivot[i] * n + j] = tmp;
            }
        }
        for (i = 1; i < j; i++) {                /* U_ij, i < j: unit lower solve (ddot) */
            double s = 0.0;
            for (k = 0; k < i; k++) s = fma_exact(M[i * n + k], M[k * n + j], s);
            M[i * n + j] = M[i * n + j] - s;
        }
        for (i = j; i < n && j > 0; i++) {       /* rows j..n-1 (dgemv, alpha = -1) */
            double s = 0.0;
            for (k = 0; k < j; k++) s = fma_exact(M[i * n + k], M[k * n + j], s);
            M[i * n + j] = M[i * n + j] - s;
        }
        best = magnitude(M[j * n + j]);          /* idamax: the first largest */
        for (i = j + 1; i < n; i++) {
            if (magnitude(M[i * n + j]) > best) {
                best = magnitude(M[i * n + j]);
                p = i;
            }
        }
        pivot[j] = p;
        if (M[p * n + j] == 0.0) return TWODOF_NUM_SINGULAR;
        if (p != j) {
            for (k = 0; k <= j; k++) {
                double tmp = M[j * n + k];
                M[j * n + k] = M[p * n + k];
                M[p * n + k] = tmp;
            }
        }
        inverse[j] = 1.0 / M[j * n + j];
        for (i = j + 1; i < n; i++) M[i * n + j] *= inverse[j];
    }
    memset(X, 0, sizeof(double) * (size_t)(n * n));
    for (i = 0; i < n; i++) X[i * n + i] = 1.0;
    for (k = 0; k < n; k++) {                    /* row interchanges of the right-hand side */
        if (pivot[k] != k) {
            for (j = 0; j < n; j++) {
                double tmp = X[k * n + j];
                X[k * n + j] = X[pivot[k] * n + j];
                X[pivot[k] * n + j] = tmp;
            }
        }
    }
    for (c = 0; c < n; c++) {
        /* L y = b, unit diagonal, in row blocks from the top (8, 4, 2, 1 rows as n's bits
         * say: trsm_kernel_LT's remainder loop), a block's rows first reduced by the rows
         * above it in one fused sum (the GEMM kernel), then solved row by row */
        int start = 0, end, size;
        for (size = 8; size > 0; size /= 2) {
            if (!(n & size)) continue;
            end = start + size;
            for (i = start; i < end && start > 0; i++) {
                double s = 0.0;
                for (k = 0; k < start; k++) s = fma_exact(M[i * n + k], X[k * n + c], s);
                X[i * n + c] = X[i * n + c] - s;
            }
            for (i = start; i < end; i++) {
                double y = X[i * n + c];
                for (k = i + 1; k < end; k++)
                    X[k * n + c] = fma_exact(-y, M[k * n + i], X[k * n + c]);
            }
            start = end;
        }
        /* U x = y in row blocks from the bottom (1, 2, 4, 8 rows: trsm_kernel_LN), each
         * reduced by the rows below it, then solved upwards with the reciprocal diagonal */
        end = n;
        for (size = 1; size <= 8; size *= 2) {
            if (!(n & size)) continue;
            start = end - size;
            for (i = start; i < end && end < n; i++) {
                double s = 0.0;
                for (k = end; k < n; k++) s = fma_exact(M[i * n + k], X[k * n + c], s);
                X[i * n + c] = X[i * n + c] - s;
            }
            for (i = end - 1; i >= start; i--) {
                double x = X[i * n + c] * inverse[i];
                X[i * n + c] = x;
                for (k = start; k < i; k++)
                    X[k * n + c] = fma_exact(-x, M[k * n + i], X[k * n + c]);
            }
            end = start;
        }
    }
    return TWODOF_NUM_OK;
}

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
 * The Tustin matrices of period T into f's cache (TustinFilter.discrete), each product as
 * numpy forms it (see the header comment); I -+ A T/2 element by element as numpy does.
 */
static int discrete(TwodofTustin *f, double T, TwodofMessage *error)
{
    char text[TWODOF_MESSAGE_SIZE], value[32];
    double M[NN], N[NN], Minv[NN], Ad[NN], Bd[MAXN], Cd[MAXN], Dd, half;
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
            M[i * n + j] = eye - f->A[i * n + j] * half;      /* ident - A * (T / 2.0) */
            N[i * n + j] = eye + f->A[i * n + j] * half;      /* ident + A * (T / 2.0) */
        }
    }
    if (n > 0 && np_inverse(n, M, Minv) != TWODOF_NUM_OK)
        return twodof_fail(error, twodof_numerics_message(TWODOF_NUM_SINGULAR));
    np_matmul(n, Minv, N, Ad);                                /* Minv @ (I + A T/2) */
    for (i = 0; i < n; i++)
        Bd[i] = np_matvec_row(n, &Minv[i * n], f->B) * T;     /* (Minv @ B) * T */
    for (j = 0; j < n; j++) Cd[j] = np_vecmat(n, f->C, Minv, j);   /* C @ Minv */
    /* D + float(C @ Minv @ B) * T / 2.0: ((C @ Minv) @ B) times T, halved, added to D */
    Dd = n > 0 ? f->D + np_dot(n, Cd, f->B) * T / 2.0 : f->D;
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
    /* y = float(Cd @ x) + Dd * u, from the state before the update (direct feedthrough) */
    out = np_dot(n, f->Cd, f->x) + f->Dd * u;
    /* x = Ad @ x + Bd * u */
    for (i = 0; i < n; i++) x[i] = np_matvec_row(n, &f->Ad[i * n], f->x) + f->Bd[i] * u;
    memcpy(f->x, x, sizeof(double) * (size_t)n);
    f->output = out;
    *y = out;
    return TWODOF_OK;
}
