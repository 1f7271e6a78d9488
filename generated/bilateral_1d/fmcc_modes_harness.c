/*
 * The closed-loop harness of a function-mode controller (paper 1): the fixed
 * part of every generated directory's harness, a translation unit of its own.
 * What differs by spec is data: sizes, flags and the controller's names in
 * the generated harness_config.h, tables and the CasADi plant's calls in the
 * generated harness.c (their interface: fmcc_modes_harness.h).
 *
 *   ./harness                 run the scenario and its checks, then the limit
 *                             drives ("N passed, N failed")
 *   ./harness --scenario      the scenario and its checks only
 *   ./harness --trajectory FILE  the scenario, writing its trajectory for
 *                             fmcc simulate (docs/trajectory-format.md)
 *   ./harness --log FILE      the scenario, writing it as a CSV log
 *                             (docs/logs.md): what a robot records, the
 *                             measured positions and the commanded currents
 *   ./harness --vectors       read controller states and inputs on stdin, write
 *                             outputs and next states (back-to-back tests)
 *   ./harness --bench [N]     time N controller steps on recorded states
 *   ./harness --repeat N      read states and inputs as --vectors does, and run
 *                             the step N times from each, printing only a
 *                             checksum (counting the step's instructions on a
 *                             target: fmcc bench --target, docs/targets.md)
 *   ./harness --drives        only drive each limit into its bound in every role
 *                             and check what the fallback displaces
 *   ./harness --singular [FILE]  drive into the singular set of fTr (for a
 *                             build with the limits widened out of the way),
 *                             writing t, status, q_r[M], current[M] to FILE
 *   ./harness --sample FILE|- ...  the scenario under one sample's
 *                             perturbations (fmcc verify, docs/verify.md)
 *   ./harness --replay IN OUT  the controller alone on a log's samples
 *                             (fmcc replay, docs/logs.md): IN holds rows of
 *                             binary64 t, role, q_r[M]; OUT is a trajectory
 *                             file of what the step gave at each
 *   ./harness --help, -h      the usage (exit 0); an unknown option, or a
 *                             known one with the wrong number of arguments,
 *                             prints it to stderr and exits 2, running nothing
 *
 * Built with -DFMCC_EXTERNAL_PLANT (make harness-lib) it is a shared library:
 * its main is fmcc_harness_main, and its host sets the plant (fmcc_set_plant).
 */
#define _POSIX_C_SOURCE 199309L
/* the runtime's own headers first: the config's one-letter sizes (M, F,
 * L, N) are macros */
#include "fmcc_bench.h"
#include "fmcc_lu.h"
#include "fmcc_noise.h"
#include "fmcc_report.h"
#include "fmcc_trajectory.h"
#include "fmcc_modes_harness.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef FMCC_EXTERNAL_PLANT
/* The plant of another simulator (fmcc simulate --plant mujoco,
 * docs/mujoco.md): one sample from (q, dq) under current, with the
 * scenario's forces, which that simulator's model does not have: on the
 * motors (external forces on arm coordinates, aTr^T f) and on each free
 * body (3 each, world frame); h_scale is the sample's period over the
 * sample time (fmcc verify's jitter: 1 without it). The host keeps its own
 * state, and starts it again from (q, dq) where they are not what it
 * returned last (a limit drive starting from its snapshot). The host's
 * model carries the sample's other factors (masses, friction, stiffness:
 * fmcc verify --plant mujoco); the harness applies the operator's. */
typedef void (*fmcc_external_plant)(const double *q, const double *dq, const double *current, double t,
                                    double h_scale, const double *motor_force, const double *body_force,
                                    double *q_next, double *dq_next);
/* the host's plant is in double: so is this build */
typedef char fmcc_external_plant_is_double[sizeof(real) == sizeof(double) ? 1 : -1];
static fmcc_external_plant external_plant;
void fmcc_set_plant(fmcc_external_plant plant);
void fmcc_set_plant(fmcc_external_plant plant)
{
    external_plant = plant;
}
/* That simulator's truth at (q, dq, t), as harness_plant_truth's: the
 * environment's generalized force on the motors (its contacts, its springs
 * and the scenario's forces), and each contact of the spec's (springs,
 * free-body contacts, surfaces: contacts.py's contact_names) with its force
 * and whether it touches. Optional: without it the truth is NaN. */
typedef void (*fmcc_external_truth)(const double *q, const double *dq, double t, double *tau_env,
                                    double *contact_force, double *touching);
static fmcc_external_truth external_truth;
void fmcc_set_plant_truth(fmcc_external_truth truth);
void fmcc_set_plant_truth(fmcc_external_truth truth)
{
    external_truth = truth;
}
#endif

/* fmcc verify's perturbations of one sample (--sample, docs/verify.md):
 * the plant's uncertain factors (derive/plant.py, theta_size), the sample's
 * sensor noise, current delay and period jitter, and the seed of its noise
 * (fmcc_noise.h). Nominal (all factors 1, nothing else) unless --sample sets
 * them. */
static real plant_theta[THETA];
static real plant_h_scale = 1;
static struct {
    int on;
    real position_noise, current_noise, jitter;
    int delay;
    unsigned long long seed;
} perturb;

/* The noise's channels (fmcc_noise.h): 12 per motor's position noise, then
 * 12 per motor's current noise, then the period's jitter: 24 M + 1 < 2^16
 * for M <= 512 motors. */
#define JITTER_CHANNEL (24 * M)

#ifdef FMCC_EXTERNAL_PLANT
/* The scenario's forces at (q, t) for the host's plant, times the sample's
 * operator factor (theta's last entry: derive/plant.py, theta_size), as
 * the spec's plant scales them. */
static void external_forces(const real *q, real t, real *motor_force, real *body_force)
{
    int i;
    harness_plant_forces(q, t, motor_force, body_force);
    for (i = 0; i < M; ++i) {
        motor_force[i] *= plant_theta[THETA - 1];
    }
    for (i = 0; i < BODY_FORCES; ++i) {
        body_force[i] *= plant_theta[THETA - 1];
    }
}
#endif

/* One sample of the plant: the spec's (harness_plant_step), or under
 * FMCC_EXTERNAL_PLANT the host's, with the scenario's forces. */
static void plant_step(const real *q, const real *dq, const real *current, real t,
                       real *q_next, real *dq_next)
{
#ifdef FMCC_EXTERNAL_PLANT
    real motor_force[M], body_force[BODY_FORCES];
    external_forces(q, t, motor_force, body_force);
    external_plant(q, dq, current, t, plant_h_scale, motor_force, body_force, q_next, dq_next);
#else
    harness_plant_step(q, dq, current, t, plant_theta, plant_h_scale, q_next, dq_next);
#endif
}

/* One sample of the plant in place: q and dq advance under current. */
static void advance_plant(real *q, real *dq, const real *current, real t)
{
    real q_next[PLANT], dq_next[PLANT];
    plant_step(q, dq, current, t, q_next, dq_next);
    memcpy(q, q_next, sizeof q_next);
    memcpy(dq, dq_next, sizeof dq_next);
}

static int all_finite(const ctl_output *out)
{
    int i;
    for (i = 0; i < M; ++i) {
        if (!isfinite(out->current[i]) || !isfinite(out->accel_ref[i])) {
            return 0;
        }
    }
    return 1;
}

/* the function in each role slot */
/* The release check (docs/design-choices.md, "Performance limits"): a
 * position function that a limit displaces tracks again once the limit's
 * cause is gone. The cause is gone when its reference has come back past the
 * function's position (ref - x changes sign from the sign it had when the
 * displacement began; at that instant the error is zero, so the check looks
 * at what follows). Tracking is: not displaced, and the error within
 * RELEASE_SHARE of the largest it had while displaced, plus its PD law's lag
 * release_lag * |reference speed|, the speed held at its peak and decaying
 * after at release_decay per sample, as the error of a PD loop at its slowest
 * pole does when the reference stops. Every sample from release_within seconds
 * after the cause went is to be tracking, until a new displacement by a
 * reference that pushes outward again (ref - x of the first sign). */

typedef struct {
    int push;           /* sign of ref - x as its displacement began; 0: none */
    real worst_error;   /* the largest |ref - x| while displaced */
    real previous_ref;
    real speed;         /* |reference speed|, held at its peak and decaying */
    double gone;        /* when the cause went; -1: not gone */
    double last_bad;    /* the last sample since then that was not tracking */
    double longest;     /* the longest time from a cause gone to its last_bad */
    int causes;         /* causes gone */
} release_watch;

/* the end of an episode: how long after its cause went it last did not track */
static void close_release(release_watch *w)
{
    if (w->gone >= 0 && w->last_bad - w->gone > w->longest) {
        w->longest = w->last_bad - w->gone;
    }
    w->gone = -1;
    w->push = 0;
}

static void watch_release(release_watch *w, int c, const ctl_state *state, const ctl_output *out,
                          const ctl_input *input, double time, long k)
{
    int f = release_function[c], displaced = 0, s;
    real error = input->ref[f] - out->x_F[f];
    real rate = k > 0 ? fabs(input->ref[f] - w->previous_ref) / SAMPLE_TIME : 0;
    w->previous_ref = input->ref[f];
    w->speed = rate > w->speed * release_decay[c] ? rate : w->speed * release_decay[c];
    for (s = 0; s < N; ++s) {
        displaced |= role_function[state->role][s] == f && out->displaced_by[s] >= 0;
    }
    if (w->gone >= 0 && displaced && w->push * error > 0) {
        close_release(w);   /* displaced anew, by a reference pushing outward again */
    }
    if (!w->push) {
        if (!displaced || error == 0) {
            return;
        }
        w->push = error > 0 ? 1 : -1;
        w->worst_error = 0;
    }
    if (displaced && fabs(error) > w->worst_error) {
        w->worst_error = fabs(error);
    }
    if (w->gone < 0 && w->push * error < 0) {
        w->gone = w->last_bad = time;
        ++w->causes;
    }
    if (w->gone >= 0
        && (displaced || fabs(error) > RELEASE_SHARE * w->worst_error + release_lag[c] * w->speed)) {
        w->last_bad = time;
    }
}

