/*
 * numerics.c -- expm, ZOH, saturation and quantization, as twodof/models/{linear,saturation}.py.
 *
 * Agreement with the Python reference: the same formulas evaluated in the same order, so the
 * results differ only where numpy's BLAS/LAPACK sums in another order or uses FMA (a few ulps).
 * Build with -ffp-contract=off so that this compiler does not fuse multiply-adds either.
 */
#include "numerics.h"

#include <stdio.h>
#include <string.h>

#define NN (TWODOF_MAX_ORDER * TWODOF_MAX_ORDER)

/* Pade bounds theta_m (Higham 2005, Table 2.3), as linear._THETA. */
static const double THETA_3 = 1.495585217958292e-2;
static const double THETA_5 = 2.539398330063230e-1;
static const double THETA_7 = 9.504178996162932e-1;
static const double THETA_9 = 2.097847961257068e0;
static const double THETA_13 = 5.371920351148152e0;

/*
 * Coefficients b_j = (2m - j)! / (j! (m - j)!) of the [m/m] Pade numerator (linear._PADE_B):
 * exact integers; the compiler rounds the decimal literals exactly as Python's float(int).
 */
static const double PADE_3[] = {120.0, 60.0, 12.0, 1.0};
static const double PADE_5[] = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
static const double PADE_7[] = {17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0,
                                56.0, 1.0};
static const double PADE_9[] = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0,
                                30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0};
static const double PADE_13[] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                 1187353796428800.0, 129060195264000.0, 10559470521600.0,
                                 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0,
                                 960960.0, 16380.0, 182.0, 1.0};

const char *twodof_numerics_message(int status)
{
    switch (status) {
    case TWODOF_NUM_OK: return "";
    case TWODOF_NUM_SIZE: return "matrix is larger than TWODOF_MAX_ORDER";
    case TWODOF_NUM_NONFINITE: return "expm: matrix has non-finite entries";
    case TWODOF_NUM_SINGULAR: return "Singular matrix";
    case TWODOF_NUM_A_NONFINITE: return "A has non-finite entries";
    case TWODOF_NUM_B_NONFINITE: return "B has non-finite entries";
    case TWODOF_NUM_X_NONFINITE: return "state has non-finite entries";
    case TWODOF_NUM_NAN_TO_INT: return "cannot convert float NaN to integer";
    case TWODOF_NUM_INF_TO_INT: return "cannot convert float infinity to integer";
    default: return "unknown numerics error";
    }
}

/* -- scalars ------------------------------------------------------------------------------ */

int twodof_isnan(double x)
{
    return x != x;
}

int twodof_isfinite(double x)
{
    /* x - x is 0 for every finite x and NaN for NaN and +-inf */
    return (x - x) == 0.0;
}

static double absolute(double x)
{
    return x < 0.0 ? -x : x;
}

double twodof_saturate(double u, double lower, double upper)
{
    if (u < lower) return lower;
    if (u > upper) return upper;
    return u;
}

double twodof_dead_zone(double x, double width)
{
    if (x > width) return x - width;
    if (x < -width) return x + width;
    return 0.0;
}

double twodof_round_half_even(double x)
{
    double t, f;
    long long whole;
    /* from 2^52 on every double is an integer (and NaN/inf are returned as they are) */
    if (!(absolute(x) < 4503599627370496.0)) return x;
    whole = (long long)x;                 /* truncation toward zero: exact here */
    t = (double)whole;
    f = x - t;                            /* exact fractional part, with the sign of x */
    if (f > 0.5 || (f == 0.5 && (whole & 1))) t += 1.0;
    else if (f < -0.5 || (f == -0.5 && (whole & 1))) t -= 1.0;
    return t;                             /* +0.0 for |x| < 0.5, as Python's int 0 */
}

int twodof_quantize(double x, double resolution, double *out)
{
    double q;
    if (resolution == 0.0) {
        *out = x;
        return TWODOF_NUM_OK;
    }
    q = x / resolution;
    if (twodof_isnan(q)) return TWODOF_NUM_NAN_TO_INT;
    if (!twodof_isfinite(q)) return TWODOF_NUM_INF_TO_INT;
    *out = resolution * twodof_round_half_even(q);
    return TWODOF_NUM_OK;
}

