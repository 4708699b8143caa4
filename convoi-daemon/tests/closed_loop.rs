//! Closed-loop runs in the simulator with the ground-truth annotator (a
//! stand-in for the VLM): CoNVOI reaches the goal without collision and closer
//! to the reference route than plain DWA; extrapolation saves queries; a VLM
//! that always fails still gets the robot there on Q1; the reference path
//! stays put in the world while the robot moves during a slow query.

use convoi_daemon::pipeline::reference_task::DecisionRecord;
use convoi_daemon::simulation::{self, Method, Oracle, RunOptions, RunResult, summarize};
use convoi_sim::Annotator;

fn drive(name: &str, method: Method, oracle: Oracle) -> (RunResult, f64) {
    let scenario = convoi_sim::builtin_scenarios()
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, s)| s)
        .unwrap_or_else(|| panic!("no built-in scenario {name}"));
    let (_, platform) = simulation::platform_for(scenario.family()).unwrap();
    let catalogue = simulation::catalogue().unwrap();
    let options = RunOptions {
        timeout: 110.0,
        ..RunOptions::new(oracle)
    };
    let run = simulation::run(
        &scenario,
        &platform,
        &catalogue,
        method,
        &options,
        &mut |_| {},
    )
    .unwrap();
    let frechet = summarize(&run, &scenario, 1).frechet;
    (run, frechet)
}

fn annotator() -> Oracle {
    Oracle::Annotator(Annotator::new(5.0))
}

/// CoNVOI reaches the goal of `name` without collision, asks the VLM, and
/// ends closer to the careful human's route than plain DWA.
fn beats_dwa(name: &str) {
    let (convoi, f_convoi) = drive(name, Method::Convoi, annotator());
    let (dwa, f_dwa) = drive(name, Method::Dwa, annotator());
    assert!(
        convoi.reached_goal,
        "{name}: CoNVOI did not reach the goal in {:.0} s",
        convoi.duration
    );
    assert_eq!(convoi.collisions, 0, "{name}: CoNVOI collided");
    assert!(!convoi.queries.is_empty(), "{name}: no VLM query");
    // The decision stream opens with the detected context and records each change once.
    assert!(
        matches!(convoi.records.first(), Some(DecisionRecord::Context { .. })),
        "{name}: {:?}",
        convoi.records.first()
    );
    let contexts: Vec<_> = convoi
        .records
        .iter()
        .filter_map(|r| match r {
            DecisionRecord::Context {
                name,
                probabilities,
                ..
            } => Some((name, probabilities)),
            _ => None,
        })
        .collect();
    for pair in contexts.windows(2) {
        assert_ne!(pair[0].0, pair[1].0, "{name}: a repeated context record");
    }
    for (context, p) in &contexts {
        let sum: f64 = p.iter().map(|x| x.1).sum();
        assert!((sum - 1.0).abs() < 1e-6, "{name}: {context}: {p:?}");
    }
    assert!(
        f_convoi < f_dwa,
        "{name}: Fréchet to the route: CoNVOI {f_convoi:.3} m, DWA {f_dwa:.3} m (reached {})",
        dwa.reached_goal
    );
}

#[test]
fn convoi_reaches_the_goal_closer_to_the_route_than_dwa() {
    // One scenario per family (the detour family in its own test below, so the
    // two run in parallel).
    for name in [
        "corridor_right",
        "people_group_left",
        "terrain_mirrored",
        "crosswalk",
    ] {
        beats_dwa(name);
    }
}

#[test]
fn convoi_follows_the_detour_sign_through_the_narrow_gap() {
    // The gap beside the barricade is narrower than the marker column spacing:
    // it gets numbers only because blocked lattice points move onto free cells.
    beats_dwa("detour_right");
}

#[test]
fn extrapolation_cuts_queries_on_a_straight_corridor_and_a_sidewalk() {
    for name in ["corridor_right", "terrain_straight"] {
        let (with, _) = drive(name, Method::Convoi, annotator());
        let (without, _) = drive(name, Method::NoExtrapolation, annotator());
        assert!(with.reached_goal && without.reached_goal);
        let saved = 1.0 - with.queries.len() as f64 / without.queries.len() as f64;
        assert!(
            saved >= 0.5,
            "{name}: extrapolation saved {:.0} % of the queries ({} vs {})",
            100.0 * saved,
            with.queries.len(),
            without.queries.len()
        );
    }
}

#[test]
fn a_vlm_that_always_fails_still_gets_the_robot_there_on_q1() {
    let (run, _) = drive(
        "corridor_right",
        Method::Convoi,
        Oracle::AlwaysFails { latency: 2.0 },
    );
    assert!(run.reached_goal, "stalled after {:.0} s", run.duration);
    assert_eq!(run.collisions, 0);
    assert_eq!(run.q2_steps, 0, "no answer, so no reference path");
    assert!(run.queries.len() >= 2, "failed queries are retried");
    assert!(run.records.iter().any(|r| matches!(
        r,
        convoi_daemon::pipeline::reference_task::DecisionRecord::Failure { .. }
    )));
}

#[test]
fn the_reference_path_stays_put_while_the_robot_moves_during_a_slow_query() {
    let (run, _) = drive(
        "corridor_right",
        Method::Convoi,
        Oracle::Annotator(Annotator::new(8.0)),
    );
    let q = run
        .queries
        .iter()
        .find(|q| q.numbers.is_some())
        .expect("an answered query");
    // The robot drove on for the 8 s the answer took…
    let at_answer = (q.t + 8.0 / 0.1) as usize;
    let (x0, y0) = (q.capture_world.x, q.capture_world.y);
    let moved = run
        .trajectory
        .get(at_answer)
        .map(|p| (p.0 - x0).hypot(p.1 - y0))
        .unwrap_or(0.0);
    assert!(
        moved > 0.5,
        "the robot only moved {moved:.2} m during the query"
    );
    // …and the path the pipeline follows is where the markers were seen from the
    // capture pose, not from where the robot was when the answer came.
    let answer_path = run
        .records
        .iter()
        .find_map(|r| match r {
            convoi_daemon::pipeline::reference_task::DecisionRecord::Answer {
                id, path, ..
            } if *id == q.id => Some(path.clone()),
            _ => None,
        })
        .expect("the answer was recorded");
    assert_eq!(answer_path.len(), q.path_world.len());
    for (a, b) in answer_path.iter().zip(&q.path_world) {
        assert!((a.0 - b.0).hypot(a.1 - b.1) < 1e-6, "{a:?} vs {b:?}");
    }
}