static void report_releases(tally *t, release_watch *watch, double end)
{
    char name[160], detail[256];
    int c;
    for (c = 0; c < RELEASES; ++c) {
        release_watch *w = &watch[c];
        int open = w->gone >= 0, at_end = open && w->last_bad >= end - 1.5 * SAMPLE_TIME;
        double gone = w->gone;
        close_release(w);
        sprintf(name, "%s tracks again after its limit's cause is gone", release_name[c]);
        if (!w->causes) {
            printf("%s: no displacement whose cause went\n", name);
            continue;
        }
        if (at_end) {
            sprintf(detail, "still not tracking at the end, %.4g s after its cause went at %.4g s "
                    "(allowed %.4g s)", end - gone, gone, release_within[c]);
        } else {
            sprintf(detail, "tracking %.4g s after its cause went (allowed %.4g s), %d time(s)",
                    w->longest, release_within[c], w->causes);
        }
        report(t, !at_end && w->longest <= release_within[c], name, detail);
    }
}

/* A drive in role r starts from the scenario's state at drive_start[r]. */

/* the closed loop at the start of a drive */
typedef struct {
    ctl_state state;
    real q[PLANT], dq[PLANT];
    long k;
} drive_snapshot;

/* Run the scenario (its references, forces and role switches) once, and keep
 * its state at each role's drive start. */
static void warm_starts(drive_snapshot *snap)
{
    static ctl_state state;
    ctl_input input;
    ctl_output out;
    real q[PLANT], dq[PLANT];
    int taken[CTL_ROLES], i, r, left = CTL_ROLES, next_switch = 1;
    long k;
    for (i = 0; i < PLANT; ++i) {
        q[i] = initial_plant[i];
        dq[i] = 0;
    }
    for (r = 0; r < CTL_ROLES; ++r) {
        taken[r] = 0;
    }
    ctl_init(&state, switch_role[0]);
    ctl_default_input(&input);
    for (k = 0; left > 0; ++k) {
        real time = k * SAMPLE_TIME;
        if (next_switch < SWITCHES && time >= switch_time[next_switch] - 1e-12) {
            ctl_set_role(&state, switch_role[next_switch]);
            ++next_switch;
        }
        for (r = 0; r < CTL_ROLES; ++r) {
            if (!taken[r] && time >= drive_start[r] - 1e-12) {
                taken[r] = 1;
                --left;
                snap[r].state = state;
                if (k == 0 || state.role != r) {   /* a role the scenario never reaches */
                    ctl_init(&snap[r].state, r);
                }
                memcpy(snap[r].q, q, sizeof q);
                memcpy(snap[r].dq, dq, sizeof dq);
                snap[r].k = k;
            }
        }
        for (i = 0; i < M; ++i) {
            input.q_r[i] = q[i];
        }
        harness_scenario(time, input.ref);
        ctl_step(&state, &input, &out);
        advance_plant(q, dq, out.current, time);
    }
}

/* Take up a drive at its snapshot; base[] gets the references latched there. */
static void start_drive(const drive_snapshot *from, ctl_state *state, real *q, real *dq, real *base)
{
    int i;
    *state = from->state;
    memcpy(q, from->q, sizeof from->q);
    memcpy(dq, from->dq, sizeof from->dq);
    for (i = 0; i < F; ++i) {
        base[i] = state->latched[i];
    }
}

/* Moves first ... last - 1 at ramp: a latched reference (rigid and spring
 * coupling) from its base, the caller's reference in ref by its delta. */
static void apply_moves(int first, int last, const int *function, const int *latched,
                        const real *delta, real ramp, const real *base, ctl_state *state, real *ref)
{
    int m;
    for (m = first; m < last; ++m) {
        int f = function[m];
        if (latched[m]) {
            state->latched[f] = base[f] + ramp * delta[m];
        } else {
            ref[f] += ramp * delta[m];
        }
    }
}
/* The singular drive (fmcc/schemes/function_modes/plan/drives.py, plan_singular_drive): for a
 * build with the limits off, the references of role SINGULAR_ROLE ramp over
 * DRIVE_RAMP seconds to their values at a configuration on the singular set
 * of fTr, then hold. The step must keep its outputs finite and bounded and
 * say so in its status (it cannot solve, or its currents saturate). */

static void run_singular_drive(tally *t, FILE *csv)
{
    static drive_snapshot snap[CTL_ROLES];
    static ctl_state state;
    ctl_input input;
    ctl_output out;
    real q[PLANT], dq[PLANT], base[F];
    long k, k0, bad = 0, flagged = 0;
    int i;
    char detail[160];
    warm_starts(snap);
    start_drive(&snap[SINGULAR_ROLE], &state, q, dq, base);
    k0 = snap[SINGULAR_ROLE].k;
    ctl_default_input(&input);
    for (k = k0; k < k0 + DRIVE_STEPS; ++k) {
        real time = k * SAMPLE_TIME, ramp = (k - k0) * SAMPLE_TIME / DRIVE_RAMP;
        ramp = ramp < 1 ? ramp : 1;
        for (i = 0; i < M; ++i) {
            input.q_r[i] = q[i];
        }
        harness_scenario(time, input.ref);
        apply_moves(0, SINGULAR_MOVES, singular_function, singular_latched, singular_delta, ramp, base,
                    &state, input.ref);
        ctl_step(&state, &input, &out);
        if (csv) {
            fprintf(csv, "%.9g,%d", time, out.status);
            for (i = 0; i < M; ++i) {
                fprintf(csv, ",%.12g", q[i]);
            }
            for (i = 0; i < M; ++i) {
                fprintf(csv, ",%.12g", out.current[i]);
            }
            fprintf(csv, "\n");
        }
        bad += !all_finite(&out);
        flagged += (out.status & (CTL_SINGULAR | CTL_FORCE_SINGULAR | CTL_SATURATED)) != 0;
        advance_plant(q, dq, out.current, time);
    }
    sprintf(detail, "%ld of %ld steps with non-finite outputs", bad, DRIVE_STEPS);
    report(t, bad == 0, "outputs finite on the way into the singular set", detail);
    sprintf(detail, "%ld of %ld steps report SINGULAR, FORCE_SINGULAR or SATURATED", flagged, DRIVE_STEPS);
    report(t, flagged > 0, "the step says so near the singular set", detail);
}
/* What the limits did during a run: how far each went past its bound (the
 * worst excursion, when, in which role, and which function the limit
 * displaced then), whether it engaged, and whether the run-time fallback
 * displaced what the compile-time table says (for sets of active limits the
 * table holds), with the first answer off it. An answer off the table that
 * is marginal (see marginal_fallback) is counted apart. Every limit is
 * watched in every run, whichever limit a drive drives. */
typedef struct {
    real excursion[L_ALLOC];
    double excursion_time[L_ALLOC];
    int excursion_role[L_ALLOC];
    /* the function limit i displaced at its worst excursion; -1: none */
    int excursion_function[L_ALLOC];
    int engaged[L_ALLOC];
    long mismatch;
    long checked;
    long marginal;
    long top_displaced;
    /* the first mismatch: when, in which role, the limit whose displacement
     * is off the table, the function the run time displaced (-1: none) and
     * the role slots the table's rows give it (-1: none; one per row, the
     * rest -2) */
    double mismatch_time;
    int mismatch_role, mismatch_limit, mismatch_function;
    int mismatch_table[FMCC_ALLOC(EXPECTED)];
} limit_watch;

static void clear_watch(limit_watch *w)
{
    int i;
    memset(w, 0, sizeof *w);
    for (i = 0; i < L_ALLOC; ++i) {
        w->excursion_function[i] = -1;
    }
}

/* Whether the fallback's answer for this step hangs on its rank test's
 * threshold: the same step, from the same state, displaces other functions
 * with the tolerance MARGIN times tighter or looser. The table's sampled
 * answers cannot cover such thin bands of the workspace (docs/design-choices.md). */
#define MARGIN 3.0
static int marginal_fallback(const ctl_state *before, const ctl_input *input,
                             const ctl_output *out)
{
    static ctl_state probe;
    ctl_output other;
    int k, s;
    for (k = 0; k < 2; ++k) {
        probe = *before;
        probe.fallback_tolerance = k == 0 ? before->fallback_tolerance * MARGIN
                                          : before->fallback_tolerance / MARGIN;
        ctl_step(&probe, input, &other);
        for (s = 0; s < N; ++s) {
            if (other.displaced_by[s] != out->displaced_by[s]) {
                return 1;
            }
        }
    }
    return 0;
}

/* The role slot limit i displaced in this step's output; -1: none */
static int displaced_slot(const ctl_output *out, int i)
{
    int s;
    for (s = 0; s < N; ++s) {
        if (out->displaced_by[s] == i) {
            return s;
        }
    }
    return -1;
}

/* The first mismatch of a step whose answer is on none of the table's rows
 * for its role and mask: the first limit (active, or displacing) whose slot
 * differs from the first row's, with what each row gives it. */
static void note_mismatch(limit_watch *w, const ctl_state *state, const ctl_output *out, unsigned long mask,
                          double time)
{
    int e, i, first = -1, rows = 0, role = state->role;
    for (e = 0; e < EXPECTED && first < 0; ++e) {
        if (expected_role[e] == role && (unsigned long)expected_mask[e] == mask) {
            first = e;
        }
    }
    w->mismatch_time = time;
    w->mismatch_role = role;
    w->mismatch_limit = 0;
    for (i = 0; i < L && first >= 0; ++i) {
        int slot = displaced_slot(out, i);
        if ((state->limit_active[i] || slot >= 0) && slot != expected_slot[first][i]) {
            w->mismatch_limit = i;
            break;
        }
    }
    i = w->mismatch_limit;
    w->mismatch_function = displaced_slot(out, i) >= 0 ? role_function[role][displaced_slot(out, i)] : -1;
    for (e = 0; e < EXPECTED; ++e) {
        w->mismatch_table[e] = -2;
        if (expected_role[e] == role && (unsigned long)expected_mask[e] == mask) {
            w->mismatch_table[rows++] = expected_slot[e][i];
        }
    }
}

/* "A" or "nothing": the name of function f (-1: none) */
static const char *function_or_nothing(int f)
{
    return f >= 0 ? ctl_function_name(f) : "nothing";
}

/* The first mismatch, for a FAIL line: ", first at t = T s in role R, limit
 * X displaced A, the table says B (or C)"; empty without one */
static void describe_mismatch(const limit_watch *w, char *text, size_t size)
{
    size_t used;
    int e;
    text[0] = '\0';
    if (!w->mismatch) {
        return;
    }
    used = (size_t)snprintf(text, size, ", the first at t = %.4g s in role %s, limit %s displaced %s, "
                            "the table says ", w->mismatch_time, ctl_role_name(w->mismatch_role),
                            ctl_limit_name(w->mismatch_limit), function_or_nothing(w->mismatch_function));
    for (e = 0; e < EXPECTED && w->mismatch_table[e] != -2 && used < size; ++e) {
        int slot = w->mismatch_table[e];
        used += (size_t)snprintf(text + used, size - used, "%s%s", e ? " or " : "",
                                 function_or_nothing(slot >= 0 ? role_function[w->mismatch_role][slot] : -1));
    }
}

