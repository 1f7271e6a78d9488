/* fmcc_observers.h: each first-order stage against the closed-form
 * discrete response y_k = u + (y_0 - u) (1 - a)^k, the estimates, and the
 * current saturation. */
#include "fmcc_observers.h"

#include "check.h"

static const fmcc_real J_n[2] = { 1, 0.5 }, K_tn[2] = { 1, 2 }, I_max[2] = { 10, 10 };
static const fmcc_real viscous[2] = { 0, 0.1 }, coulomb[2] = { 0, 0.2 }, sign_only[2] = { 0, 0 };

static void test_step_responses(void)
{
    /* q jumps from 0 to q1 at k = 0; the applied torque is constant */
    const fmcc_observer_gains g = { 0.2, 0.2 / 1e-3, 0.1, 0.1 / 1e-3, 0.05, 0.05 / 1e-3, 0 };
    const fmcc_motor_data m = { J_n, K_tn, I_max, viscous, coulomb, sign_only };
    const fmcc_real q0[2] = { 0, 0 }, q1[2] = { 0.3, -0.2 }, grav[2] = { 0, 0 };
    const fmcc_real accel[2] = { 2, -4 };
    fmcc_real z_v[2], w_dis[2], w_reac[2], dq[2], tau_dis[2], tau_env[2], current[2];
    int k, i;
    fmcc_observers_start(2, q0, grav, z_v, w_dis, w_reac);
    for (k = 0; k < 40; ++k) {
        fmcc_observers_estimate(2, &g, &m, z_v, w_dis, w_reac, q1, dq, tau_dis, tau_env);
        for (i = 0; i < 2; ++i) {
            /* z_k = q1 (1 - (1 - a)^k), so dq_k = g_vel q1 (1 - a)^k */
            CHECK_CLOSE(dq[i], g.g_vel * q1[i] * pow(1 - g.a_vel, k), 1e-11, "pseudo-derivative's step response");
        }
        CHECK(fmcc_observers_apply(2, &g, &m, q1, dq, grav, accel, tau_dis, current, z_v, w_dis, w_reac) == 0,
              "no saturation");
        for (i = 0; i < 2; ++i) {
            CHECK_CLOSE(current[i], J_n[i] * accel[i] / K_tn[i], 1e-15, "I = J_n accel / K_tn, DOB off");
            CHECK_CLOSE(z_v[i], q1[i] * (1 - pow(1 - g.a_vel, k + 1)), 1e-13, "z_v's step response");
        }
    }
}

static void test_observer_at_rest(void)
{
    /* at rest (dq = 0) the DOB converges to the applied torque tau:
     * w_k = tau + (w_0 - tau) (1 - a_dis)^k, and tau_dis = w; the reaction
     * observer, from 0, to tau less the identified gravity (the standard
     * form: gravity inside the filter) */
    const fmcc_observer_gains g = { 0.2, 200, 0.1, 100, 0.05, 50, 1 };
    const fmcc_motor_data m = { J_n, K_tn, I_max, viscous, coulomb, sign_only };
    const fmcc_observer_gains g_off = { 0.2, 200, 0.1, 100, 0.05, 50, 0 };
    const fmcc_real q[2] = { 0.1, 0.2 }, grav[2] = { 0.5, -0.25 };
    fmcc_real z_v[2], w_dis[2], w_reac[2], dq[2], tau_dis[2], tau_env[2], current[2];
    const fmcc_real tau[2] = { 1.5, -0.75 };
    int k, i;
    fmcc_observers_start(2, q, grav, z_v, w_dis, w_reac);
    CHECK(w_dis[0] == grav[0] && w_reac[1] == 0 && z_v[1] == q[1],
          "the DOB starts at the gravity load, the reaction observer at it less the identified gravity");
    for (k = 0; k < 30; ++k) {
        fmcc_observers_estimate(2, &g, &m, z_v, w_dis, w_reac, q, dq, tau_dis, tau_env);
        for (i = 0; i < 2; ++i) {
            fmcc_real w = tau[i] + (grav[i] - tau[i]) * pow(1 - g.a_dis, k);
            fmcc_real r = tau[i] + (grav[i] - tau[i]) * pow(1 - g.a_reac, k);
            CHECK(dq[i] == 0, "at rest");
            CHECK_CLOSE(tau_dis[i], w, 1e-13, "the DOB's step response");
            /* w_reac -> tau - gravity (friction 0 at rest), tau_env = -w_reac */
            CHECK_CLOSE(tau_env[i], grav[i] - r, 1e-13, "the reaction observer's step response");
        }
        /* the torque tau applied, DOB not fed back: accel = tau / J_n */
        {
            fmcc_real a[2];
            for (i = 0; i < 2; ++i) {
                a[i] = tau[i] / J_n[i];
            }
            fmcc_observers_apply(2, &g_off, &m, q, dq, grav, a, tau_dis, current, z_v, w_dis, w_reac);
        }
    }
}

