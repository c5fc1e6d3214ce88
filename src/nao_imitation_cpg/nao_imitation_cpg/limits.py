"""Keep commands inside NAO's joint limits and velocity limits, and count what was saturated.

Limits come from NAO's joint table, :func:`nao_description.joint_table.joint_specs`
(NAO H25 V5 published figures). Per command step of ``dt_s`` seconds:

.. math::
    q^\\text{lim} = \\operatorname{clip}(q, q_\\min + m, q_\\max - m), \\qquad
    q^\\text{cmd}_t = q^\\text{cmd}_{t-1} + \\operatorname{clip}(q^\\text{lim} -
    q^\\text{cmd}_{t-1},
    -\\dot q_\\max\\,\\beta\\,dt,\\ \\dot q_\\max\\,\\beta\\,dt)

with margin m (rad) and velocity fraction :math:`\\beta \\le 1`; the commanded velocity is clipped
to :math:`\\pm\\beta\\dot q_\\max` and set to the actual step rate where the step was limited.

Given the command period T (the node's nominal tick), a step is then never larger than what the
commanded velocities allow in one period, plus a slack s:

.. math::
    |q^\\text{cmd}_t - q^\\text{cmd}_{t-1}| \\le
    \\max(|\\dot q^\\text{cmd}_{t-1}|, |\\dot q^\\text{cmd}_t|)\\,T + s

A tick that comes late (the scheduler, the VM) would otherwise carry the whole delay's motion
in one step: in whole runs on the 2-core machine (17 Dec 2026, ``bench_run_timing.py``) 5-30
steps per run after the take-over were 0.3-3.7 degrees over that bound, each at a tick 13-28 ms
after the one before. The part held back is caught up over the next ticks, at up to s per
tick beyond the velocity (0.5 degrees by default: within the 1 degree the run benchmark allows).
Where the loop runs slow for a while, T is the ticks' recent mean interval where that is longer
(an exponential mean over about 20 ticks, each counted up to 2 periods). With the nominal
period alone, a loop starved to 233 ticks in 3 s (a CI run, 18 Dec 2026) kept its commands
behind the network: their amplitude was 0.653 of the fit's, where 0.7 was set. The mean's
share never takes a step beyond the velocities' motion over one nominal period plus 0.95
degrees (one whole run of three, 23 Dec 2026, had a step 0.07 degrees over the benchmark's
1 degree while its loop ran slow): a loop 30 % slow is followed up to 5.5 rad/s. The speed
counted is the velocity asked, not the one sent after a cut at NAO's speed. A step cut
while it catches up counts as the step rule's (``step_limited``), not as velocity saturation:
that counts where the motion asked is itself faster than NAO.
"""

from __future__ import annotations

import numpy as np

from nao_description.joint_command import JointLimits
from nao_description.joint_table import arm_joint_names

__all__ = ["CommandLimiter", "STEP_CEILING_RAD", "STEP_SLACK_RAD", "arm_limits"]

#: How much a command's step may exceed what its velocity allows in one period [rad].
STEP_SLACK_RAD = float(np.radians(0.5))
#: What a step may never exceed beyond the velocities' motion over one nominal period [rad]:
#: the run benchmark's bound is 1 degree, and a loop slow for a while (below) stays under it.
STEP_CEILING_RAD = float(np.radians(0.95))
#: Weight of each tick's interval in the recent mean interval (about the last 20 ticks).
MEAN_DT_WEIGHT = 0.05


def arm_limits(names=None) -> JointLimits:
    """Limits of ``names`` (default: the 8 arm joints) from NAO's joint table."""
    return JointLimits.of(tuple(names or arm_joint_names()))


