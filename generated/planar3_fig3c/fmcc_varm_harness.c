/*
 * fmcc_varm_harness.c: the closed-loop harness of a virtual-arm controller,
 * the same for every spec (fmcc_varm_harness.h says what is generated).
 * Part of fmcc, copied verbatim into a generated directory; not part of the
 * controller. No heap and no mutable globals, like the generated C.
 *
 * The integration computes in fmcc_real; what the checks and reports
 * compare and print is double (explicit casts), so that a float build
 * reports in the same format.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmcc_bench.h"
#include "fmcc_cholesky.h"
#include "fmcc_trajectory.h"
#include "fmcc_varm_harness.h"

typedef fmcc_real real;

#define M FMCC_VARM_M
#define N FMCC_VARM_N
#define STATE FMCC_VARM_STATE
#define STEP FMCC_C(FMCC_VARM_STEP)
#define STEPS FMCC_VARM_STEPS

void fmcc_varm_check(fmcc_varm_tally *tally, int ok, const char *what)
{
    printf("%s: %s\n", ok ? "PASS" : "FAIL", what);
    if (ok) ++tally->passed; else ++tally->failed;
}

/* d/dt (theta, dtheta, s) with the goals xdes: the controller's tau and
 * ds/dt, then theta'' from M theta'' = tau - h - g */
static int closed_loop(const real x[STATE], const real xdes[2 * N], real dx[STATE], real tau[M])
{
    fmcc_varm_state state;
    real mass[M * M], bias[M];
    int j;
    state.s = x[2 * M];
    fmcc_varm_control(&state, x, x + M, xdes, tau, &dx[2 * M]);
    fmcc_varm_mass(x, mass);
    fmcc_varm_bias(x, x + M, bias);
    for (j = 0; j < M; ++j) {
        dx[j] = x[M + j];
        dx[M + j] = tau[j] - bias[j];
    }
    return fmcc_cholesky_solve(M, mass, dx + M);
}

int fmcc_varm_derivative(real t, const real x[STATE], real dx[STATE], real tau[M])
{
    real xdes[2 * N];
    fmcc_varm_desired(t, xdes);
    return closed_loop(x, xdes, dx, tau);
}

int fmcc_varm_rk4_step(real t, real x[STATE])
{
    real k1[STATE], k2[STATE], k3[STATE], k4[STATE], y[STATE], tau[M];
    int i, ok = 1;
    ok &= fmcc_varm_derivative(t, x, k1, tau);
    for (i = 0; i < STATE; ++i) y[i] = x[i] + STEP / 2 * k1[i];
    ok &= fmcc_varm_derivative(t + STEP / 2, y, k2, tau);
    for (i = 0; i < STATE; ++i) y[i] = x[i] + STEP / 2 * k2[i];
    ok &= fmcc_varm_derivative(t + STEP / 2, y, k3, tau);
    for (i = 0; i < STATE; ++i) y[i] = x[i] + STEP * k3[i];
    ok &= fmcc_varm_derivative(t + STEP, y, k4, tau);
    for (i = 0; i < STATE; ++i) x[i] += STEP / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    return ok;
}

static real energy_at(real t, const real x[STATE])
{
    real xdes[2 * N];
    fmcc_varm_desired(t, xdes);
    return fmcc_varm_energy(x, x + M, fmcc_varm_lambda(x[2 * M]), xdes);
}

/* |a - b| / (1 + |b|) */
static double relative_difference(real a, real b)
{
    return fabs((double)a - (double)b) / (1 + fabs((double)b));
}

double fmcc_varm_checkpoint_difference(void)
{
    double worst = 0;
    int c, i;
    for (c = 0; c < FMCC_VARM_CHECKPOINTS; ++c) {
        real dx[STATE], tau[M];
        fmcc_varm_derivative(0, fmcc_varm_checkpoint_state[c], dx, tau);
        for (i = 0; i <= M; ++i) {
            double e = relative_difference(i < M ? tau[i] : dx[2 * M], fmcc_varm_checkpoint_output[c][i]);
            if (e > worst) worst = e;
        }
    }
    return worst;
}

/* the files of --csv (text) and --trajectory (fmcc_trajectory.h) */
typedef struct {
    FILE *csv, *trajectory;
} recording;

static int open_recording(recording *files, const char *csv_path, const char *trajectory_path)
{
    int i;
    files->csv = NULL;
    files->trajectory = NULL;
    if (csv_path) {
        files->csv = fopen(csv_path, "w");
        if (!files->csv) {
            fprintf(stderr, "cannot write %s\n", csv_path);
            return 0;
        }
        fprintf(files->csv, "t");
        for (i = 0; i < M; ++i) fprintf(files->csv, ",theta%d", i + 1);
        for (i = 0; i < M; ++i) fprintf(files->csv, ",dtheta%d", i + 1);
        fprintf(files->csv, ",s,H\n");
    }
    if (trajectory_path) {
        files->trajectory = fmcc_trajectory_open(trajectory_path, "virtual_arms", fmcc_varm_trajectory_columns,
                                                 FMCC_VARM_COLUMNS);
        if (!files->trajectory) {
            fprintf(stderr, "cannot write %s\n", trajectory_path);
            if (files->csv) fclose(files->csv);
            return 0;
        }
    }
    return 1;
}