/* The function the table says limit i alone displaces in role r; -1: none
 * (the table has no such row, or it displaces nothing) */
static int table_function(int r, int i)
{
    int e;
    for (e = 0; e < EXPECTED && i < 31; ++e) {
        if (expected_role[e] == r && (unsigned long)expected_mask[e] == 1UL << i && expected_slot[e][i] >= 0) {
            return role_function[r][expected_slot[e][i]];
        }
    }
    return -1;
}

/* Where limit i's worst excursion was, for its line: " at t = T s in role R,
 * displacing A" (or "not displacing, the table says A"); empty where it never
 * went past its bound */
static void describe_excursion(const limit_watch *w, int i, char *text, size_t size)
{
    int r = w->excursion_role[i], f = w->excursion_function[i];
    text[0] = '\0';
    if (!(w->excursion[i] > 0)) {
        return;
    }
    if (f >= 0) {
        snprintf(text, size, " at t = %.4g s in role %s, displacing %s", w->excursion_time[i], ctl_role_name(r),
                 ctl_function_name(f));
    } else {
        snprintf(text, size, " at t = %.4g s in role %s, displacing nothing (the table says %s)",
                 w->excursion_time[i], ctl_role_name(r), function_or_nothing(table_function(r, i)));
    }
}

static void watch_limits(limit_watch *w, const ctl_state *state, const ctl_output *out,
                         const ctl_state *before, const ctl_input *input, double time)
{
    int i, e, s, found, matched;
    unsigned long mask = 0;
    for (i = 0; i < L; ++i) {
        real over = out->value_L[i] - limit_upper[i];
        real under = limit_lower[i] - out->value_L[i];
        real beyond = over > under ? over : under;
        if (beyond > w->excursion[i]) {
            int slot = displaced_slot(out, i);
            w->excursion[i] = beyond;
            w->excursion_time[i] = time;
            w->excursion_role[i] = state->role;
            w->excursion_function[i] = slot >= 0 ? role_function[state->role][slot] : -1;
        }
        if (state->limit_active[i]) {
            w->engaged[i] = 1;
            if (i < 31) {
                mask |= 1UL << i;
            }
        }
    }
    if (!mask) {
        return;
    }
    if (out->displaced_by[0] >= 0) {
        ++w->top_displaced;
    }
    /* a set of limits may have several rows, one per answer found across
     * the workspace: the run-time answer must be one of them */
    found = matched = 0;
    for (e = 0; e < EXPECTED && !matched; ++e) {
        int same = 1;
        if (expected_role[e] != state->role || (unsigned long)expected_mask[e] != mask) {
            continue;
        }
        found = 1;
        for (s = 0; s < N; ++s) {
            int limit = out->displaced_by[s];
            if (limit >= 0 && expected_slot[e][limit] != s) {
                same = 0;
            }
        }
        for (i = 0; i < L; ++i) {
            if (state->limit_active[i] && expected_slot[e][i] >= 0
                && out->displaced_by[expected_slot[e][i]] != i) {
                same = 0;
            }
        }
        matched = same;
    }
    if (found) {
        ++w->checked;
        if (!matched && before && marginal_fallback(before, input, out)) {
            ++w->marginal;
        } else if (!matched) {
            if (!w->mismatch) {
                note_mismatch(w, state, out, mask, time);
            }
            ++w->mismatch;
        }
    }
}
/* limit drives (fmcc/schemes/function_modes/plan/drives.py): in role drive_role, references
 * (latched ones for rigid and spring coupling) ramp by their move's delta per
 * DRIVE_RAMP seconds until the driven limit engages; drive d's moves are
 * drive_first[d] ... drive_first[d + 1] - 1. A drive in role r starts from
 * the scenario's state at drive_start[r]. */
/* how drive d is aimed again at its start (plan/drives.py): 0 the
 * function of its only move pushes alone, 1 the limited variable moves alone */
/* the speed a drive of each limit approaches its bound at, 0 for any
 * (plan/drives.py, approach_speeds): so that the stop is the limit's, not
 * the motors' current limit's */
#define DRIVE_NEGLIGIBLE 1e-9
#define DRIVE_OVERSHOOT 1.5
#define DRIVE_KEEP_NEAR 0.3
#define DRIVE_KEEP_FAR 3.0

/* On the path x_L + s * sign * rates, s > 0: how far along it limit l
 * reaches its bound (infinite where it does not move), and whether it is the
 * first position limit to reach one (a limit reaching its own at the same
 * time, a symmetric arm, does not come first). */
static real bound_reach(int l, int sign, const real *rates, const real *x_L, int *first)
{
    real own, rate = sign * rates[l];
    int j;
    *first = 0;
    if (fabs(rate) < DRIVE_NEGLIGIBLE) {
        return INFINITY;
    }
    own = ((rate > 0 ? limit_upper[l] : limit_lower[l]) - x_L[l]) / rate;
    *first = 1;
    for (j = 0; j < L; ++j) {
        real other = sign * rates[j];
        if (j == l || limit_is_velocity[j] || fabs(other) < DRIVE_NEGLIGIBLE) {
            continue;
        }
        if (((other > 0 ? limit_upper[j] : limit_lower[j]) - x_L[j]) / other < own * (1 - 1e-9)) {
            *first = 0;
        }
    }
    return own;
}

/* Limit l's bound nearer to its value x_L[l] (the upper one on a tie) */
static real nearer_bound(int l, const real *x_L)
{
    return limit_upper[l] - x_L[l] <= x_L[l] - limit_lower[l] ? limit_upper[l] : limit_lower[l];
}

/* How far limit l moves before its bound on the path x_L + s * rates, in
 * the direction of s where it is the first position limit to reach one;
 * 0 where it is first in neither. */
static int first_bound(int l, const real *rates, const real *x_L, real *distance)
{
    int found = 0, sign, first;
    real best = 0;
    for (sign = 1; sign >= -1; sign -= 2) {
        real own = bound_reach(l, sign, rates, x_L, &first);
        if (first && (!found || own < best)) {
            found = 1;
            best = own;
            *distance = sign * rates[l] * own;
        }
    }
    return found;
}

/* rates = T_L A^-1 dx, A the role's rows of T_F: how the limited variables
 * move as the role's functions move by dx (in slot order). -1 where A is
 * singular. */
static int limit_rates(const int *functions, const real *T_F, const real *T_L, real *dx, real *rates)
{
    real A[M * M];
    int i, j;
    for (i = 0; i < M; ++i) {   /* row-major */
        for (j = 0; j < M; ++j) {
            A[i * M + j] = T_F[functions[i] + F * j];
        }
    }
    if (fmcc_lu_solve(M, A, dx, 1e-12) != 0) {
        return -1;
    }
    for (i = 0; i < L; ++i) {
        rates[i] = 0;
        for (j = 0; j < M; ++j) {
            rates[i] += T_L[i + L * j] * dx[j];
        }
    }
    return 0;
}

/* dx: drive d's moves of the role's functions (in slot order) */
static void move_dx(int d, const int *functions, const real *delta, real *dx)
{
    int i, m;
    for (i = 0; i < M; ++i) {
        dx[i] = 0;
        for (m = drive_first[d]; m < drive_first[d + 1]; ++m) {
            if (move_function[m] == functions[i]) {
                dx[i] = delta[m];
            }
        }
    }
}

/* Whether drive d's moves as planned (at the nominal pose), linearised at
 * the configuration the drive starts from, still serve: the limit reaches
 * its bound between DRIVE_KEEP_NEAR and DRIVE_KEEP_FAR of the way through
 * the move (planned: 1/1.5 of it), and no other position limit reaches one
 * before half that. The margins keep a plan that the linearisation at the
 * start finds only nearly first: near ties, as between symmetric arms, are
 * not worth a new aim from a linearisation over a long move. */
static int still_first(int d, const int *functions, const real *T_F, const real *x_L, const real *T_L,
                       const real *delta)
{
    real dx[M], rates[L_ALLOC], own;
    int l = drive_limit[d], i, first;
    move_dx(d, functions, delta, dx);
    if (limit_rates(functions, T_F, T_L, dx, rates) != 0) {
        return 0;
    }
    own = bound_reach(l, 1, rates, x_L, &first);
    if (!(own >= DRIVE_KEEP_NEAR && own <= DRIVE_KEEP_FAR)) {
        return 0;
    }
    if (drive_aim[d] == 1 && (rates[l] > 0) != (nearer_bound(l, x_L) == limit_upper[l])) {
        return 0;   /* a joint-space move heads for the bound nearer at the start */
    }
    for (i = 0; i < L; ++i) {
        if (i != l && !limit_is_velocity[i] && bound_reach(i, 1, rates, x_L, &first) < 0.5 * own) {
            return 0;
        }
    }
    return 1;
}

/* The displaced function (drive d's first move) pushes alone: its delta
 * 1.5 times the distance to the bound limit l reaches first, over
 * g = t_L fTr^-1 e_slot, the other moves none. 0 where g vanishes or the
 * limit comes first in neither direction. */
static int aim_displaced(int d, const int *functions, const real *T_F, const real *x_L, const real *T_L,
                         real *delta)
{
    real y[M], rates[L_ALLOC], distance = 0;
    int l = drive_limit[d], first = drive_first[d], i;
    for (i = 0; i < M; ++i) {
        y[i] = functions[i] == move_function[first];
    }
    if (limit_rates(functions, T_F, T_L, y, rates) != 0 || fabs(rates[l]) < DRIVE_NEGLIGIBLE) {
        return 0;
    }
    if (!first_bound(l, rates, x_L, &distance)) {
        return 0;
    }
    delta[first] = DRIVE_OVERSHOOT * distance / rates[l];
    for (i = first + 1; i < drive_first[d + 1]; ++i) {
        delta[i] = 0;
    }
    return 1;
}

/* Position limit l moves alone by 1.5 times the distance to its nearer
 * bound, the role's force functions held: the least-norm dq with
 * t_L dq = distance and C dq = 0 (C the force functions' rows of T_F),
 * dq = r distance / (t_L . r), r = t_L - C^T (C C^T)^-1 C t_L; each move's
 * delta is t_f dq. 0 where the force functions hold the limit in place. */
