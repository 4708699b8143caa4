//! The planning step: window → samples → rollouts → V_r → Q1/Q2 → command.

use super::clearance_scan::{RowScan, Scan, Skip};
use super::cost::{self, Range, Total};
use super::rollout::ArcTable;
use super::window::{DynamicWindow, fill_samples};
use super::{NoAdmissiblePolicy, PlannerParams};
use crate::grid::LocalMap;

/// What one planning step looks at. All points are in the robot frame.
#[derive(Debug, Clone, Copy)]
pub struct PlanInput<'a> {
    /// O_t with its distance field.
    pub map: &'a LocalMap,
    /// Current (v, ω) from odometry, m/s and rad/s.
    pub velocity: (f64, f64),
    /// The goal, metres.
    pub goal: (f64, f64),
    /// The reference path (may be empty: plain Q1).
    pub reference: &'a [(f64, f64)],
}

/// A velocity command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
}

/// The decision of one planning step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanOutcome {
    /// The best admissible velocity.
    Drive {
        /// The chosen (v*, ω*).
        command: Command,
        /// Its objective value (Q1 or Q2).
        cost: f64,
        /// Whether the reference cost was part of the objective (Q2).
        used_reference: bool,
    },
    /// The goal is within tolerance: zero velocity.
    GoalReached,
    /// No velocity in the window is admissible; the configured fallback.
    NoAdmissible {
        /// The fallback command.
        command: Command,
        /// The policy that produced it.
        policy: NoAdmissiblePolicy,
    },
}

impl PlanOutcome {
    /// The velocity to send to the base.
    pub fn command(&self) -> Command {
        match *self {
            PlanOutcome::Drive { command, .. } | PlanOutcome::NoAdmissible { command, .. } => {
                command
            }
            PlanOutcome::GoalReached => Command::default(),
        }
    }
}

/// The outcome with what led to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanReport {
    /// The decision.
    pub outcome: PlanOutcome,
    /// The dynamic window the samples spanned.
    pub window: DynamicWindow,
    /// Samples rolled out.
    pub evaluated: usize,
    /// Samples in V_r.
    pub admissible: usize,
    /// The reference point the ref term followed, if Q2 was used.
    pub reference_target: Option<(f64, f64)>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    v: f64,
    w: f64,
    admissible: bool,
    end: (f64, f64, f64),
    head: f64,
    obs: f64,
    vel: f64,
    reference: f64,
    q1: f64,
}

/// The DWA planner. Owns every buffer it needs, so that [`plan`](Self::plan)
/// allocates nothing.
#[derive(Debug, Clone)]
pub struct Planner {
    params: PlannerParams,
    vs: Vec<f64>,
    ws: Vec<f64>,
    arcs: ArcTable,
    scan: RowScan,
    samples: Vec<Sample>,
    best: Option<usize>,
    /// A speed limit below the platform's (`nav2_msgs/SpeedLimit`), m/s.
    speed_cap: Option<f64>,
}

