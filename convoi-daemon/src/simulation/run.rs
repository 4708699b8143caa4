//! One closed-loop run: world, control step, reference task, and the oracle
//! answering its queries.

use super::faults::{FailedClip, Rejected, SensorFaults};
use super::oracle::{Asked, Pending};
use super::{Method, Oracle, SimPerception};
use crate::pipeline::clip_perception::ClipPerception;
use crate::pipeline::control::{ControlLoop, ControlStatus};
use crate::pipeline::decisions::DecisionRecord;
use crate::pipeline::perception::Perception;
use crate::pipeline::reference_task::{ReferenceTask, TaskOptions};
use crate::pipeline::slots::{InputSlots, Odometry};
use convoi_core::config::{Catalogue, PlatformConfig};
use convoi_core::frames::Pose2;
use convoi_core::marking::MarkerTable;
use convoi_core::planner::Command;
use convoi_core::planner::PlanOutcome;
use convoi_core::time::Stamp;
use convoi_sim::faults::FaultPlan;
use convoi_sim::{Annotator, Scenario, SimOptions, World};
use image::RgbImage;
use nalgebra::Point2;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How a run is set up.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Seed of the world's noise.
    pub seed: u64,
    /// Give up after this much sim time, seconds.
    pub timeout: f64,
    /// Seconds between reference-task ticks (and camera frames).
    pub tick_period: f64,
    /// Seconds between scans.
    pub scan_period: f64,
    /// Render the camera at this fraction of the configured resolution (the
    /// homography is scaled to match); 1.0 renders at full size.
    pub render_scale: f64,
    /// Who answers queries.
    pub oracle: Oracle,
    /// CLIP for the context and the paved check; `None`: the scenario's
    /// ground truth (a stand-in for CLIP).
    pub clip: Option<Arc<Mutex<ClipPerception>>>,
    /// Record the run (sensors, outputs, `/tf`, ground truth, decisions) as MCAP.
    pub record: Option<super::SimRecorder>,
    /// Keep sim time from running ahead of the wall clock (to watch the run
    /// live); otherwise the run goes as fast as the machine allows.
    pub real_time: bool,
    /// Faults injected on purpose (the scenario's `faults` and `--fault`).
    pub faults: FaultPlan,
}

impl RunOptions {
    /// The defaults of `convoi demo` and `convoi eval` with `oracle`.
    pub fn new(oracle: Oracle) -> Self {
        Self {
            seed: 1,
            timeout: 120.0,
            tick_period: 0.5,
            scan_period: 0.1,
            render_scale: 0.5,
            oracle,
            clip: None,
            record: None,
            real_time: false,
            faults: FaultPlan::default(),
        }
    }
}

/// One query as it happened.
#[derive(Debug, Clone)]
pub struct QueryLog {
    /// The reference task's id of the query.
    pub id: u64,
    /// Sim time it was sent.
    pub t: f64,
    /// The robot's true (world) pose at capture.
    pub capture_world: Pose2,
    /// The context it was asked for.
    pub context: String,
    /// I^Mark_t.
    pub marked: Arc<RgbImage>,
    /// Its marker table.
    pub table: Arc<MarkerTable>,
    /// The numbers answered (None: the query failed).
    pub numbers: Option<Vec<u32>>,
    /// What the ground-truth annotator (a careful human) picks on the same image.
    pub truth: Vec<u32>,
    /// The answer's path in the world frame.
    pub path_world: Vec<(f64, f64)>,
    /// Seconds from send to answer.
    pub latency: Option<f64>,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Scenario name.
    pub scenario: String,
    /// Method.
    pub method: Method,
    /// Who answered queries.
    pub oracle: String,
    /// The robot's true positions, world frame, one per control step.
    pub trajectory: Vec<(f64, f64)>,
    /// Forward speed at each step, m/s.
    pub speeds: Vec<f64>,
    /// Whether the goal was reached in time.
    pub reached_goal: bool,
    /// Collisions of the footprint counted by the world.
    pub collisions: usize,
    /// Sim seconds driven.
    pub duration: f64,
    /// The queries.
    pub queries: Vec<QueryLog>,
    /// The reference task's decision stream.
    pub records: Vec<DecisionRecord>,
    /// Wall-clock duration of each control step, microseconds.
    pub step_times_us: Vec<f64>,
    /// Control steps that used the reference cost (Q2).
    pub q2_steps: usize,
    /// Control steps that found no admissible velocity.
    pub no_admissible_steps: usize,
    /// The last control status.
    pub last_status: Option<ControlStatus>,
    /// In real time: how late each control step started after its due
    /// wall-clock time, microseconds (empty otherwise).
    pub late_us: Vec<f32>,
    /// Every control step: sim time, status and the twist sent.
    pub steps: Vec<(f64, ControlStatus, Command)>,
    /// Inputs the pipeline refused (at most 100 kept), and how many in all.
    pub rejected: Vec<Rejected>,
    /// How many inputs the pipeline refused in all.
    pub rejected_count: usize,
    /// The closest approach to a person (walkers and group members) at the recorded steps.
    pub closest_person: convoi_sim::ClosestApproach,
}

