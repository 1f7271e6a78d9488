/*
 * fmcc_cholesky.h: the solve of a symmetric positive definite system, for
 * the virtual-arm harness's M(theta) theta'' = tau - h - g (eq. 4). Part of
 * fmcc, copied verbatim into a generated directory (fmcc/runtime,
 * docs/virtual-arms.md); not part of the controller.
 *
 * Header-only, the size a parameter: one function serves every arm.
 */
#ifndef FMCC_CHOLESKY_H
#define FMCC_CHOLESKY_H

#include "fmcc_real.h"

/* Solve A x = b for the symmetric positive definite m x m matrix A
 * (Cholesky, A overwritten by its factor, b by x); returns 0 when A is not
 * positive definite (a zero, negative or NaN pivot), 1 otherwise. CasADi
 * stores A column-major, which for a symmetric matrix is the same as
 * row-major. */
static inline int fmcc_cholesky_solve(int m, fmcc_real *A, fmcc_real *b)
{
    int i, j, k;
    for (j = 0; j < m; ++j) {
        fmcc_real d = A[j * m + j];
        for (k = 0; k < j; ++k) {
            d -= A[j * m + k] * A[j * m + k];
        }
        if (!(d > 0)) {
            return 0;
        }
        A[j * m + j] = fmcc_sqrt(d);
        for (i = j + 1; i < m; ++i) {
            fmcc_real v = A[i * m + j];
            for (k = 0; k < j; ++k) {
                v -= A[i * m + k] * A[j * m + k];
            }
            A[i * m + j] = v / A[j * m + j];
        }
    }
    /* forward (L y = b), then back substitution (L^T x = y) */
    for (i = 0; i < m; ++i) {
        for (k = 0; k < i; ++k) {
            b[i] -= A[i * m + k] * b[k];
        }
        b[i] /= A[i * m + i];
    }
    for (i = m - 1; i >= 0; --i) {
        for (k = i + 1; k < m; ++k) {
            b[i] -= A[k * m + i] * b[k];
        }
        b[i] /= A[i * m + i];
    }
    return 1;
}

#endif
