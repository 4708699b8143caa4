//! The optimised DWA ([`Planner`]) decides exactly as the pre-#25 one
//! ([`ReferencePlanner`]) did: on every planning step recorded from
//! `convoi eval` runs (`tests/data/plan_inputs.bin`, docs/planner.md,
//! "Recorded planning inputs") and on random maps and windows.
//!
//! "Exactly" is the whole [`PlanReport`]: the same (v, ω) bit for bit, the
//! same cost, the same number of admissible samples, the same window and
//! reference target. No tolerance is needed: the fast planner computes every
//! sample's terms with the same floating-point operations in the same order
//! and only skips work whose result cannot change (docs/planner.md).

use convoi_core::grid::LocalMap;
use convoi_core::planner::plan_record::PlanRecords;
use convoi_core::planner::reference_dwa::ReferencePlanner;
use convoi_core::planner::{PlanInput, PlanOutcome, Planner, PlannerParams};
use convoi_core::synthetic::point_map;

const RECORDED: &[u8] = include_bytes!("data/plan_inputs.bin");

/// Scratch for the two planners' best trajectories.
type Trajectories = (Vec<(f64, f64)>, Vec<(f64, f64)>);

fn check(
    fast: &mut Planner,
    reference: &mut ReferencePlanner,
    input: &PlanInput<'_>,
    what: &str,
    traj: &mut Trajectories,
) {
    let want = reference.plan(input);
    let got = fast.plan(input);
    assert_eq!(got, want, "{what}");
    fast.best_trajectory(&mut traj.0);
    reference.best_trajectory(&mut traj.1);
    assert_eq!(traj.0, traj.1, "{what}: best trajectory");
}

#[test]
fn fast_dwa_decides_as_the_reference_on_every_recorded_input() {
    let set = PlanRecords::decode(RECORDED).expect("tests/data/plan_inputs.bin decodes");
    assert!(
        set.records.len() >= 1000,
        "only {} recorded inputs",
        set.records.len()
    );
    let mut builders: Vec<_> = set.setups.iter().map(|s| s.grid_builder()).collect();
    let mut fast: Vec<Planner> = set.setups.iter().map(|s| Planner::new(s.params)).collect();
    let mut reference: Vec<ReferencePlanner> = set
        .setups
        .iter()
        .map(|s| ReferencePlanner::new(s.params))
        .collect();
    let mut maps: Vec<LocalMap> = builders.iter().map(|b| b.new_map()).collect();
    let mut points = Vec::new();
    let mut traj = (Vec::new(), Vec::new());
    let (mut drive, mut q2, mut blocked, mut none, mut slow) = (0, 0, 0, 0, 0);
    for (k, r) in set.records.iter().enumerate() {
        let s = r.setup;
        r.rebuild_map(&mut builders[s], &mut points, &mut maps[s]);
        fast[s].set_speed_cap(r.speed_cap);
        reference[s].set_speed_cap(r.speed_cap);
        let input = r.input(&maps[s]);
        let what = format!("record {k}");
        // The recording is faithful: the reference planner, on the rebuilt
        // map, decides what the daemon's planner decided during the run.
        let want = reference[s].plan(&input);
        assert_eq!(want.outcome, r.outcome, "{what}: recorded outcome");
        assert_eq!(want.admissible, r.admissible, "{what}: recorded admissible");
        check(&mut fast[s], &mut reference[s], &input, &what, &mut traj);
        match want.outcome {
            PlanOutcome::Drive { used_reference, .. } => {
                drive += 1;
                q2 += usize::from(used_reference);
            }
            PlanOutcome::NoAdmissible { .. } => none += 1,
            PlanOutcome::GoalReached => {}
        }
        blocked += usize::from(want.admissible > 0 && want.admissible < want.evaluated);
        let p = set.setups[s].params;
        slow += usize::from(want.window.v_lo.abs() < 0.5 * p.limits.v_max.abs());
    }
    println!(
        "{} recorded inputs: {drive} drive ({q2} under Q2), {none} none admissible, \
         {blocked} with some samples blocked, {slow} with the obstacle floor speed",
        set.records.len()
    );
    // The set exercises what the fast planner does differently.
    assert!(q2 > 0 && q2 < drive, "Q1 and Q2 steps: {q2} of {drive}");
    assert!(blocked > 0, "no step with blocked samples");
    assert!(slow > 0, "no step below the obstacle floor speed");
}

/// A small deterministic generator (SplitMix64), so that failures repeat.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

#[test]
fn fast_dwa_decides_as_the_reference_on_random_inputs() {
    let mut rng = Rng(25);
    let mut traj = (Vec::new(), Vec::new());
    for case in 0..300 {
        let mut params = PlannerParams::default();
        // Reversing, faster platforms (substeps > 1) and odd sample counts too.
        if case % 3 == 1 {
            params.limits.v_min = -0.2;
        }
        if case % 5 == 2 {
            params.limits.v_max = 1.2;
            params.limits.a_v = 1.5;
        }
        if case % 7 == 3 {
            params.linear_samples = 7;
            params.angular_samples = 13;
        }
        let obstacles: Vec<(f64, f64)> = (0..rng.range(0.0, 60.0) as usize)
            .map(|_| (rng.range(-1.5, 2.5), rng.range(-1.5, 1.5)))
            .collect();
        let map = point_map(&obstacles);
        let mut fast = Planner::new(params);
        let mut reference = ReferencePlanner::new(params);
        let cap = (case % 4 == 0).then(|| rng.range(0.05, 0.4));
        fast.set_speed_cap(cap);
        reference.set_speed_cap(cap);
        let path: Vec<(f64, f64)> = (0..(case % 3) * 4)
            .map(|k| (0.4 * k as f64 - 0.5, rng.range(-0.6, 0.6)))
            .collect();
        for _ in 0..4 {
            let v_max = params.limits.v_max;
            let input = PlanInput {
                map: &map,
                velocity: (rng.range(params.limits.v_min, v_max), rng.range(-1.0, 1.0)),
                goal: (rng.range(-1.0, 4.0), rng.range(-2.0, 2.0)),
                reference: &path,
            };
            check(
                &mut fast,
                &mut reference,
                &input,
                &format!("random case {case}: {input:?} obstacles {obstacles:?}"),
                &mut traj,
            );
        }
    }
}
