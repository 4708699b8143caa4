//! `convoi sim serve`'s `map` frame: the map → odom transform a localiser
//! (AMCL, a SLAM node) publishes on `/tf`, from `--map-offset X,Y,YAW`, and
//! its jumps (`--map-jump DX,DY,DYAW@T`), as a localisation correction
//! makes them. The world does not move: only map → odom changes, so a goal
//! fixed in `map` moves in `odom`.

use convoi_core::frames::{Pose2, wrap_angle};
use convoi_core::time::Stamp;
use convoi_ros::convert;
use convoi_ros::msgs::{self, TfMessage, TransformStamped};
use std::fmt;
use std::str::FromStr;

/// The map frame (REP 105).
pub const MAP_FRAME: &str = "map";

/// Largest |x| or |y| of an offset or a jump, metres.
const MAX_METRES: f64 = 10_000.0;

/// `X,Y,YAW` (metres, radians): three finite numbers, x and y within ±10 km;
/// `form` is how the flag writes them, for the error.
fn pose_of(text: &str, what: &str, form: &str) -> Result<Pose2, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, yaw] = parts[..] else {
        return Err(format!("{what} `{text}`: write {form}, e.g. 1.5,-2,0.3"));
    };
    let number = |t: &str| -> Result<f64, String> {
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{what} `{text}`: `{t}` is not a finite number"))
    };
    let (x, y, yaw) = (number(x)?, number(y)?, number(yaw)?);
    if x.abs() > MAX_METRES || y.abs() > MAX_METRES {
        return Err(format!(
            "{what} `{text}`: x and y must be within ±{MAX_METRES} m"
        ));
    }
    Ok(Pose2::new(x, y, yaw))
}

/// Where odom sits in map at the start (`--map-offset X,Y,YAW`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapOffset(pub Pose2);

impl FromStr for MapOffset {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        pose_of(s, "--map-offset", "X,Y,YAW (metres, radians)").map(Self)
    }
}

/// A localisation correction: map → odom jumps by `by` (added to its x, y
/// and yaw) at sim time `at` and stays so (`--map-jump DX,DY,DYAW@T`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapJump {
    /// Added to map → odom's x, y (metres) and yaw (radians).
    pub by: Pose2,
    /// Sim seconds.
    pub at: f64,
}

impl FromStr for MapJump {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (by, at) = s.split_once('@').ok_or_else(|| {
            format!("--map-jump `{s}`: write DX,DY,DYAW@T (metres, radians, sim seconds)")
        })?;
        let by = pose_of(
            by,
            "--map-jump",
            "DX,DY,DYAW@T (metres, radians, sim seconds)",
        )?;
        let at = at
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|t| t.is_finite() && (0.0..=86_400.0).contains(t))
            .ok_or_else(|| format!("--map-jump `{s}`: `{at}` is not a time in 0 to 86400 s"))?;
        Ok(Self { by, at })
    }
}

impl fmt::Display for MapJump {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = self.by;
        write!(f, "map_jump={},{},{}@{}", b.x, b.y, b.yaw, self.at)
    }
}

/// map → odom over a run: the offset, and each jump from its time on.
#[derive(Debug, Clone, PartialEq)]
pub struct MapToOdom {
    offset: Pose2,
    jumps: Vec<MapJump>,
}

impl MapToOdom {
    /// Starting at `offset`, jumping by `jumps`.
    pub fn new(offset: Pose2, jumps: Vec<MapJump>) -> Self {
        Self { offset, jumps }
    }

    /// The jumps.
    pub fn jumps(&self) -> &[MapJump] {
        &self.jumps
    }

    /// map → odom at sim time `t` (the pose of odom in map).
    pub fn at(&self, t: f64) -> Pose2 {
        let mut p = self.offset;
        for j in self.jumps.iter().filter(|j| t >= j.at) {
            p = Pose2::new(p.x + j.by.x, p.y + j.by.y, wrap_angle(p.yaw + j.by.yaw));
        }
        p
    }

