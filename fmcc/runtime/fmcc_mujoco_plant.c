/*
 * fmcc_mujoco_plant.c: MuJoCo as the plant of the function-mode harness
 * (fmcc simulate --plant mujoco, fmcc verify --plant mujoco; docs/mujoco.md).
 * Part of fmcc, the same for every spec; not part of the controller. It is
 * built once per MuJoCo (fmcc/schemes/function_modes/mujoco/native.py)
 * against the headers and libmujoco of the installed wheel, and loaded next
 * to the harness's shared library (make harness-lib, FMCC_EXTERNAL_PLANT).
 *
 * The host (Python) builds the model and data, looks up every address by
 * name, and fills a fmcc_mj_plan: the addresses, and the arrays the plant
 * writes its measurements into. Then fmcc_mj_plant_step and
 * fmcc_mj_plant_truth are the harness's fmcc_external_plant and
 * fmcc_external_truth. Each control sample:
 *
 *   1. where (q, dq) is not the state the plant returned last (the first
 *      sample, a limit drive starting from its snapshot), MuJoCo's state is
 *      set from fmcc's plant coordinates (fmcc_mj_reset);
 *   2. ctrl = the currents, qfrc_applied and xfrc_applied = the scenario's
 *      forces, and `substeps` mj_step calls with them held (a zero-order
 *      hold, as a current amplifier holds them), each of the model's
 *      timestep times the sample's period scale (fmcc verify's jitter);
 *   3. the motors' angles and speeds, and each free body's position and
 *      rotation vector and their rates, are read back in fmcc's coordinates;
 *   4. until the scenario ends, what only MuJoCo has is measured: the pads'
 *      normal forces and slip on the object, the surfaces' normal forces,
 *      the bodies' lowest height, and a snapshot of qpos at each role switch.
 *
 * One plant per process: the harness's callbacks carry no context.
 */
#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

/* The plan: sizes and MuJoCo addresses (read only), and the measurements
 * (written). Mirrored by fmcc/schemes/function_modes/mujoco/native.py
 * (Plan); fmcc_mj_plan_size lets it check the layout. */
typedef struct {
    int motors, plant_size, substeps, steps;
    int coupled, bodies, pads, surfaces, springs, switches;
    int scenario_done; /* set by the plant at `steps` samples, or by the host */
    double sample_time, duration;
    double grasp_from; /* NaN: no force check, nothing measured on pads */
    /* per motor: qpos and dof address */
    const int *motor_qpos, *motor_dof;
    /* per coupled joint (a twin drive's passive joint): its addresses, its
     * coupling row over the motors (coupled x motors) and offset */
    const int *coupled_qpos, *coupled_dof;
    const double *coupling, *coupled_offset;
    /* per free body: body id, qpos and dof address of its first joint, and
     * whether it rotates (a free joint) or only translates (three slides) */
    const int *body_id, *body_qpos, *body_dof, *body_rotates;
    /* per pad holding an object: the pad's geom, the object's geom and body */
    const int *pad_geom, *pad_object_geom, *pad_object_body;
    /* per surface contact: its two geoms */
    const int *surface_geom, *surface_other;
    /* per spring tendon: its id, whether it is one-sided (a tendon limit),
     * and whether it is a Hunt-Crossley tissue (its law in the tendon's
     * user data, TISSUE_*; the plant applies its push, MuJoCo has no such
     * spring) */
    const int *spring_tendon, *spring_one_sided, *spring_tissue;
    /* per role switch: its time */
    const double *switch_time;
    /* the measurements: per pad its slip, sum of normal forces and number of
     * samples after the grasp, its last contact normal (world, 3) and its
     * place on the object at the grasp (3) */
    double *slip, *pad_force_sum, *pad_force_samples, *pad_normal, *pad_reference;
    /* per surface: the normal force's sum and count over the last quarter,
     * and its largest */
    double *surface_force;
    /* per switch: the time and qpos (nq) as it was taken */
    double *snapshot_time, *snapshots;
    /* samples after the grasp with a pad off the object, with none on it,
     * and in all; the lowest height of a body; samples stepped; state
     * resets; snapshots taken; whether the pads' reference is set */
    long untouched, dropped, held, calls, resets, snapshots_taken, has_reference;
    double lowest;
} fmcc_mj_plan;