int twodof_counts_resolution(double counts, double span, double *out)
{
    if (!twodof_isfinite(counts) || counts < 0.0) return -1;
    *out = counts == 0.0 ? 0.0 : span / counts;
    return 0;
}

/* -- small dense matrices (n x n, row-major, stride n) ------------------------------------ */

static void identity(int n, double *I)
{
    int i;
    memset(I, 0, sizeof(double) * (size_t)(n * n));
    for (i = 0; i < n; i++) I[i * n + i] = 1.0;
}

double twodof_dot(int n, const double *a, const double *b)
{
    double s;
    int i;
    if (n <= 0) return 0.0;
    s = a[0] * b[0];
    for (i = 1; i < n; i++) s += a[i] * b[i];
    return s;
}

/* C = A B, summing over k in increasing order; C must not alias A or B. */
void twodof_multiply(int n, const double *A, const double *B, double *C)
{
    int i, j, k;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            double s = A[i * n] * B[j];
            for (k = 1; k < n; k++) s += A[i * n + k] * B[k * n + j];
            C[i * n + j] = s;
        }
    }
}

/* Induced 1-norm: the largest column sum of |M| (rows summed in order, as numpy's sum). */
static double norm1(int n, const double *M)
{
    double best = 0.0;
    int i, j;
    for (j = 0; j < n; j++) {
        double s = absolute(M[j]);
        for (i = 1; i < n; i++) s += absolute(M[i * n + j]);
        if (s > best) best = s;
    }
    return best;
}

/*
 * Odd part U and even part V of the [m/m] Pade numerator at M for m in {3, 5, 7, 9}
 * (linear._pade_uv, low degrees): sums the even powers I, M^2, ..., M^(m-1) directly.
 */
static void pade_low(int n, const double *M, int m, const double *b, double *U, double *V)
{
    double M2[NN], power[NN], next[NN], odd[NN], I[NN];
    int k, i, nn = n * n;
    twodof_multiply(n, M, M, M2);
    identity(n, I);
    memcpy(power, I, sizeof(double) * (size_t)nn);
    for (i = 0; i < nn; i++) {
        odd[i] = b[1] * I[i];
        V[i] = b[0] * I[i];
    }
    for (k = 1; k <= (m - 1) / 2; k++) {
        twodof_multiply(n, power, M2, next);
        memcpy(power, next, sizeof(double) * (size_t)nn);
        for (i = 0; i < nn; i++) {
            odd[i] = odd[i] + b[2 * k + 1] * power[i];
            V[i] = V[i] + b[2 * k] * power[i];
        }
    }
    twodof_multiply(n, M, odd, U);
}

/*
 * U and V of the [13/13] approximant, with Higham's grouping (linear._pade_uv, m == 13):
 *   U = M (M6 (b13 M6 + b11 M4 + b9 M2) + b7 M6 + b5 M4 + b3 M2 + b1 I)
 *   V =    M6 (b12 M6 + b10 M4 + b8 M2) + b6 M6 + b4 M4 + b2 M2 + b0 I
 * Element-wise sums are evaluated left to right, as numpy evaluates the Python expression.
 */
static void pade_13(int n, const double *M, double *U, double *V)
{
    const double *b = PADE_13;
    double M2[NN], M4[NN], M6[NN], I[NN], inner[NN], product[NN], sum[NN];
    int i, nn = n * n;
    twodof_multiply(n, M, M, M2);
    twodof_multiply(n, M2, M2, M4);
    twodof_multiply(n, M4, M2, M6);
    identity(n, I);
    for (i = 0; i < nn; i++) inner[i] = b[13] * M6[i] + b[11] * M4[i] + b[9] * M2[i];
    twodof_multiply(n, M6, inner, product);
    for (i = 0; i < nn; i++)
        sum[i] = product[i] + b[7] * M6[i] + b[5] * M4[i] + b[3] * M2[i] + b[1] * I[i];
    twodof_multiply(n, M, sum, U);
    for (i = 0; i < nn; i++) inner[i] = b[12] * M6[i] + b[10] * M4[i] + b[8] * M2[i];
    twodof_multiply(n, M6, inner, product);
    for (i = 0; i < nn; i++)
        V[i] = product[i] + b[6] * M6[i] + b[4] * M4[i] + b[2] * M2[i] + b[0] * I[i];
}

