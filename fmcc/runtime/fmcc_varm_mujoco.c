/*
 * fmcc_varm_mujoco.c: the closed loop of a virtual-arm controller with
 * MuJoCo as its plant (fmcc simulate --plant mujoco of a virtual_arms spec;
 * docs/mujoco.md). Part of fmcc, the same for every spec; not part of the
 * controller. Built against the installed wheel's headers and libmujoco
 * (fmcc/mujoco_native.py).
 *
 * The host (Python) builds the model and data and hands over the generated
 * controller's two functions from its shared library (make lib): the
 * control law (fmcc_NAME_control, eqs. 8-10 and 19) and the CasADi function
 * of the goals X*(t) (fmcc_NAME_desired). Each control sample of step h:
 *
 *   1. theta, dtheta = MuJoCo's qpos, qvel; X* = desired(t);
 *   2. tau, ds/dt = control; s += ds/dt * h (the embedded caller's
 *      integration of eq. 19);
 *   3. ctrl = tau (motors of gear 1), held for the sample;
 *   4. `substeps` mj_step calls of h / substeps.
 */
#include <mujoco/mujoco.h>

/* fmcc_NAME_control: the controller's state is a struct of its s alone */
typedef void (*fmcc_varm_control_fn)(const double *state, const double *theta, const double *dtheta,
                                     const double *xdes, double *tau, double *sdot);
/* fmcc_NAME_desired: a CasADi function of t, with one-element work arrays */
typedef int (*fmcc_varm_desired_fn)(const double **arg, double **res, int *iw, double *w, int mem);

int fmcc_varm_mj_run(const mjModel *m, mjData *d, int motors, int goals, long steps, int substeps, double step,
                     fmcc_varm_control_fn control, fmcc_varm_desired_fn desired, double *s);

/* the most joints and goal entries this loop keeps on its stack */
#define FMCC_VARM_MJ_MAX 256

/* 0; -1 where the controller is larger than the loop keeps, -2 where X*(t)
 * failed; s is the controller's state, in and out */
int fmcc_varm_mj_run(const mjModel *m, mjData *d, int motors, int goals, long steps, int substeps, double step,
                     fmcc_varm_control_fn control, fmcc_varm_desired_fn desired, double *s)
{
    double t, xdes[FMCC_VARM_MJ_MAX], tau[FMCC_VARM_MJ_MAX], sdot, w[1];
    const double *arg[1];
    double *res[1];
    int iw[1], i;
    long k;
    if (motors > FMCC_VARM_MJ_MAX || goals > FMCC_VARM_MJ_MAX || motors > m->nu) {
        return -1;
    }
    arg[0] = &t;
    res[0] = xdes;
    for (k = 0; k < steps; ++k) {
        t = k * step;
        if (desired(arg, res, iw, w, 0) != 0) {
            return -2;
        }
        control(s, d->qpos, d->qvel, xdes, tau, &sdot);
        *s += sdot * step;
        for (i = 0; i < motors; ++i) {
            d->ctrl[i] = tau[i];
        }
        for (i = 0; i < substeps; ++i) {
            mj_step(m, d);
        }
    }
    return 0;
}
