//! The planar laser scan, with the field names and types of
//! `sensor_msgs/msg/LaserScan`, and the meaning of its special range values
//! as ROS defines them (REP 117).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A planar laser scan in the lidar's own frame (x forward, y left), as in
/// `sensor_msgs/msg/LaserScan` without the header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle of the last beam, radians. Beams are placed by `angle_increment`;
    /// `ranges` must have as many beams as `angle_min`, `angle_max` and
    /// `angle_increment` imply (see [`LaserScan::implied_beams`]). In JSON it
    /// may be left out (it reads as 0): `convoi mark --scan` then takes it
    /// from `ranges` ([`LaserScan::fill_angle_max`]); a ROS message always has it.
    #[serde(default)]
    pub angle_max: f32,
    /// Angle between beams, radians (negative for clockwise scanners).
    pub angle_increment: f32,
    /// Time between beams, seconds.
    #[serde(default)]
    pub time_increment: f32,
    /// Time between scans, seconds.
    #[serde(default)]
    pub scan_time: f32,
    /// Smallest valid range, metres.
    pub range_min: f32,
    /// Largest valid range, metres.
    pub range_max: f32,
    /// One range per beam, metres; NaN, ±inf and out-of-range values have REP 117 meanings.
    /// In JSON, `null` and the strings `"nan"`, `"inf"`, `"-inf"` stand for the
    /// values JSON cannot spell.
    #[serde(deserialize_with = "lenient_floats", serialize_with = "spelled_floats")]
    pub ranges: Vec<f32>,
    /// Intensities (device-specific units), may be empty.
    #[serde(default)]
    pub intensities: Vec<f32>,
}

/// Writes non-finite ranges as `"nan"`, `"inf"`, `"-inf"` so JSON keeps their meaning.
fn spelled_floats<S: serde::Serializer>(values: &[f32], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(values.len()))?;
    for &v in values {
        if v.is_finite() {
            seq.serialize_element(&v)?;
        } else if v.is_nan() {
            seq.serialize_element("nan")?;
        } else if v > 0.0 {
            seq.serialize_element("inf")?;
        } else {
            seq.serialize_element("-inf")?;
        }
    }
    seq.end()
}

/// A float, or `null` / `"nan"` / `"inf"` / `"-inf"` (any case) for the values JSON lacks.
fn lenient_floats<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f32>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Value {
        Number(f64),
        Text(String),
        Null(()),
    }
    let values: Vec<Option<Value>> = Vec::deserialize(d)?;
    values
        .into_iter()
        .enumerate()
        .map(|(i, v)| match v {
            None | Some(Value::Null(())) => Ok(f32::NAN),
            Some(Value::Number(x)) => Ok(x as f32),
            Some(Value::Text(t)) => match t.trim().to_ascii_lowercase().as_str() {
                "nan" => Ok(f32::NAN),
                "inf" | "+inf" | "infinity" | "+infinity" => Ok(f32::INFINITY),
                "-inf" | "-infinity" => Ok(f32::NEG_INFINITY),
                other => Err(serde::de::Error::custom(format!(
                    "ranges[{i}] = {:?}: expected a number, null, \"nan\", \"inf\" or \"-inf\"",
                    crate::quoted::cut(other)
                ))),
            },
        })
        .collect()
}

/// Makes the JSON that Python's `json.dumps` writes for NaN and ±infinity
/// (the bare words `NaN`, `Infinity`, `-Infinity`) standard, by quoting them.
pub fn quote_non_finite_json(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        if c == '"' {
            in_string = true;
        }
        let word = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|w| rest.starts_with(w));
        match word {
            Some(w) => {
                out.push('"');
                out.push_str(w);
                out.push('"');
                rest = &rest[w.len()..];
            }
            None => {
                out.push(c);
                rest = &rest[c.len_utf8()..];
            }
        }
    }
    out
}

/// What one range value says, following REP 117 and `laser_geometry`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// An obstacle at this range (metres), `range_min <= r < range_max`.
    Hit(f32),
    /// Nothing within range: `+inf`, or a finite value at or beyond `range_max`
    /// (drivers report `range_max` for "no return"; `laser_geometry` cuts there too).
    NoReturn,
    /// Something closer than the sensor can measure: `-inf`.
    TooClose,
    /// No information: NaN, or a finite value below `range_min`.
    Invalid,
}

