/* fmcc_lu.h: dense and block LU against known solutions, and the pivot
 * tolerance on singular and nearly singular matrices. */
#include "fmcc_lu.h"

#include "check.h"

#define N 4

/* A with known x; b = A x (exact in binary: small integers) */
static const fmcc_real A0[N * N] = {
    0, 2, 1, -1,   /* a zero leading pivot: needs a row exchange */
    3, 1, 0, 2,
    1, -1, 4, 0,
    2, 0, 1, 5,
};
static const fmcc_real x0[N] = { 1, -2, 3, 0.5 };

static void multiply(const fmcc_real *A, const fmcc_real *x, fmcc_real *b, int n)
{
    int i, j;
    for (i = 0; i < n; ++i) {
        b[i] = 0;
        for (j = 0; j < n; ++j) {
            b[i] += A[i * n + j] * x[j];
        }
    }
}

static void test_dense_solve(void)
{
    fmcc_real A[N * N], b[N];
    int i;
    for (i = 0; i < N * N; ++i) {
        A[i] = A0[i];
    }
    multiply(A0, x0, b, N);
    CHECK(fmcc_lu_solve(N, A, b, 1e-12) == 0, "a regular matrix solves");
    for (i = 0; i < N; ++i) {
        CHECK_CLOSE(b[i], x0[i], 1e-14, "dense solution equals the known x");
    }
}

static void test_dense_singular(void)
{
    /* row 3 = row 0 + row 1: exactly singular */
    fmcc_real A[N * N], b[N] = { 1, 2, 3, 4 };
    fmcc_real zero[N * N] = { 0 };
    int i;
    for (i = 0; i < N * N; ++i) {
        A[i] = A0[i];
    }
    for (i = 0; i < N; ++i) {
        A[3 * N + i] = A0[i] + A0[N + i];
    }
    CHECK(fmcc_lu_solve(N, A, b, 1e-12) == -1, "a singular matrix is detected");
    CHECK(fmcc_lu_solve(N, zero, b, 0) == -1, "the zero matrix is detected at tolerance 0");
}

static void test_pivot_tolerance(void)
{
    /* diag(1, eps): the second pivot is eps times the largest entry */
    fmcc_real A[4], b[2];
    A[0] = 1; A[1] = 0; A[2] = 0; A[3] = 1e-9;
    b[0] = 1; b[1] = 1e-9;
    CHECK(fmcc_lu_solve(2, A, b, 1e-8) == -1, "a pivot below the tolerance fails");
    A[0] = 1; A[1] = 0; A[2] = 0; A[3] = 1e-9;
    b[0] = 1; b[1] = 1e-9;
    CHECK(fmcc_lu_solve(2, A, b, 1e-10) == 0, "the same pivot above a lower tolerance passes");
    CHECK_CLOSE(b[1], 1.0, 1e-12, "and solves");
}

static void test_block_factor_and_solves(void)
{
    /* the block sits at global rows {5, 2, 7, 0} and columns {1, 6, 3, 4} */
    const int rows[N] = { 5, 2, 7, 0 }, cols[N] = { 1, 6, 3, 4 };
    fmcc_real F[N * N], y[8] = { 0 }, z[8] = { 0 }, x[8] = { 0 }, g[8] = { 0 }, f[8] = { 0 };
    fmcc_real AT[N * N], bt[N], fx[N];
    int p[N], i, j;
    for (i = 0; i < N; ++i) {
        x[cols[i]] = x0[i];
    }
    fmcc_block_product(A0, N, rows, cols, x, y);
    for (i = 0; i < N; ++i) {
        fmcc_real expected = 0;
        for (j = 0; j < N; ++j) {
            expected += A0[i * N + j] * x0[j];
        }
        CHECK_CLOSE(y[rows[i]], expected, 1e-15, "block product writes A x at the block's rows");
    }
    CHECK(fmcc_lu_factor(A0, F, p, N, 1e-12) == 0, "a regular block factors");
    CHECK(p[0] == 1, "partial pivoting picks the largest first column entry");
    fmcc_lu_solve_factored(F, p, N, rows, cols, y, z);
    for (i = 0; i < N; ++i) {
        CHECK_CLOSE(z[cols[i]], x0[i], 1e-14, "factored solve recovers x at the block's columns");
    }
    /* transposed: A^T f = g with f known */
    for (i = 0; i < N; ++i) {
        fx[i] = x0[N - 1 - i];
        for (j = 0; j < N; ++j) {
            AT[i * N + j] = A0[j * N + i];
        }
    }
    multiply(AT, fx, bt, N);
    for (i = 0; i < N; ++i) {
        g[cols[i]] = bt[i];
    }
    fmcc_lu_solve_factored_T(F, p, N, rows, cols, g, f);
    for (i = 0; i < N; ++i) {
        CHECK_CLOSE(f[rows[i]], fx[i], 1e-14, "transposed factored solve recovers f at the block's rows");
    }
}

static void test_block_singular(void)
{
    fmcc_real J[9] = { 1, 2, 3, 2, 4, 6, 0, 1, 1 }, F[9];
    int p[3];
    CHECK(fmcc_lu_factor(J, F, p, 3, 1e-12) == -1, "a block with dependent rows fails to factor");
    J[3] = 2 + 1e-6;
    CHECK(fmcc_lu_factor(J, F, p, 3, 1e-12) == 0, "perturbed, it factors at a small tolerance");
    CHECK(fmcc_lu_factor(J, F, p, 3, 1e-3) == -1, "and fails at a tolerance above its pivot");
}

int main(void)
{
    test_dense_solve();
    test_dense_singular();
    test_pivot_tolerance();
    test_block_factor_and_solves();
    test_block_singular();
    return CHECK_SUMMARY();
}
