//! Recorded planning steps: what [`Planner::plan`](super::Planner::plan) was
//! given and what it decided, in a compact binary form.
//!
//! `convoi eval --record-plan-inputs FILE` writes them (every Nth planning
//! step of every run); `convoi-core/tests/dwa_equality.rs` reads
//! `tests/data/plan_inputs.bin` and checks that the optimised planner decides
//! exactly as the reference one did (docs/planner.md, "Recorded planning
//! inputs"). Only bytes here: the caller reads and writes the file.
//!
//! The grid is stored as its obstacle cells; inflation and the distance
//! field are computed from them alone ([`GridBuilder::build_from_points`]),
//! so the map rebuilt from a record is the one the planner saw. Every float
//! is stored as its bits.
//!
//! Layout (little-endian): the magic `CVPLAN01`; a count and the distinct
//! setups (planner parameters and grid shape); a count and the records,
//! each its setup's index, the speed cap, velocity, goal, reference path,
//! the sorted obstacle cell indices as LEB128 deltas, and the outcome.

use super::{
    Command, NoAdmissiblePolicy, PlanInput, PlanOutcome, PlanReport, PlannerParams, VelocityLimits,
    Weights,
};
use crate::frames::Pose2;
use crate::grid::{GridBuilder, GridOptions, LocalMap};
use thiserror::Error;

const MAGIC: &[u8; 8] = b"CVPLAN01";

/// Why bytes could not be read as recorded planning steps.
#[derive(Debug, Error, PartialEq)]
pub enum PlanRecordError {
    /// The bytes do not start with the format's magic.
    #[error("not a planning-input file (no CVPLAN01 magic)")]
    BadMagic,
    /// The bytes end inside a value.
    #[error("truncated at byte {at}")]
    Truncated {
        /// Where the missing value began.
        at: usize,
    },
    /// A value is out of its range.
    #[error("invalid {what} at byte {at}")]
    Invalid {
        /// Which value.
        what: &'static str,
        /// Where it ends.
        at: usize,
    },
}

/// The planner parameters and the grid shape of a group of records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanSetup {
    /// The planner's parameters.
    pub params: PlannerParams,
    /// Cells per side of the grid.
    pub n: usize,
    /// Cell edge, metres.
    pub resolution: f64,
    /// The inflation radius, metres.
    pub inflation_radius: f64,
}

impl PlanSetup {
    /// A grid builder of this shape, to rebuild each record's map with
    /// ([`PlanRecord::rebuild_map`]).
    pub fn grid_builder(&self) -> GridBuilder {
        GridBuilder::new(GridOptions {
            n: self.n,
            resolution: self.resolution,
            inflation_radius: self.inflation_radius,
            lidar_extrinsic: Pose2::default(),
            too_close_is_obstacle: false,
            min_range_max: 0.0,
        })
    }
}

/// One planning step: its inputs and what the planner decided then.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRecord {
    /// Index into [`PlanRecords::setups`].
    pub setup: usize,
    /// The speed cap in force ([`Planner::set_speed_cap`](super::Planner::set_speed_cap)).
    pub speed_cap: Option<f64>,
    /// [`PlanInput::velocity`].
    pub velocity: (f64, f64),
    /// [`PlanInput::goal`].
    pub goal: (f64, f64),
    /// [`PlanInput::reference`].
    pub reference: Vec<(f64, f64)>,
    /// The obstacle cells of the grid (row-major indices, ascending).
    pub occupied: Vec<u32>,
    /// The decision.
    pub outcome: PlanOutcome,
    /// How many samples were admissible.
    pub admissible: usize,
}

impl PlanRecord {
    /// Rebuilds the recorded grid into `map` with `builder` (from this
    /// record's [`PlanSetup::grid_builder`]); `points` is scratch space.
    pub fn rebuild_map(
        &self,
        builder: &mut GridBuilder,
        points: &mut Vec<(f64, f64)>,
        map: &mut LocalMap,
    ) {
        let g = builder.geometry();
        let n = g.n();
        points.clear();
        points.extend(self.occupied.iter().map(|&i| {
            let i = i as usize;
            g.cell_center(i % n, i / n)
        }));
        builder.build_from_points(points, map);
    }