static int aim_joint(int d, const int *functions, const real *T_F, const real *x_L, const real *T_L,
                     real *delta)
{
    real r[M], C[M * M], CCt[M * M], z[M], reach = 0, scale = 0, distance;
    int l = drive_limit[d], forces = 0, i, j, k;
    for (i = 0; i < M; ++i) {
        if (function_is_force[functions[i]]) {
            for (j = 0; j < M; ++j) {
                C[forces * M + j] = T_F[functions[i] + F * j];
            }
            ++forces;
        }
    }
    for (j = 0; j < M; ++j) {
        r[j] = T_L[l + L * j];
        scale += r[j] * r[j];
    }
    if (forces) {
        for (i = 0; i < forces; ++i) {
            z[i] = 0;
            for (j = 0; j < M; ++j) {
                z[i] += C[i * M + j] * r[j];
            }
            for (k = 0; k < forces; ++k) {
                CCt[i * forces + k] = 0;
                for (j = 0; j < M; ++j) {
                    CCt[i * forces + k] += C[i * M + j] * C[k * M + j];
                }
            }
        }
        if (fmcc_lu_solve(forces, CCt, z, 1e-12) != 0) {
            return 0;
        }
        for (j = 0; j < M; ++j) {
            for (i = 0; i < forces; ++i) {
                r[j] -= C[i * M + j] * z[i];
            }
        }
    }
    for (j = 0; j < M; ++j) {
        reach += T_L[l + L * j] * r[j];
    }
    if (!(fabs(reach) >= DRIVE_NEGLIGIBLE * scale) || !(scale > 0)) {
        return 0;
    }
    distance = DRIVE_OVERSHOOT * (nearer_bound(l, x_L) - x_L[l]);
    for (i = drive_first[d]; i < drive_first[d + 1]; ++i) {
        real dx = 0;
        for (j = 0; j < M; ++j) {
            dx += T_F[move_function[i] + F * j] * r[j] * distance / reach;
        }
        delta[i] = fabs(dx) >= DRIVE_NEGLIGIBLE ? dx : 0;
    }
    return 1;
}

/* Drive d aimed at the configuration q it starts from. A velocity limit's
 * moves stand as planned, and so do a displaced function's push where,
 * linearised at q, it still serves (still_first). Otherwise the rules of
 * plan/drives.py apply at q: the displaced function pushes alone where
 * the limit comes first that way, else the limited variable moves alone to
 * the bound nearer at q. The deltas are written into delta (indexed as
 * move_delta); returns 1 where they were aimed again, 0 where they stand as
 * planned (also where neither rule finds an aim at q). */
static int aim_at(int d, const int *functions, const real *T_F, const real *x_L, const real *T_L,
                  real *delta)
{
    if (limit_is_velocity[drive_limit[d]] || still_first(d, functions, T_F, x_L, T_L, delta)) {
        return 0;
    }
    if (drive_aim[d] == 0 && aim_displaced(d, functions, T_F, x_L, T_L, delta)) {
        return 1;
    }
    return aim_joint(d, functions, T_F, x_L, T_L, delta);
}

/* How long drive d's ramp takes over its whole move (delta), at least
 * DRIVE_RAMP: long enough that its limited variable, linearised where the
 * drive starts, heads for its bound no faster than limit_approach_speed, up
 * to DRIVE_LONGEST_RAMP. */
static real ramp_time(int d, const int *functions, const real *T_F, const real *T_L, const real *delta)
{
    real dx[M], rates[L_ALLOC], speed = limit_approach_speed[drive_limit[d]], time;
    if (!(speed > 0)) {
        return DRIVE_RAMP;
    }
    move_dx(d, functions, delta, dx);
    if (limit_rates(functions, T_F, T_L, dx, rates) != 0) {
        return DRIVE_RAMP;
    }
    time = fabs(rates[drive_limit[d]]) / speed;
    time = time < DRIVE_LONGEST_RAMP ? time : DRIVE_LONGEST_RAMP;
    return time > DRIVE_RAMP ? time : DRIVE_RAMP;
}

/* aim_at at the configuration q drive d starts from, and the drive's ramp
 * time (ramp_time) there */
static int aim_drive(int d, const real *q, real *delta, real *ramp)
{
    int aimed;
    static real x_F[F], T_F[F * M], x_L[L_ALLOC], T_L[L_ALLOC * M], aTr[M * M], tau_grav[M];
    const int *functions = role_function[drive_role[d]];
    harness_kinematics(q, x_F, T_F, x_L, T_L, aTr, tau_grav);
    aimed = aim_at(d, functions, T_F, x_L, T_L, delta);
    *ramp = ramp_time(d, functions, T_F, T_L, delta);
    return aimed;
}

static void run_limit_drives(tally *t)
{
    static ctl_state state, before;
    static drive_snapshot snap[CTL_ROLES];
    /* per limit: its own drives (all[l]); every drive, whichever limit it
     * drives (every: the worst of each limit, in drive worst_drive[i]) */
    static limit_watch all[L_ALLOC], every, watch;
    static int runs[L_ALLOC], engaged_runs[L_ALLOC], worst_drive[L_ALLOC], over_drives[L_ALLOC];
    ctl_input input;
    ctl_output out;
    real q[PLANT], dq[PLANT], base[F];
    long k, bad = 0;
    int d, i;
    char name[160], detail[768], where[256], first[384];
    static real delta[FMCC_ALLOC(MOVES)];
    int aimed = 0, slowed = 0;
    for (i = 0; i < L_ALLOC; ++i) {
        clear_watch(&all[i]);
        runs[i] = engaged_runs[i] = over_drives[i] = 0;
        worst_drive[i] = -1;
    }
    clear_watch(&every);
    memcpy(delta, move_delta, sizeof delta);
    warm_starts(snap);
    for (d = 0; d < DRIVES; ++d) {
        int l = drive_limit[d];
        const drive_snapshot *from = &snap[drive_role[d]];
        real ramp = 0, ramp_seconds;
        long steps;
        int frozen = 0;
        clear_watch(&watch);
        start_drive(from, &state, q, dq, base);
        aimed += aim_drive(d, q, delta, &ramp_seconds);
        slowed += ramp_seconds > DRIVE_RAMP;
        /* a slower ramp reaches the bound later: as long after it as a drive at DRIVE_RAMP */
        steps = DRIVE_STEPS + (long)((ramp_seconds - DRIVE_RAMP) / (DRIVE_OVERSHOOT * SAMPLE_TIME) + 0.5);
        ctl_default_input(&input);
        for (k = from->k; k < from->k + steps; ++k) {
            real time = k * SAMPLE_TIME;
            /* once engaged, hold the references, also after a release: a
             * ramp taken up again where the clock has got to would step
             * every moved reference (the Panda's shoulder, released by
             * the scenario's return at 1.26 s, stepped its pitch 0.16 rad,
             * and the wrist ran 0.04 rad past its bound) */
            frozen |= state.limit_active[l] != 0;
            if (!frozen) {
                ramp = (k - from->k) * SAMPLE_TIME / ramp_seconds;
                ramp = ramp < DRIVE_MAX_RAMP ? ramp : DRIVE_MAX_RAMP;
            }
            for (i = 0; i < M; ++i) {
                input.q_r[i] = q[i];
            }
            harness_scenario(time, input.ref);
            apply_moves(drive_first[d], drive_first[d + 1], move_function, move_latched, delta, ramp,
                        base, &state, input.ref);
            before = state;
            ctl_step(&state, &input, &out);
            if (!all_finite(&out) || (out.status & (CTL_SINGULAR | CTL_NONFINITE_INPUT))) {
                ++bad;
            }
            watch_limits(&watch, &state, &out, &before, &input, time);
            advance_plant(q, dq, out.current, time);
        }
        ++runs[l];
        engaged_runs[l] += watch.engaged[l];
        if (watch.excursion[l] > all[l].excursion[l]) {
            all[l].excursion[l] = watch.excursion[l];
        }
        if (watch.mismatch && !all[l].mismatch) {   /* the first mismatch of this limit's drives */
            all[l].mismatch_time = watch.mismatch_time;
            all[l].mismatch_role = watch.mismatch_role;
            all[l].mismatch_limit = watch.mismatch_limit;
            all[l].mismatch_function = watch.mismatch_function;
            memcpy(all[l].mismatch_table, watch.mismatch_table, sizeof watch.mismatch_table);
        }
        all[l].mismatch += watch.mismatch;
        all[l].checked += watch.checked;
        all[l].marginal += watch.marginal;
        all[l].top_displaced += watch.top_displaced;
        for (i = 0; i < L; ++i) {   /* every limit, in every drive */
            over_drives[i] += watch.excursion[i] > limit_tolerance[i];
            if (watch.excursion[i] > every.excursion[i]) {
                every.excursion[i] = watch.excursion[i];
                every.excursion_time[i] = watch.excursion_time[i];
                every.excursion_role[i] = watch.excursion_role[i];
                every.excursion_function[i] = watch.excursion_function[i];
                worst_drive[i] = d;
            }
        }
    }
    for (i = 0; i < L; ++i) {
        if (!runs[i]) {
            continue;
        }
        describe_mismatch(&all[i], first, sizeof first);
        sprintf(name, "limit %s driven into its bound", ctl_limit_name(i));
        snprintf(detail, sizeof detail, "engaged in %d of %d roles, worst excursion %.3g (tolerance %.3g), "
                 "%ld fallback mismatches in %ld steps (and %ld marginal answers off the table)%s, "
                 "highest priority displaced in %ld",
                 engaged_runs[i], runs[i], all[i].excursion[i], limit_tolerance[i],
                 all[i].mismatch, all[i].checked, all[i].marginal, first, all[i].top_displaced);
        report(t, engaged_runs[i] == runs[i] && all[i].excursion[i] <= limit_tolerance[i]
               && all[i].mismatch == 0 && (!top_must_stay || all[i].top_displaced == 0), name, detail);
    }
    for (i = 0; i < L; ++i) {
        int w = worst_drive[i];
        sprintf(name, "limit %s held in every limit drive", ctl_limit_name(i));
        describe_excursion(&every, i, where, sizeof where);
        if (w >= 0) {
            snprintf(detail, sizeof detail, "worst excursion %.3g beyond its bound, tolerance %.3g, in the drive "
                     "of limit %s, %.3g s into it,%s; past its tolerance in %d of %d drives",
                     every.excursion[i], limit_tolerance[i], ctl_limit_name(drive_limit[w]),
                     every.excursion_time[i] - snap[drive_role[w]].k * SAMPLE_TIME, where, over_drives[i],
                     DRIVES);
        } else {
            snprintf(detail, sizeof detail, "never beyond its bound in %d drives", DRIVES);
        }
        report(t, over_drives[i] == 0, name, detail);
    }
    sprintf(detail, "%ld bad steps in %d drives (%d aimed again at their start, the rest as planned; "
            "%d slowed to their limit's approach speed)", bad, DRIVES, aimed, slowed);
    report(t, bad == 0, "limit drives finite and solvable", detail);
}