impl Planner {
    /// A planner with preallocated buffers for `params`.
    pub fn new(params: PlannerParams) -> Self {
        let nv = params.linear_samples.max(1);
        let nw = params.angular_samples.max(1);
        let arcs = ArcTable::new(nw, params.steps(), 1, params.dt);
        let mut scan = RowScan::default();
        scan.reserve(nv, arcs.len());
        Self {
            params,
            vs: vec![0.0; nv],
            ws: vec![0.0; nw],
            arcs,
            scan,
            samples: vec![Sample::default(); nv * nw],
            best: None,
            speed_cap: None,
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &PlannerParams {
        &self.params
    }

    /// Caps |v| below the platform's limits from the next step on (`None`:
    /// the platform's own). The samples and the costs use the capped limits;
    /// the rollouts' collision substeps stay those of the platform's maximum,
    /// so a changing cap never reallocates.
    pub fn set_speed_cap(&mut self, cap: Option<f64>) {
        self.speed_cap = cap.filter(|c| c.is_finite() && *c >= 0.0);
    }

    /// The speed cap in force, m/s.
    pub fn speed_cap(&self) -> Option<f64> {
        self.speed_cap
    }

    /// One planning step.
    pub fn plan(&mut self, input: &PlanInput<'_>) -> PlanReport {
        let mut p = self.params;
        if let Some(cap) = self.speed_cap {
            p.limits.v_max = p.limits.v_max.min(cap);
            p.limits.v_min = p.limits.v_min.max(-cap).min(p.limits.v_max);
        }
        let (v_now, w_now) = input.velocity;
        let window = DynamicWindow::new(v_now, w_now, &p.limits, p.control_period);
        self.best = None;
        let goal = input.goal;
        let goal_dist = goal.0.hypot(goal.1);
        if !goal_dist.is_finite() {
            // A goal that is not a point scores every sample NaN: stop.
            return PlanReport {
                outcome: PlanOutcome::NoAdmissible {
                    command: Command::default(),
                    policy: NoAdmissiblePolicy::Stop,
                },
                window,
                evaluated: 0,
                admissible: 0,
                reference_target: None,
            };
        }
        if goal_dist <= p.goal_tolerance {
            return PlanReport {
                outcome: PlanOutcome::GoalReached,
                window,
                evaluated: 0,
                admissible: 0,
                reference_target: None,
            };
        }
        let theta_goal = goal.1.atan2(goal.0);
        // Q2 while the goal is in view (eq. 7) and farther than the reference point
        // followed: a path never leads the robot past its goal.
        let target_index = if theta_goal.abs() <= p.theta_fov {
            cost::reference_target_index(input.reference)
                .filter(|&i| input.reference[i].0.hypot(input.reference[i].1) < goal_dist)
        } else {
            None
        };
        let target = target_index.map(|i| input.reference[i]);
        let path_direction = target_index.map(|i| cost::path_direction(input.reference, i));
        let path_sin_cos = path_direction.map(f64::sin_cos);
        // Pursue a point beyond the rollouts' reach on the path's line.
        let lookahead = 1.5 * (p.limits.v_max * p.horizon).max(0.5);
        let pursuit = target
            .zip(path_direction)
            .map(|(t, dir)| cost::carrot(t, dir, lookahead));

        fill_samples(window.v_lo, window.v_hi, &mut self.vs);
        fill_samples(window.w_lo, window.w_hi, &mut self.ws);
        // Check collisions at least once per grid cell travelled: subdivide Δt when the
        // fastest sample moves more than a cell per step (only reallocates when the
        // grid resolution or speed limits change).
        let fastest = (self.params.limits.v_max.abs()).max(self.params.limits.v_min.abs());
        let substeps =
            ((fastest * p.dt / input.map.geometry().resolution()).ceil() as usize).max(1);
        if substeps != self.arcs.substeps() {
            self.arcs = ArcTable::new(self.ws.len(), p.steps(), substeps, p.dt);
            self.scan.reserve(self.vs.len(), self.arcs.len());
        }
        self.arcs.fill_interleaved(&self.ws);

        let horizon = p.steps() as f64 * p.dt;
        let v_floor = OBSTACLE_FLOOR_SPEED * p.limits.v_max.abs();
        let goal_near =
            goal_dist < p.limits.v_max.abs().max(p.limits.v_min.abs()) * horizon + p.goal_tolerance;
        // The floor speed's arcs are only needed when the window reaches below it.
        let floor_v = (window.v_lo.abs() < v_floor).then_some(v_floor);
        let skip = Skip {
            clearance_cap: p.clearance_cap,
            step_time: p.dt / self.arcs.substeps() as f64,
        };
        let (mut head_r, mut obs_r, mut vel_r) =
            (Total::default(), Total::default(), Total::default());
        let mut admissible = 0;
        let nv = self.vs.len();
        for (j, &w) in self.ws.iter().enumerate() {
            let row = self.arcs.row(j);
            let last = row[row.len() - 1];
            let reach = self.arcs.reach(j);
            self.scan
                .load(input.map, row, reach, &self.vs, floor_v, skip);
            // How close this turn rate's arc comes to obstacles at the obstacle
            // term's floor speed (see below): only looked up once a sample slower
            // than the floor speed is admissible, the only ones that use it.
            let mut floor_clearance: Option<f64> = None;
            for (i, &v) in self.vs.iter().enumerate() {
                let s = &mut self.samples[j * nv + i];
                *s = Sample {
                    v,
                    w,
                    ..Sample::default()
                };
                let Scan::Free(min_clearance) = self.scan.min_clearance(input.map, row, i, v)
                else {
                    continue;
                };
                // Fox et al.: admissible only if the robot can brake to a stop within the
                // free distance known along its curve (here the collision-free rollout).
                let free_distance = v.abs() * horizon;
                let stopping_distance = v * v / (2.0 * p.limits.a_v);
                if stopping_distance > free_distance + 1e-9 {
                    continue;
                }
                s.admissible = true;
                admissible += 1;
                s.end = (v * last.0, v * last.1, w * horizon);
                // Under Q2, head(.) measures the bearing of the path's pursuit point
                // rather than of the goal: the goal is in view (|θ_goal| ≤ θ_fov) and a
                // head term pulling toward it would make the robot stop and turn
                // wherever the path bends away from the straight line to the goal
                // (see docs/planner.md).
                s.head = cost::heading(pursuit.unwrap_or(goal), s.end);
                // A rollout that passes through the goal region reaches the goal: its
                // end heading no longer matters (else a goal nearer than the horizon's
                // reach is never driven into, since every rollout overshoots it).
                // "Through" is within half the tolerance: one that only grazes the
                // region's edge is chosen again from every pose it leads to, and the
                // robot circles the goal at the tolerance without ever being within it.
                if goal_near
                    && row.iter().any(|&(gx, gy)| {
                        let (dx, dy) = (v * gx - goal.0, v * gy - goal.1);
                        // hypot ≥ max(|dx|, |dy|): only points inside the
                        // square around the goal need it.
                        dx.abs() <= 0.5 * p.goal_tolerance
                            && dy.abs() <= 0.5 * p.goal_tolerance
                            && dx.hypot(dy) <= 0.5 * p.goal_tolerance
                    })
                {
                    s.head = 0.0;
                }
                // A rollout slower than the floor speed is scored for obstacles as
                // if it went at the floor speed with the same ω: a slow rollout ends
                // short of the obstacle a faster one passes, and would otherwise look
                // safer just for stopping short, so DWA crawls (a few cm/s) through
                // any gap it could drive (docs/planner.md).
                let clearance = if v.abs() < v_floor {
                    let floor = *floor_clearance.get_or_insert_with(|| {
                        if window.v_lo.abs() < v_floor {
                            self.scan.floor_clearance(input.map, row, v_floor)
                        } else {
                            f64::INFINITY
                        }
                    });
                    min_clearance.min(floor)
                } else {
                    min_clearance
                };
                s.obs = cost::obstacle(clearance, p.clearance_cap);
                s.vel = cost::velocity(v, p.limits.v_max);
                head_r.add(s.head);
                obs_r.add(s.obs);
                vel_r.add(s.vel);
                if let (Some(t), Some(sc)) = (target, path_sin_cos) {
                    s.reference =
                        (cost::cross_track_sin_cos(t, sc, s.end) - p.reference_tolerance).max(0.0);
                }
            }
        }
        let evaluated = self.samples.len();
        if admissible == 0 {
            return self.no_choice(theta_goal, window, evaluated, admissible);
        }
        let wt = p.weights;
        // Q1 = σ(α1·head + α2·obs + α3·vel) (eq. 1): each term is normalised over V_r
        // as the sample's share of the term's sum over V_r (`Total::share`, not
        // min–max, so small differences stay small) so the weights compare like with
        // like, then σ min–max normalises the weighted sum over V_r into [0, 1]
        // (`Range::normalise`).
        let mut q1_r = Range::default();
        for s in self.samples.iter_mut().filter(|s| s.admissible) {
            s.q1 = wt.heading * head_r.share(s.head)
                + wt.obstacle * obs_r.share(s.obs)
                + wt.velocity * vel_r.share(s.vel);
            q1_r.add(s.q1);
        }
        // Only an admissible sample with a finite cost is ever chosen (a NaN
        // cost compares false with everything and must not leave an
        // unchecked sample in place).
        let mut best: Option<(f64, usize)> = None;
        for (k, s) in self.samples.iter().enumerate() {
            if !s.admissible {
                continue;
            }
            let mut q = q1_r.normalise(s.q1);
            if target.is_some() {
                // Q2 = Q1 + α4·ref (eqs. 6–7), ref in metres as the paper writes it.
                q += wt.reference * s.reference;
            }
            if q.is_finite() && best.is_none_or(|(b, _)| q < b) {
                best = Some((q, k));
            }
        }
        let Some(best) = best else {
            return self.no_choice(theta_goal, window, evaluated, admissible);
        };
        self.best = Some(best.1);
        let s = self.samples[best.1];
        PlanReport {
            outcome: PlanOutcome::Drive {
                command: Command { v: s.v, w: s.w },
                cost: best.0,
                used_reference: target.is_some(),
            },
            window,
            evaluated,
            admissible,
            reference_target: target,
        }
    }

    /// The rollout of the last chosen command (robot frame, Δt apart, starting
    /// after the first step), written into `out`; empty when nothing was chosen.
    pub fn best_trajectory(&self, out: &mut Vec<(f64, f64)>) {
        out.clear();
        if let Some(k) = self.best {
            let nv = self.vs.len();
            let s = self.samples[k];
            out.extend(
                self.arcs
                    .row(k / nv)
                    .iter()
                    .map(|&(x, y)| (s.v * x, s.v * y)),
            );
        }
    }

    /// The report when no sample can be chosen: the fallback command.
    fn no_choice(
        &self,
        theta_goal: f64,
        window: DynamicWindow,
        evaluated: usize,
        admissible: usize,
    ) -> PlanReport {
        PlanReport {
            outcome: self.fallback(theta_goal, window),
            window,
            evaluated,
            admissible,
            reference_target: None,
        }
    }

    fn fallback(&self, theta_goal: f64, window: DynamicWindow) -> PlanOutcome {
        let policy = self.params.no_admissible;
        let command = match policy {
            NoAdmissiblePolicy::Stop => Command::default(),
            NoAdmissiblePolicy::RotateInPlace => {
                let target = theta_goal.signum() * self.params.limits.w_max;
                Command {
                    v: 0.0,
                    w: target.clamp(window.w_lo, window.w_hi),
                }
            }
        };
        PlanOutcome::NoAdmissible { command, policy }
    }
}

/// The fraction of v_max below which the obstacle term scores a rollout as if
/// it were this fast.
const OBSTACLE_FLOOR_SPEED: f64 = 0.5;
