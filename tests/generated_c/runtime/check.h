/* A minimal check macro for the runtime's unit tests: each test program
 * ends with CHECK_SUMMARY(), which prints "N passed, N failed" and returns
 * non-zero when a check failed (tests/generated_c/test_runtime_c.py runs them). */
#ifndef CHECK_H
#define CHECK_H

#include <math.h>
#include <stdio.h>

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

/* |a - b| <= tol * max(1, |b|) */
#define CHECK_CLOSE(a, b, tol, what) \
    CHECK(fabs((double)(a) - (double)(b)) <= (tol) * (fabs((double)(b)) > 1 ? fabs((double)(b)) : 1), what)

#define CHECK_SUMMARY() \
    (printf("%d passed, %d failed\n", check_passed, check_failed), check_failed != 0)

#endif