static void test_saturation_and_friction(void)
{
    const fmcc_observer_gains g = { 0.2, 200, 0.1, 100, 0.05, 50, 1 };
    const fmcc_motor_data m = { J_n, K_tn, I_max, viscous, coulomb, sign_only };
    const fmcc_real q[2] = { 0, 0 }, q_moved[2] = { 0, 1e-3 }, grav[2] = { 0, 0.3 };
    const fmcc_real accel[2] = { 25, -1 }, tau_dis[2] = { 0, 3 };
    fmcc_real z_v[2], w_dis[2], w_reac[2], dq[2], td[2], tau_env[2], current[2];
    fmcc_observers_start(2, q, grav, z_v, w_dis, w_reac);
    fmcc_observers_estimate(2, &g, &m, z_v, w_dis, w_reac, q, dq, td, tau_env);
    CHECK(fmcc_observers_apply(2, &g, &m, q, dq, grav, accel, tau_dis, current, z_v, w_dis, w_reac) == 1,
          "a current beyond I_max saturates");
    CHECK(current[0] == 10, "clipped to +I_max");
    /* DOB on: (J_n accel + tau_dis) / K_tn */
    CHECK_CLOSE(current[1], (0.5 * -1 + 3) / 2.0, 1e-15, "the DOB's estimate is fed back");
    CHECK_CLOSE(w_dis[0], 0.1 * 10, 1e-15, "the observers see the saturated torque");
    /* moving: viscous and Coulomb friction and the gravity enter the
     * reaction observer's filter (the standard form), not its output */
    fmcc_observers_start(2, q, grav, z_v, w_dis, w_reac);
    fmcc_observers_estimate(2, &g, &m, z_v, w_dis, w_reac, q_moved, dq, td, tau_env);
    CHECK_CLOSE(dq[1], 200 * 1e-3, 1e-15, "dq = g_vel (q - z_v)");
    CHECK_CLOSE(tau_env[1], 50 * 0.5 * dq[1], 1e-14, "the derivative term alone, before the filter");
    CHECK_CLOSE(td[1], 0.3 - 100 * 0.5 * dq[1], 1e-14, "tau_dis = w_dis - g_dis J_n dq");
    fmcc_observers_apply(2, &g, &m, q_moved, dq, grav, accel, td, current, z_v, w_dis, w_reac);
    CHECK_CLOSE(w_reac[1], 0.05 * (2 * current[1] + 50 * 0.5 * dq[1] - 0.1 * dq[1] - 0.2 - 0.3), 1e-14,
                "friction and gravity inside the filter");
}

static void test_coulomb_speed(void)
{
    /* c dq / sqrt(dq^2 + v^2): 0 at rest, c / sqrt(2) at dq = v, and
     * c sign(dq) where v = 0 */
    const fmcc_real speed[2] = { 0, 1e-3 };
    const fmcc_motor_data m = { J_n, K_tn, I_max, viscous, coulomb, speed };
    CHECK(fmcc_friction(&m, 1, 0) == 0, "no Coulomb at rest");
    CHECK_CLOSE(fmcc_friction(&m, 1, 1e-3), 0.1 * 1e-3 + 0.2 / sqrt(2.0), 1e-7, "smoothed at dq = v");
    CHECK_CLOSE(fmcc_friction(&m, 1, -1.0), -0.1 - 0.2 / sqrt(1 + 1e-6), 1e-7, "nearly c sign(dq) fast");
    {
        const fmcc_real one[2] = { 0.2, 0.2 };
        const fmcc_motor_data s = { J_n, K_tn, I_max, viscous, one, sign_only };
        CHECK_CLOSE(fmcc_friction(&s, 0, -1e-9), -0.2, 1e-7, "sign(dq) where v = 0");
        CHECK(fmcc_friction(&s, 0, 0) == 0, "and 0 at rest");
    }
}

int main(void)
{
    test_step_responses();
    test_observer_at_rest();
    test_saturation_and_friction();
    test_coulomb_speed();
    return CHECK_SUMMARY();
}