/* row[c ...] = values[0 ... n - 1]; the next free column */
static int put_reals(double *row, int c, const real *values, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        row[c++] = values[i];
    }
    return c;
}

/* The plant's truth at (q, dq, t) (issue 28; docs/trajectory-format.md):
 * each function's true force, the environment's true torque on the motors
 * mapped onto its mode as the controller maps its estimate (f_a from
 * aTr^T f_a = tau_env, f_F = fTa f_a: eq. 4), and each contact's force and
 * whether it touches. An external plant (FMCC_EXTERNAL_PLANT: MuJoCo) has
 * its own contacts, which fmcc's model of them would misstate: there the
 * host gives its own (fmcc_set_plant_truth), or the truth is NaN and the
 * force checks are judged on the estimate alone. */
/* whether the plant tells its truth (the spec's does; a host's when it gave
 * fmcc_set_plant_truth) */
static int plant_has_truth(void)
{
#ifdef FMCC_EXTERNAL_PLANT
    return external_truth != NULL;
#else
    return 1;
#endif
}

static int environment_truth(const real *q, const real *dq, real t, real *tau_env, real *contact_force,
                             real *touching)
{
#ifdef FMCC_EXTERNAL_PLANT
    /* the host's contacts and springs, and the scenario's forces on the
     * motors, which the host applies but does not model */
    real motor_force[M], body_force[BODY_FORCES];
    int i;
    if (!plant_has_truth()) {
        return 0;
    }
    external_truth(q, dq, t, tau_env, contact_force, touching);
    external_forces(q, t, motor_force, body_force);
    for (i = 0; i < M; ++i) {
        tau_env[i] += motor_force[i];
    }
#else
    harness_plant_truth(q, dq, t, plant_theta, tau_env, contact_force, touching);
#endif
    return 1;
}

static void plant_truth(const real *q, const real *dq, real t, real *f_true, real *contact_force,
                        real *touching, real *motor_env)
{
    static real x_F[F], T_F[F * M], x_L[L_ALLOC], T_L[L_ALLOC * M], aTr[M * M], tau_grav[M];
    real tau_env[M];
    int i, j;
    if (!environment_truth(q, dq, t, tau_env, contact_force, touching)) {
        for (i = 0; i < F; ++i) {
            f_true[i] = (real)NAN;
        }
        for (i = 0; i < CONTACTS; ++i) {
            contact_force[i] = (real)NAN;
            touching[i] = (real)NAN;
        }
        for (i = 0; i < M; ++i) {
            motor_env[i] = (real)NAN;
        }
        return;
    }
    /* what a force or torque sensor in each motor's drive reads (the log's
     * F_NAME, docs/logs.md), before the solve below overwrites it */
    for (i = 0; i < M; ++i) {
        motor_env[i] = tau_env[i];
    }
    /* aTr column-major (CasADi) is aTr^T row-major: the solve's matrix */
    harness_kinematics(q, x_F, T_F, x_L, T_L, aTr, tau_grav);
    if (fmcc_lu_solve(M, aTr, tau_env, PIVOT_TOLERANCE) != 0) {
        for (i = 0; i < M; ++i) {
            tau_env[i] = 0;   /* as the controller's FORCE_SINGULAR: no force */
        }
    }
    for (i = 0; i < F; ++i) {
        f_true[i] = 0;
        for (j = 0; j < M; ++j) {
            f_true[i] += function_fTa[i][j] * tau_env[j];
        }
    }
}

/* A force check's watch of the contacts it relies on (check_relies): a
 * contact that touched in the check's window and then does not is lost; the
 * first loss is kept, its time and how long it lasted (to the next touch or
 * the window's end). */
typedef struct {
    int held[FMCC_ALLOC(CONTACTS)];
    int contact;          /* the first contact lost, or -1 */
    double at;            /* when */
    long samples;         /* how many samples it stayed lost */
    int ongoing;          /* the first loss is still going on */
} contact_watch;

static void watch_contacts(contact_watch *w, int i, const real *touching, double time)
{
    int c;
    for (c = 0; c < CONTACTS; ++c) {
        if (!check_relies[i][c] || isnan(touching[c])) {
            continue;
        }
        if (touching[c] > 0.5) {
            w->held[c] = 1;
            if (w->contact == c) {
                w->ongoing = 0;
            }
        } else if (w->held[c] && w->contact < 0) {
            w->contact = c;
            w->at = time;
            w->ongoing = 1;
        }
    }
    if (w->contact >= 0 && w->ongoing) {
        ++w->samples;
    }
}

/* A force check's line: the worst error of the estimate the controller acts
 * on and of the plant's true force; either past the tolerance, or a contact
 * it relies on lost, fails it. The detail starts with "worst error W,
 * tolerance T" (W the larger of the two; fmcc verify reads it) and holds
 * no ':' (verify/campaign.py, parse_output). */
static void report_force_check(tally *t, int i, real estimate, real plant, const contact_watch *lost)
{
    char detail[512], truth[64], contact[256] = "";
    real worst = plant_has_truth() && plant > estimate ? plant : estimate;
    int passed = worst <= check_tolerance[i] && lost->contact < 0;
    if (plant_has_truth()) {
        sprintf(truth, "%.4g", plant);
    } else {
        sprintf(truth, "- (an external plant)");
    }
    if (lost->contact >= 0) {
        snprintf(contact, sizeof contact, ", contact %s lost at t = %.4g s for %.4g s",
                 contact_name[lost->contact], lost->at, lost->samples * SAMPLE_TIME);
    }
    snprintf(detail, sizeof detail, "worst error %.4g, tolerance %.4g; estimate worst error %.4g, "
             "plant worst error %s%s", worst, check_tolerance[i], estimate, truth, contact);
    report(t, passed, check_name[i], detail);
}

/* --log FILE: the scenario's log, a row per sample (write_log_row) */
static FILE *log_file = NULL;

/* The log's header, t, role, q_NAME..., I_NAME... and, where the plant
 * tells its truth, F_NAME... (an ideal force sensor in every drive): the
 * motors' names are the trajectory's current:NAME columns
 * (docs/trajectory-format.md). */
static void write_log_header(FILE *log)
{
    const char *prefix[3] = {"q_", "I_", "F_"};
    int i, p;
    fputs("t,role", log);
    for (p = 0; p < (plant_has_truth() ? 3 : 2); ++p) {
        for (i = 0; i < M; ++i) {
            fprintf(log, ",%s%s", prefix[p], trajectory_columns[3 + PLANT + i] + strlen("current:"));
        }
    }
    fputc('\n', log);
}

/* One sample, every value at 17 significant digits as fmcc simulate --log
 * writes it (each double reads back as itself): the same bytes. */
static void write_log_row(FILE *log, double time, int role, const real *q_r, const real *current,
                          const real *force)
{
    int i;
    fprintf(log, "%.17g,%d", time, role);
    for (i = 0; i < M; ++i) {
        fprintf(log, ",%.17g", (double)q_r[i]);
    }
    for (i = 0; i < M; ++i) {
        fprintf(log, ",%.17g", (double)current[i]);
    }
    for (i = 0; plant_has_truth() && i < M; ++i) {
        fprintf(log, ",%.17g", (double)force[i]);
    }
    fputc('\n', log);
}

#if LINK_SAMPLES > 0
/* A delayed bilateral link (docs/bilateral.md, "Delay"; the oracle is
 * fmcc/schemes/function_modes/reference/link.py): the master's side and the
 * slave's each run the step on their own motors' measurements and on the
 * newest message from the other side that has arrived (its motors' q_r and
 * its observers' velocity and environment torque), and each drives its own
 * motors. A message sent at sample k arrives LINK_SAMPLES samples on, plus,
 * with a jitter, a whole number of samples drawn from 0 ... LINK_JITTER per
 * message (fmcc_noise.h's stream LINK_CHANNEL + side, seed LINK_SEED). The
 * caller's state is the master's side; its output is that side's, with the
 * slave's motors' currents from the slave's side and both sides' status.
 * Before anything arrives, a side reads the other at rest where the
 * scenario starts. */
#define LINK_RING (LINK_SAMPLES + LINK_JITTER + 1)
#define LINK_SEED 0ULL
#define LINK_CHANNEL 60000
static struct {
    ctl_state slave;
    /* q[side][k % LINK_RING]: what the side sent at sample k */
    real q[2][LINK_RING][M], dq[2][LINK_RING][M], tau_env[2][LINK_RING][M];
    real rest[M], zero[M];
    long k;
} channel;

static void link_start(int role)
{
    int i;
    ctl_init(&channel.slave, role);
    for (i = 0; i < M; ++i) {
        channel.rest[i] = initial_plant[i];
        channel.zero[i] = 0;
    }
    channel.k = 0;
}

/* the delay in samples of the message side sent at sample k */
static long message_delay(int side, long k)
{
    return LINK_SAMPLES + (LINK_JITTER ? (long)(uniform_at(LINK_SEED, k, LINK_CHANNEL + side) * (LINK_JITTER + 1)) : 0);
}

/* the newest message from side that has arrived by this sample */
static void newest(int side, const real **q, const real **dq, const real **tau_env)
{
    long back;
    for (back = LINK_SAMPLES; back <= LINK_SAMPLES + LINK_JITTER; ++back) {
        long sent = channel.k - back;
        if (sent < 0) {
            break;
        }
        if (message_delay(side, sent) <= back) {
            int slot = (int)(sent % LINK_RING);
            *q = channel.q[side][slot];
            *dq = channel.dq[side][slot];
            *tau_env = channel.tau_env[side][slot];
            return;
        }
    }
    *q = channel.rest;   /* nothing has arrived yet */
    *dq = channel.zero;
    *tau_env = channel.zero;
}