int fmcc_mj_plan_size(void);
int fmcc_mj_plant_open(mjModel *model, mjData *data, fmcc_mj_plan *plan);
void fmcc_mj_plant_step(const double *q, const double *dq, const double *current, double t, double h_scale,
                        const double *motor_force, const double *body_force, double *q_next, double *dq_next);
void fmcc_mj_plant_truth(const double *q, const double *dq, double t, double *tau_env, double *contact_force,
                         double *touching);

/* the largest plant fmcc hands a host (q and dq kept for the state check) */
#define FMCC_MJ_MAX_PLANT 4096

/* a tissue tendon's user data (mujoco/model.py, TISSUE_USER): k, λ, n and
 * the tendon's length where it starts to press */
enum { TISSUE_STIFFNESS, TISSUE_DAMPING, TISSUE_EXPONENT, TISSUE_REST };

static mjModel *m;
static mjData *d;
/* the model's own step: a sample's jitter scales it (h_scale) */
static double timestep;
static fmcc_mj_plan *p;
static double last_q[FMCC_MJ_MAX_PLANT], last_dq[FMCC_MJ_MAX_PLANT];
static int has_last;
/* whether the plan has a Hunt-Crossley tissue, which the substeps push
 * between mj_step1 and mj_step2 (set at open) */
static int has_tissue;

int fmcc_mj_plan_size(void)
{
    return (int)sizeof(fmcc_mj_plan);
}

/* 0, or -1 where the plant is larger than this build keeps */
int fmcc_mj_plant_open(mjModel *model, mjData *data, fmcc_mj_plan *plan)
{
    int s;
    if (plan->plant_size > FMCC_MJ_MAX_PLANT) {
        return -1;
    }
    m = model;
    d = data;
    p = plan;
    has_last = 0;
    timestep = model->opt.timestep;
    has_tissue = 0;
    for (s = 0; s < plan->springs; ++s) {
        has_tissue |= plan->spring_tissue[s] != 0;
    }
    return 0;
}

/* A Hunt-Crossley tissue's push along its tendon at MuJoCo's current
 * kinematics, derive/plant.py's law: delta^n (k - lambda s'), delta the
 * depth below its rest length, s' the tendon's rate; it only pushes, and
 * only while pressed. */
static double tissue_push(int tendon)
{
    const mjtNum *law = m->tendon_user + m->nuser_tendon * tendon;
    double depth = law[TISSUE_REST] - d->ten_length[tendon], push;
    if (depth <= 0) {
        return 0;
    }
    push = pow(depth, law[TISSUE_EXPONENT]) * (law[TISSUE_STIFFNESS] - law[TISSUE_DAMPING] * d->ten_velocity[tendon]);
    return push > 0 ? push : 0;
}