class CommandLimiter:
    """Saturates position and velocity; ``counters`` counts saturated joint-samples."""

    def __init__(
        self,
        limits: JointLimits,
        margin_rad: float = 0.01,
        velocity_fraction: float = 1.0,
        period_s: float | None = None,
        step_slack_rad: float = STEP_SLACK_RAD,
    ):
        self.limits = limits
        self.period_s, self.step_slack_rad = period_s, float(step_slack_rad)
        self.mean_dt_s = period_s  # the ticks' recent mean interval (see apply)
        self.lower = limits.lower_rad + margin_rad
        self.upper = limits.upper_rad - margin_rad
        self.v_max = limits.velocity_rad_s * velocity_fraction
        self.previous: np.ndarray | None = None  # the last command sent
        self.previous_asked: np.ndarray | None = None  # the last position asked (within range)
        # the last velocity asked (within NAO's speed), not the one sent: see apply
        self.previous_velocity = np.zeros(len(limits.names))
        self.counters = {"position_saturated": 0, "velocity_saturated": 0, "step_limited": 0}

    def reset(self, position_rad=None) -> None:
        self.previous = (
            None if position_rad is None else np.clip(position_rad, self.lower, self.upper)
        )
        self.previous_asked = self.previous
        self.previous_velocity = np.zeros(len(self.limits.names))

    def apply(self, position_rad, velocity_rad_s, dt_s: float):
        """(position, velocity, n_saturated) inside the limits for one step of ``dt_s``."""
        q = np.asarray(position_rad, float)
        dq = np.asarray(velocity_rad_s, float)
        q_lim = np.clip(q, self.lower, self.upper)
        pos_sat = q_lim != q
        dq = np.where(pos_sat, 0.0, dq)
        vel_sat = np.abs(dq) > self.v_max
        dq = np.clip(dq, -self.v_max, self.v_max)
        asked, asked_velocity = q_lim, dq
        if self.previous is not None:
            step = q_lim - self.previous
            held = np.zeros(step.shape, dtype=bool)  # joints whose step is cut short
            if self.period_s is not None:  # first: no step beyond what the velocities allow
                # over one period, or over the ticks' recent mean interval where the loop runs
                # slow for a while: a late tick is spread, a slow loop is followed (a tick
                # counts for at most two periods, so a single late one moves the mean by at
                # most 0.05 T: v_max 0.05 T is 0.24 degrees at 100 Hz, under the slack)
                speed = np.maximum(np.abs(dq), np.abs(self.previous_velocity))
                allowed = np.minimum(
                    speed * max(self.period_s, self.mean_dt_s) + self.step_slack_rad,
                    speed * self.period_s + STEP_CEILING_RAD,
                )
                interval = min(dt_s, 2 * self.period_s)
                self.mean_dt_s += MEAN_DT_WEIGHT * (interval - self.mean_dt_s)
                held = np.abs(step) > allowed
                step = np.where(held, np.clip(step, -allowed, allowed), step)
            max_step = self.v_max * dt_s
            too_fast = np.abs(step) > max_step
            step = np.where(too_fast, np.clip(step, -max_step, max_step), step)
            dq = np.where(too_fast, np.sign(step) * self.v_max, dq)
            # NAO's speed is exceeded where the motion asked is too fast; a step cut short only
            # because it catches up on a held-back one is the step rule's, not saturation
            cut, beyond = held | too_fast, np.abs(asked - self.previous_asked) > max_step
            vel_sat |= cut & beyond
            self.counters["step_limited"] += int((cut & ~beyond).sum())
            q_lim = np.where(cut, self.previous + step, q_lim)
        # the allowance of the next step counts the velocity asked, not the one sent: a step cut
        # at NAO's speed sends v_max, and counting that let a catch-up run on at NAO's speed
        # (a tick just after a late one is cut at v_max, and the ticks after it then moved at
        # 8.27 rad/s where the movement asked 4.5: test_cpg_node in a CI run, 23 Dec 2026)
        self.previous, self.previous_asked = q_lim, asked
        self.previous_velocity = asked_velocity
        self.counters["position_saturated"] += int(pos_sat.sum())
        self.counters["velocity_saturated"] += int(vel_sat.sum())
        return q_lim, dq, int(pos_sat.sum() + vel_sat.sum())