/// Classifies one range value against the scan's limits.
pub fn classify(r: f32, range_min: f32, range_max: f32) -> Reading {
    if r.is_nan() {
        Reading::Invalid
    } else if r == f32::INFINITY {
        Reading::NoReturn
    } else if r == f32::NEG_INFINITY {
        Reading::TooClose
    } else if r < range_min {
        Reading::Invalid
    } else if r >= range_max {
        Reading::NoReturn
    } else {
        Reading::Hit(r)
    }
}

/// Largest number of beams accepted in one scan.
pub const MAX_BEAMS: usize = 1 << 17;

/// Beams by which `ranges` may differ from the count its angles imply
/// (drivers that round `angle_max` differently).
pub const BEAM_COUNT_SLACK: usize = 1;

/// Largest share of beams without information (NaN, below `range_min`, −inf,
/// or the one beam of [`BEAM_COUNT_SLACK`] missing from `ranges`) a usable
/// scan may have. A scan with more is no scan: it cannot tell free space from
/// a blind sensor. (−inf, "too close to measure", counts here: a lidar whose
/// beams mostly read −inf is covered or blinded.)
pub const MAX_INVALID_SHARE: f64 = 0.5;

fn implied_text(implied: Option<usize>) -> String {
    match implied {
        Some(n) => {
            format!("{n} (round((angle_max - angle_min) / angle_increment) + 1, one beam of slack)")
        }
        None => "no beam count (angle_max not on angle_increment's side of angle_min, or too far)"
            .into(),
    }
}

/// A scan whose header fields or readings make it unusable.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ScanError {
    /// `angle_min` is not finite.
    #[error("LaserScan.angle_min = {0}: must be finite")]
    AngleMin(f32),
    /// `angle_increment` is zero or not finite.
    #[error("LaserScan.angle_increment = {0}: must be finite and non-zero")]
    AngleIncrement(f32),
    /// `range_min` is negative or not finite.
    #[error("LaserScan.range_min = {0}: must be finite and >= 0")]
    RangeMin(f32),
    /// `range_max` is not finite or not above `range_min`.
    #[error("LaserScan.range_max = {max}: must be finite and > range_min = {min}")]
    RangeMax {
        /// The offending `range_max`.
        max: f32,
        /// The scan's `range_min`.
        min: f32,
    },
    /// Too many beams.
    #[error("LaserScan.ranges has {0} beams: at most {MAX_BEAMS} are accepted")]
    TooManyBeams(usize),
    /// `ranges` is empty.
    #[error("LaserScan.ranges is empty: no scan")]
    NoReadings,
    /// `ranges` does not have the beam count the angles imply (more than
    /// [`BEAM_COUNT_SLACK`] off, or the angles imply no count at all): its
    /// beams would be placed at angles the scan does not mean.
    #[error(
        "LaserScan.ranges has {present} beams, but angle_min = {angle_min}, angle_max = {angle_max}, \
         angle_increment = {angle_increment} imply {}: a scan whose ranges do not match its angles \
         places its obstacles where they are not",
        implied_text(*.implied)
    )]
    BeamCount {
        /// Beams `ranges` has.
        present: usize,
        /// `round((angle_max − angle_min) / angle_increment) + 1`, when that is a count.
        implied: Option<usize>,
        /// The scan's `angle_min`.
        angle_min: f32,
        /// The scan's `angle_max`.
        angle_max: f32,
        /// The scan's `angle_increment`.
        angle_increment: f32,
    },
    /// `range_max` is below the range the planner needs to stop before an
    /// obstacle it sees ([`crate::planner::PlannerParams::stopping_range`]).
    #[error(
        "LaserScan.range_max = {range_max} m: below the {needed:.3} m this robot needs to stop \
         (radius + stopping distance at max_linear_velocity + one control period's travel); \
         every farther obstacle would read as no return"
    )]
    RangeMaxTooShort {
        /// The scan's `range_max`.
        range_max: f32,
        /// The range needed, metres.
        needed: f64,
    },
    /// More than [`MAX_INVALID_SHARE`] of the beams carry no information.
    #[error(
        "LaserScan has {invalid} of {beams} beams without information (NaN, -inf, below range_min; \
         {missing} of them missing: the angles imply {beams}, ranges has {present}); \
         more than half invalid counts as no scan"
    )]
    MostlyInvalid {
        /// Beams that are NaN, −inf, below `range_min`, or missing.
        invalid: usize,
        /// Of those, beams the angles imply but `ranges` lacks.
        missing: usize,
        /// Beams the scan should have (the larger of `ranges.len()` and what the angles imply).
        beams: usize,
        /// Beams `ranges` has.
        present: usize,
    },
}

