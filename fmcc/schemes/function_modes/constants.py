"""Codes that Python and the generated C share: one table, read by the
reference controller, the analysis and the templates alike, so that a status
bit or a limit kind cannot mean one thing in Python and another in C."""

from __future__ import annotations

#: status bits of a step (``fmcc_NAME.h`` defines the same values)
STATUS_BITS = {
    "NONFINITE_INPUT": 1,
    "SINGULAR": 2,
    "FORCE_SINGULAR": 4,
    "SATURATED": 8,
    "LIMIT_ACTIVE": 16,
    "FALLBACK_FAILED": 32,
    "NONFINITE_RESULT": 64,
    # the caller's state held a value no step can produce (a role out of
    # range, a limit side not -1/0/+1, a non-finite filter); it was reset
    "STATE_RESET": 128,
    # a motor moved further since the last accepted sample than its
    # max_speed allows: the sample is rejected as a non-finite one is
    "IMPLAUSIBLE_INPUT": 256,
}

#: rejected samples counted toward the plausibility allowance, at most
#: (the allowance max_speed * sample_time * (rejected + 1) is by then huge)
REJECTED_CAP = 1000000

#: performance-limit kinds in the order of the generated ``limit_kind`` codes
#: (eqs. 12, 13, 14)
LIMIT_KINDS = ("motor_velocity", "virtual_position", "arm_position")

#: tracking-check kinds in the order of the harness's check codes
CHECK_KINDS = ("force", "position")

#: what a function is in a measured step (the harness's ``roles_of`` codes;
#: 0: not measured)
SEGMENT_KINDS = {"spring": 1, "rigid": 2, "grasping": 3}

#: a limit drive of the harness (plan/drives.py): seconds of the whole
#: planned move; how far past it the ramp may go (times); seconds of a drive;
#: the most seconds a move slowed to its limit's approach speed may take (a
#: bound farther than that speed covers in it is approached faster, and the
#: harness's run time stays bounded)
DRIVE_RAMP = 1.0
DRIVE_MAX_RAMP = 4.0
DRIVE_DURATION = 2.75
DRIVE_LONGEST_RAMP = 10.0

#: the harness's release check (docs/design-choices.md, "Performance
#: limits"): a position function displaced by a limit must track again
#: within RELEASE_TIME_CONSTANTS time constants of its slowest closed-loop
#: pole after the cause is gone, to within RELEASE_SHARE of the largest error
#: it had while displaced (plus the lag of its PD law at its reference's speed)
RELEASE_TIME_CONSTANTS = 10.0
RELEASE_SHARE = 0.05

#: the longest current delay (samples) fmcc verify may draw (docs/verify.md):
#: the harness's ring buffer of commanded currents
DELAY_MAX = 10


def theta_size(M: int) -> int:
    """The length of ``plant_step``'s ``theta`` (fmcc verify, docs/verify.md):
    factors on each motor's true inertia, viscous and Coulomb friction and
    torque constant (M each), then on the links' masses, the free bodies'
    masses, the contacts' and springs' stiffness and their damping, and the
    scenario's forces (last: the harness scales a host's plant's forces by
    it). All ones: the simulation section's plant."""
    return 4 * M + 5

#: the tones of a bilateral pair's frequency-domain figures (Hz): force
#: tracking in contact, operationality in free motion (docs/bilateral.md,
#: "Figures"); the JSON's keys name them (force_tracking_error_10hz,
#: operationality_force_1hz)
TRACKING_HZ, OPERATIONALITY_HZ = 10.0, 1.0