static void write_row(const recording *files, real t, const real x[STATE], real H)
{
    int i;
    if (files->csv) {
        fprintf(files->csv, "%.17g", (double)t);
        for (i = 0; i < STATE; ++i) fprintf(files->csv, ",%.17g", (double)x[i]);
        fprintf(files->csv, ",%.17g\n", (double)H);
    }
    if (files->trajectory) {
        double row[FMCC_VARM_COLUMNS];
        real xdes[2 * N];
        fmcc_varm_desired(t, xdes);
        row[0] = (double)t;
        for (i = 0; i < STATE; ++i) row[1 + i] = (double)x[i];
        row[1 + STATE] = (double)H;
        for (i = 0; i < 2 * N; ++i) row[2 + STATE + i] = (double)xdes[i];
        fmcc_trajectory_row(files->trajectory, row, FMCC_VARM_COLUMNS);
    }
}

int fmcc_varm_run(const char *csv_path, const char *trajectory_path)
{
    real x[STATE], H, H_prev, rise = 0, speed = 0;
    recording files;
    fmcc_varm_tally tally = { 0, 0 };
    long k;
    int i, ok = 1;
    double worst;
    for (i = 0; i < STATE; ++i) x[i] = fmcc_varm_initial_state[i];
    if (!open_recording(&files, csv_path, trajectory_path)) {
        return 2;
    }
    /* the controller agrees with the reference at the recorded states */
    worst = fmcc_varm_checkpoint_difference();
    printf("largest relative difference from the reference: %.3g\n", worst);
    fmcc_varm_check(&tally, worst <= 1e-9, "tau and ds/dt agree with the reference at its states (1e-9)");
    H_prev = energy_at(0, x);
    write_row(&files, 0, x, H_prev);
    for (k = 0; k < STEPS; ++k) {
        ok &= fmcc_varm_rk4_step(k * STEP, x);
        H = energy_at((k + 1) * STEP, x);
        if (H - H_prev > rise) rise = H - H_prev;
        H_prev = H;
        if ((k + 1) % FMCC_VARM_RECORD_EVERY == 0 || k + 1 == STEPS) write_row(&files, (k + 1) * STEP, x, H);
    }
    if (files.csv) fclose(files.csv);
    if (files.trajectory && fmcc_trajectory_close(files.trajectory) != 0) {
        fprintf(stderr, "cannot write %s\n", trajectory_path);
        return 2;
    }
    for (i = 0; i < STATE; ++i) {
        ok &= fabs((double)x[i]) <= 1e300; /* false for NaN and infinity */
    }
    fmcc_varm_check(&tally, ok, "M(theta) stays positive definite and the state finite along the run");
    for (i = 0; i < M; ++i) {
        if (fmcc_fabs(x[M + i]) > speed) speed = fmcc_fabs(x[M + i]);
    }
    printf("largest rise of H in one step: %.3g (tolerance %.3g); final |dtheta| %.3g\n",
           (double)rise, FMCC_VARM_H_TOLERANCE, (double)speed);
    /* only with constant goals does eq. 20 hold and the arm come to rest */
    if (FMCC_VARM_CONSTANT_GOALS) {
        fmcc_varm_check(&tally, (double)rise <= FMCC_VARM_H_TOLERANCE,
                        "H (eq. 11) is non-increasing along the run");
        fmcc_varm_check(&tally, (double)speed <= FMCC_VARM_SETTLE_SPEED,
                        "the arm comes to rest (eq. 20: H decreases until dtheta = 0)");
    }
    printf("%d passed, %d failed\n", tally.passed, tally.failed);
    return tally.failed ? 1 : 0;
}

/* n values into x; 0 at the end of the input or on a malformed one */
static int read_values(FILE *in, real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        double value;
        if (fscanf(in, "%lf", &value) != 1) return 0;
        x[i] = (real)value;
    }
    return 1;
}

int fmcc_varm_eval(FILE *in, FILE *out)
{
    real x[STATE], xdes[2 * N], dx[STATE], tau[M];
    int i;
    for (;;) {
        if (!read_values(in, x, STATE)) return 0;
        if (!read_values(in, xdes, 2 * N)) return 1;
        closed_loop(x, xdes, dx, tau);
        for (i = 0; i < M; ++i) fprintf(out, "%.17g ", (double)tau[i]);
        fprintf(out, "%.17g ", (double)dx[2 * M]);
        for (i = 0; i < M; ++i) fprintf(out, "%.17g ", (double)dx[M + i]);
        fprintf(out, "%.17g\n", (double)fmcc_varm_energy(x, x + M, fmcc_varm_lambda(x[2 * M]), xdes));
    }
}

