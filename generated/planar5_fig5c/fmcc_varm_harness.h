/*
 * fmcc_varm_harness.h: the closed-loop harness of a virtual-arm controller
 * (Tsuji, Nakayama, Ito), the same for every spec. Part of fmcc, copied
 * verbatim into a generated directory (fmcc/runtime, docs/virtual-arms.md);
 * not part of the controller.
 *
 * The controller drives the arm's dynamics M(theta) theta'' + h + g = tau
 * (eq. 4), integrated with fixed-step RK4 on (theta, dtheta, s). What differs
 * between specs is generated:
 *
 *   harness_config.h  sizes and settings (FMCC_VARM_M, FMCC_VARM_STEP, ...)
 *                     and the controller's names (fmcc_varm_state,
 *                     fmcc_varm_control, fmcc_varm_lambda)
 *   harness.c         the tables and the adapters declared below, and main
 *
 * fmcc_varm_harness.c is the rest: the checks, the run, the back-to-back
 * evaluation, the bench and the command line (fmcc_varm_main).
 */
#ifndef FMCC_VARM_HARNESS_H
#define FMCC_VARM_HARNESS_H

#include <stdio.h>

#include "fmcc_real.h"
#include "harness_config.h"

/* (theta, dtheta, s) */
#define FMCC_VARM_STATE (2 * FMCC_VARM_M + 1)
/* the trajectory file's columns: t, theta, dtheta, s, H, each goal X_v^*(t) */
#define FMCC_VARM_COLUMNS (2 + FMCC_VARM_STATE + 2 * FMCC_VARM_N)
/* the most controller calls --bench times */
#define FMCC_VARM_BENCH_MAX 100000

/* --- generated (harness.c) --- */

/* states from the NumPy reference and the torques and ds/dt it computes
 * there: tau (M entries), then ds/dt */
extern const fmcc_real fmcc_varm_checkpoint_state[FMCC_VARM_CHECKPOINTS][FMCC_VARM_STATE];
extern const fmcc_real fmcc_varm_checkpoint_output[FMCC_VARM_CHECKPOINTS][FMCC_VARM_M + 1];
/* (theta0, dtheta0, s0) */
extern const fmcc_real fmcc_varm_initial_state[FMCC_VARM_STATE];
extern const char *const fmcc_varm_trajectory_columns[FMCC_VARM_COLUMNS];

/* the arm and its goals, each a CasADi function: X*(t) of every virtual arm
 * (two entries each), M(theta) (column-major), h + g, and H (eq. 11) */
void fmcc_varm_desired(fmcc_real t, fmcc_real xdes[2 * FMCC_VARM_N]);
void fmcc_varm_mass(const fmcc_real theta[FMCC_VARM_M], fmcc_real mass[FMCC_VARM_M * FMCC_VARM_M]);
void fmcc_varm_bias(const fmcc_real theta[FMCC_VARM_M], const fmcc_real dtheta[FMCC_VARM_M],
                    fmcc_real bias[FMCC_VARM_M]);
fmcc_real fmcc_varm_energy(const fmcc_real theta[FMCC_VARM_M], const fmcc_real dtheta[FMCC_VARM_M],
                           fmcc_real lambda, const fmcc_real xdes[2 * FMCC_VARM_N]);

/* --- the runtime (fmcc_varm_harness.c) --- */

/* the checks' count; a check prints "PASS: what" or "FAIL: what" */
typedef struct {
    int passed, failed;
} fmcc_varm_tally;

void fmcc_varm_check(fmcc_varm_tally *tally, int ok, const char *what);

/* d/dt (theta, dtheta, s) of the closed loop at t, with the controller's
 * tau; 0 when M(theta) is not positive definite */
int fmcc_varm_derivative(fmcc_real t, const fmcc_real x[FMCC_VARM_STATE], fmcc_real dx[FMCC_VARM_STATE],
                         fmcc_real tau[FMCC_VARM_M]);

/* one RK4 step from t; 0 when any stage's M(theta) was not positive definite */
int fmcc_varm_rk4_step(fmcc_real t, fmcc_real x[FMCC_VARM_STATE]);

/* the largest relative difference of tau and ds/dt from the reference's at
 * its checkpoints */
double fmcc_varm_checkpoint_difference(void);

/* the closed-loop run and its checks, ending "N passed, N failed"; also
 * writes the CSV and trajectory files when their paths are not NULL.
 * 0 when every check passed, 1 when one failed, 2 when a file cannot be written */
int fmcc_varm_run(const char *csv_path, const char *trajectory_path);

/* states "theta dtheta s xdes" from in, "tau sdot ddtheta H" to out, a line each */
int fmcc_varm_eval(FILE *in, FILE *out);

/* times count calls of the controller on the run's states */
int fmcc_varm_bench(long count);

/* the controller count times from the initial state, printing a checksum */
int fmcc_varm_repeat(long count);

/* the command line: --repeat N, --eval, --bench [N], --csv FILE,
 * --trajectory FILE, or nothing (the run) */
int fmcc_varm_main(int argc, char **argv);

#endif
