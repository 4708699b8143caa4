//! The simulated world: a scenario, a unicycle robot with the platform's
//! limits, pedestrians, a sim clock, collisions, and the sensors (lidar in
//! `lidar.rs`, camera in `camera/`), all deterministic from one seed.

use crate::bodies::{Body, Footprint, StaticBodies, distance_to_person, touching_people};
use crate::people::{Crowd, Person};
use crate::scenario::Scenario;
use convoi_core::camera::CameraModel;
use convoi_core::config::PlatformConfig;
use convoi_core::frames::{Pose2, wrap_angle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// How odometry drifts from the truth. All zero: odometry is exact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdomDrift {
    /// Relative error of the distance travelled (0.02: odometry reads 2 % long).
    pub scale_error: f64,
    /// Constant yaw-rate bias, rad/s.
    pub yaw_bias: f64,
    /// Standard deviation of the relative distance error of each step.
    pub linear_noise: f64,
    /// Standard deviation of the heading error per metre travelled, rad/m.
    pub angular_noise: f64,
}

/// Everything about a run that the scenario and the platform do not fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Seed of every random draw (lidar noise, odometry drift): same seed, same run.
    pub seed: u64,
    /// Lidar beams per scan.
    pub lidar_beams: usize,
    /// Lidar field of view, degrees (centred on the lidar's x axis; 360 = all round).
    pub lidar_fov_deg: f64,
    /// Smallest range the lidar measures, metres (closer: −inf, REP 117).
    pub lidar_range_min: f64,
    /// Largest range, metres (farther: +inf).
    pub lidar_range_max: f64,
    /// Standard deviation of the Gaussian range noise, metres.
    pub lidar_noise_std: f64,
    /// Odometry drift; `None`: odometry is the ground truth.
    pub odom_drift: Option<OdomDrift>,
    /// Longest physics substep, seconds (a longer `step` is split).
    pub max_substep: f64,
}

impl Default for SimOptions {
    /// A VLP-16 flattened to one 720-beam ring, 0.1–30 m, 1 cm noise; exact odometry.
    fn default() -> Self {
        Self {
            seed: 0,
            lidar_beams: 720,
            lidar_fov_deg: 360.0,
            lidar_range_min: 0.1,
            lidar_range_max: 30.0,
            lidar_noise_std: 0.01,
            odom_drift: None,
            max_substep: 0.05,
        }
    }
}

impl SimOptions {
    /// The defaults with another seed.
    pub fn with_seed(seed: u64) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }
}

/// What the wheel encoders and gyro say (nav_msgs/Odometry without covariances).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Odometry {
    /// Pose in the odom frame: the world frame, plus the drift if any.
    pub pose: Pose2,
    /// Linear velocity, m/s (robot frame, x).
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    /// Sim time of the reading, seconds.
    pub stamp: f64,
}

/// A contact ends when the footprint is this far from the body again, metres.
pub const CONTACT_RELEASE: f64 = 0.05;

/// Motion limits of the robot, from the platform's `[robot]`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Limits {
    v_min: f64,
    v_max: f64,
    w_max: f64,
    a_v: f64,
    a_w: f64,
}

/// The simulated world (cloning it forks the run, random streams included).
#[derive(Clone)]
pub struct World {
    pub(crate) scenario: Scenario,
    pub(crate) options: SimOptions,
    limits: Limits,
    /// Radius of the circle around the footprint, metres.
    pub(crate) robot_radius: f64,
    footprint: Footprint,
    pub(crate) statics: StaticBodies,
    pub(crate) camera: CameraModel,
    pub(crate) lidar_mount: Pose2,
    time: f64,
    pose: Pose2,
    v: f64,
    w: f64,
    odom_pose: Pose2,
    odom_v: f64,
    odom_w: f64,
    crowd: Crowd,
    pub(crate) people: Vec<Person>,
    /// What the footprint overlaps at the current pose.
    overlaps: Vec<Body>,
    /// `overlaps` plus what stopped the last move.
    contacts: Vec<Body>,
    collisions: usize,
    pub(crate) lidar_rng: ChaCha8Rng,
    odom_rng: ChaCha8Rng,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("scenario", &self.scenario.name())
            .field("time", &self.time)
            .field("pose", &self.pose)
            .field("v", &self.v)
            .field("w", &self.w)
            .field("collisions", &self.collisions)
            .finish_non_exhaustive()
    }
}