/*
 * X = P^{-1} Q for n x n P and Q (P is overwritten by its LU factors): LU with partial
 * pivoting (the first row of largest |pivot|, as LAPACK's idamax), multipliers scaled by
 * the reciprocal pivot and triangular solves with reciprocal diagonals, as OpenBLAS's
 * dgesv (getf2 + getrs) behind numpy.linalg.solve.
 */
int twodof_solve(int n, double *P, const double *Q, double *X)
{
    int i, j, k, c;
    int pivot[TWODOF_MAX_ORDER];
    double inverse[TWODOF_MAX_ORDER];
    for (k = 0; k < n; k++) {
        int p = k;
        double best = absolute(P[k * n + k]);
        for (i = k + 1; i < n; i++) {
            if (absolute(P[i * n + k]) > best) {
                best = absolute(P[i * n + k]);
                p = i;
            }
        }
        pivot[k] = p;
        if (P[p * n + k] == 0.0) return TWODOF_NUM_SINGULAR;
        if (p != k) {
            for (j = 0; j < n; j++) {
                double tmp = P[k * n + j];
                P[k * n + j] = P[p * n + j];
                P[p * n + j] = tmp;
            }
        }
        inverse[k] = 1.0 / P[k * n + k];
        for (i = k + 1; i < n; i++) {
            double l = P[i * n + k] * inverse[k];
            P[i * n + k] = l;
            for (j = k + 1; j < n; j++) P[i * n + j] -= l * P[k * n + j];
        }
    }
    memcpy(X, Q, sizeof(double) * (size_t)(n * n));
    for (k = 0; k < n; k++) {                    /* row interchanges of the right-hand side */
        if (pivot[k] != k) {
            for (j = 0; j < n; j++) {
                double tmp = X[k * n + j];
                X[k * n + j] = X[pivot[k] * n + j];
                X[pivot[k] * n + j] = tmp;
            }
        }
    }
    for (c = 0; c < n; c++) {                    /* one column of the right-hand side */
        for (i = 0; i < n; i++)                  /* L y = b, unit diagonal */
            for (k = i + 1; k < n; k++) X[k * n + c] -= P[k * n + i] * X[i * n + c];
        for (i = n - 1; i >= 0; i--) {           /* U x = y */
            X[i * n + c] *= inverse[i];
            for (k = 0; k < i; k++) X[k * n + c] -= P[k * n + i] * X[i * n + c];
        }
    }
    return TWODOF_NUM_OK;
}

/* r_m(M) = (V - U)^{-1} (V + U) into E. */
static int pade_quotient(int n, const double *U, const double *V, double *E)
{
    double P[NN], Q[NN];
    int i;
    for (i = 0; i < n * n; i++) {
        P[i] = V[i] - U[i];
        Q[i] = V[i] + U[i];
    }
    return twodof_solve(n, P, Q, E);
}

/*
 * Smallest s >= 0 with x <= 2^s, i.e. ceil(log2(x)) clipped at 0, computed exactly with
 * powers of two. (Python's math.log2 can round to an integer for an x within a few ulps
 * above a power of two; both choices of s give a full-precision exponential.)
 */
static int scaling_power(double x)
{
    double p = 1.0;
    int s = 0;
    while (p < x) {
        p *= 2.0;
        s++;
    }
    return s;
}