static void link_step(ctl_state *master, const ctl_input *measured, ctl_output *out)
{
    ctl_state *states[2];
    ctl_output outs[2];
    ctl_input input = *measured;
    int slot = (int)(channel.k % LINK_RING), side, i;
    states[0] = master;
    states[1] = &channel.slave;
    for (side = 0; side < 2; ++side) {
        const real *q, *dq, *tau_env;
        newest(1 - side, &q, &dq, &tau_env);
        for (i = 0; i < M; ++i) {
            input.remote[i] = link_side[i] != side;
            input.q_r[i] = input.remote[i] ? q[i] : measured->q_r[i];
            input.dq_remote[i] = dq[i];
            input.tau_env_remote[i] = tau_env[i];
        }
        ctl_step(states[side], &input, &outs[side]);
    }
    for (side = 0; side < 2; ++side) {   /* this sample's messages */
        for (i = 0; i < M; ++i) {
            channel.q[side][slot][i] = measured->q_r[i];
            channel.dq[side][slot][i] = outs[side].dq[i];
            channel.tau_env[side][slot][i] = outs[side].tau_env[i];
        }
    }
    ++channel.k;
    *out = outs[0];
    for (i = 0; i < M; ++i) {
        out->current[i] = outs[link_side[i]].current[i];
    }
    out->status = outs[0].status | outs[1].status;
}
#endif

/* the closed loop's controller: one step, or both sides of a delayed link */
static void loop_start(ctl_state *state, int role)
{
    ctl_init(state, role);
#if LINK_SAMPLES > 0
    link_start(role);
#endif
}

static void loop_set_role(ctl_state *state, int role)
{
    ctl_set_role(state, role);
#if LINK_SAMPLES > 0
    ctl_set_role(&channel.slave, role);
#endif
}

static void loop_step(ctl_state *state, const ctl_input *input, ctl_output *out)
{
#if LINK_SAMPLES > 0
    link_step(state, input, out);
#else
    ctl_step(state, input, out);
#endif
}

static void run_closed_loop(FILE *trajectory, tally *t)
{
    static ctl_state state;
    static real delayed[DELAY_MAX + 1][M];
    static real x_min[FMCC_ALLOC(SEGMENTS)][F], x_max[FMCC_ALLOC(SEGMENTS)][F], grasp_error[FMCC_ALLOC(SEGMENTS)][F];
    static long samples[FMCC_ALLOC(SEGMENTS)];
    real previous_current[M], switch_jump[SWITCHES], other_jump = 0;
    int segment = 0, switched = 0;
    ctl_input input;
    ctl_output out;
    real q[PLANT], dq[PLANT];
    long k, bad_steps = 0;
    int i, next_switch = 1;
    char detail[768];
    static limit_watch watch;
    static release_watch releases[FMCC_ALLOC(RELEASES)];
    real worst[FMCC_ALLOC(CHECKS)], plant_worst[FMCC_ALLOC(CHECKS)];
    static contact_watch lost[FMCC_ALLOC(CHECKS)];
    static const contact_watch no_loss = {{0}, -1, 0, 0, 0};
    real f_true[F], contact_force[FMCC_ALLOC(CONTACTS)], touching[FMCC_ALLOC(CONTACTS)], motor_env[M];
    clear_watch(&watch);
    for (i = 0; i < CHECKS; ++i) {
        worst[i] = 0;
        plant_worst[i] = 0;
        /* a copy, not memset: with no checks (CHECKS = 0) gcc -O0 reads the
         * memset as writing into a region of size 0 (-Wstringop-overflow) */
        lost[i] = no_loss;
    }

    for (i = 0; i < PLANT; ++i) {
        q[i] = initial_plant[i];
        dq[i] = 0;
    }
    for (i = 0; i < M; ++i) {
        previous_current[i] = 0;
    }
    for (i = 0; i < SWITCHES; ++i) {
        switch_jump[i] = 0;
    }
    for (i = 0; i < RELEASES; ++i) {
        releases[i].gone = -1;
    }
    loop_start(&state, switch_role[0]);
    ctl_default_input(&input);
    for (k = 0; k < STEPS; ++k) {
        real time = k * SAMPLE_TIME;
        switched = 0;
        if (next_switch < SWITCHES && time >= switch_time[next_switch] - 1e-12) {
            loop_set_role(&state, switch_role[next_switch]);
            segment = next_switch;
            ++next_switch;
            switched = 1;
        }
        for (i = 0; i < M; ++i) {
            input.q_r[i] = q[i];
        }
        if (perturb.on) {
            for (i = 0; i < M; ++i) {
                input.q_r[i] += perturb.position_noise * normal_at(perturb.seed, k, i);
            }
        }
        harness_scenario(time, input.ref);
        loop_step(&state, &input, &out);
        plant_truth(q, dq, time, f_true, contact_force, touching, motor_env);
        if (!all_finite(&out) || (out.status & (CTL_SINGULAR | CTL_NONFINITE_INPUT))) {
            ++bad_steps;
        }
        if (k > 0) {
            real jump = 0;
            for (i = 0; i < M; ++i) {
                real change = fabs(out.current[i] - previous_current[i]);
                jump = change > jump ? change : jump;
            }
            if (switched) {
                switch_jump[segment] = jump;
            } else {
                other_jump = jump > other_jump ? jump : other_jump;
            }
        }
        for (i = 0; i < M; ++i) {
            previous_current[i] = out.current[i];
        }
        if (time >= segment_from[segment] && time < segment_to[segment]) {
            for (i = 0; i < F; ++i) {
                if (samples[segment] == 0 || out.x_F[i] < x_min[segment][i]) {
                    x_min[segment][i] = out.x_F[i];
                }
                if (samples[segment] == 0 || out.x_F[i] > x_max[segment][i]) {
                    x_max[segment][i] = out.x_F[i];
                }
                if (segment_role_of[segment][i] == 3) {
                    grasp_error[segment][i] += fabs(-out.f_F[i] - input.ref[i]);
                }
            }
            ++samples[segment];
        }
        watch_limits(&watch, &state, &out, NULL, NULL, time);
        for (i = 0; i < RELEASES; ++i) {
            watch_release(&releases[i], i, &state, &out, &input, time, k);
        }
        for (i = 0; i < CHECKS; ++i) {
            if (time >= check_start[i] && time <= check_stop[i]) {
                int f = check_function[i];
                real error = check_kind[i] == 0 ? -out.f_F[f] - input.ref[f] : out.x_F[f] - input.ref[f];
                if (fabs(error) > worst[i]) {
                    worst[i] = fabs(error);
                }
                if (check_kind[i] == 0) {   /* a force check: the plant's true force too */
                    real truth = fabs(-f_true[f] - input.ref[f]);
                    if (truth > plant_worst[i]) {
                        plant_worst[i] = truth;
                    }
                    watch_contacts(&lost[i], i, touching, time);
                }
            }
        }
        if (log_file) {
            write_log_row(log_file, time, state.role, input.q_r, out.current, motor_env);
        }
        if (trajectory) {
            double row[COLUMNS];
            int c = 0;
            row[c++] = time;
            row[c++] = state.role;
            row[c++] = out.status;
            c = put_reals(row, c, q, PLANT);
            c = put_reals(row, c, out.current, M);
            c = put_reals(row, c, out.x_F, F);
            c = put_reals(row, c, out.f_F, F);
            c = put_reals(row, c, input.ref, F);
            c = put_reals(row, c, out.value_L, L);
            for (i = 0; i < N; ++i) {
                row[c++] = out.displaced_by[i];
            }
            c = put_reals(row, c, dq, PLANT);
            c = put_reals(row, c, f_true, F);
            c = put_reals(row, c, contact_force, CONTACTS);
            c = put_reals(row, c, touching, CONTACTS);
            c = put_reals(row, c, motor_env, M);
            fmcc_trajectory_row(trajectory, row, c);
        }
        if (perturb.on) {
            /* the amplifier applies the current of DELAY samples ago, with its noise,
             * over a period that jitters */
            real applied[M];
            for (i = 0; i < M; ++i) {
                delayed[k % (DELAY_MAX + 1)][i] = out.current[i];
                applied[i] = k >= perturb.delay ? delayed[(k - perturb.delay) % (DELAY_MAX + 1)][i] : 0;
                applied[i] += perturb.current_noise * normal_at(perturb.seed, k, M + i);
            }
            plant_h_scale = 1 + perturb.jitter * (2 * uniform_at(perturb.seed, k, JITTER_CHANNEL) - 1);
            advance_plant(q, dq, applied, time);
        } else {
            advance_plant(q, dq, out.current, time);
        }
    }
    sprintf(detail, "%ld of %ld steps bad", bad_steps, (long)STEPS);
    report(t, bad_steps == 0, "outputs finite and solvable", detail);
    for (i = 0; i < L; ++i) {
        char name[128];
        char where[256];
        describe_excursion(&watch, i, where, sizeof where);
        sprintf(name, "limit %s held", ctl_limit_name(i));
        snprintf(detail, sizeof detail, "worst excursion %.3g beyond its bound, tolerance %.3g%s%s",
                 watch.excursion[i], limit_tolerance[i], where[0] ? "," : "", where);
        report(t, watch.excursion[i] <= limit_tolerance[i], name, detail);
        if (limit_engaged_expected[i]) {
            sprintf(name, "limit %s engaged", ctl_limit_name(i));
            report(t, watch.engaged[i], name, "");
        }
    }
    if (L > 0) {
        char first[384];
        describe_mismatch(&watch, first, sizeof first);
        snprintf(detail, sizeof detail, "%ld mismatches in %ld steps with limits active%s", watch.mismatch,
                 watch.checked, first);
        report(t, watch.mismatch == 0, "run-time fallback matches the compile-time table", detail);
    }
    if (top_must_stay) {
        sprintf(detail, "displaced in %ld steps", watch.top_displaced);
        report(t, watch.top_displaced == 0, "highest-priority function kept", detail);
    }
    report_releases(t, releases, STEPS * SAMPLE_TIME);
    for (i = 0; i < CHECKS; ++i) {
        if (check_kind[i] != 0) {
            sprintf(detail, "worst error %.4g, tolerance %.4g", worst[i], check_tolerance[i]);
            report(t, worst[i] <= check_tolerance[i], check_name[i], detail);
            continue;
        }
        report_force_check(t, i, worst[i], plant_worst[i], &lost[i]);
    }
    for (k = 0; k < SEGMENTS; ++k) {
        real spring = 0, rigid = 0, grasp = -1;
        char name[160];
        for (i = 0; i < F; ++i) {
            real motion = x_max[k][i] - x_min[k][i];
            if (segment_role_of[k][i] == 1 && motion > spring) {
                spring = motion;
            } else if (segment_role_of[k][i] == 2 && motion > rigid) {
                rigid = motion;
            } else if (segment_role_of[k][i] == 3 && samples[k] > 0
                       && grasp_error[k][i] / samples[k] > grasp) {
                grasp = grasp_error[k][i] / samples[k];
            }
        }
        printf("step %s: ", segment_name[k]);
        if (spring > 0) {
            printf("interference ratio %.4f", rigid / spring);
        } else {
            printf("interference ratio -");
        }
        if (grasp >= 0) {
            printf(", grasp force error %.4g (mean)", grasp);
        }
        printf("\n");
        if (segment_max_ratio[k] > 0) {
            sprintf(name, "step %s: modes under rigid coupling stay still", segment_name[k]);
            sprintf(detail, "interference ratio %.4f, bound %.4f", spring > 0 ? rigid / spring : 0.0,
                    segment_max_ratio[k]);
            report(t, spring > 0 && rigid / spring <= segment_max_ratio[k], name, detail);
        }
    }
    for (k = 1; k < SWITCHES; ++k) {
        char name[160];
        printf("switch to %s: largest current jump %.4g A (elsewhere at most %.4g A)\n",
               ctl_role_name(switch_role[k]), switch_jump[k], other_jump);
        if (switch_latched_only[k]) {
            sprintf(name, "switch to %s is bumpless", ctl_role_name(switch_role[k]));
            sprintf(detail, "current jump %.4g A, elsewhere at most %.4g A", switch_jump[k], other_jump);
            report(t, switch_jump[k] <= other_jump, name, detail);
        }
    }
}