/// Integrates a constant-twist unicycle exactly for `dt`.
pub(crate) fn integrate(p: Pose2, v: f64, w: f64, dt: f64) -> Pose2 {
    let th = p.yaw;
    if w.abs() < 1e-9 {
        Pose2::new(p.x + v * dt * th.cos(), p.y + v * dt * th.sin(), th)
    } else {
        let th2 = th + w * dt;
        Pose2::new(
            p.x + v / w * (th2.sin() - th.sin()),
            p.y - v / w * (th2.cos() - th.cos()),
            wrap_angle(th2),
        )
    }
}

fn approach(current: f64, target: f64, max_change: f64) -> f64 {
    current + (target - current).clamp(-max_change, max_change)
}

impl World {
    /// A world running `scenario` with the robot of `platform` at the scenario's start.
    pub fn new(scenario: Scenario, platform: &PlatformConfig, options: SimOptions) -> World {
        let r = &platform.robot;
        let limits = Limits {
            v_min: r.min_linear_velocity,
            v_max: r.max_linear_velocity,
            w_max: r.max_angular_velocity,
            a_v: r.max_linear_acceleration,
            a_w: r.max_angular_acceleration,
        };
        let robot_radius = r.footprint_circumradius().unwrap_or(0.0).max(r.radius);
        let statics = StaticBodies::new(&scenario);
        let crowd = Crowd::new(&scenario);
        let people = crowd.people(&scenario);
        let start = scenario.start();
        let mut lidar_rng = ChaCha8Rng::seed_from_u64(options.seed);
        lidar_rng.set_stream(1);
        let mut odom_rng = ChaCha8Rng::seed_from_u64(options.seed);
        odom_rng.set_stream(2);
        let l = &platform.lidar;
        World {
            limits,
            robot_radius,
            footprint: Footprint::from_robot(r),
            statics,
            camera: platform.camera.model(),
            lidar_mount: Pose2::new(l.x, l.y, l.yaw_deg.to_radians()),
            time: 0.0,
            pose: start,
            v: 0.0,
            w: 0.0,
            odom_pose: start,
            odom_v: 0.0,
            odom_w: 0.0,
            crowd,
            people,
            overlaps: Vec::new(),
            contacts: Vec::new(),
            collisions: 0,
            lidar_rng,
            odom_rng,
            scenario,
            options,
        }
    }

