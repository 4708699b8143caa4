//! One closed-loop run: the world stepped in lockstep with an integer sim
//! clock, the control step, and the pipeline's [`Driver`] with the oracle
//! answering its queries.

use super::faults::{FailedClip, Rejected, SensorFaults};
use super::oracle::Asked;
use super::{Method, Oracle};
use crate::pipeline::answerer::Answer;
use crate::pipeline::clip_perception::ClipPerception;
use crate::pipeline::control::{ControlLoop, ControlStatus};
use crate::pipeline::decisions::DecisionRecord;
use crate::pipeline::driver::{Driver, Sink};
use crate::pipeline::http_vlm::query_deadline;
use crate::pipeline::perception::Perception;
use crate::pipeline::reference_task::{QueryRequest, ReferenceTask, TaskOptions};
use crate::pipeline::slots::{InputSlots, Odometry};
use crate::stand_in::SimPerception;
use convoi_core::config::{Catalogue, PlatformConfig};
use convoi_core::frames::Pose2;
use convoi_core::marking::MarkerTable;
use convoi_core::planner::Command;
use convoi_core::planner::PlanOutcome;
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use convoi_sim::faults::FaultPlan;
use convoi_sim::{Annotator, Scenario, SimOptions, World, scale_camera};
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
    /// Keep planning inputs for the planner's equality test
    /// (`convoi eval --record-plan-inputs`).
    pub plan_inputs: Option<super::PlanInputLog>,
}

