/* fmcc_cholesky.h: solves against known solutions, the factor left in
 * place, and the refusal of matrices that are not positive definite. */
#include "fmcc_cholesky.h"

#include "check.h"

/* A = L L^T with L = [2 0 0; 1 3 0; -1 2 1]: small integers, exact in binary */
static const fmcc_real A0[9] = {
    4, 2, -2,
    2, 10, 5,
    -2, 5, 6,
};
static const fmcc_real L0[3][3] = { { 2, 0, 0 }, { 1, 3, 0 }, { -1, 2, 1 } };
static const fmcc_real x0[3] = { 1, -2, 0.5 };

static void copy(const fmcc_real *from, fmcc_real *to, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        to[i] = from[i];
    }
}

static void test_solves_a_known_system(void)
{
    fmcc_real A[9], b[3];
    int i, j;
    copy(A0, A, 9);
    for (i = 0; i < 3; ++i) {
        b[i] = 0;
        for (j = 0; j < 3; ++j) {
            b[i] += A0[i * 3 + j] * x0[j];
        }
    }
    CHECK(fmcc_cholesky_solve(3, A, b) == 1, "a positive definite matrix solves");
    for (i = 0; i < 3; ++i) {
        CHECK_CLOSE(b[i], x0[i], 1e-6, "the solution equals the known x");
        for (j = 0; j <= i; ++j) {
            CHECK_CLOSE(A[i * 3 + j], L0[i][j], 1e-6, "the lower triangle holds the factor L");
        }
    }
}

static void test_one_by_one(void)
{
    fmcc_real A[1] = { 4 }, b[1] = { 6 };
    CHECK(fmcc_cholesky_solve(1, A, b) == 1 && b[0] == FMCC_C(1.5) && A[0] == 2, "1 x 1: b / a, sqrt(a)");
}

static void test_refuses_what_is_not_positive_definite(void)
{
    fmcc_real indefinite[4] = { 1, 2, 2, 1 }, zero[4] = { 0, 0, 0, 0 }, b[2] = { 1, 1 };
    fmcc_real not_a_number[4] = { 1, 0, 0, 0 };
    not_a_number[3] = (fmcc_real)NAN;
    CHECK(fmcc_cholesky_solve(2, indefinite, b) == 0, "an indefinite matrix is refused");
    CHECK(fmcc_cholesky_solve(2, zero, b) == 0, "a zero pivot is refused");
    CHECK(fmcc_cholesky_solve(2, not_a_number, b) == 0, "a NaN pivot is refused");
}

int main(void)
{
    test_solves_a_known_system();
    test_one_by_one();
    test_refuses_what_is_not_positive_definite();
    return CHECK_SUMMARY();
}