/* One line in: role latch_pending initialized z_v[M] w_dis[M] w_reac[M]
 * latched[F] limit_active[L] q_r[M] ref[F]. One line out: status current[M]
 * x_F[F] dx_F[F] f_F[F] value_L[L] accel_ref[M] tau_dis[M] displaced_by[N]
 * z_v[M] w_dis[M] w_reac[M] latched[F] limit_active[L]. */
static int read_reals(real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        double x;
        if (scanf("%lf", &x) != 1) {
            return 0;
        }
        v[i] = (real)x;
    }
    return 1;
}

static void write_reals(const real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        printf(" %.17g", (double)v[i]);
    }
}

/* One --vectors line into state and input: 1, 0 at the end of the input,
 * -1 on a malformed line. */
static int read_vector(ctl_state *state, ctl_input *input)
{
    int i;
    if (scanf("%d %d %d", &state->role, &state->latch_pending, &state->initialized) != 3) {
        return 0;
    }
    if (!read_reals(state->z_v, M) || !read_reals(state->w_dis, M) || !read_reals(state->w_reac, M)
        || !read_reals(state->latched, F)) {
        return -1;
    }
    for (i = 0; i < L; ++i) {
        if (scanf("%d", &state->limit_active[i]) != 1) {
            return -1;
        }
    }
    if (!read_reals(input->q_r, M) || !read_reals(input->ref, F)) {
        return -1;
    }
    /* a line carries no plausibility history: this sample is the last */
    for (i = 0; i < M; ++i) {
        state->q_last[i] = input->q_r[i];
    }
    state->rejected = 0;
    return 1;
}

/* --repeat N: the step N times from each line's state (the step alone, to
 * be counted: two runs, N and 0, differenced); prints a checksum. */
static int run_repeat(long count)
{
    static ctl_state state, start;
    ctl_input input;
    ctl_output out;
    double checksum = 0;
    long k, lines = 0;
    int read;
    ctl_init(&start, 0);   /* the fields a line does not carry */
    ctl_default_input(&input);   /* a delayed link's messages: none (one step sees both sides) */
    while ((read = read_vector(&start, &input)) == 1) {
        for (k = 0; k < count; ++k) {
            state = start;
            ctl_step(&state, &input, &out);
            checksum += (double)out.current[0];
        }
        ++lines;
    }
    printf("repeated the step %ld times from each of %ld states: checksum %.9g\n", count, lines, checksum);
    return read < 0 ? 2 : 0;
}

static int run_vectors(void)
{
    ctl_state state;
    ctl_input input;
    ctl_output out;
    int i, read;
    ctl_init(&state, 0);   /* the fields a line does not carry */
    ctl_default_input(&input);   /* a delayed link's messages: none (one step sees both sides) */
    while ((read = read_vector(&state, &input)) == 1) {
        ctl_step(&state, &input, &out);
        printf("%d", out.status);
        write_reals(out.current, M);
        write_reals(out.x_F, F);
        write_reals(out.dx_F, F);
        write_reals(out.f_F, F);
        write_reals(out.value_L, L);
        write_reals(out.accel_ref, M);
        write_reals(out.tau_dis, M);
        for (i = 0; i < N; ++i) {
            printf(" %d", out.displaced_by[i]);
        }
        write_reals(state.z_v, M);
        write_reals(state.w_dis, M);
        write_reals(state.w_reac, M);
        write_reals(state.latched, F);
        for (i = 0; i < L; ++i) {
            printf(" %d", state.limit_active[i]);
        }
        printf("\n");
    }
    return read < 0 ? 2 : 0;
}

#define BENCH_MAX 100000L
#define BENCH_RECORD 2000L
static double bench_times[4][BENCH_MAX];

/* Time the step on the closed-loop run's own states. The run goes in
 * chunks of BENCH_CHUNK samples: first the closed loop itself, untimed,
 * records every sample's state and input; then each variant is timed in its
 * own pass over the recorded samples, every step on a copy of the recorded
 * state: the nominal step, the step with a performance limit forced active
 * (limit 0, on the side the release rule keeps; counted only where it
 * displaced a function) and the dense M x M elimination
 * (FMCC_DENSE_VARIANT). Own passes, so that neither the plant nor another
 * variant evicts a variant's code and data between two of its samples: at
 * K = 10 cells the dense variant's 0.3 MB of matrices doubled the nominal
 * step's time when the three ran interleaved. The first BENCH_RECORD inputs
 * are printed for the NumPy reference's timing. */
#define BENCH_CHUNK 2048L
static ctl_state bench_states[BENCH_CHUNK];
static ctl_input bench_inputs[BENCH_CHUNK];

static void print_input(const ctl_input *input)
{
    int i;
    printf("input");
    for (i = 0; i < M; ++i) {
        printf(" %.17g", input->q_r[i]);
    }
    for (i = 0; i < F; ++i) {
        printf(" %.17g", input->ref[i]);
    }
    printf("\n");
}

/* one timed step of the variant (0 nominal, 1 limit 0 forced to side, 2
 * dense) on a copy of recorded sample j */
static double time_step(int variant, long j, int side, ctl_output *out)
{
    static ctl_state copy;
    double start;
    copy = bench_states[j];
    if (L > 0 && variant == 1) {
        copy.limit_active[0] = side;
    }
    start = fmcc_now_ns();
#ifdef FMCC_DENSE_VARIANT
    if (variant == 2) {
        ctl_step_dense(&copy, &bench_inputs[j], out);
        return fmcc_now_ns() - start;
    }
#endif
    ctl_step(&copy, &bench_inputs[j], out);
    return fmcc_now_ns() - start;
}

static int run_bench(long count)
{
    static ctl_state state;
    ctl_input input;
    ctl_output out;
    real q[PLANT], dq[PLANT];
    long k, j, chunk, n = count < BENCH_MAX ? count : BENCH_MAX, n_pl = 0;
    int i, side = 1;
    double median_ns;
    for (i = 0; i < PLANT; ++i) {
        q[i] = initial_plant[i];
        dq[i] = 0;
    }
    ctl_init(&state, switch_role[0]);
    ctl_default_input(&input);
    for (k = 0; k < n; k += chunk) {
        chunk = n - k < BENCH_CHUNK ? n - k : BENCH_CHUNK;
        for (j = 0; j < chunk; ++j) {
            real time = ((k + j) % STEPS) * SAMPLE_TIME;
            for (i = 0; i < M; ++i) {
                input.q_r[i] = q[i];
            }
            harness_scenario(time, input.ref);
            if (k + j < BENCH_RECORD) {
                print_input(&input);
            }
            bench_states[j] = state;
            bench_inputs[j] = input;
            ctl_step(&state, &input, &out);
            advance_plant(q, dq, out.current, time);
        }
        for (j = 0; j < chunk; ++j) {
            bench_times[0][k + j] = time_step(0, j, side, &out);
        }
        for (j = 0; L > 0 && j < chunk; ++j) {
            bench_times[1][n_pl] = time_step(1, j, side, &out);
            for (i = 0; i < N && out.displaced_by[i] != 0; ++i) {
            }
            if (i < N) {
                ++n_pl;
            } else {
                side = -side;   /* released: the task pulled it in; try the other side */
            }
        }
#ifdef FMCC_DENSE_VARIANT
        for (j = 0; j < chunk; ++j) {
            bench_times[2][k + j] = time_step(2, j, side, &out);
        }
#endif
    }
    median_ns = fmcc_percentile(bench_times[0], n, 0.5);
    fmcc_time_noise(bench_times[3], n, median_ns);
    printf("steps %ld median_ns %.1f p999_ns %.1f", n, median_ns, fmcc_percentile(bench_times[0], n, 0.999));
    printf(" noise_median_ns %.1f noise_p999_ns %.1f", fmcc_percentile(bench_times[3], n, 0.5),
           fmcc_percentile(bench_times[3], n, 0.999));
    printf(" pl_steps %ld pl_median_ns %.1f pl_p999_ns %.1f", n_pl,
           fmcc_percentile(bench_times[1], n_pl, 0.5), fmcc_percentile(bench_times[1], n_pl, 0.999));
#ifdef FMCC_DENSE_VARIANT
    printf(" dense_median_ns %.1f dense_p999_ns %.1f", fmcc_percentile(bench_times[2], n, 0.5),
           fmcc_percentile(bench_times[2], n, 0.999));
#endif
    printf("\n");
    return 0;
}

/* --sample FILE|- THETA[THETA] POSITION_NOISE CURRENT_NOISE DELAY JITTER SEED:
 * the scenario with one sample's perturbations (fmcc verify), writing its
 * trajectory to FILE unless "-" */