/* Time the controller (all subsystems and their sum) on the run's states;
 * then, in the same buffer, the machine's own noise (fmcc_bench.h). The
 * buffer is on the stack: the harness has no mutable globals. */
int fmcc_varm_bench(long count)
{
    double times[FMCC_VARM_BENCH_MAX], median, p999;
    real x[STATE], xdes[2 * N], tau[M], sdot;
    fmcc_varm_state state;
    long k, n = count < FMCC_VARM_BENCH_MAX ? count : FMCC_VARM_BENCH_MAX;
    int i;
    for (i = 0; i < STATE; ++i) x[i] = fmcc_varm_initial_state[i];
    for (k = 0; k < n; ++k) {
        double start;
        fmcc_varm_desired((k % STEPS) * STEP, xdes);
        state.s = x[2 * M];
        start = fmcc_now_ns();
        fmcc_varm_control(&state, x, x + M, xdes, tau, &sdot);
        times[k] = fmcc_now_ns() - start;
        if (k % STEPS == STEPS - 1) {
            for (i = 0; i < STATE; ++i) x[i] = fmcc_varm_initial_state[i];
        } else {
            fmcc_varm_rk4_step((k % STEPS) * STEP, x);
        }
    }
    median = fmcc_percentile(times, n, 0.5);
    p999 = fmcc_percentile(times, n, 0.999);
    fmcc_time_noise(times, n, median);
    printf("steps %ld median_ns %.1f p999_ns %.1f noise_median_ns %.1f noise_p999_ns %.1f\n", n, median,
           p999, fmcc_percentile(times, n, 0.5), fmcc_percentile(times, n, 0.999));
    return 0;
}

/* Two runs, N and 0, differenced give the controller alone (fmcc bench
 * --target counts its instructions); the desired point is the one at t = 0. */
int fmcc_varm_repeat(long count)
{
    real x[STATE], xdes[2 * N], tau[M], sdot = 0;
    fmcc_varm_state state;
    double checksum = 0;
    long k;
    int i;
    for (i = 0; i < STATE; ++i) x[i] = fmcc_varm_initial_state[i];
    fmcc_varm_desired(0, xdes);
    for (k = 0; k < count; ++k) {
        state.s = x[2 * M];
        fmcc_varm_control(&state, x, x + M, xdes, tau, &sdot);
        checksum += (double)tau[0];
    }
    printf("repeated the controller %ld times: checksum %.9g\n", count, checksum);
    return 0;
}

static const char fmcc_varm_usage[] =
    "usage: harness [OPTION]\n"
    "  (none), --scenario  run the closed loop and its checks (\"N passed, N failed\");\n"
    "                      --scenario as the function-mode harness takes it: a\n"
    "                      virtual-arm run is its scenario alone\n"
    "  --csv FILE          the same, writing the run to FILE as CSV\n"
    "  --trajectory FILE   the same, writing its trajectory to FILE\n"
    "  --eval              tau, ds/dt, the accelerations and H at states and goals on stdin\n"
    "  --repeat N          the controller N times from the initial state\n"
    "  --bench [N]         time N controller steps\n"
    "  -h, --help          this text\n"
    "Exit 0, 1 on a failed check, 2 on a usage error.\n";

/* The command line: an option with as many arguments as it takes, else
 * the usage on stderr and exit 2, running nothing. */
int fmcc_varm_main(int argc, char **argv)
{
    const char *option = argc >= 2 ? argv[1] : "";
    if (strcmp(option, "-h") == 0 || strcmp(option, "--help") == 0) {
        fputs(fmcc_varm_usage, stdout);
        return 0;
    }
    if (argc == 1 || (argc == 2 && strcmp(option, "--scenario") == 0)) {
        return fmcc_varm_run(NULL, NULL);
    }
    if (argc == 3 && strcmp(option, "--repeat") == 0) {
        return fmcc_varm_repeat(atol(argv[2]));
    }
    if (argc == 2 && strcmp(option, "--eval") == 0) {
        return fmcc_varm_eval(stdin, stdout);
    }
    if (argc <= 3 && strcmp(option, "--bench") == 0) {
        return fmcc_varm_bench(argc == 3 ? atol(argv[2]) : FMCC_VARM_BENCH_MAX);
    }
    if (argc == 3 && strcmp(option, "--csv") == 0) {
        return fmcc_varm_run(argv[2], NULL);
    }
    if (argc == 3 && strcmp(option, "--trajectory") == 0) {
        return fmcc_varm_run(NULL, argv[2]);
    }
    fprintf(stderr, "harness: unknown option or wrong arguments: %s\n", option);
    fputs(fmcc_varm_usage, stderr);
    return 2;
}