/* qfrc += each tissue's push through its tendon's Jacobian */
static void add_tissues(mjtNum *qfrc)
{
    int s, j;
    for (s = 0; s < p->springs; ++s) {
        if (p->spring_tissue[s]) {
            int tendon = p->spring_tendon[s], start = m->ten_J_rowadr[tendon];
            double push = tissue_push(tendon);
            for (j = 0; j < m->ten_J_rownnz[tendon]; ++j) {
                qfrc[m->ten_J_colind[start + j]] += push * d->ten_J[start + j];
            }
        }
    }
}

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* r = R^T v, R row-major 3x3 */
static void transpose_times(const double *R, const double *v, double *r)
{
    int i;
    for (i = 0; i < 3; ++i) {
        r[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
    }
}

/* the rotation vector (axis times angle) of a unit quaternion (w, x, y, z) */
static void rotation_vector(const double *quat, double *r)
{
    double n = norm3(quat + 1), angle;
    int i;
    if (n < 1e-15) {
        for (i = 0; i < 3; ++i) {
            r[i] = 2 * quat[1 + i];
        }
        return;
    }
    angle = 2 * atan2(n, quat[0]);
    for (i = 0; i < 3; ++i) {
        r[i] = quat[1 + i] / n * angle;
    }
}

/* whether (q, dq) is the state the plant returned or reset to last */
static int is_last(const double *q, const double *dq)
{
    size_t n = (size_t)p->plant_size * sizeof *q;
    return has_last && memcmp(q, last_q, n) == 0 && memcmp(dq, last_dq, n) == 0;
}

/* (q, dq) is MuJoCo's state now */
static void remember(const double *q, const double *dq)
{
    size_t n = (size_t)p->plant_size * sizeof *q;
    memcpy(last_q, q, n);
    memcpy(last_dq, dq, n);
    has_last = 1;
}

/* MuJoCo's state from fmcc's plant coordinates: the motors, the coupled
 * joints through their couplings, each free body's position and rotation
 * vector (its angular rate is the world's: MuJoCo's is the body's own) */
static void fmcc_mj_reset(const double *q, const double *dq)
{
    int i, j, b, k = p->motors;
    mju_copy(d->qpos, m->qpos0, m->nq);
    mju_zero(d->qvel, m->nv);
    for (i = 0; i < p->motors; ++i) {
        d->qpos[p->motor_qpos[i]] = q[i];
        d->qvel[p->motor_dof[i]] = dq[i];
    }
    for (j = 0; j < p->coupled; ++j) {
        double angle = p->coupled_offset[j], rate = 0;
        for (i = 0; i < p->motors; ++i) {
            angle += p->coupling[j * p->motors + i] * q[i];
            rate += p->coupling[j * p->motors + i] * dq[i];
        }
        d->qpos[p->coupled_qpos[j]] = angle;
        d->qvel[p->coupled_dof[j]] = rate;
    }
    for (b = 0; b < p->bodies; ++b) {
        double *qpos = d->qpos + p->body_qpos[b], *qvel = d->qvel + p->body_dof[b];
        mju_copy3(qpos, q + k);
        mju_copy3(qvel, dq + k);
        if (p->body_rotates[b]) {
            double angle = norm3(q + k + 3), axis[3], R[9];
            for (i = 0; i < 3; ++i) {
                axis[i] = q[k + 3 + i] / (angle > 1e-300 ? angle : 1e-300);
            }
            mju_axisAngle2Quat(qpos + 3, axis, angle);
            mju_quat2Mat(R, qpos + 3);
            transpose_times(R, dq + k + 3, qvel + 3);
            k += 6;
        } else {
            k += 3;
        }
    }
    if (m->na) {
        mju_zero(d->act, m->na);
    }
    mju_zero(d->qacc_warmstart, m->nv);
    mj_forward(m, d);
    p->resets += 1;
}

/* fmcc's plant coordinates from MuJoCo's state */
static void fmcc_mj_read(double *q, double *dq)
{
    int i, b, k = p->motors;
    for (i = 0; i < p->motors; ++i) {
        q[i] = d->qpos[p->motor_qpos[i]];
        dq[i] = d->qvel[p->motor_dof[i]];
    }
    for (b = 0; b < p->bodies; ++b) {
        const double *qpos = d->qpos + p->body_qpos[b], *qvel = d->qvel + p->body_dof[b];
        mju_copy3(q + k, qpos);
        mju_copy3(dq + k, qvel);
        if (p->body_rotates[b]) {
            rotation_vector(qpos + 3, q + k + 3);
            mju_mulMatVec3(dq + k + 3, d->xmat + 9 * p->body_id[b], qvel + 3);
            k += 6;
        } else {
            k += 3;
        }
    }
}

/* whether contact c is between geoms g1 and g2 (either way round) */
static int between(const mjContact *c, int g1, int g2)
{
    return (c->geom[0] == g1 && c->geom[1] == g2) || (c->geom[0] == g2 && c->geom[1] == g1);
}

/* MuJoCo's own normal force on each surface contact (the harness's truth is
 * fmcc's model of it at MuJoCo's state: docs/mujoco.md) */
static void measure_surfaces(double t)
{
    int i, k;
    double wrench[6];
    for (k = 0; k < p->surfaces; ++k) {
        double pushed = 0, *record = p->surface_force + 3 * k;
        for (i = 0; i < d->ncon; ++i) {
            if (between(d->contact + i, p->surface_geom[k], p->surface_other[k])) {
                mj_contactForce(m, d, i, wrench);
                pushed += wrench[0];
            }
        }
        record[2] = record[2] > pushed ? record[2] : pushed;
        if (t >= 0.75 * p->duration) {
            record[0] += pushed;
            record[1] += 1;
        }
    }
}

/* the scenario's MuJoCo figures at t (the drives that follow are not measured) */
static void measure(double t)
{
    int i, k, b, off = 0, none = 1;
    double wrench[6];
    while (p->snapshots_taken < p->switches && t >= p->switch_time[p->snapshots_taken]) {
        p->snapshot_time[p->snapshots_taken] = t;
        mju_copy(p->snapshots + p->snapshots_taken * m->nq, d->qpos, m->nq);
        p->snapshots_taken += 1;
    }
    for (b = 0; b < p->bodies; ++b) {
        double height = d->qpos[p->body_qpos[b] + 2];
        p->lowest = height < p->lowest ? height : p->lowest;
    }
    if (p->surfaces) {
        measure_surfaces(t);
    }
    if (!p->pads || isnan(p->grasp_from) || t < p->grasp_from) {
        return;
    }
    for (k = 0; k < p->pads; ++k) {
        double touching = 0, local[3], normal[3], moved[3], along, *reference = p->pad_reference + 3 * k;
        const double *R = d->xmat + 9 * p->pad_object_body[k], *at = d->xpos + 3 * p->pad_object_body[k];
        double offset[3];
        for (i = 0; i < d->ncon; ++i) {
            if (between(d->contact + i, p->pad_geom[k], p->pad_object_geom[k])) {
                mj_contactForce(m, d, i, wrench);
                touching += wrench[0];
                mju_copy3(p->pad_normal + 3 * k, d->contact[i].frame);
            }
        }
        mju_sub3(offset, d->geom_xpos + 3 * p->pad_geom[k], at);
        transpose_times(R, offset, local);
        transpose_times(R, p->pad_normal + 3 * k, normal);
        if (!p->has_reference) {
            mju_copy3(reference, local);
        }
        /* slip is along the surface: a pad pressed deeper is not slipping */
        mju_sub3(moved, local, reference);
        along = mju_dot3(moved, normal);
        for (i = 0; i < 3; ++i) {
            moved[i] -= along * normal[i];
        }
        p->slip[k] = p->slip[k] > norm3(moved) ? p->slip[k] : norm3(moved);
        p->pad_force_sum[k] += touching;
        p->pad_force_samples[k] += 1;
        off |= touching <= 0;
        none &= touching <= 0;
    }
    p->has_reference = 1;
    p->untouched += off;
    p->dropped += none;
    p->held += 1;
}

void fmcc_mj_plant_step(const double *q, const double *dq, const double *current, double t, double h_scale,
                        const double *motor_force, const double *body_force, double *q_next, double *dq_next)
{
    int i, b;
    if (!is_last(q, dq)) {
        fmcc_mj_reset(q, dq);
    }
    mju_copy(d->ctrl, current, p->motors);
    for (b = 0; b < p->bodies; ++b) {
        mju_copy3(d->xfrc_applied + 6 * p->body_id[b], body_force + 3 * b);
    }
    m->opt.timestep = timestep * h_scale;
    for (i = 0; i < p->substeps; ++i) {
        int k;
        mju_zero(d->qfrc_applied, m->nv);
        for (k = 0; k < p->motors; ++k) {
            d->qfrc_applied[p->motor_dof[k]] = motor_force[k];
        }
        if (!has_tissue) {
            mj_step(m, d);
            continue;
        }
        /* a tissue's push follows the substep's state: the kinematics
         * first (mj_step1), then the push, then the integration */
        mj_step1(m, d);
        add_tissues(d->qfrc_applied);
        mj_step2(m, d);
    }
    fmcc_mj_read(q_next, dq_next);
    remember(q_next, dq_next);
    p->calls += 1;
    if (!p->scenario_done) {
        measure(t + p->sample_time);
        if (p->calls >= p->steps) {
            p->scenario_done = 1;
        }
    }
}

static int is_contact_row(int type)
{
    return type == mjCNSTR_CONTACT_FRICTIONLESS || type == mjCNSTR_CONTACT_PYRAMIDAL
           || type == mjCNSTR_CONTACT_ELLIPTIC;
}

/* whether tendon is one of the plan's one-sided springs */
static int one_sided_spring(int tendon)
{
    int s;
    for (s = 0; s < p->springs; ++s) {
        if (p->spring_tendon[s] == tendon && p->spring_one_sided[s]) {
            return 1;
        }
    }
    return 0;
}

/* MuJoCo's truth at (q, dq) for the harness's checks (issue 28,
 * fmcc_set_plant_truth): the generalized force of its contacts and of the
 * springs' tendons on the motors (the coupled joints' share through their
 * couplings: the virtual work of the motors' speeds), and per contact of
 * contacts.py's contact_names (the springs, the pads, the surfaces) its
 * force and whether it touches. The harness adds the scenario's forces,
 * which it applies. mj_forward at the state makes the constraint forces the
 * state's own; it reads the state only, so the run stays the same. */
void fmcc_mj_plant_truth(const double *q, const double *dq, double t, double *tau_env, double *contact_force,
                         double *touching)
{
    int i, j, k, s, pairs = p->pads + p->surfaces;
    (void)t;
    if (!is_last(q, dq)) {
        fmcc_mj_reset(q, dq);
        remember(q, dq);
    } else {
        mj_forward(m, d);
    }
    mj_markStack(d);
    {
        mjtNum *qfrc = mj_stackAllocNum(d, m->nv), *rows;
        double wrench[6];
        mju_zero(qfrc, m->nv);
        if (d->nefc) {
            rows = mj_stackAllocNum(d, d->nefc);
            for (i = 0; i < d->nefc; ++i) {
                int keep = is_contact_row(d->efc_type[i])
                           || (d->efc_type[i] == mjCNSTR_LIMIT_TENDON && one_sided_spring(d->efc_id[i]));
                rows[i] = keep ? d->efc_force[i] : 0.0;
            }
            mj_mulJacTVec(m, d, qfrc, rows);
        }
        for (s = 0; s < p->springs; ++s) {
            int tendon = p->spring_tendon[s];
            double push = 0;
            if (p->spring_tissue[s]) {
                push = tissue_push(tendon);
                touching[s] = d->ten_length[tendon] < m->tendon_user[m->nuser_tendon * tendon + TISSUE_REST] ? 1.0 : 0.0;
            } else if (p->spring_one_sided[s]) {
                for (i = 0; i < d->nefc; ++i) {
                    if (d->efc_type[i] == mjCNSTR_LIMIT_TENDON && d->efc_id[i] == tendon) {
                        push += d->efc_force[i];
                    }
                }
                touching[s] = d->ten_length[tendon] < m->tendon_range[2 * tendon] ? 1.0 : 0.0;
            } else {
                int start = m->ten_J_rowadr[tendon], count = m->ten_J_rownnz[tendon];
                push = m->tendon_stiffness[tendon] * (m->tendon_lengthspring[2 * tendon] - d->ten_length[tendon])
                       - m->tendon_damping[tendon] * d->ten_velocity[tendon];
                for (j = 0; j < count; ++j) {
                    qfrc[m->ten_J_colind[start + j]] += push * d->ten_J[start + j];
                }
                touching[s] = 1.0;
            }
            contact_force[s] = push;
        }
        add_tissues(qfrc);
        for (k = 0; k < pairs; ++k) {
            int g1 = k < p->pads ? p->pad_geom[k] : p->surface_geom[k - p->pads];
            int g2 = k < p->pads ? p->pad_object_geom[k] : p->surface_other[k - p->pads];
            double world[3] = {0, 0, 0}, normal = 0, felt[3];
            int touches = 0;
            for (i = 0; i < d->ncon; ++i) {
                const mjContact *c = d->contact + i;
                if (between(c, g1, g2)) {
                    mj_contactForce(m, d, i, wrench);
                    transpose_times(c->frame, wrench, felt);
                    mju_addTo3(world, felt);
                    normal += wrench[0];
                    touches = touches || c->dist < 0 || wrench[0] > 0;
                }
            }
            contact_force[p->springs + k] = k < p->pads ? norm3(world) : normal;
            touching[p->springs + k] = touches ? 1.0 : 0.0;
        }
        for (i = 0; i < p->motors; ++i) {
            tau_env[i] = qfrc[p->motor_dof[i]];
        }
        for (j = 0; j < p->coupled; ++j) {
            for (i = 0; i < p->motors; ++i) {
                tau_env[i] += p->coupling[j * p->motors + i] * qfrc[p->coupled_dof[j]];
            }
        }
    }
    mj_freeStack(d);
}
