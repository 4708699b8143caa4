//! Faults injected on purpose: what goes wrong with a robot's sensors, its
//! goal, its VLM and its CLIP, each over a window of sim time. The simulator
//! applies the sensor and goal faults where a driver would produce them (the
//! messages it publishes); the VLM and CLIP faults are applied by whoever
//! answers queries and classifies images (`convoi-daemon`).
//!
//! A fault is written `KIND[=VALUE]@START[-END]` (seconds of sim time; no END:
//! until the run ends), e.g. `lidar_nan@10-15`, `vlm_slow=30@0-60`,
//! `odom_jump=2@12`, in `--fault` flags and in a scenario's `faults = [...]`.

use std::fmt;
use std::str::FromStr;

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// The lidar publishes nothing.
    LidarDropout,
    /// Every range is NaN.
    LidarNan,
    /// 80 % of the ranges, at random, are NaN (1/3), +inf (1/5) or −inf (4/15).
    LidarStorm,
    /// The last scan before the window is published again and again, with its old stamp.
    LidarFrozen,
    /// Scans arrive in a frame that is not the lidar's.
    LidarWrongFrame,
    /// The scan's header lies about its beams: `angle_increment` is halved
    /// (`angle_min` and `angle_max` kept), so the angles say twice the beams
    /// `ranges` has (issue #21 item 1: 360 ranges under angles of 719).
    LidarAnglesDouble,
    /// The scan's `range_max` is VALUE metres (and `range_min` 0), whatever
    /// the ranges: every return at or beyond it reads as "no return" (issue
    /// #21 item 2, `lidar_range_max=0.01`).
    LidarRangeMax(f64),
    /// The odometry jumps by VALUE metres sideways at START and stays offset.
    OdomJump(f64),
    /// Odometry stamps run VALUE seconds ahead of the clock.
    OdomFuture(f64),
    /// The camera publishes nothing.
    CameraDropout,
    /// Camera frames arrive as truncated JPEGs.
    CameraCorrupt,
    /// The goal becomes (NaN, NaN).
    GoalNan,
    /// The goal moves VALUE metres beyond the scenario's goal, through walls.
    GoalUnreachable(f64),
    /// The VLM answers after VALUE seconds.
    VlmSlow(f64),
    /// The VLM never answers.
    VlmSilent,
    /// Every request fails with HTTP 503 (after the client's retries).
    Vlm5xx,
    /// Every request is refused with HTTP 429 (a rate-limit storm).
    Vlm429,
    /// The VLM answers with numbers that are not on the image.
    VlmOffImage,
    /// The VLM answers with 4 MB of text.
    VlmHuge,
    /// The VLM answers with text that tries to change the instructions.
    VlmHostile,
    /// The VLM answers with no list of numbers at all.
    VlmMalformed,
    /// CLIP fails on every image (its model gone or broken mid-run).
    ClipFail,
}

/// Every kind's name, as written in a fault, and whether it takes a VALUE.
pub const FAULT_KINDS: &[(&str, bool)] = &[
    ("lidar_dropout", false),
    ("lidar_nan", false),
    ("lidar_storm", false),
    ("lidar_frozen", false),
    ("lidar_wrong_frame", false),
    ("lidar_angles_double", false),
    ("lidar_range_max", true),
    ("odom_jump", true),
    ("odom_future", true),
    ("camera_dropout", false),
    ("camera_corrupt", false),
    ("goal_nan", false),
    ("goal_unreachable", true),
    ("vlm_slow", true),
    ("vlm_silent", false),
    ("vlm_5xx", false),
    ("vlm_429", false),
    ("vlm_off_image", false),
    ("vlm_huge", false),
    ("vlm_hostile", false),
    ("vlm_malformed", false),
    ("clip_fail", false),
];