    /// The planner's input on `map` (the one [`Self::rebuild_map`] built).
    pub fn input<'a>(&'a self, map: &'a LocalMap) -> PlanInput<'a> {
        PlanInput {
            map,
            velocity: self.velocity,
            goal: self.goal,
            reference: &self.reference,
        }
    }
}

/// A set of recorded planning steps.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanRecords {
    /// The distinct setups the records refer to.
    pub setups: Vec<PlanSetup>,
    /// The records, in the order they were taken.
    pub records: Vec<PlanRecord>,
}

impl PlanRecords {
    /// Adds the step that planned `input` with `params` and `speed_cap`
    /// and produced `report`.
    pub fn push(
        &mut self,
        params: &PlannerParams,
        speed_cap: Option<f64>,
        input: &PlanInput<'_>,
        report: &PlanReport,
    ) {
        let g = input.map.geometry();
        let setup = PlanSetup {
            params: *params,
            n: g.n(),
            resolution: g.resolution(),
            inflation_radius: input.map.inflation_radius(),
        };
        let index = match self.setups.iter().position(|s| *s == setup) {
            Some(i) => i,
            None => {
                self.setups.push(setup);
                self.setups.len() - 1
            }
        };
        let occupied = input
            .map
            .occupied()
            .iter()
            .enumerate()
            .filter(|(_, c)| **c != 0)
            .map(|(i, _)| i as u32)
            .collect();
        self.records.push(PlanRecord {
            setup: index,
            speed_cap,
            velocity: input.velocity,
            goal: input.goal,
            reference: input.reference.to_vec(),
            occupied,
            outcome: report.outcome,
            admissible: report.admissible,
        });
    }

