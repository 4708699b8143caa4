//! Planner parameters (filled from the platform config).

use serde::{Deserialize, Serialize};

/// Velocity and acceleration limits of the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityLimits {
    /// Smallest linear velocity, m/s (0 for no reversing).
    pub v_min: f64,
    /// Largest linear velocity, m/s (the paper's v_max).
    pub v_max: f64,
    /// Largest angular speed, rad/s (symmetric).
    pub w_max: f64,
    /// Linear acceleration and braking limit, m/s².
    pub a_v: f64,
    /// Angular acceleration and braking limit, rad/s².
    pub a_w: f64,
}

/// Weights of the objective (the paper's α1–α4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// α1: heading toward the goal.
    pub heading: f64,
    /// α2: distance to obstacles.
    pub obstacle: f64,
    /// α3: forward velocity.
    pub velocity: f64,
    /// α4: lateral distance to the reference point ahead.
    pub reference: f64,
}

/// What to command when no velocity in the window is admissible.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum NoAdmissiblePolicy {
    /// Command zero velocity.
    Stop,
    /// Command zero linear velocity and turn toward the goal (a circular
    /// footprint cannot collide by turning in place).
    RotateInPlace,
}

config_words!(NoAdmissiblePolicy {
    Stop => "stop",
    RotateInPlace => "rotate_in_place",
});

/// Everything the planner needs besides its inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerParams {
    /// Base limits.
    pub limits: VelocityLimits,
    /// Objective weights.
    pub weights: Weights,
    /// Linear velocity samples across the window.
    pub linear_samples: usize,
    /// Angular velocity samples across the window.
    pub angular_samples: usize,
    /// Rollout horizon t_hor, seconds.
    pub horizon: f64,
    /// Rollout step Δt, seconds.
    pub dt: f64,
    /// Control period (1 / rate), seconds: the window is what is reachable in it.
    pub control_period: f64,
    /// θ_fov: the reference cost applies when |θ_goal| ≤ this, radians.
    pub theta_fov: f64,
    /// Clearance beyond which obstacles no longer add cost, metres.
    pub clearance_cap: f64,
    /// The goal counts as reached within this distance, metres.
    pub goal_tolerance: f64,
    /// Cross-track distance to the reference path that costs nothing, metres:
    /// markers are d_col apart, so finer lateral precision means nothing, and
    /// without a dead band the robot would rather stand next to the path than
    /// drive past an obstacle slightly off it.
    pub reference_tolerance: f64,
    /// Fallback when V_r is empty.
    pub no_admissible: NoAdmissiblePolicy,
}

impl PlannerParams {
    /// Rollout steps, `round(horizon / dt)`, at least 1.
    pub fn steps(&self) -> usize {
        ((self.horizon / self.dt).round() as usize).max(1)
    }

    /// The shortest sensing range with which a robot of `robot_radius`
    /// (metres, from its centre) can still stop before an obstacle it sees:
    /// `robot_radius + v_max² / (2·a_v) + v_max·control_period` (its radius,
    /// its braking distance from `v_max`, and what it travels in the period
    /// before the next scan is planned on). A scan whose `range_max` is below
    /// this would report the obstacles the robot must brake for as "no return".
    pub fn stopping_range(&self, robot_radius: f64) -> f64 {
        let v = self.limits.v_max.max(-self.limits.v_min).max(0.0);
        let braking = if self.limits.a_v > 0.0 {
            v * v / (2.0 * self.limits.a_v)
        } else {
            f64::INFINITY
        };
        robot_radius + braking + v * self.control_period
    }
}

impl Default for PlannerParams {
    /// The paper's weights (α1 = 10, α2 = 7, α3 = 1, α4 = 7.5) and v_max = 0.3 m/s,
    /// with 20 × 40 samples over a 3 s horizon at 0.1 s, planned at 10 Hz.
    fn default() -> Self {
        Self {
            limits: VelocityLimits {
                v_min: 0.0,
                v_max: 0.3,
                w_max: 1.0,
                a_v: 0.5,
                a_w: 2.0,
            },
            weights: Weights {
                heading: 10.0,
                obstacle: 7.0,
                velocity: 1.0,
                reference: 7.5,
            },
            linear_samples: 20,
            angular_samples: 40,
            horizon: 3.0,
            dt: 0.1,
            control_period: 0.1,
            theta_fov: 100f64.to_radians(),
            clearance_cap: 1.0,
            goal_tolerance: 0.25,
            reference_tolerance: 0.2,
            no_admissible: NoAdmissiblePolicy::RotateInPlace,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stopping_range_is_radius_plus_braking_plus_one_period() {
        let p = PlannerParams::default(); // v_max 0.3, a_v 0.5, period 0.1
        let expected = 0.2 + 0.09 / 1.0 + 0.03;
        assert!((p.stopping_range(0.2) - expected).abs() < 1e-12);
        // Reversing fast counts as well.
        let mut back = p;
        back.limits.v_min = -0.6;
        assert!((back.stopping_range(0.2) - (0.2 + 0.36 + 0.06)).abs() < 1e-12);
        // Faster and slower-braking robots need farther.
        let mut fast = p;
        fast.limits.v_max = 1.0;
        fast.limits.a_v = 0.25;
        assert!((fast.stopping_range(0.3) - (0.3 + 2.0 + 0.1)).abs() < 1e-12);
    }
}
