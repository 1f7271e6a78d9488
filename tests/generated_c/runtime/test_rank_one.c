/* fmcc_rank_one.h: Sherman-Morrison substitutions against a direct solve of
 * the substituted matrix, and the rank test of a substitution. */
#include "fmcc_rank_one.h"

#include "check.h"

#define N 4

static const fmcc_real A0[N * N] = {
    4, 1, 0, 2,
    1, 3, 1, 0,
    0, 1, 5, 1,
    2, 0, 1, 6,
};

static void copy(const fmcc_real *from, fmcc_real *to, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        to[i] = from[i];
    }
}

/* x = A^-1 b (or A^-T b), directly */
static int solve(const fmcc_real *A, const fmcc_real *b, fmcc_real *x, int transposed)
{
    fmcc_real work[N * N];
    int i, j;
    for (i = 0; i < N; ++i) {
        for (j = 0; j < N; ++j) {
            work[i * N + j] = transposed ? A[j * N + i] : A[i * N + j];
        }
    }
    copy(b, x, N);
    return fmcc_lu_solve(N, work, x, 1e-14);
}

static void unit(int s, fmcc_real *e)
{
    int j;
    for (j = 0; j < N; ++j) {
        e[j] = j == s;
    }
}

/* two substitutions, kept as the controller keeps them, against direct
 * solves of A_1 and A_2 */
static void test_two_substitutions(void)
{
    const int slots[2] = { 3, 1 };
    const fmcc_real rows[2][N] = { { 1, -1, 2, 0.5 }, { 0.5, 2, -1, 1 } };
    fmcc_real l[2 * N], c[2 * N], w[2 * N], d[2];
    fmcc_real A[N * N], u[N] = { 1, -2, 0.5, 3 }, x[N], direct[N], e[N], expected[N];
    int k, j;
    copy(A0, A, N * N);
    CHECK(solve(A0, u, x, 0) == 0, "the unsubstituted matrix solves");
    for (k = 0; k < 2; ++k) {
        fmcc_real *ck = c + k * N, *wk = w + k * N;
        const int s = slots[k];
        copy(rows[k], l + k * N, N);
        /* from the unsubstituted solves, updated by the earlier substitutions */
        unit(s, e);
        solve(A0, e, ck, 0);
        fmcc_rank_one_column(N, k, l, c, d, ck);
        solve(A0, rows[k], wk, 1);
        fmcc_rank_one_row(N, k, slots, c, w, d, rows[k], wk);
        /* A is A_(k-1): direct solves of it */
        solve(A, e, expected, 0);
        for (j = 0; j < N; ++j) {
            CHECK_CLOSE(ck[j], expected[j], 1e-13, "c_k = A_(k-1)^-1 e_s");
        }
        solve(A, rows[k], expected, 1);
        for (j = 0; j < N; ++j) {
            CHECK_CLOSE(wk[j], expected[j], 1e-13, "w_k = A_(k-1)^-T l_k");
        }
        d[k] = fmcc_dot(rows[k], ck, N);
        CHECK_CLOSE(wk[s], d[k], 1e-13, "w_k[s] is the denominator l_k . c_k");
        /* substitute, in A and u */
        copy(rows[k], A + s * N, N);
        u[s] = 2.5 - k;
    }
    fmcc_rank_one_solution(N, 2, slots, l, c, d, u, x);
    CHECK(solve(A, u, direct, 0) == 0, "the substituted matrix solves directly");
    for (j = 0; j < N; ++j) {
        CHECK_CLOSE(x[j], direct[j], 1e-13, "the updated solution equals the direct solve");
    }
    /* and it is not the unsubstituted one: the test would see a no-op update */
    solve(A0, u, expected, 0);
    CHECK(fabs(expected[0] - direct[0]) > 1e-3, "the substitution changes the solution");
}

static void test_substitution_rank_test(void)
{
    fmcc_real trial[N * N], column[N], row[N];
    int j;
    /* a row of the span of rows 0 and 1 in place of row 2: singular */
    for (j = 0; j < N; ++j) {
        row[j] = A0[j] + 2 * A0[N + j];
    }
    CHECK(!fmcc_substitution_passes(N, A0, row, 2, 1e-6, trial, column),
          "a row in the span of the others fails");
    /* the same row in place of row 0 leaves rows 1, 2, 3 and the row: regular */
    CHECK(fmcc_substitution_passes(N, A0, row, 0, 1e-6, trial, column), "a row off the span passes");
    /* nearly in the span: passes at a small tolerance, fails at a large one */
    row[3] += 1e-4;
    CHECK(fmcc_substitution_passes(N, A0, row, 2, 1e-8, trial, column), "a small sine passes a small tolerance");
    CHECK(!fmcc_substitution_passes(N, A0, row, 2, 1e-2, trial, column), "and fails a large one");
    /* the Sherman-Morrison form agrees: |l . c| > tol |l| |c| */
    {
        fmcc_real e[N], c[N];
        unit(2, e);
        solve(A0, e, c, 0);
        CHECK(fabs(fmcc_dot(row, c, N)) > 1e-8 * sqrt(fmcc_dot(row, row, N)) * sqrt(fmcc_dot(c, c, N)),
              "the rank-one test passes where the dense one does");
        CHECK(!(fabs(fmcc_dot(row, c, N)) > 1e-2 * sqrt(fmcc_dot(row, row, N)) * sqrt(fmcc_dot(c, c, N))),
              "and fails where it fails");
    }
}

int main(void)
{
    test_two_substitutions();
    test_substitution_rank_test();
    return CHECK_SUMMARY();
}