/// Drives `scenario` with `method` until the goal or the timeout.
/// `progress` is called with the sim time after every control step.
pub fn run(
    scenario: &Scenario,
    platform: &PlatformConfig,
    catalogue: &Catalogue,
    method: Method,
    options: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunResult, String> {
    let mut platform = platform.clone();
    scale_camera(&mut platform, options.render_scale);
    let mut world = World::new(
        scenario.clone(),
        &platform,
        SimOptions {
            seed: options.seed,
            ..SimOptions::default()
        },
    );
    let slots = InputSlots::new(platform.robot.max_linear_velocity);
    let mut control = ControlLoop::new(&platform);
    let mut task = ReferenceTask::new(
        &platform,
        catalogue,
        TaskOptions {
            mmvm: method != Method::NoMmvm,
            extrapolate: method != Method::NoExtrapolation,
            no_cbp: method == Method::NoCbp || platform.vlm.no_cbp,
            query_deadline: crate::robot::reference_loop::query_deadline(&platform.vlm)
                .as_secs_f64(),
            ..TaskOptions::default()
        },
    )
    .map_err(|e| format!("[camera]: {e}"))?;

    let dt = 1.0 / platform.planner.rate_hz;
    let goal = scenario.goal();
    if let Some(r) = &options.record {
        r.goal(Stamp::ZERO, goal);
        r.mounts(&platform);
        let latency = match &options.oracle {
            Oracle::Annotator(a) => Some(a.latency()),
            _ => None,
        };
        r.simulation(
            scenario.name(),
            options.seed,
            method,
            options.render_scale,
            latency,
        );
    }
    let (mut next_scan, mut next_tick) = (0.0, 0.0);
    let mut pending: Vec<Pending> = Vec::new();
    let mut recorded_path: Option<Vec<(f64, f64)>> = None;
    let mut queries: Vec<QueryLog> = Vec::new();
    let mut result = RunResult {
        scenario: scenario.name().to_string(),
        method,
        oracle: if method.uses_vlm() {
            options.oracle.describe()
        } else {
            "none (plain DWA)".into()
        },
        trajectory: vec![(world.robot_pose().x, world.robot_pose().y)],
        speeds: Vec::new(),
        reached_goal: false,
        collisions: 0,
        duration: 0.0,
        queries: Vec::new(),
        records: Vec::new(),
        step_times_us: Vec::new(),
        q2_steps: 0,
        no_admissible_steps: 0,
        last_status: None,
        late_us: Vec::new(),
        steps: Vec::new(),
        rejected: Vec::new(),
        rejected_count: 0,
        closest_person: convoi_sim::ClosestApproach::default(),
    };
    let mut sensors = SensorFaults::new(options.faults.clone(), platform.ros.clone(), options.seed);
    let wall_start = Instant::now();
    let mut recorded_decisions = 0;
    while world.time() < options.timeout {
        let t = world.time();
        let stamp = Stamp::from_secs_f64(t);
        if options.real_time {
            let ahead = Duration::from_secs_f64(t).saturating_sub(wall_start.elapsed());
            if !ahead.is_zero() {
                std::thread::sleep(ahead);
            }
            // How late this step starts after its due time (0 when on time).
            let late = wall_start.elapsed().as_secs_f64() - t;
            result.late_us.push((late.max(0.0) * 1e6) as f32);
        }
        // Every input goes through the robot's conversions (ros_inputs), with
        // the faults a driver would produce.
        sensors.put_goal(t, stamp, goal, &slots);
        if t + 1e-9 >= next_scan {
            if let Some((at, scan)) = sensors.put_scan(t, stamp, world.scan(), &slots)
                && let Some(r) = &options.record
            {
                r.scan(at, &scan);
            }
            next_scan += options.scan_period;
        }
        let odom = world.odometry();
        // Odometry as a ROS driver sends it (the heading a quaternion), and
        // as the pipeline reads it back: a recording of this run replays
        // exactly what the pipeline saw.
        let msg = sensors.put_odometry(
            t,
            stamp,
            Odometry {
                pose: odom.pose,
                v: odom.v,
                w: odom.w,
            },
            &slots,
        );
        if let Some(r) = &options.record {
            r.odometry(stamp, msg, world.robot_pose());
        }

        if method.uses_vlm() && t + 1e-9 >= next_tick {
            next_tick += options.tick_period;
            let frame = world.render();
            if let Some(r) = &options.record {
                r.image(stamp, &frame);
                if let Some(c) = world.context() {
                    r.true_context(stamp, c);
                }
            }
            sensors.put_image(t, stamp, frame, &slots);
            let mut truth = SimPerception { world: &world };
            let mut failed = FailedClip;
            let mut clip = options
                .clip
                .as_ref()
                .map(|c| c.lock().unwrap_or_else(|poisoned| poisoned.into_inner()));
            let perception: &mut dyn Perception = match clip.as_deref_mut() {
                _ if sensors.clip_failed(t) => &mut failed,
                Some(c) => c,
                None => &mut truth,
            };
            let request = task.tick(t, &slots, perception);
            drop(clip);
            if let Some(req) = request {
                if let Some(r) = &options.record {
                    r.marked(stamp, &req.jpeg);
                }
                let capture_world = world.robot_pose();
                let answer = options.oracle.ask(&Asked {
                    method,
                    world: &world,
                    request: &req,
                    capture_world,
                    t,
                    faults: &options.faults,
                });
                let truth = Annotator::new(0.0).answer(world.rules(), &req.table, capture_world);
                queries.push(QueryLog {
                    id: req.id,
                    truth,
                    t,
                    capture_world,
                    context: req.context.clone(),
                    marked: req.marked.clone(),
                    table: req.table.clone(),
                    numbers: None,
                    path_world: Vec::new(),
                    latency: None,
                });
                pending.push(answer);
            }
        }
        // A real VLM takes real time: keep sim time from running ahead of the
        // wall clock while its query is in flight.
        if let Some(lead) = pending.iter().map(|p| p.lead(t)).max()
            && !lead.is_zero()
        {
            std::thread::sleep(lead);
        }
        // Deliver answers that are due.
        let mut i = 0;
        while i < pending.len() {
            if let Some(answer) = pending[i].take_due(t) {
                let p = pending.swap_remove(i);
                let numbers = answer.as_ref().ok().map(|r| r.numbers.clone());
                let delivered = task.on_answer(t, p.id, answer, &slots).is_some();
                if let Some(q) = queries
                    .iter_mut()
                    .rev()
                    .find(|q| q.id == p.id)
                    .filter(|_| delivered)
                {
                    q.numbers = numbers.clone();
                    q.latency = Some(t - q.t);
                    if let Some(nums) = &numbers
                        && let Ok(points) = q.table.path(nums)
                    {
                        q.path_world = points
                            .iter()
                            .map(|&(x, y)| {
                                let w = q.capture_world.transform_point(Point2::new(x, y));
                                (w.x, w.y)
                            })
                            .collect();
                    }
                }
            } else {
                i += 1;
            }
        }

        let started = Instant::now();
        if let Some(r) = &options.record {
            // A new path (an answer, or an extrapolated point): record it.
            let points = task.path().map(|p| &p.points);
            if points != recorded_path.as_ref() {
                if let Some(p) = points {
                    r.path(stamp, p);
                }
                recorded_path = points.cloned();
            }
        }
        let out = control.step(stamp, &slots);
        if let Some(r) = &options.record {
            r.twist(stamp, out.command);
        }
        result
            .step_times_us
            .push(started.elapsed().as_secs_f64() * 1e6);
        result.q2_steps += usize::from(out.used_reference());
        result.no_admissible_steps += usize::from(matches!(
            out.status,
            ControlStatus::Planned(PlanOutcome::NoAdmissible { .. })
        ));
        result.last_status = Some(out.status);
        result.steps.push((t, out.status, out.command));
        let pose = world.robot_pose();
        if matches!(out.status, ControlStatus::Planned(PlanOutcome::GoalReached))
            || (pose.x - goal.0).hypot(pose.y - goal.1) <= platform.planner.goal_tolerance
        {
            result.reached_goal = true;
            break;
        }
        // Decisions are recorded as they are made (a live viewer sees them then).
        if let Some(r) = &options.record {
            for d in &task.records()[recorded_decisions..] {
                r.decision(d);
            }
            recorded_decisions = task.records().len();
        }
        world.step(out.command.v, out.command.w, dt);
        let pose = world.robot_pose();
        result.trajectory.push((pose.x, pose.y));
        result
            .closest_person
            .observe((pose.x, pose.y), world.people());
        result.speeds.push(world.odometry().v);
        progress(world.time());
    }
    result.duration = world.time();
    result.collisions = world.collisions();
    result.records = task.records().to_vec();
    if let Some(r) = &options.record {
        for d in &result.records[recorded_decisions..] {
            r.decision(d);
        }
    }
    result.queries = queries;
    result.rejected_count = sensors.rejected_count;
    result.rejected = std::mem::take(&mut sensors.rejected);
    Ok(result)
}

/// Scales the configured camera to `scale` of its resolution (same lens).
pub fn scale_camera(platform: &mut PlatformConfig, scale: f64) {
    if !(scale > 0.0 && scale < 1.0) {
        return;
    }
    let c = &mut platform.camera;
    let (w, h) = (
        (c.width as f64 * scale).round() as u32,
        (c.height as f64 * scale).round() as u32,
    );
    let (sx, sy) = (w as f64 / c.width as f64, h as f64 / c.height as f64);
    c.width = w;
    c.height = h;
    c.fx *= sx;
    c.fy *= sy;
    c.cx *= sx;
    c.cy *= sy;
    let patch = &mut platform.reference.patch_size;
    *patch = ((*patch as f64 * scale).round() as u32).max(8);
    if let Some(m) = c.homography.as_mut() {
        for (row, s) in m.iter_mut().zip([sx, sy, 1.0]) {
            for v in row.iter_mut() {
                *v *= s;
            }
        }
    }
}
