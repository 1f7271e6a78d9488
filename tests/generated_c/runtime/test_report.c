/* fmcc_report.h: a check's verdict is counted where it is printed, and the
 * closing line's exit code is 0 only without a failure. */
#include "check.h"
#include "fmcc_report.h"

int main(void)
{
    tally t = {0, 0};
    report(&t, 1, "a check that holds", "");
    report(&t, 1, "another", "with a detail");
    CHECK(t.passed == 2 && t.failed == 0, "passes counted");
    CHECK(summary(&t) == 0, "no failure: exit code 0");
    report(&t, 0, "a check that fails", "its detail");
    CHECK(t.passed == 2 && t.failed == 1, "a failure counted");
    CHECK(summary(&t) == 1, "a failure: exit code 1");
    return CHECK_SUMMARY();
}