impl FaultKind {
    /// The name it is written with.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::LidarDropout => "lidar_dropout",
            FaultKind::LidarNan => "lidar_nan",
            FaultKind::LidarStorm => "lidar_storm",
            FaultKind::LidarFrozen => "lidar_frozen",
            FaultKind::LidarWrongFrame => "lidar_wrong_frame",
            FaultKind::LidarAnglesDouble => "lidar_angles_double",
            FaultKind::LidarRangeMax(_) => "lidar_range_max",
            FaultKind::OdomJump(_) => "odom_jump",
            FaultKind::OdomFuture(_) => "odom_future",
            FaultKind::CameraDropout => "camera_dropout",
            FaultKind::CameraCorrupt => "camera_corrupt",
            FaultKind::GoalNan => "goal_nan",
            FaultKind::GoalUnreachable(_) => "goal_unreachable",
            FaultKind::VlmSlow(_) => "vlm_slow",
            FaultKind::VlmSilent => "vlm_silent",
            FaultKind::Vlm5xx => "vlm_5xx",
            FaultKind::Vlm429 => "vlm_429",
            FaultKind::VlmOffImage => "vlm_off_image",
            FaultKind::VlmHuge => "vlm_huge",
            FaultKind::VlmHostile => "vlm_hostile",
            FaultKind::VlmMalformed => "vlm_malformed",
            FaultKind::ClipFail => "clip_fail",
        }
    }

    /// Whether the fault is about the VLM's answers.
    pub fn is_vlm(self) -> bool {
        self.name().starts_with("vlm_")
    }

    fn with_value(name: &str, value: Option<f64>) -> Result<Self, String> {
        let takes = FAULT_KINDS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, v)| v)
            .ok_or_else(|| {
                let names: Vec<&str> = FAULT_KINDS.iter().map(|(n, _)| *n).collect();
                format!("unknown fault `{name}`: the kinds are {}", names.join(", "))
            })?;
        let value = match (takes, value) {
            (true, Some(v)) if v.is_finite() && v > 0.0 && v <= 1000.0 => v,
            (true, Some(v)) => {
                return Err(format!(
                    "fault `{name}={v}`: the value must be above 0 and at most 1000"
                ));
            }
            (true, None) => {
                return Err(format!(
                    "fault `{name}` needs a value: `{name}=VALUE@START-END`"
                ));
            }
            (false, Some(_)) => return Err(format!("fault `{name}` takes no value")),
            (false, None) => 0.0,
        };
        Ok(match name {
            "lidar_dropout" => FaultKind::LidarDropout,
            "lidar_nan" => FaultKind::LidarNan,
            "lidar_storm" => FaultKind::LidarStorm,
            "lidar_frozen" => FaultKind::LidarFrozen,
            "lidar_wrong_frame" => FaultKind::LidarWrongFrame,
            "lidar_angles_double" => FaultKind::LidarAnglesDouble,
            "lidar_range_max" => FaultKind::LidarRangeMax(value),
            "odom_jump" => FaultKind::OdomJump(value),
            "odom_future" => FaultKind::OdomFuture(value),
            "camera_dropout" => FaultKind::CameraDropout,
            "camera_corrupt" => FaultKind::CameraCorrupt,
            "goal_nan" => FaultKind::GoalNan,
            "goal_unreachable" => FaultKind::GoalUnreachable(value),
            "vlm_slow" => FaultKind::VlmSlow(value),
            "vlm_silent" => FaultKind::VlmSilent,
            "vlm_5xx" => FaultKind::Vlm5xx,
            "vlm_429" => FaultKind::Vlm429,
            "vlm_off_image" => FaultKind::VlmOffImage,
            "vlm_huge" => FaultKind::VlmHuge,
            "vlm_hostile" => FaultKind::VlmHostile,
            "vlm_malformed" => FaultKind::VlmMalformed,
            _ => FaultKind::ClipFail,
        })
    }
}

/// One fault over a window of sim time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What goes wrong.
    pub kind: FaultKind,
    /// From, seconds of sim time.
    pub start: f64,
    /// Until (exclusive), seconds; infinite: to the end of the run.
    pub end: f64,
}

impl Fault {
    /// Whether it is active at sim time `t`.
    pub fn active_at(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
}

impl FromStr for Fault {
    type Err = String;

