/* fmcc_noise.h: the noise of fmcc verify's samples is a pure function of
 * (seed, sample, channel), uniform in [0, 1), and its normal numbers have
 * mean 0 and variance 1 (Irwin-Hall of 12 uniforms). */
#include "check.h"
#include "fmcc_noise.h"

int main(void)
{
    double sum = 0, sum2 = 0, low = 1, high = 0, normal = 0, normal2 = 0;
    long k, n = 200000;
    /* splitmix64 of the counter, computed by Python's integers */
    CHECK(uniform_at(0ULL, 0, 0) == 0.8833108082136426, "uniform_at(0, 0, 0) is splitmix64's");
    CHECK(uniform_at(12345ULL, 7, 3) == 0.7024411127253222, "uniform_at(12345, 7, 3) is splitmix64's");
    CHECK(uniform_at(1ULL, 5, 2) == uniform_at(1ULL, 5, 2), "a number depends only on its arguments");
    CHECK(uniform_at(1ULL, 5, 2) != uniform_at(2ULL, 5, 2), "another seed, another number");
    CHECK(uniform_at(1ULL, 5, 2) != uniform_at(1ULL, 5, 3), "another channel, another number");
    CHECK(uniform_at(1ULL, 5, 2) != uniform_at(1ULL, 6, 2), "another sample, another number");
    for (k = 0; k < n; ++k) {
        double u = uniform_at(42ULL, k, 1), g = normal_at(42ULL, k, 2);
        sum += u;
        sum2 += u * u;
        low = u < low ? u : low;
        high = u > high ? u : high;
        normal += g;
        normal2 += g * g;
    }
    CHECK(low >= 0 && high < 1, "uniform numbers in [0, 1)");
    CHECK(fabs(sum / n - 0.5) < 0.005, "uniform mean 1/2");
    CHECK(fabs(sum2 / n - sum / n * (sum / n) - 1.0 / 12) < 0.002, "uniform variance 1/12");
    CHECK(fabs(normal / n) < 0.01, "normal mean 0");
    CHECK(fabs(normal2 / n - 1) < 0.02, "normal variance 1");
    return CHECK_SUMMARY();
}
