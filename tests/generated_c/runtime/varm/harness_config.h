/* The configuration the unit test of fmcc_varm_harness.c builds the runtime
 * for (test_varm_harness.c), in place of a generated harness_config.h: two
 * joints, one virtual arm whose goal X* is the joints' target, and the
 * test's own controller, a PD law with a decaying s (see there). */
#ifndef FMCC_VARM_HARNESS_CONFIG_H
#define FMCC_VARM_HARNESS_CONFIG_H

#include "fmcc_real.h"

#define FMCC_VARM_M 2
#define FMCC_VARM_N 1
#define FMCC_VARM_STEP 0.01
#define FMCC_VARM_STEPS 1000
#define FMCC_VARM_RECORD_EVERY 100
#define FMCC_VARM_H_TOLERANCE 1e-12
#define FMCC_VARM_SETTLE_SPEED 1e-3
#define FMCC_VARM_CHECKPOINTS 2
#define FMCC_VARM_CONSTANT_GOALS 1

typedef struct {
    fmcc_real s;
} test_state;

void test_control(const test_state *state, const fmcc_real theta[2], const fmcc_real dtheta[2],
                  const fmcc_real xdes[2], fmcc_real tau[2], fmcc_real *sdot);
fmcc_real test_lambda(fmcc_real s);

typedef test_state fmcc_varm_state;
#define fmcc_varm_control test_control
#define fmcc_varm_lambda test_lambda

#endif
