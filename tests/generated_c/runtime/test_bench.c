/* fmcc_bench.h: quantiles of the timed steps, and the busy loop the
 * machine's noise is timed with. */
#define _POSIX_C_SOURCE 199309L
#include "check.h"
#include "fmcc_bench.h"

int main(void)
{
    double times[5] = {5, 1, 4, 2, 3}, noise[8];
    long k;
    CHECK(fmcc_percentile(times, 0, 0.5) == -1, "no times: -1");
    CHECK(fmcc_percentile(times, 5, 0.5) == 3, "the median");
    CHECK(times[0] == 1 && times[4] == 5, "sorted in place");
    CHECK(fmcc_percentile(times, 5, 0.0) == 1, "the least");
    CHECK(fmcc_percentile(times, 5, 0.999) == 5, "a high quantile is the largest");
    CHECK(fmcc_percentile(times, 5, 1.0) == 5, "q = 1 stays in the array");
    CHECK(fmcc_now_ns() > 0, "a monotonic clock");
    fmcc_time_noise(noise, 8, 1000.0);
    for (k = 0; k < 8; ++k) {
        CHECK(noise[k] > 0, "each busy loop takes time");
    }
    return CHECK_SUMMARY();
}
