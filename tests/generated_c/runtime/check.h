/* A minimal check macro for the runtime's unit tests: each test program
 * ends with CHECK_SUMMARY(), which prints "N passed, N failed" and returns
 * non-zero when a check failed (tests/generated_c/test_runtime_c.py runs them). */
#ifndef CHECK_H
#define CHECK_H

#include <float.h>
#include <math.h>
#include <stdio.h>

#include "fmcc_real.h"

/* A tolerance is stated for the double build; the float build's is as many
 * of float's epsilons as the double's is of double's. */
#define CHECK_PRECISION (FMCC_SINGLE ? (double)FLT_EPSILON / DBL_EPSILON : 1.0)

static int check_passed, check_failed;

#define CHECK(condition, what)                                                            \
    do {                                                                                  \
        if (condition) {                                                                  \
            ++check_passed;                                                               \
        } else {                                                                          \
            ++check_failed;                                                               \
            printf("FAIL %s:%d: %s (%s)\n", __FILE__, __LINE__, what, #condition);        \
        }                                                                                 \
    } while (0)

/* |a - b| <= tol * max(1, |b|), tol in the build's precision */
#define CHECK_CLOSE(a, b, tol, what)                                                            \
    CHECK(fabs((double)(a) - (double)(b))                                                        \
              <= (tol) * CHECK_PRECISION * (fabs((double)(b)) > 1 ? fabs((double)(b)) : 1), what)

#define CHECK_SUMMARY() \
    (printf("%d passed, %d failed\n", check_passed, check_failed), check_failed != 0)

#endif