    /// The binary form (see the module).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(1024 + 1024 * self.records.len());
        out.extend_from_slice(MAGIC);
        put_varint(&mut out, self.setups.len() as u64);
        for s in &self.setups {
            put_params(&mut out, &s.params);
            put_varint(&mut out, s.n as u64);
            put_f64(&mut out, s.resolution);
            put_f64(&mut out, s.inflation_radius);
        }
        put_varint(&mut out, self.records.len() as u64);
        for r in &self.records {
            put_varint(&mut out, r.setup as u64);
            match r.speed_cap {
                Some(c) => {
                    out.push(1);
                    put_f64(&mut out, c);
                }
                None => out.push(0),
            }
            for x in [r.velocity.0, r.velocity.1, r.goal.0, r.goal.1] {
                put_f64(&mut out, x);
            }
            put_varint(&mut out, r.reference.len() as u64);
            for &(x, y) in &r.reference {
                put_f64(&mut out, x);
                put_f64(&mut out, y);
            }
            put_varint(&mut out, r.occupied.len() as u64);
            let mut last = 0u32;
            for &i in &r.occupied {
                put_varint(&mut out, u64::from(i.wrapping_sub(last)));
                last = i;
            }
            match r.outcome {
                PlanOutcome::Drive {
                    command,
                    cost,
                    used_reference,
                } => {
                    out.push(0);
                    put_f64(&mut out, command.v);
                    put_f64(&mut out, command.w);
                    put_f64(&mut out, cost);
                    out.push(u8::from(used_reference));
                }
                PlanOutcome::GoalReached => out.push(1),
                PlanOutcome::NoAdmissible { command, policy } => {
                    out.push(2);
                    put_f64(&mut out, command.v);
                    put_f64(&mut out, command.w);
                    out.push(policy_byte(policy));
                }
            }
            put_varint(&mut out, r.admissible as u64);
        }
        out
    }

    /// Reads the binary form back; any malformed byte is an error.
    pub fn decode(bytes: &[u8]) -> Result<Self, PlanRecordError> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(MAGIC.len()).ok() != Some(&MAGIC[..]) {
            return Err(PlanRecordError::BadMagic);
        }
        let setups = (0..r.count("setup count", 1 << 16)?)
            .map(|_| {
                Ok(PlanSetup {
                    params: r.params()?,
                    n: r.count("grid size", 1 << 15)?,
                    resolution: r.f64()?,
                    inflation_radius: r.f64()?,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let count = r.count("record count", 1 << 24)?;
        let mut records = Vec::with_capacity(count.min(1 << 16));
        for _ in 0..count {
            let setup = r.count("setup index", setups.len().saturating_sub(1))?;
            let cells = setups[setup].n * setups[setup].n;
            let speed_cap = match r.byte()? {
                0 => None,
                1 => Some(r.f64()?),
                _ => return Err(r.invalid("speed cap flag")),
            };
            let velocity = (r.f64()?, r.f64()?);
            let goal = (r.f64()?, r.f64()?);
            let reference = (0..r.count("reference length", 1 << 16)?)
                .map(|_| Ok((r.f64()?, r.f64()?)))
                .collect::<Result<Vec<_>, _>>()?;
            let occupied_count = r.count("obstacle cell count", cells)?;
            let mut occupied = Vec::with_capacity(occupied_count);
            let mut last = 0u64;
            for k in 0..occupied_count {
                let delta = r.varint()?;
                let i = last.saturating_add(delta);
                if (k > 0 && delta == 0) || i >= cells as u64 {
                    return Err(r.invalid("obstacle cell"));
                }
                occupied.push(i as u32);
                last = i;
            }
            let outcome = match r.byte()? {
                0 => PlanOutcome::Drive {
                    command: Command {
                        v: r.f64()?,
                        w: r.f64()?,
                    },
                    cost: r.f64()?,
                    used_reference: match r.byte()? {
                        0 => false,
                        1 => true,
                        _ => return Err(r.invalid("used_reference")),
                    },
                },
                1 => PlanOutcome::GoalReached,
                2 => PlanOutcome::NoAdmissible {
                    command: Command {
                        v: r.f64()?,
                        w: r.f64()?,
                    },
                    policy: r.policy()?,
                },
                _ => return Err(r.invalid("outcome")),
            };
            let admissible = r.count("admissible count", 1 << 24)?;
            records.push(PlanRecord {
                setup,
                speed_cap,
                velocity,
                goal,
                reference,
                occupied,
                outcome,
                admissible,
            });
        }
        if r.at != bytes.len() {
            return Err(r.invalid("trailing bytes"));
        }
        Ok(Self { setups, records })
    }
}

fn policy_byte(p: NoAdmissiblePolicy) -> u8 {
    match p {
        NoAdmissiblePolicy::Stop => 0,
        NoAdmissiblePolicy::RotateInPlace => 1,
    }
}

fn put_f64(out: &mut Vec<u8>, x: f64) {
    out.extend_from_slice(&x.to_bits().to_le_bytes());
}

fn put_varint(out: &mut Vec<u8>, mut x: u64) {
    while x >= 0x80 {
        out.push((x as u8 & 0x7f) | 0x80);
        x >>= 7;
    }
    out.push(x as u8);
}

fn put_params(out: &mut Vec<u8>, p: &PlannerParams) {
    let l = &p.limits;
    let w = &p.weights;
    for x in [
        l.v_min,
        l.v_max,
        l.w_max,
        l.a_v,
        l.a_w,
        w.heading,
        w.obstacle,
        w.velocity,
        w.reference,
    ] {
        put_f64(out, x);
    }
    put_varint(out, p.linear_samples as u64);
    put_varint(out, p.angular_samples as u64);
    for x in [
        p.horizon,
        p.dt,
        p.control_period,
        p.theta_fov,
        p.clearance_cap,
        p.goal_tolerance,
        p.reference_tolerance,
    ] {
        put_f64(out, x);
    }
    out.push(policy_byte(p.no_admissible));
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], PlanRecordError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(PlanRecordError::Truncated { at: self.at });
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn invalid(&self, what: &'static str) -> PlanRecordError {
        PlanRecordError::Invalid { what, at: self.at }
    }

    fn byte(&mut self) -> Result<u8, PlanRecordError> {
        Ok(self.take(1)?[0])
    }

    fn f64(&mut self) -> Result<f64, PlanRecordError> {
        let mut b = [0u8; 8];
        b.copy_from_slice(self.take(8)?);
        Ok(f64::from_bits(u64::from_le_bytes(b)))
    }

    fn varint(&mut self) -> Result<u64, PlanRecordError> {
        let mut x = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            x |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(x);
            }
        }
        Err(self.invalid("varint"))
    }

    /// A varint that must be at most `max`.
    fn count(&mut self, what: &'static str, max: usize) -> Result<usize, PlanRecordError> {
        let x = self.varint()?;
        usize::try_from(x)
            .ok()
            .filter(|&x| x <= max)
            .ok_or_else(|| self.invalid(what))
    }

    fn policy(&mut self) -> Result<NoAdmissiblePolicy, PlanRecordError> {
        match self.byte()? {
            0 => Ok(NoAdmissiblePolicy::Stop),
            1 => Ok(NoAdmissiblePolicy::RotateInPlace),
            _ => Err(self.invalid("no_admissible policy")),
        }
    }

    fn params(&mut self) -> Result<PlannerParams, PlanRecordError> {
        let limits = VelocityLimits {
            v_min: self.f64()?,
            v_max: self.f64()?,
            w_max: self.f64()?,
            a_v: self.f64()?,
            a_w: self.f64()?,
        };
        let weights = Weights {
            heading: self.f64()?,
            obstacle: self.f64()?,
            velocity: self.f64()?,
            reference: self.f64()?,
        };
        Ok(PlannerParams {
            limits,
            weights,
            linear_samples: self.count("linear_samples", 1 << 12)?,
            angular_samples: self.count("angular_samples", 1 << 12)?,
            horizon: self.f64()?,
            dt: self.f64()?,
            control_period: self.f64()?,
            theta_fov: self.f64()?,
            clearance_cap: self.f64()?,
            goal_tolerance: self.f64()?,
            reference_tolerance: self.f64()?,
            no_admissible: self.policy()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::Planner;
    use crate::synthetic::point_map;

    #[test]
    fn records_round_trip_and_rebuild_the_same_map() {
        let map = point_map(&[(1.0, 0.3), (1.05, 0.3), (-2.0, 1.0), (0.5, -1.5)]);
        let params = PlannerParams::default();
        let mut planner = Planner::new(params);
        let mut set = PlanRecords::default();
        let reference = [(1.5, 0.2), (3.0, 0.4)];
        for (k, v) in [0.0, 0.1, 0.25].into_iter().enumerate() {
            let input = PlanInput {
                map: &map,
                velocity: (v, -0.1),
                goal: (4.0, 0.5),
                reference: if k == 1 { &reference } else { &[] },
            };
            let cap = (k == 2).then_some(0.2);
            planner.set_speed_cap(cap);
            let report = planner.plan(&input);
            set.push(&params, cap, &input, &report);
        }
        assert_eq!(set.setups.len(), 1);
        let bytes = set.encode();
        let back = PlanRecords::decode(&bytes).expect("own encoding");
        assert_eq!(back, set);
        let r = &back.records[1];
        let mut builder = back.setups[0].grid_builder();
        let mut rebuilt = builder.new_map();
        r.rebuild_map(&mut builder, &mut Vec::new(), &mut rebuilt);
        assert_eq!(rebuilt.occupied(), map.occupied());
        assert_eq!(rebuilt.distance(), map.distance());
        assert_eq!(rebuilt.inflated(), map.inflated());
        planner.set_speed_cap(None);
        assert_eq!(planner.plan(&r.input(&rebuilt)).outcome, r.outcome);
    }

    #[test]
    fn malformed_bytes_are_errors() {
        assert_eq!(PlanRecords::decode(b"nope"), Err(PlanRecordError::BadMagic));
        let map = point_map(&[(1.0, 0.3)]);
        let params = PlannerParams::default();
        let input = PlanInput {
            map: &map,
            velocity: (0.1, 0.0),
            goal: (3.0, 0.0),
            reference: &[],
        };
        let report = Planner::new(params).plan(&input);
        let mut set = PlanRecords::default();
        set.push(&params, None, &input, &report);
        let bytes = set.encode();
        for cut in [9, bytes.len() / 2, bytes.len() - 1] {
            assert!(
                matches!(
                    PlanRecords::decode(&bytes[..cut]),
                    Err(PlanRecordError::Truncated { .. })
                ),
                "cut at {cut}"
            );
        }
        let mut long = bytes.clone();
        long.push(0);
        assert!(matches!(
            PlanRecords::decode(&long),
            Err(PlanRecordError::Invalid {
                what: "trailing bytes",
                ..
            })
        ));
    }
}
