/* fmcc_varm_harness.c on a system whose answers are known (harness_config.h
 * beside this file): two joints with a constant mass matrix and no bias, a
 * PD controller toward a constant goal, and ds/dt = -s / 2. The test
 * defines what a generated harness.c would: the tables and the adapters. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <string.h>

#include "fmcc_varm_harness.h"

#include "../check.h"

typedef fmcc_real real;

#define STIFFNESS 4
#define DAMPING 3

/* M = [2 0.5; 0.5 1], its inverse = [1 -0.5; -0.5 2] / 1.75 */
static const real mass0[4] = { 2, 0.5, 0.5, 1 };
static const real goal[2] = { 0.5, -0.5 };

/* tau = K (X* - theta) - B dtheta, ds/dt = -s / 2 */
void test_control(const test_state *state, const real theta[2], const real dtheta[2], const real xdes[2],
                  real tau[2], real *sdot)
{
    int j;
    for (j = 0; j < 2; ++j) {
        tau[j] = STIFFNESS * (xdes[j] - theta[j]) - DAMPING * dtheta[j];
    }
    *sdot = -state->s / 2;
}

real test_lambda(real s)
{
    return s;
}

/* states and what test_control gives there at X* = goal */
const real fmcc_varm_checkpoint_state[FMCC_VARM_CHECKPOINTS][FMCC_VARM_STATE] = {
    { 0.25, -0.5, 0.5, 0.25, 1 },
    { 0, 0, 0, 0, -2 },
};
const real fmcc_varm_checkpoint_output[FMCC_VARM_CHECKPOINTS][FMCC_VARM_M + 1] = {
    { -0.5, -0.75, -0.5 },
    { 2, -2, 1 },
};
const real fmcc_varm_initial_state[FMCC_VARM_STATE] = { 0, 0, 0, 0, 1 };
const char *const fmcc_varm_trajectory_columns[FMCC_VARM_COLUMNS] = {
    "t", "theta:1", "theta:2", "dtheta:1", "dtheta:2", "s", "H", "desired:arm.x", "desired:arm.y",
};

void fmcc_varm_desired(real t, real xdes[2])
{
    (void)t;
    xdes[0] = goal[0];
    xdes[1] = goal[1];
}

void fmcc_varm_mass(const real theta[2], real mass[4])
{
    int i;
    (void)theta;
    for (i = 0; i < 4; ++i) {
        mass[i] = mass0[i];
    }
}

void fmcc_varm_bias(const real theta[2], const real dtheta[2], real bias[2])
{
    (void)theta;
    (void)dtheta;
    bias[0] = 0;
    bias[1] = 0;
}

/* H = dtheta^T M dtheta / 2 + K |X* - theta|^2 / 2 + lambda: Ḣ = -B |dtheta|^2 - lambda / 2 */
real fmcc_varm_energy(const real theta[2], const real dtheta[2], real lambda, const real xdes[2])
{
    real kinetic = (mass0[0] * dtheta[0] * dtheta[0] + 2 * mass0[1] * dtheta[0] * dtheta[1]
                    + mass0[3] * dtheta[1] * dtheta[1]) / 2;
    real e0 = xdes[0] - theta[0], e1 = xdes[1] - theta[1];
    return kinetic + STIFFNESS * (e0 * e0 + e1 * e1) / 2 + lambda;
}

static void test_check_counts(void)
{
    fmcc_varm_tally tally = { 0, 0 };
    fmcc_varm_check(&tally, 1, "a check that passes");
    fmcc_varm_check(&tally, 0, "a failing check (tallied here, not a failure of this test)");
    fmcc_varm_check(&tally, 1, "another that passes");
    CHECK(tally.passed == 2 && tally.failed == 1, "the tally counts passes and failures");
}

static void test_derivative_solves_the_dynamics(void)
{
    const real x[FMCC_VARM_STATE] = { 0.25, -0.5, 0.5, 0.25, 1 };
    real dx[FMCC_VARM_STATE], tau[2];
    CHECK(fmcc_varm_derivative(0, x, dx, tau) == 1, "M is positive definite");
    CHECK(dx[0] == x[2] && dx[1] == x[3], "dtheta is the derivative of theta");
    CHECK_CLOSE(tau[0], -0.5, 1e-6, "tau from the controller");
    CHECK_CLOSE(tau[1], -0.75, 1e-6, "tau from the controller");
    /* M ddtheta = tau: ddtheta = M^-1 tau */
    CHECK_CLOSE(dx[2], (-0.5 + 0.5 * 0.75) / 1.75, 1e-6, "ddtheta = M^-1 (tau - h - g)");
    CHECK_CLOSE(dx[3], (0.5 * 0.5 - 2 * 0.75) / 1.75, 1e-6, "ddtheta = M^-1 (tau - h - g)");
    CHECK(dx[4] == FMCC_C(-0.5), "ds/dt from the controller");
}