impl LaserScan {
    /// Checks the header fields; range values themselves are never an error.
    pub fn validate(&self) -> Result<(), ScanError> {
        if !self.angle_min.is_finite() {
            return Err(ScanError::AngleMin(self.angle_min));
        }
        if !self.angle_increment.is_finite() || self.angle_increment == 0.0 {
            return Err(ScanError::AngleIncrement(self.angle_increment));
        }
        if !self.range_min.is_finite() || self.range_min < 0.0 {
            return Err(ScanError::RangeMin(self.range_min));
        }
        if !self.range_max.is_finite() || self.range_max <= self.range_min {
            return Err(ScanError::RangeMax {
                max: self.range_max,
                min: self.range_min,
            });
        }
        if self.ranges.len() > MAX_BEAMS {
            return Err(ScanError::TooManyBeams(self.ranges.len()));
        }
        Ok(())
    }

    /// How many beams `angle_min`, `angle_max` and `angle_increment` imply,
    /// `round((angle_max − angle_min) / angle_increment) + 1`, when that is a
    /// count (`angle_max` on the increment's side of `angle_min`, fewer than
    /// [`MAX_BEAMS`]); `None` otherwise. A scan whose `ranges` is not this
    /// long (within [`BEAM_COUNT_SLACK`]) is refused ([`Self::check_beam_count`]).
    pub fn implied_beams(&self) -> Option<usize> {
        let span = (self.angle_max as f64 - self.angle_min as f64) / self.angle_increment as f64;
        (span.is_finite() && span >= 0.0 && span < MAX_BEAMS as f64)
            .then(|| span.round() as usize + 1)
    }

    /// Sets `angle_max` to the angle of the last beam of `ranges`, for a
    /// scan read from a file that left it out.
    pub fn fill_angle_max(&mut self) {
        self.angle_max = self.beam_angle(self.ranges.len().saturating_sub(1));
    }

    /// Checks that `ranges` has the beam count the angles imply, within
    /// [`BEAM_COUNT_SLACK`] (an empty `ranges` is [`ScanError::NoReadings`]).
    pub fn check_beam_count(&self) -> Result<(), ScanError> {
        let present = self.ranges.len();
        let implied = self.implied_beams();
        match implied {
            _ if present == 0 => Ok(()),
            Some(n) if n.abs_diff(present) <= BEAM_COUNT_SLACK => Ok(()),
            _ => Err(ScanError::BeamCount {
                present,
                implied,
                angle_min: self.angle_min,
                angle_max: self.angle_max,
                angle_increment: self.angle_increment,
            }),
        }
    }

    /// Beams the angles imply but `ranges` lacks.
    pub fn missing_beams(&self) -> usize {
        self.implied_beams()
            .map_or(0, |n| n.saturating_sub(self.ranges.len()))
    }

    /// Checks the readings: a scan with no ranges, with a beam count its
    /// angles do not imply ([`Self::check_beam_count`]), or with more than
    /// [`MAX_INVALID_SHARE`] of its beams invalid or missing, is no scan.
    pub fn check_readings(&self) -> Result<(), ScanError> {
        if self.ranges.is_empty() {
            return Err(ScanError::NoReadings);
        }
        self.check_beam_count()?;
        let missing = self.missing_beams();
        let present = self.ranges.len();
        let invalid = missing
            + self
                .ranges
                .iter()
                .filter(|&&r| {
                    matches!(
                        classify(r, self.range_min, self.range_max),
                        Reading::Invalid | Reading::TooClose
                    )
                })
                .count();
        let beams = present + missing;
        if invalid as f64 > MAX_INVALID_SHARE * beams as f64 {
            return Err(ScanError::MostlyInvalid {
                invalid,
                missing,
                beams,
                present,
            });
        }
        Ok(())
    }