    /// `KIND[=VALUE]@START[-END]`.
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        let (head, window) = s.split_once('@').ok_or_else(|| {
            format!("fault `{s}`: write KIND[=VALUE]@START[-END], e.g. lidar_nan@10-15")
        })?;
        let (name, value) = match head.split_once('=') {
            Some((n, v)) => {
                let v: f64 = v
                    .trim()
                    .parse()
                    .map_err(|_| format!("fault `{s}`: `{v}` is not a number"))?;
                (n.trim(), Some(v))
            }
            None => (head.trim(), None),
        };
        let kind = FaultKind::with_value(name, value)?;
        let number = |t: &str| -> Result<f64, String> {
            let v: f64 = t
                .trim()
                .parse()
                .map_err(|_| format!("fault `{s}`: `{t}` is not a number of seconds"))?;
            if v.is_finite() && (0.0..=86_400.0).contains(&v) {
                Ok(v)
            } else {
                Err(format!(
                    "fault `{s}`: {v} s is out of range: allowed 0 to 86400 s"
                ))
            }
        };
        let (start, end) = match window.split_once('-') {
            Some((a, b)) => (number(a)?, number(b)?),
            None => (number(window)?, f64::INFINITY),
        };
        if end <= start {
            return Err(format!(
                "fault `{s}`: it ends ({end} s) before it starts ({start} s)"
            ));
        }
        Ok(Fault { kind, start, end })
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.kind.name())?;
        match self.kind {
            FaultKind::OdomJump(v)
            | FaultKind::LidarRangeMax(v)
            | FaultKind::OdomFuture(v)
            | FaultKind::GoalUnreachable(v)
            | FaultKind::VlmSlow(v) => write!(f, "={v}")?,
            _ => {}
        }
        write!(f, "@{}", self.start)?;
        if self.end.is_finite() {
            write!(f, "-{}", self.end)?;
        }
        Ok(())
    }
}

/// The faults of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultPlan {
    faults: Vec<Fault>,
}

impl FaultPlan {
    /// A plan of `faults`.
    pub fn new(faults: Vec<Fault>) -> Self {
        Self { faults }
    }

    /// Whether it has no fault.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// The faults.
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// The first fault active at `t` that `pick` accepts, as its kind.
    pub fn active<T>(&self, t: f64, pick: impl Fn(FaultKind) -> Option<T>) -> Option<T> {
        self.faults
            .iter()
            .filter(|f| f.active_at(t))
            .find_map(|f| pick(f.kind))
    }

    /// Whether a fault of exactly `kind` (values ignored) is active at `t`.
    pub fn is_active(&self, t: f64, kind: FaultKind) -> bool {
        self.active(t, |k| {
            (std::mem::discriminant(&k) == std::mem::discriminant(&kind)).then_some(())
        })
        .is_some()
    }

    /// The faults active at `t`, by name (for a status line).
    pub fn names_at(&self, t: f64) -> Vec<&'static str> {
        self.faults
            .iter()
            .filter(|f| f.active_at(t))
            .map(|f| f.kind.name())
            .collect()
    }

    /// The sideways odometry offset at `t`, metres (the sum of the jumps begun by then).
    pub fn odom_offset(&self, t: f64) -> f64 {
        self.faults
            .iter()
            .filter_map(|f| match f.kind {
                FaultKind::OdomJump(d) if t >= f.start => Some(d),
                _ => None,
            })
            .sum()
    }

    /// The latest window end of all finite faults (when every fault has cleared).
    pub fn clears_at(&self) -> Option<f64> {
        self.faults
            .iter()
            .map(|f| f.end)
            .filter(|e| e.is_finite())
            .reduce(f64::max)
    }
}