static void test_rk4_step_is_fourth_order(void)
{
    /* s' = -s / 2 alone: one RK4 step multiplies s by the Taylor polynomial
     * of exp(-h / 2) to the fourth order */
    real x[FMCC_VARM_STATE] = { 0.5, -0.5, 0, 0, 1 };
    double h = 0.01, z = -h / 2;
    CHECK(fmcc_varm_rk4_step(0, x) == 1, "the step succeeds");
    CHECK_CLOSE(x[4], 1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24, 1e-6, "RK4's factor");
    CHECK(x[0] == FMCC_C(0.5) && x[1] == FMCC_C(-0.5) && x[2] == 0 && x[3] == 0, "at the goal and at rest it stays");
}

static void test_checkpoints_agree(void)
{
    CHECK(fmcc_varm_checkpoint_difference() <= 1e-6, "the controller gives the checkpoints' outputs");
}

static void test_eval_reads_states_and_writes_outputs(void)
{
    FILE *in = tmpfile(), *out = tmpfile();
    double v[8];
    char line[512];
    CHECK(in && out, "temporary files");
    if (!in || !out) return;
    fputs("0.25 -0.5 0.5 0.25 1 0.5 -0.5\n0 0 0 0 -2 0.5 -0.5\n", in);
    rewind(in);
    CHECK(fmcc_varm_eval(in, out) == 0, "the end of the input ends --eval with 0");
    rewind(out);
    CHECK(fgets(line, sizeof line, out) != NULL, "a line per state");
    CHECK(sscanf(line, "%lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]) == 6,
          "tau (2), sdot, ddtheta (2), H");
    CHECK_CLOSE(v[0], -0.5, 1e-6, "tau");
    CHECK_CLOSE(v[2], -0.5, 1e-6, "sdot");
    CHECK_CLOSE(v[3], (-0.5 + 0.5 * 0.75) / 1.75, 1e-6, "ddtheta");
    /* H = (2 * 0.25 + 2 * 0.5 * 0.5 * 0.25 + 0.0625) / 2 + 4 * (0.0625 + 0) / 2 + 1 */
    CHECK_CLOSE(v[5], (0.5 + 0.125 + 0.0625) / 2 + 0.125 + 1, 1e-6, "H");
    CHECK(fgets(line, sizeof line, out) != NULL && fgets(line, sizeof line, out) == NULL, "two lines");
    fclose(in);
    fclose(out);
    in = tmpfile();
    out = tmpfile();
    if (!in || !out) return;
    fputs("0 0 0 0 1 0.5\n", in);
    rewind(in);
    CHECK(fmcc_varm_eval(in, out) == 1, "a state without its goals ends --eval with 1");
    fclose(in);
    fclose(out);
}

static long lines_of(const char *path, char *first, size_t size)
{
    FILE *file = fopen(path, "r");
    char line[512];
    long count = 0;
    if (!file) return -1;
    while (fgets(line, sizeof line, file)) {
        if (count++ == 0) {
            size_t n = strlen(line) < size ? strlen(line) : size - 1;
            memcpy(first, line, n);
            first[n] = 0;
        }
    }
    fclose(file);
    return count;
}

static void test_run_passes_and_records(void)
{
    char csv[] = "test_varm_harness.csv", trajectory[] = "test_varm_harness.trajectory", first[512];
    FILE *file;
    CHECK(fmcc_varm_run(NULL, NULL) == 0, "the run's checks pass on a damped arm with constant goals");
    CHECK(fmcc_varm_run(csv, NULL) == 0, "the run with a CSV file");
    /* a header, the initial state, then every RECORD_EVERY steps */
    CHECK(lines_of(csv, first, sizeof first) == 1 + 1 + FMCC_VARM_STEPS / FMCC_VARM_RECORD_EVERY, "CSV rows");
    CHECK(strcmp(first, "t,theta1,theta2,dtheta1,dtheta2,s,H\n") == 0, "CSV header");
    CHECK(fmcc_varm_run(NULL, trajectory) == 0, "the run with a trajectory file");
    file = fopen(trajectory, "rb");
    CHECK(file != NULL, "the trajectory file exists");
    if (file) {
        char head[64] = { 0 };
        CHECK(fread(head, 1, 36, file) == 36, "its header");
        CHECK(strncmp(head, "fmcc-trajectory 1\nscheme virtual_arms", 36) == 0, "magic, version, scheme");
        fclose(file);
    }
    remove(csv);
    remove(trajectory);
    CHECK(fmcc_varm_run("/nonexistent-directory/x.csv", NULL) == 2, "an unwritable CSV is exit status 2");
    CHECK(fmcc_varm_run(NULL, "/nonexistent-directory/x.bin") == 2, "an unwritable trajectory is 2");
}

static void test_command_line(void)
{
    char program[] = "harness", repeat[] = "--repeat", three[] = "3", bench[] = "--bench", hundred[] = "100";
    char *repeat_argv[] = { program, repeat, three, NULL }, *bench_argv[] = { program, bench, hundred, NULL };
    CHECK(fmcc_varm_main(3, repeat_argv) == 0, "--repeat N");
    CHECK(fmcc_varm_main(3, bench_argv) == 0, "--bench N");
}

int main(void)
{
    test_check_counts();
    test_derivative_solves_the_dynamics();
    test_rk4_step_is_fourth_order();
    test_checkpoints_agree();
    test_eval_reads_states_and_writes_outputs();
    test_run_passes_and_records();
    test_command_line();
    return CHECK_SUMMARY();
}