static int run_sample(int argc, char **argv)
{
    tally t = {0, 0};
    FILE *trajectory = NULL;
    int i;
    char *end;
    if (argc != 3 + THETA + 5) {
        fprintf(stderr, "--sample takes FILE|- and %d numbers\n", THETA + 5);
        return 2;
    }
    for (i = 0; i < THETA; ++i) {
        plant_theta[i] = strtod(argv[3 + i], &end);
    }
    perturb.position_noise = strtod(argv[3 + THETA], &end);
    perturb.current_noise = strtod(argv[4 + THETA], &end);
    perturb.delay = atoi(argv[5 + THETA]);
    perturb.jitter = strtod(argv[6 + THETA], &end);
    perturb.seed = strtoull(argv[7 + THETA], &end, 10);
    if (perturb.delay < 0 || perturb.delay > DELAY_MAX) {
        fprintf(stderr, "the delay must be 0 to %d samples\n", DELAY_MAX);
        return 2;
    }
    perturb.on = 1;
    if (strcmp(argv[2], "-") != 0) {
        trajectory = fmcc_trajectory_open(argv[2], "function_modes", trajectory_columns, COLUMNS);
        if (!trajectory) {
            fprintf(stderr, "cannot write %s\n", argv[2]);
            return 2;
        }
    }
    run_closed_loop(trajectory, &t);
    if (trajectory && fmcc_trajectory_close(trajectory) != 0) {
        fprintf(stderr, "cannot write %s\n", argv[2]);
        return 2;
    }
    return summary(&t);
}

static const char usage_text[] =
    "usage: harness [OPTION]\n"
    "  (none)              run the scenario and its checks, then the limit drives\n"
    "  --scenario          the scenario and its checks only\n"
    "  --drives            only the limit drives: each limit into its bound in every role\n"
    "  --trajectory FILE   the scenario, writing its trajectory to FILE\n"
    "  --log FILE          the scenario, writing its log (measured q_r, currents) to FILE\n"
    "  --sample FILE|- ... the scenario under one sample's perturbations (fmcc verify)\n"
    "  --replay IN OUT     the controller alone on a log's samples (fmcc replay)\n"
    "  --singular [FILE]   drive into the singular set of fTr (a build with the limits\n"
    "                      widened), writing t, status, q_r, current to FILE\n"
    "  --vectors           controller states and inputs on stdin, outputs and next states out\n"
    "  --repeat N          the step N times from each state read as --vectors does\n"
    "  --bench [N]         time N controller steps on recorded states\n"
    "  -h, --help          this text\n"
    "Checking modes print PASS/FAIL lines and close with \"N passed, N failed\"\n"
    "(exit 0, or 1 on a failure); a usage error exits 2.\n";

/* fmcc replay (docs/logs.md): the controller alone, on a log's samples read
 * from `in` (rows of binary64 in this machine's byte order: t, role,
 * q_r[M]), each with the scenario's references at its t. As the closed loop
 * runs it: the first sample's role initialises the step, a change of role
 * is ctl_set_role at that sample. Each sample's outputs go to the trajectory
 * file `out`: t, role, status, current[M], the DOB's tau_dis[M], the modes'
 * forces f_F[F] (the RFOB's), the limits' activity limit_active[L] (+1
 * upper, -1 lower, 0) and, per role slot, the limit that displaced its
 * function (-1: none). Exit 0, or 2 when a file cannot be read or written
 * or a role is out of range. */
#define REPLAY_COLUMNS (3 + 2 * M + F + L + N)
static int run_replay(const char *in_path, const char *out_path)
{
    static char names[REPLAY_COLUMNS][24];
    const char *columns[REPLAY_COLUMNS];
    static ctl_state state;
    ctl_input input;
    ctl_output out;
    double row[2 + M], result[REPLAY_COLUMNS];
    FILE *in, *trajectory;
    long k = 0;
    int c = 0, i, failed = 0;
    strcpy(names[c++], "t");
    strcpy(names[c++], "role");
    strcpy(names[c++], "status");
    for (i = 0; i < M; ++i) {
        sprintf(names[c++], "current:%d", i);
    }
    for (i = 0; i < M; ++i) {
        sprintf(names[c++], "tau_dis:%d", i);
    }
    for (i = 0; i < F; ++i) {
        sprintf(names[c++], "f:%d", i);
    }
    for (i = 0; i < L; ++i) {
        sprintf(names[c++], "active:%d", i);
    }
    for (i = 0; i < N; ++i) {
        sprintf(names[c++], "displaced:%d", i);
    }
    for (i = 0; i < REPLAY_COLUMNS; ++i) {
        columns[i] = names[i];
    }
    in = fopen(in_path, "rb");
    if (!in) {
        fprintf(stderr, "cannot read %s\n", in_path);
        return 2;
    }
    trajectory = fmcc_trajectory_open(out_path, "function_modes", columns, REPLAY_COLUMNS);
    if (!trajectory) {
        fclose(in);
        fprintf(stderr, "cannot write %s\n", out_path);
        return 2;
    }
    ctl_default_input(&input);
    while (fread(row, sizeof(double), 2 + M, in) == 2 + M) {
        int role;
        /* the range on the double first: converting a NaN or a huge value
         * to int is undefined */
        if (!(row[1] >= 0 && row[1] < CTL_ROLES) || row[1] != (int)row[1]) {
            /* said once: the file itself was read, so no "cannot read" after it */
            fprintf(stderr, "sample %ld: role %g out of range\n", k, row[1]);
            fclose(in);
            (void)fmcc_trajectory_close(trajectory);
            return 2;
        }
        role = (int)row[1];
        if (k == 0) {
            ctl_init(&state, role);
        } else if (role != state.role) {
            ctl_set_role(&state, role);
        }
        for (i = 0; i < M; ++i) {
            input.q_r[i] = (real)row[2 + i];
        }
        harness_scenario((real)row[0], input.ref);
        ctl_step(&state, &input, &out);
        c = 0;
        result[c++] = row[0];
        result[c++] = state.role;
        result[c++] = out.status;
        c = put_reals(result, c, out.current, M);
        c = put_reals(result, c, out.tau_dis, M);
        c = put_reals(result, c, out.f_F, F);
        for (i = 0; i < L; ++i) {
            result[c++] = state.limit_active[i];
        }
        for (i = 0; i < N; ++i) {
            result[c++] = out.displaced_by[i];
        }
        fmcc_trajectory_row(trajectory, result, c);
        ++k;
    }
    failed = ferror(in) != 0;
    fclose(in);
    if (fmcc_trajectory_close(trajectory) != 0 || failed) {
        fprintf(stderr, failed ? "cannot read %s\n" : "cannot write %s\n", failed ? in_path : out_path);
        return 2;
    }
    return 0;
}

/* Whether the command line is one the harness runs: an option it knows with
 * as many arguments as it takes (--sample counts its own). */
static int usage_ok(int argc, char **argv)
{
    static const struct {
        const char *name;
        int least, most;   /* arguments after the option */
    } options[] = {{"--scenario", 0, 0}, {"--drives", 0, 0}, {"--vectors", 0, 0}, {"--singular", 0, 1},
                   {"--repeat", 1, 1}, {"--bench", 0, 1}, {"--trajectory", 1, 1}, {"--log", 1, 1}, {"--sample", 1, 1 << 20},
                   {"--replay", 2, 2}};
    size_t i;
    if (argc < 2) {
        return 1;
    }
    for (i = 0; i < sizeof options / sizeof options[0]; ++i) {
        if (strcmp(argv[1], options[i].name) == 0) {
            return argc - 2 >= options[i].least && argc - 2 <= options[i].most;
        }
    }
    return 0;
}

#ifdef FMCC_EXTERNAL_PLANT
int fmcc_harness_main(int argc, char **argv);
#define main fmcc_harness_main
#endif
int main(int argc, char **argv)
{
    tally t = {0, 0};
    int k;
    if (argc >= 2 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0)) {
        fputs(usage_text, stdout);
        return 0;
    }
    if (!usage_ok(argc, argv)) {
        fprintf(stderr, "harness: unknown option or wrong arguments: %s\n", argv[1]);
        fputs(usage_text, stderr);
        return 2;
    }
    for (k = 0; k < THETA; ++k) {
        plant_theta[k] = 1;
    }
    if (argc >= 3 && strcmp(argv[1], "--sample") == 0) {
        return run_sample(argc, argv);
    }
    if (argc >= 4 && strcmp(argv[1], "--replay") == 0) {
        return run_replay(argv[2], argv[3]);
    }
    if (argc >= 2 && strcmp(argv[1], "--vectors") == 0) {
        return run_vectors();
    }
    if (argc >= 2 && strcmp(argv[1], "--drives") == 0) {
        if (L > 0 && DRIVES > 0) {
            run_limit_drives(&t);
        }
        return summary(&t);
    }
    if (argc >= 2 && strcmp(argv[1], "--singular") == 0) {
        if (SINGULAR_DRIVE) {
            FILE *csv = argc >= 3 ? fopen(argv[2], "w") : NULL;
            if (argc >= 3 && !csv) {
                fprintf(stderr, "cannot write %s\n", argv[2]);
                return 2;
            }
            run_singular_drive(&t, csv);
            if (csv) {
                fclose(csv);
            }
        }
        return summary(&t);
    }
    if (argc >= 3 && strcmp(argv[1], "--repeat") == 0) {
        return run_repeat(atol(argv[2]));
    }
    if (argc >= 2 && strcmp(argv[1], "--bench") == 0) {
        return run_bench(argc >= 3 ? atol(argv[2]) : 100000);
    }
    if (argc >= 3 && strcmp(argv[1], "--trajectory") == 0) {
        FILE *trajectory = fmcc_trajectory_open(argv[2], "function_modes", trajectory_columns, COLUMNS);
        if (!trajectory) {
            fprintf(stderr, "cannot write %s\n", argv[2]);
            return 2;
        }
        run_closed_loop(trajectory, &t);
        if (fmcc_trajectory_close(trajectory) != 0) {
            fprintf(stderr, "cannot write %s\n", argv[2]);
            return 2;
        }
        return summary(&t);
    }
    if (argc >= 3 && strcmp(argv[1], "--log") == 0) {
        int failed;
        log_file = fopen(argv[2], "w");
        if (!log_file) {
            fprintf(stderr, "cannot write %s\n", argv[2]);
            return 2;
        }
        write_log_header(log_file);
        run_closed_loop(NULL, &t);
        failed = ferror(log_file) != 0;
        failed |= fclose(log_file) != 0;
        if (failed) {
            fprintf(stderr, "cannot write %s\n", argv[2]);
            return 2;
        }
        log_file = NULL;
        return summary(&t);
    }
    run_closed_loop(NULL, &t);
    if (L > 0 && DRIVES > 0 && (argc < 2 || strcmp(argv[1], "--scenario") != 0)) {
        run_limit_drives(&t);
    }
    return summary(&t);
}