    /// Angle of beam `i` in the lidar frame, radians.
    pub fn beam_angle(&self, i: usize) -> f32 {
        self.angle_min + self.angle_increment * i as f32
    }

    /// Iterates `(angle, reading)` over all beams.
    pub fn readings(&self) -> impl Iterator<Item = (f32, Reading)> + '_ {
        self.ranges.iter().enumerate().map(move |(i, &r)| {
            (
                self.beam_angle(i),
                classify(r, self.range_min, self.range_max),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_values_follow_rep_117() {
        assert_eq!(classify(f32::NAN, 0.1, 10.0), Reading::Invalid);
        assert_eq!(classify(f32::INFINITY, 0.1, 10.0), Reading::NoReturn);
        assert_eq!(classify(f32::NEG_INFINITY, 0.1, 10.0), Reading::TooClose);
        assert_eq!(classify(0.05, 0.1, 10.0), Reading::Invalid);
        assert_eq!(classify(10.0, 0.1, 10.0), Reading::NoReturn);
        assert_eq!(classify(12.0, 0.1, 10.0), Reading::NoReturn);
        assert_eq!(classify(0.1, 0.1, 10.0), Reading::Hit(0.1));
        assert_eq!(classify(3.0, 0.1, 10.0), Reading::Hit(3.0));
    }

    #[test]
    fn json_spells_the_special_values() {
        let text = r#"{"angle_min": -1.0, "angle_increment": 0.5, "range_min": 0.1, "range_max": 10,
                      "ranges": [1.5, null, "inf", "-INF", "nan", NaN, Infinity, -Infinity]}"#;
        let scan: LaserScan = serde_json::from_str(&quote_non_finite_json(text)).unwrap();
        let r = &scan.ranges;
        assert_eq!(r[0], 1.5);
        assert!(r[1].is_nan() && r[4].is_nan() && r[5].is_nan());
        assert_eq!(
            (r[2], r[3], r[6], r[7]),
            (
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::INFINITY,
                f32::NEG_INFINITY
            )
        );
        // Serialising keeps the special values.
        let back: LaserScan = serde_json::from_str(&serde_json::to_string(&scan).unwrap()).unwrap();
        assert_eq!(back.ranges[2], f32::INFINITY);
        assert_eq!(back.ranges[3], f32::NEG_INFINITY);
        assert!(back.ranges[1].is_nan());
        // Inside strings the words stay as they are.
        assert_eq!(
            quote_non_finite_json(r#"{"a": "NaN \" Infinity"}"#),
            r#"{"a": "NaN \" Infinity"}"#
        );
        let bad = r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0, "range_max": 1, "ranges": ["far"]}"#;
        let err = serde_json::from_str::<LaserScan>(bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("ranges[0]"), "{err}");
        // A long string is quoted cut, with its length (issue #21 item 11).
        let long = format!(
            r#"{{"angle_min": 0, "angle_increment": 0.1, "range_min": 0, "range_max": 1, "ranges": ["{}"]}}"#,
            "far".repeat(30_000)
        );
        let err = serde_json::from_str::<LaserScan>(&long)
            .unwrap_err()
            .to_string();
        assert!(
            err.len() < 400 && err.contains("(90000 bytes in all)"),
            "{err}"
        );
    }

    #[test]
    fn bad_headers_name_the_field() {
        let good = LaserScan {
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 0.5,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0; 5],
            intensities: vec![],
        };
        assert!(good.validate().is_ok());
        let mut s = good.clone();
        s.angle_increment = 0.0;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("angle_increment")
        );
        let mut s = good.clone();
        s.range_max = 0.05;
        assert!(s.validate().unwrap_err().to_string().contains("range_max"));
        let mut s = good.clone();
        s.angle_min = f32::NAN;
        assert!(s.validate().unwrap_err().to_string().contains("angle_min"));
        let mut s = good;
        s.range_min = -1.0;
        assert!(s.validate().unwrap_err().to_string().contains("range_min"));
    }
}