int twodof_expm(int n, const double *M, double *E)
{
    double U[NN], V[NN], scaled[NN], square[NN], norm, factor = 1.0;
    int i, s;
    if (n < 0 || n > TWODOF_MAX_ORDER) return TWODOF_NUM_SIZE;
    for (i = 0; i < n * n; i++)
        if (!twodof_isfinite(M[i])) return TWODOF_NUM_NONFINITE;
    if (n == 0) return TWODOF_NUM_OK;

    /* the lowest degree whose bound admits M is used directly, without scaling */
    norm = norm1(n, M);
    if (norm <= THETA_3) { pade_low(n, M, 3, PADE_3, U, V); return pade_quotient(n, U, V, E); }
    if (norm <= THETA_5) { pade_low(n, M, 5, PADE_5, U, V); return pade_quotient(n, U, V, E); }
    if (norm <= THETA_7) { pade_low(n, M, 7, PADE_7, U, V); return pade_quotient(n, U, V, E); }
    if (norm <= THETA_9) { pade_low(n, M, 9, PADE_9, U, V); return pade_quotient(n, U, V, E); }

    /* otherwise scale by 2^-s into the [13/13] bound, then square s times */
    s = scaling_power(norm / THETA_13);
    for (i = 0; i < s; i++) factor *= 0.5;      /* 2^-s, exact */
    for (i = 0; i < n * n; i++) scaled[i] = M[i] * factor;
    pade_13(n, scaled, U, V);
    if ((i = pade_quotient(n, U, V, E)) != TWODOF_NUM_OK) return i;
    for (i = 0; i < s; i++) {
        twodof_multiply(n, E, E, square);
        memcpy(E, square, sizeof(double) * (size_t)(n * n));
    }
    return TWODOF_NUM_OK;
}

int twodof_zoh_discretize(int n, int m, const double *A, const double *B, double T,
                          double *Phi, double *Gamma)
{
    double aug[NN], E[NN];
    int i, j, status, size = n + m;
    if (n < 1 || m < 0 || size > TWODOF_MAX_ORDER) return TWODOF_NUM_SIZE;
    /* [[A T, B T], [0, 0]]: its exponential is [[Phi, Gamma], [0, I]] */
    memset(aug, 0, sizeof(double) * (size_t)(size * size));
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) aug[i * size + j] = A[i * n + j] * T;
        for (j = 0; j < m; j++) aug[i * size + n + j] = B[i * m + j] * T;
    }
    status = twodof_expm(size, aug, E);
    if (status != TWODOF_NUM_OK) return status;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) Phi[i * n + j] = E[i * size + j];
        for (j = 0; j < m; j++) Gamma[i * m + j] = E[i * size + n + j];
    }
    return TWODOF_NUM_OK;
}

/* -- the ZOH stepper ----------------------------------------------------------------------- */

static int all_finite(int count, const double *x)
{
    int i;
    for (i = 0; i < count; i++)
        if (!twodof_isfinite(x[i])) return 0;
    return 1;
}

int twodof_zoh_init(TwodofZoh *z, int n, int m, const double *A, const double *B,
                    const double *x0)
{
    if (n < 1 || m < 0 || n + m > TWODOF_MAX_ORDER) return TWODOF_NUM_SIZE;
    if (!all_finite(n * n, A)) return TWODOF_NUM_A_NONFINITE;
    if (!all_finite(n * m, B)) return TWODOF_NUM_B_NONFINITE;
    if (x0 != NULL && !all_finite(n, x0)) return TWODOF_NUM_X_NONFINITE;
    memset(z, 0, sizeof *z);
    z->n = n;
    z->m = m;
    memcpy(z->A, A, sizeof(double) * (size_t)(n * n));
    memcpy(z->B, B, sizeof(double) * (size_t)(n * m));
    if (x0 != NULL) memcpy(z->x, x0, sizeof(double) * (size_t)n);
    return TWODOF_NUM_OK;
}

/* The cached (Phi, Gamma) of step h, computed into the oldest slot on a miss. */
static int discrete(TwodofZoh *z, double h, const TwodofZohEntry **entry)
{
    TwodofZohEntry *slot;
    int i, status;
    for (i = 0; i < TWODOF_ZOH_CACHE; i++) {
        if (z->cache[i].used && z->cache[i].h == h) {
            *entry = &z->cache[i];
            return TWODOF_NUM_OK;
        }
    }
    slot = &z->cache[z->next];
    slot->used = 0;
    status = twodof_zoh_discretize(z->n, z->m, z->A, z->B, h, slot->Phi, slot->Gamma);
    if (status != TWODOF_NUM_OK) return status;
    slot->h = h;
    slot->used = 1;
    z->next = (z->next + 1) % TWODOF_ZOH_CACHE;
    *entry = slot;
    return TWODOF_NUM_OK;
}