impl RunOptions {
    /// The defaults of `convoi demo` and `convoi eval` with `oracle`.
    pub fn new(oracle: Oracle) -> Self {
        Self {
            seed: 1,
            timeout: 120.0,
            scan_period: 0.1,
            render_scale: 0.5,
            oracle,
            clip: None,
            record: None,
            real_time: false,
            faults: FaultPlan::default(),
            plan_inputs: None,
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
    let task = ReferenceTask::new(
        &platform,
        catalogue,
        TaskOptions {
            mmvm: method != Method::NoMmvm,
            extrapolate: method != Method::NoExtrapolation,
            no_cbp: method == Method::NoCbp || platform.vlm.no_cbp,
            ..TaskOptions::default()
        },
    )
    .map_err(|e| format!("[camera]: {e}"))?;

    let dt = 1.0 / platform.planner.rate_hz;
    // The sim clock in integer nanoseconds: step k is at k·dt exactly, and
    // a scan is due at each multiple of the scan period, with no rounding
    // drift between the two.
    let dt_ns = Stamp::from_secs_f64(dt).0.max(1);
    let scan_ns = Stamp::from_secs_f64(options.scan_period).0.max(1);
    let timeout = Stamp::from_secs_f64(options.timeout);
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
    let mut driver = Driver::new(task, query_deadline(&platform.vlm));
    let mut oracle = options.oracle.clone();
    let mut next_scan = Stamp::ZERO;
    let mut now = Stamp::ZERO;
    let mut queries: Vec<QueryLog> = Vec::new();
    let mut records: Vec<DecisionRecord> = Vec::new();
    let mut recorded_decisions = 0;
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
    while now < timeout {
        let t = now.as_secs_f64();
        let stamp = now;
        if options.real_time {
            let ahead = Duration::from_secs_f64(t).saturating_sub(wall_start.elapsed());
            if !ahead.is_zero() {
                std::thread::sleep(ahead);
            }
            // How late this step starts after its due time (0 when on time).
            let late = wall_start.elapsed().as_secs_f64() - t;
            result.late_us.push((late.max(0.0) * 1e6) as f32);
        }
        // Every input goes through the pipeline's ROS ingest, with the
        // faults a driver would produce.
        sensors.put_goal(t, stamp, goal, &slots);
        if now >= next_scan {
            if let Some((at, scan)) = sensors.put_scan(t, stamp, world.scan(), &slots)
                && let Some(r) = &options.record
            {
                r.scan(at, &scan);
            }
            next_scan = Stamp(next_scan.0 + scan_ns);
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

        let mut sink = SimSink {
            world: &world,
            record: options.record.as_ref(),
            queries: &mut queries,
            records: &mut records,
        };
        if method.uses_vlm() && driver.tick_due(now) {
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
            let mut asked = Asked {
                oracle: &mut oracle,
                method,
                world: &world,
                faults: &options.faults,
            };
            driver.tick(now, &slots, perception, &mut asked, &mut sink);
        }
        // A real VLM takes real time: keep sim time from running ahead of the
        // wall clock while its query is in flight.
        let lead = driver.wall_lead(now);
        if !lead.is_zero() {
            std::thread::sleep(lead);
        }
        driver.deliver(now, &slots, &mut sink);

        let started = Instant::now();
        // A new path (an answer, an extrapolated point) is recorded before
        // the step that follows it.
        driver.publish(now, &mut sink);
        let out = control.step(stamp, &slots);
        if let Some(r) = &options.record {
            r.twist(stamp, out.command);
        }
        result
            .step_times_us
            .push(started.elapsed().as_secs_f64() * 1e6);
        if let Some(log) = &options.plan_inputs {
            log.observe(&control);
        }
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
            for d in &records[recorded_decisions..] {
                r.decision(d);
            }
            recorded_decisions = records.len();
        }
        world.step(out.command.v, out.command.w, dt);
        now = Stamp(now.0 + dt_ns);
        let pose = world.robot_pose();
        result.trajectory.push((pose.x, pose.y));
        result
            .closest_person
            .observe((pose.x, pose.y), world.people());
        result.speeds.push(world.odometry().v);
        progress(now.as_secs_f64());
    }
    result.duration = now.as_secs_f64();
    result.collisions = world.collisions();
    if let Some(r) = &options.record {
        for d in &records[recorded_decisions..] {
            r.decision(d);
        }
    }
    result.records = records;
    result.queries = queries;
    result.rejected_count = sensors.rejected_count;
    result.rejected = std::mem::take(&mut sensors.rejected);
    Ok(result)
}

/// What the simulator keeps of the driver's reports: the queries with the
/// true pose and the annotator's picks beside them, the decision stream
/// (recorded after the control step, as the run goes), and — when the run
/// is recorded — the marked images and paths.
struct SimSink<'a> {
    world: &'a World,
    record: Option<&'a super::SimRecorder>,
    queries: &'a mut Vec<QueryLog>,
    records: &'a mut Vec<DecisionRecord>,
}

impl Sink for SimSink<'_> {
    fn query(&mut self, now: Stamp, req: &QueryRequest) {
        if let Some(r) = self.record {
            r.marked(now, &req.jpeg);
        }
        let capture_world = self.world.robot_pose();
        let truth = Annotator::new(0.0).answer(self.world.rules(), &req.table, capture_world);
        self.queries.push(QueryLog {
            id: req.id,
            truth,
            t: now.as_secs_f64(),
            capture_world,
            context: req.context.clone(),
            marked: req.marked.clone(),
            table: req.table.clone(),
            numbers: None,
            path_world: Vec::new(),
            latency: None,
        });
    }

    fn answered(
        &mut self,
        now: Stamp,
        req: &QueryRequest,
        answer: &Answer,
        path: Option<&ReferencePath>,
    ) {
        let Some(q) = self
            .queries
            .iter_mut()
            .rev()
            .find(|q| q.id == req.id)
            .filter(|_| path.is_some())
        else {
            return;
        };
        let numbers = answer.as_ref().ok().map(|r| r.numbers.clone());
        q.latency = Some(now.seconds_since(req.sent_at));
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
        q.numbers = numbers;
    }

    fn decision(&mut self, record: &DecisionRecord) {
        self.records.push(record.clone());
    }

    fn path(&mut self, now: Stamp, points: &[(f64, f64)]) {
        if let Some(r) = self.record {
            r.path(now, points);
        }
    }
}