/// Applies the NaN, storm and header-lie faults active at `t` to a scan about
/// to be published; `false` when nothing is to be published (a dropout). A
/// frozen lidar is the caller's: it republishes the scan and stamp it froze on.
pub fn corrupt_scan(
    plan: &FaultPlan,
    t: f64,
    scan: &mut convoi_core::scan::LaserScan,
    rng_state: &mut u64,
) -> bool {
    if plan.is_active(t, FaultKind::LidarDropout) {
        return false;
    }
    if plan.is_active(t, FaultKind::LidarNan) {
        scan.ranges.fill(f32::NAN);
    } else if plan.is_active(t, FaultKind::LidarStorm) {
        for r in scan.ranges.iter_mut() {
            // xorshift64: deterministic from the run's seed.
            *rng_state ^= *rng_state << 13;
            *rng_state ^= *rng_state >> 7;
            *rng_state ^= *rng_state << 17;
            match *rng_state % 15 {
                0..=4 => *r = f32::NAN,
                5..=7 => *r = f32::INFINITY,
                8..=11 => *r = f32::NEG_INFINITY,
                _ => {}
            }
        }
    }
    if plan.is_active(t, FaultKind::LidarAnglesDouble) {
        scan.angle_increment *= 0.5;
    }
    if let Some(max) = plan.active(t, |k| match k {
        FaultKind::LidarRangeMax(v) => Some(v),
        _ => None,
    }) {
        scan.range_min = 0.0;
        scan.range_max = max as f32;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_and_print_back() {
        for text in [
            "lidar_nan@10-15",
            "vlm_slow=30@0-60",
            "odom_jump=2@12",
            "clip_fail@5",
        ] {
            let f: Fault = text.parse().unwrap();
            assert_eq!(f.to_string(), text);
        }
        let f: Fault = "vlm_slow=30@0-60".parse().unwrap();
        assert_eq!(f.kind, FaultKind::VlmSlow(30.0));
        assert!(f.active_at(0.0) && f.active_at(59.9) && !f.active_at(60.0));
        for (bad, says) in [
            ("lidar_nan", "KIND[=VALUE]@START[-END]"),
            ("lidar_melt@1", "unknown fault `lidar_melt`"),
            ("vlm_slow@1", "needs a value"),
            ("lidar_nan=3@1", "takes no value"),
            ("lidar_nan@5-2", "ends (2 s) before it starts (5 s)"),
            ("lidar_nan@nan", "NaN s is out of range"),
            ("lidar_nan@soon", "not a number of seconds"),
            ("vlm_slow=-1@1", "above 0"),
        ] {
            let e = bad.parse::<Fault>().unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn the_plan_answers_by_time() {
        let plan = FaultPlan::new(vec![
            "lidar_nan@10-15".parse().unwrap(),
            "odom_jump=2@12".parse().unwrap(),
            "odom_jump=0.5@20-21".parse().unwrap(),
        ]);
        assert!(plan.is_active(10.0, FaultKind::LidarNan));
        assert!(!plan.is_active(15.0, FaultKind::LidarNan));
        assert_eq!(plan.odom_offset(11.0), 0.0);
        assert_eq!(plan.odom_offset(13.0), 2.0);
        assert_eq!(plan.odom_offset(30.0), 2.5, "a jump stays");
        assert_eq!(plan.clears_at(), Some(21.0));
        assert_eq!(plan.names_at(12.5), vec!["lidar_nan", "odom_jump"]);
    }

    #[test]
    fn storms_and_dropouts_touch_the_scan() {
        let plan = FaultPlan::new(vec![
            "lidar_storm@0-1".parse().unwrap(),
            "lidar_dropout@1-2".parse().unwrap(),
        ]);
        let mut scan = convoi_core::scan::LaserScan {
            angle_min: 0.0,
            angle_max: 0.0,
            angle_increment: 0.01,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![2.0; 1000],
            intensities: vec![],
        };
        let mut rng = 42;
        assert!(corrupt_scan(&plan, 0.5, &mut scan, &mut rng));
        let spoilt = scan.ranges.iter().filter(|r| !r.is_finite()).count();
        assert!((700..900).contains(&spoilt), "{spoilt}");
        assert!(!corrupt_scan(&plan, 1.5, &mut scan, &mut rng));
        assert!(corrupt_scan(&plan, 2.5, &mut scan, &mut rng));
    }

    #[test]
    fn every_fault_kind_is_in_the_faults_table() {
        let doc = include_str!("../../../docs/faults.md");
        for (name, _) in FAULT_KINDS {
            assert!(
                doc.contains(&format!("| `{name}")) || doc.contains(&format!(", `{name}`")),
                "docs/faults.md has no row for `{name}`"
            );
        }
    }

    #[test]
    fn header_lies_keep_the_ranges_and_change_the_header() {
        let plan = FaultPlan::new(vec![
            "lidar_angles_double@0-1".parse().unwrap(),
            "lidar_range_max=0.01@1-2".parse().unwrap(),
        ]);
        let inc = std::f32::consts::TAU / 360.0;
        let good = convoi_core::scan::LaserScan {
            angle_min: -std::f32::consts::PI,
            angle_max: -std::f32::consts::PI + inc * 359.0,
            angle_increment: inc,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![2.0; 360],
            intensities: vec![],
        };
        let mut rng = 1;
        let mut lie = good.clone();
        assert!(corrupt_scan(&plan, 0.5, &mut lie, &mut rng));
        assert_eq!(lie.ranges, good.ranges);
        assert_eq!(lie.angle_increment, inc / 2.0);
        assert_eq!(lie.implied_beams(), Some(719));
        let mut lie = good.clone();
        assert!(corrupt_scan(&plan, 1.5, &mut lie, &mut rng));
        assert_eq!((lie.range_min, lie.range_max), (0.0, 0.01));
        assert_eq!(lie.ranges, good.ranges);
        let f: Fault = "lidar_range_max=0.01@1-2".parse().unwrap();
        assert_eq!(f.to_string(), "lidar_range_max=0.01@1-2");
    }
}