int twodof_zoh_step(TwodofZoh *z, const double *u, double h)
{
    const TwodofZohEntry *e = NULL;
    double x[TWODOF_MAX_ORDER];
    int i, j, n = z->n, m = z->m, status = discrete(z, h, &e);
    if (status != TWODOF_NUM_OK) return status;
    /* x = Phi @ x; x += Gamma @ u: both products are summed before they are added */
    for (i = 0; i < n; i++) {
        double s = e->Phi[i * n] * z->x[0];
        for (j = 1; j < n; j++) s += e->Phi[i * n + j] * z->x[j];
        if (m > 0) {
            double g = e->Gamma[i * m] * u[0];
            for (j = 1; j < m; j++) g += e->Gamma[i * m + j] * u[j];
            s += g;
        }
        x[i] = s;
    }
    memcpy(z->x, x, sizeof(double) * (size_t)n);
    return TWODOF_NUM_OK;
}

int twodof_zoh_check(const TwodofZoh *z, const TwodofZoh *fresh, const char *name,
                     TwodofMessage *error)
{
    char field[64];
    double Phi[TWODOF_MAX_ORDER * TWODOF_MAX_ORDER], Gamma[TWODOF_MAX_ORDER * TWODOF_MAX_ORDER];
    int i, n = fresh->n, m = fresh->m;
    snprintf(field, sizeof field, "%s.n", name);
    if (twodof_check_same_int(error, field, z->n, n) != TWODOF_OK) return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.m", name);
    if (twodof_check_same_int(error, field, z->m, m) != TWODOF_OK) return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.A", name);
    if (twodof_check_same(error, field, z->A, fresh->A, (size_t)(n * n)) != TWODOF_OK)
        return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.B", name);
    if (twodof_check_same(error, field, z->B, fresh->B, (size_t)(n * m)) != TWODOF_OK)
        return TWODOF_FAILED;
    snprintf(field, sizeof field, "%s.x", name);
    if (twodof_check_finite(error, field, z->x, (size_t)n) != TWODOF_OK) return TWODOF_FAILED;
    if (z->next < 0 || z->next >= TWODOF_ZOH_CACHE) {
        snprintf(error->text, sizeof error->text, "model state %s.next = %d is not a cache slot",
                 name, z->next);
        return TWODOF_FAILED;
    }
    for (i = 0; i < TWODOF_ZOH_CACHE; i++) {
        const TwodofZohEntry *e = &z->cache[i];
        snprintf(field, sizeof field, "%s.cache[%d].used", name, i);
        if (twodof_check_flag(error, field, e->used) != TWODOF_OK) return TWODOF_FAILED;
        if (!e->used) continue;
        /* a cached step was taken, so h > 0 and finite; its matrices are recomputed */
        if (!(twodof_isfinite(e->h) && e->h > 0.0)
            || twodof_zoh_discretize(n, m, z->A, z->B, e->h, Phi, Gamma) != TWODOF_NUM_OK) {
            char value[32];
            snprintf(error->text, sizeof error->text, "model state %s.cache[%d].h = %s is no "
                     "step this plant can take", name, i,
                     twodof_format_real(value, sizeof value, e->h));
            return TWODOF_FAILED;
        }
        snprintf(field, sizeof field, "%s.cache[%d].Phi", name, i);
        if (twodof_check_same(error, field, e->Phi, Phi, (size_t)(n * n)) != TWODOF_OK)
            return TWODOF_FAILED;
        snprintf(field, sizeof field, "%s.cache[%d].Gamma", name, i);
        if (twodof_check_same(error, field, e->Gamma, Gamma, (size_t)(n * m)) != TWODOF_OK)
            return TWODOF_FAILED;
    }
    return TWODOF_OK;
}