    /// The `/tf` message of map → `odom_frame` at sim time `t`, stamped `stamp`.
    pub fn tf(&self, t: f64, stamp: Stamp, odom_frame: &str) -> TfMessage {
        let p = self.at(t);
        TfMessage {
            transforms: vec![TransformStamped {
                header: convert::header(stamp, MAP_FRAME),
                child_frame_id: odom_frame.to_string(),
                transform: msgs::Transform {
                    translation: msgs::Vector3 {
                        x: p.x,
                        y: p.y,
                        z: 0.0,
                    },
                    rotation: convert::pose3(p).orientation,
                },
            }],
        }
    }

    /// `goal` (a goal in the odom frame) as the same place in the world
    /// given in `map` at sim time `t`.
    pub fn goal_in_map(&self, t: f64, mut goal: msgs::PoseStamped) -> msgs::PoseStamped {
        let pos = goal.pose.position;
        let yaw = convoi_core::frames::yaw_from_quaternion(
            goal.pose.orientation.x,
            goal.pose.orientation.y,
            goal.pose.orientation.z,
            goal.pose.orientation.w,
        )
        .unwrap_or(0.0);
        let in_map = self.at(t).compose(Pose2::new(pos.x, pos.y, yaw));
        goal.pose = convert::pose3(in_map);
        goal.header.frame_id = MAP_FRAME.to_string();
        goal
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_and_jumps_parse_and_say_what_is_wrong() {
        let o: MapOffset = "1.5, -2, 0.25".parse().unwrap();
        assert_eq!(o.0, Pose2::new(1.5, -2.0, 0.25));
        let j: MapJump = "0.5,0,-0.1@12".parse().unwrap();
        assert_eq!(j.by, Pose2::new(0.5, 0.0, -0.1));
        assert_eq!(j.at, 12.0);
        assert_eq!(j.to_string(), "map_jump=0.5,0,-0.1@12");
        for bad in ["1,2", "1,2,3,4", "a,0,0", "nan,0,0", "1e9,0,0"] {
            let err = bad.parse::<MapOffset>().unwrap_err();
            assert!(err.starts_with("--map-offset `"), "{err}");
        }
        for bad in ["1,0,0", "1,0,0@-1", "1,0,0@x", "1,0@3"] {
            assert!(bad.parse::<MapJump>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_jump_moves_map_to_odom_from_its_time_and_a_goal_stays_in_the_world() {
        let m = MapToOdom::new(
            Pose2::new(2.0, 1.0, std::f64::consts::FRAC_PI_2),
            vec!["0.5,-0.5,0.1@10".parse().unwrap()],
        );
        assert_eq!(
            m.at(9.98),
            Pose2::new(2.0, 1.0, std::f64::consts::FRAC_PI_2)
        );
        let after = m.at(10.0);
        assert!((after.x - 2.5).abs() < 1e-12 && (after.y - 0.5).abs() < 1e-12);
        assert!((after.yaw - (std::f64::consts::FRAC_PI_2 + 0.1)).abs() < 1e-12);
        // A goal at (1, 0) in odom is at (2, 2) in map (odom turned by 90°).
        let goal = msgs::PoseStamped {
            header: convert::header(Stamp(0), "odom"),
            pose: convert::pose3(Pose2::new(1.0, 0.0, 0.0)),
        };
        let g = m.goal_in_map(0.0, goal);
        assert_eq!(g.header.frame_id, "map");
        assert!((g.pose.position.x - 2.0).abs() < 1e-12);
        assert!((g.pose.position.y - 2.0).abs() < 1e-12);
        let tf = m.tf(10.0, Stamp(10_000_000_000), "odom");
        let t = &tf.transforms[0];
        assert_eq!(
            (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
            ("map", "odom")
        );
        assert_eq!(t.header.stamp.sec, 10);
        assert!((t.transform.translation.x - 2.5).abs() < 1e-12);
    }
}