    /// The sim clock, seconds since the start.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The world as the stand-in VLM may see it: rules, no reference route.
    pub fn rules(&self) -> crate::RulesView<'_> {
        crate::RulesView::of(self)
    }

    /// The scenario this world runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The options it was made with.
    pub fn options(&self) -> &SimOptions {
        &self.options
    }

    /// The camera model the renderer uses (the platform's `[camera]` pinhole model).
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The robot's true pose, world frame.
    pub fn robot_pose(&self) -> Pose2 {
        self.pose
    }

    /// The robot's true velocities (v, w).
    pub fn robot_twist(&self) -> (f64, f64) {
        (self.v, self.w)
    }

    /// Radius of the circle that holds the robot's footprint, metres.
    pub fn robot_radius(&self) -> f64 {
        self.robot_radius
    }

    /// Puts the robot at `pose`, at rest (for tests and tools; odometry jumps with it).
    pub fn set_robot_pose(&mut self, pose: Pose2) {
        self.pose = pose;
        self.odom_pose = pose;
        self.v = 0.0;
        self.w = 0.0;
        self.odom_v = 0.0;
        self.odom_w = 0.0;
        self.overlaps = self.touching_at(pose);
        self.contacts = self.overlaps.clone();
    }

    /// What odometry reports now.
    pub fn odometry(&self) -> Odometry {
        Odometry {
            pose: self.odom_pose,
            v: self.odom_v,
            w: self.odom_w,
            stamp: self.time,
        }
    }

    /// Everyone in the world now: walkers first, then the members of each group.
    pub fn people(&self) -> &[Person] {
        &self.people
    }

    /// How many times the robot's footprint came into contact with a wall, an
    /// obstacle or a person. Each contact counts once, however long it lasts:
    /// it ends when the footprint is [`CONTACT_RELEASE`] away from that body.
    pub fn collisions(&self) -> usize {
        self.collisions
    }

    /// What the footprint is touching (or was stopped by) now.
    pub fn contacts(&self) -> &[Body] {
        &self.contacts
    }

    /// The ground-truth context label of the region under the robot.
    pub fn context(&self) -> Option<&str> {
        self.scenario.context_at(self.pose.x, self.pose.y)
    }

    /// [`Scenario::is_acceptable`], and not inside a walker as they are now.
    pub fn is_acceptable_now(&self, x: f64, y: f64) -> bool {
        self.scenario.is_acceptable(x, y)
            && !self
                .people
                .iter()
                .any(|p| p.group.is_none() && (p.position.0 - x).hypot(p.position.1 - y) < p.radius)
    }

    /// Distance from the robot to the goal, metres.
    pub fn distance_to_goal(&self) -> f64 {
        let g = self.scenario.goal();
        (g.0 - self.pose.x).hypot(g.1 - self.pose.y)
    }

    /// Advances the world by `dt` seconds with the commanded twist (v, w).
    ///
    /// The robot's velocities move towards the command within the platform's
    /// accelerations and are clamped to its velocity limits; the unicycle is
    /// integrated exactly. A move that would bring the footprint into a wall, an
    /// obstacle or a person it is not already touching is not made: the robot
    /// stops there and the contact counts as a collision. Walkers walk (and
    /// wait rather than walk into the robot, unless their scenario says
    /// otherwise); a person coming into contact counts too.
    /// Non-finite commands count as zero; a `dt` that is not positive does nothing.
    pub fn step(&mut self, v: f64, w: f64, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let v = if v.is_finite() { v } else { 0.0 };
        let w = if w.is_finite() { w } else { 0.0 };
        let n = (dt / self.options.max_substep.max(1e-3)).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            self.substep(v, w, h);
        }
    }

    fn substep(&mut self, v_cmd: f64, w_cmd: f64, h: f64) {
        let l = self.limits;
        let v_target = v_cmd.clamp(l.v_min, l.v_max);
        let w_target = w_cmd.clamp(-l.w_max, l.w_max);
        self.v = approach(self.v, v_target, l.a_v * h);
        self.w = approach(self.w, w_target, l.a_w * h);
        let next = integrate(self.pose, self.v, self.w, h);
        // A move into something the robot is not already overlapping is not made.
        let stopped_by: Vec<Body> = self
            .touching_at(next)
            .into_iter()
            .filter(|b| !self.overlaps.contains(b))
            .collect();
        if stopped_by.is_empty() {
            self.pose = next;
            self.update_odometry(h);
        } else {
            self.v = 0.0;
            self.w = 0.0;
            self.odom_v = 0.0;
            self.odom_w = 0.0;
        }
        self.crowd
            .step(self.time, h, (self.pose.x, self.pose.y), self.robot_radius);
        self.people = self.crowd.people(&self.scenario);
        self.time += h;
        self.overlaps = self.touching_at(self.pose);
        let mut now = self.overlaps.clone();
        for b in stopped_by {
            if !now.contains(&b) {
                now.push(b);
            }
        }
        // A contact ends only once the footprint is CONTACT_RELEASE away, so
        // that pressing against something counts once.
        for &b in &self.contacts {
            if !now.contains(&b) && self.distance_to(b) < CONTACT_RELEASE {
                now.push(b);
            }
        }
        self.collisions += now.iter().filter(|b| !self.contacts.contains(b)).count();
        self.contacts = now;
    }

    /// Distance from the footprint to `body` now, metres.
    fn distance_to(&self, body: Body) -> f64 {
        match body {
            Body::Person(i) => self.people.get(i).map_or(f64::INFINITY, |p| {
                distance_to_person(&self.footprint, self.pose, p)
            }),
            b => self.statics.distance_to(&self.footprint, self.pose, b),
        }
    }

    /// Walls, obstacles and people the footprint overlaps at `pose`.
    fn touching_at(&self, pose: Pose2) -> Vec<Body> {
        let mut t = self.statics.touching(&self.footprint, pose, &self.scenario);
        t.extend(touching_people(&self.footprint, pose, &self.people));
        t
    }

    fn update_odometry(&mut self, h: f64) {
        let Some(d) = self.options.odom_drift else {
            self.odom_pose = integrate(self.odom_pose, self.v, self.w, h);
            self.odom_v = self.v;
            self.odom_w = self.w;
            return;
        };
        let ds = self.v * h;
        let mut gauss = |std: f64| {
            Normal::new(0.0, std.max(0.0))
                .map(|n| n.sample(&mut self.odom_rng))
                .unwrap_or(0.0)
        };
        let ds_m = ds * (1.0 + d.scale_error + gauss(d.linear_noise));
        let dth_m = self.w * h + d.yaw_bias * h + gauss(d.angular_noise) * ds.abs();
        self.odom_pose = integrate(self.odom_pose, ds_m / h, dth_m / h, h);
        self.odom_v = ds_m / h;
        self.odom_w = dth_m / h;
    }
}
