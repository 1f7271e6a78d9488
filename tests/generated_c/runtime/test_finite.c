/* fmcc_finite.h: the finiteness check on finite, NaN and infinite vectors,
 * at every position and for odd and even lengths. */
#include "fmcc_finite.h"

#include <float.h>

#include "check.h"

int main(void)
{
    fmcc_real v[7];
    int n, i, k;
    fmcc_real bad[3];
    bad[0] = (fmcc_real)NAN;
    bad[1] = (fmcc_real)INFINITY;
    bad[2] = -(fmcc_real)INFINITY;
    CHECK(fmcc_nonfinite_sum(v, 0) == 0, "an empty vector is finite");
    for (n = 1; n <= 7; ++n) {
        for (i = 0; i < n; ++i) {
            v[i] = (i % 2 ? -1 : 1) * (i == 3 ? (FMCC_SINGLE ? (fmcc_real)FLT_MAX : (fmcc_real)DBL_MAX) : (fmcc_real)(i + 0.25));
        }
        CHECK(fmcc_nonfinite_sum(v, n) == 0, "finite entries, the largest of the precision among them, sum to 0");
        for (k = 0; k < 3; ++k) {
            for (i = 0; i < n; ++i) {
                fmcc_real keep = v[i];
                v[i] = bad[k];
                CHECK(!(fmcc_nonfinite_sum(v, n) == 0), "one NaN or infinite entry anywhere is seen");
                v[i] = keep;
            }
        }
        /* a non-finite entry past n is not looked at */
        if (n < 7) {
            v[n] = bad[0];
            CHECK(fmcc_nonfinite_sum(v, n) == 0, "only the first n entries count");
        }
    }
    return CHECK_SUMMARY();
}
