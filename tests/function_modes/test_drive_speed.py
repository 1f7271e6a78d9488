"""The speed a limit drive approaches its bound at (plan/drives.py,
approach_speeds): slow enough that the stop is the limit's, not the motors'."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmcc.schemes.function_modes.plan.drives import (CURRENT_SHARE, TOLERANCE_SHARE, approach_speeds,
                                                         unit_overshoot)


@pytest.mark.parametrize("K_p, K_v", [(600.0, 70.0), (100.0, 20.0), (400.0, 10.0), (25.0, 100.0)],
                         ids=["overdamped", "critical", "underdamped", "very_overdamped"])
def test_unit_overshoot_is_the_peak_of_the_pd_laws_response(K_p, K_v):
    """x'' + K_v x' + K_p x = 0 from x = 0 at unit speed, integrated apart."""
    t = np.linspace(0, 20 / min(K_v / 2, math.sqrt(K_p)), 200001)
    path = solve_ivp(lambda _, y: [y[1], -K_p * y[0] - K_v * y[1]], (0, t[-1]), [0.0, 1.0],
                     t_eval=t, rtol=1e-11, atol=1e-13)
    assert unit_overshoot(K_p, K_v) == pytest.approx(path.y[0].max(), rel=1e-6)


def test_approach_speeds_of_the_panda_pair(analysed_spec):
    """Every limit's speed is within what its hold controller stops from; joint
    7's (2.4 A on the wrist) is the motors'."""
    analysed = analysed_spec("panda_pair_carry")
    ir = analysed.ir
    speeds = dict(zip((l.name for l in ir.limits), approach_speeds(analysed.derived, analysed.nominal)))
    for limit in ir.limits:
        controller = TOLERANCE_SHARE * limit.tolerance / unit_overshoot(limit.K_p, limit.K_v)
        assert 0 < speeds[limit.name] <= controller * (1 + 1e-12), limit.name
    seven = speeds["panda_joint7_position_A"]
    assert seven < 0.6 * TOLERANCE_SHARE * 0.03 / unit_overshoot(600.0, 70.0)   # the motors bind
    # a = share · K_t · I_max / (rotor + the links' inertia about joint 7): below the rotor's alone
    rotor_only = math.sqrt(2 * CURRENT_SHARE * 5.0 * 2.4 / 0.5 * TOLERANCE_SHARE * 0.03)
    assert 0.5 * rotor_only < seven < rotor_only
    assert speeds["panda_joint7_position_A"] == speeds["panda_joint7_position_B"]


def test_grasp18_limits_are_bound_by_their_controllers_and_velocity_limits_not_slowed(analysed_spec):
    """grasp18's motors (twin drives, light links) stop faster than the hold
    controllers (K_p 600, K_v 70, tolerance 0.02) do."""
    analysed = analysed_spec("grasp18")
    speeds = approach_speeds(analysed.derived, analysed.nominal)
    for limit, speed in zip(analysed.ir.limits, speeds):
        if limit.kind == "motor_velocity":
            assert speed == 0, limit.name
        else:
            controller = TOLERANCE_SHARE * limit.tolerance / unit_overshoot(limit.K_p, limit.K_v)
            assert speed == pytest.approx(controller, rel=1e-12), limit.name
