/*
 * twodof_format.c -- numbers printed as Python prints them, so log messages match the
 * Python backend word for word (the slave formats values with f"{value}", i.e. repr()), and
 * the field checks components use to judge a restored model state.
 */
#include "twodof_component.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int twodof_fail(TwodofMessage *error, const char *text)
{
    if (error != NULL) {
        strncpy(error->text, text, TWODOF_MESSAGE_SIZE - 1);
        error->text[TWODOF_MESSAGE_SIZE - 1] = '\0';
    }
    return TWODOF_FAILED;
}

/* The sign bit, also of -0.0 (IEEE 754 doubles, same byte order as 64-bit integers). */
static int sign_bit(double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    return (int)(bits >> 63);
}

/*
 * The shortest decimal digits that read back as x, and the decimal exponent of the first
 * digit: x = 0.d1d2d3... * 10^(exponent + 1). x is finite and not zero. printf("%.*e") and
 * strtod() use the same locale, so the round trip works whatever the decimal separator is;
 * the digits are then taken without it.
 */
static void shortest_digits(double x, char *digits, int *exponent)
{
    char text[40];
    const char *p;
    int precision, n = 0;
    for (precision = 1; precision <= 17; precision++) {
        snprintf(text, sizeof text, "%.*e", precision - 1, x);
        if (strtod(text, NULL) == x) break;
    }
    p = text;
    if (*p == '-') p++;
    for (; *p != '\0' && *p != 'e' && *p != 'E'; p++)
        if (*p >= '0' && *p <= '9') digits[n++] = *p;
    while (n > 1 && digits[n - 1] == '0') n--;   /* "%.0e" never leaves zeros; to be safe */
    digits[n] = '\0';
    *exponent = (*p != '\0') ? atoi(p + 1) : 0;
}

char *twodof_format_real(char *buf, size_t size, double x)
{
    char digits[24], out[48];
    int exponent, n, i, k = 0;
    if (x != x) {
        snprintf(buf, size, "nan");
        return buf;
    }
    if ((x - x) != 0.0) {
        snprintf(buf, size, x > 0 ? "inf" : "-inf");
        return buf;
    }
    if (x == 0.0) {
        snprintf(buf, size, sign_bit(x) ? "-0.0" : "0.0");
        return buf;
    }
    shortest_digits(x, digits, &exponent);
    n = (int)strlen(digits);
    if (x < 0) out[k++] = '-';
    if (exponent < -4 || exponent >= 16) {
        /* repr's scientific form: d[.ddd]e+XX, at least two exponent digits */
        out[k++] = digits[0];
        if (n > 1) {
            out[k++] = '.';
            for (i = 1; i < n; i++) out[k++] = digits[i];
        }
        k += snprintf(out + k, sizeof out - (size_t)k, "e%c%02d", exponent < 0 ? '-' : '+',
                      exponent < 0 ? -exponent : exponent);
    } else if (exponent < 0) {
        /* 0.000ddd */
        out[k++] = '0';
        out[k++] = '.';
        for (i = 0; i < -exponent - 1; i++) out[k++] = '0';
        for (i = 0; i < n; i++) out[k++] = digits[i];
    } else {
        /* ddd.ddd, with ".0" after an integer */
        for (i = 0; i <= exponent; i++) out[k++] = i < n ? digits[i] : '0';
        out[k++] = '.';
        if (n > exponent + 1)
            for (i = exponent + 1; i < n; i++) out[k++] = digits[i];
        else
            out[k++] = '0';
    }
    out[k] = '\0';
    snprintf(buf, size, "%s", out);
    return buf;
}

/* -- checks of a restored model state ------------------------------------------------------ */

/* Finite: neither NaN nor +-inf (x - x is 0 only for a finite x; no libm needed). */
static int finite(double x)
{
    return (x - x) == 0.0;
}

/* "field" for one value, "field[i]" for one of several. */
static void field_name(char *buf, size_t size, const char *field, size_t i, size_t n)
{
    if (n == 1) snprintf(buf, size, "%s", field);
    else snprintf(buf, size, "%s[%lu]", field, (unsigned long)i);
}

int twodof_check_finite(TwodofMessage *error, const char *field, const double *x, size_t n)
{
    char name[96], value[32];
    size_t i;
    for (i = 0; i < n; i++) {
        if (finite(x[i])) continue;
        field_name(name, sizeof name, field, i, n);
        snprintf(error->text, sizeof error->text, "model state %s = %s is not finite", name,
                 twodof_format_real(value, sizeof value, x[i]));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

int twodof_check_same(TwodofMessage *error, const char *field, const double *x,
                      const double *fresh, size_t n)
{
    char name[96], value[32], expected[32];
    size_t i;
    for (i = 0; i < n; i++) {
        if (memcmp(&x[i], &fresh[i], sizeof x[i]) == 0) continue;
        field_name(name, sizeof name, field, i, n);
        snprintf(error->text, sizeof error->text, "model state %s = %s, the parameters give %s",
                 name, twodof_format_real(value, sizeof value, x[i]),
                 twodof_format_real(expected, sizeof expected, fresh[i]));
        return TWODOF_FAILED;
    }
    return TWODOF_OK;
}

int twodof_check_same_int(TwodofMessage *error, const char *field, int value, int fresh)
{
    if (value == fresh) return TWODOF_OK;
    snprintf(error->text, sizeof error->text, "model state %s = %d, the parameters give %d",
             field, value, fresh);
    return TWODOF_FAILED;
}

int twodof_check_flag(TwodofMessage *error, const char *field, int flag)
{
    if (flag == 0 || flag == 1) return TWODOF_OK;
    snprintf(error->text, sizeof error->text, "model state %s = %d is not 0 or 1", field, flag);
    return TWODOF_FAILED;
}
