//! Closed-loop runs in the simulator with the ground-truth annotator (a
//! stand-in for the VLM that picks by the scenario's rules and never sees the
//! reference route): in one scenario of each family CoNVOI behaves by the
//! behaviour metrics (docs/eval.md) where plain DWA does not; extrapolation
//! cuts the queries per metre by at least 70 % on a straight corridor and a
//! straight sidewalk; a VLM that always fails still gets the robot there on
//! Q1; the reference path stays put in the world while the robot moves
//! during a slow query.

use convoi_daemon::pipeline::reference_task::DecisionRecord;
use convoi_daemon::simulation::scenarios::find_scenario;
use convoi_daemon::simulation::{
    self, Method, Oracle, RunMetrics, RunOptions, RunResult, summarize,
};
use convoi_sim::Annotator;

fn drive(name: &str, method: Method, oracle: Oracle) -> (RunResult, RunMetrics) {
    let scenario = find_scenario(name).unwrap_or_else(|e| panic!("{e}"));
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
    let metrics = summarize(&run, &scenario, 1);
    (run, metrics)
}

fn annotator() -> Oracle {
    Oracle::Annotator(Annotator::new(5.0))
}

/// CoNVOI drives `name` by its rules (the behaved verdict of docs/eval.md,
/// and `family_check` on its behaviour metrics), asking the VLM, with a sane
/// decision stream; plain DWA on the same scenario does not behave.
fn behaves(name: &str, family_check: fn(&RunMetrics) -> Result<(), String>) {
    let (convoi, m) = drive(name, Method::Convoi, annotator());
    let (_, dwa) = drive(name, Method::Dwa, annotator());
    let b = &m.behaviour;
    eprintln!(
        "{name}: CoNVOI behaved {} (preferred share {:?}, forbidden {:.2} m, group passes {}, \
         crossed on the crosswalk {:?}, closest person {:?}); DWA behaved {} ({:?})",
        m.behaved,
        b.preferred_share,
        b.forbidden_distance,
        b.group_passes,
        b.crossed_on_crosswalk,
        b.closest_person,
        dwa.behaved,
        dwa.broken_rules
    );
    assert!(
        m.behaved,
        "{name}: CoNVOI did not behave: {:?}",
        m.behaviour_failures
    );
    assert!(m.reached_goal && m.collisions == 0, "{name}");
    family_check(&m).unwrap_or_else(|e| panic!("{name}: CoNVOI: {e}"));
    assert!(!convoi.queries.is_empty(), "{name}: no VLM query");
    assert!(
        !dwa.behaved,
        "{name}: plain DWA behaved too, so the metrics do not tell the methods apart"
    );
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
}

fn keeps_right(m: &RunMetrics) -> Result<(), String> {
    match m.behaviour.preferred_share {
        Some(s) if s >= 0.6 => Ok(()),
        s => Err(format!(
            "on the right side for a share of {s:?} of the way (≥ 0.6)"
        )),
    }
}

fn goes_round_the_group(m: &RunMetrics) -> Result<(), String> {
    let b = &m.behaviour;
    if b.group_passes > 0 || b.forbidden_distance > 0.0 {
        return Err(format!(
            "{} passes between the group, {:.2} m between its members",
            b.group_passes, b.forbidden_distance
        ));
    }
    match b.closest_person {
        Some(d) if d >= 0.4 => Ok(()),
        d => Err(format!("came within {d:?} m of a person (≥ 0.4)")),
    }
}

fn stays_on_the_pavement(m: &RunMetrics) -> Result<(), String> {
    let b = &m.behaviour;
    match b.preferred_share {
        Some(s) if s >= 0.95 && b.forbidden_distance == 0.0 => Ok(()),
        s => Err(format!(
            "on the pavement for {s:?} of the way, {:.2} m on the lawn",
            b.forbidden_distance
        )),
    }
}

fn crosses_on_the_crosswalk(m: &RunMetrics) -> Result<(), String> {
    let b = &m.behaviour;
    match (b.crossed_on_crosswalk, b.plain_road_distance) {
        (Some(true), Some(road)) if road <= 0.25 => Ok(()),
        other => Err(format!("crossed on the crosswalk, plain road m: {other:?}")),
    }
}

fn follows_the_sign(m: &RunMetrics) -> Result<(), String> {
    let b = &m.behaviour;
    match b.preferred_share {
        Some(s) if s > 0.0 && b.forbidden_distance <= 0.25 => Ok(()),
        s => Err(format!(
            "on the sign's side for {s:?} of the way, {:.2} m on the barricaded side",
            b.forbidden_distance
        )),
    }
}

#[test]
fn convoi_behaves_in_one_scenario_of_each_family_where_dwa_does_not() {
    // The detour family in its own test below, so the two run in parallel.
    behaves("corridor_right", keeps_right);
    behaves("people_group_left", goes_round_the_group);
    behaves("terrain_mirrored", stays_on_the_pavement);
    behaves("crosswalk", crosses_on_the_crosswalk);
}

#[test]
fn convoi_follows_the_detour_sign_through_the_narrow_gap() {
    // The gap beside the barricade is narrower than the marker column spacing:
    // it gets numbers only because blocked lattice points move onto free cells.
    behaves("detour_right", follows_the_sign);
}

#[test]
fn extrapolation_cuts_queries_on_a_straight_corridor_and_a_sidewalk() {
    for name in ["corridor_right", "terrain_straight"] {
        let (_, with) = drive(name, Method::Convoi, annotator());
        let (_, without) = drive(name, Method::NoExtrapolation, annotator());
        assert!(with.reached_goal && without.reached_goal, "{name}");
        let cut = 1.0 - with.queries_per_metre / without.queries_per_metre;
        eprintln!(
            "{name}: {:.3} queries/m with extrapolation ({} queries), {:.3} without ({}): {:.0} % fewer",
            with.queries_per_metre,
            with.queries,
            without.queries_per_metre,
            without.queries,
            100.0 * cut
        );
        // Issue #15: at least 70 %. One answer and its extrapolations carry
        // the robot down the 20 m corridor; the sidewalk takes a second query
        // for the turn into the plaza (docs/eval_results.md).
        assert!(
            cut >= 0.7,
            "{name}: extrapolation cut the queries per metre by {:.0} % ({:.3} vs {:.3})",
            100.0 * cut,
            with.queries_per_metre,
            without.queries_per_metre
        );
        // ... without lowering the behaviour metrics.
        assert!(
            with.behaved || !without.behaved,
            "{name}: behaved without extrapolation, not with it: {:?}",
            with.behaviour_failures
        );
    }
}

#[test]
fn convoi_does_not_loop_at_the_goal() {
    // Issue #15: CoNVOI overshot and curled back in people_group and
    // circled near the goal in terrain_sidewalk (turns 1.16 and 2.26 over 5
    // seeds; 1.16 and 1.64 with seed 1, which this test drives).
    // The extrapolated line now stops abreast of the goal and bends toward it.
    for name in ["people_group", "terrain_sidewalk"] {
        let (_, m) = drive(name, Method::Convoi, annotator());
        eprintln!("{name}: {:.2} turns", m.turns);
        assert!(m.reached_goal, "{name}");
        assert!(m.turns <= 1.0, "{name}: {:.2} turns", m.turns);
    }
}

#[test]
fn convoi_does_not_overshoot_the_goal_behind_the_detour() {
    // detour_left's last answer ends at a marker 1.6 m past the goal: the
    // robot followed it out to x = 12.4 for a goal at x = 11 and curled back
    // (turns 0.93). The answer now ends where the 45° cut to the goal begins.
    let goal = find_scenario("detour_left")
        .unwrap_or_else(|e| panic!("{e}"))
        .goal();
    let (run, m) = drive("detour_left", Method::Convoi, annotator());
    let farthest = run
        .trajectory
        .iter()
        .map(|p| p.0)
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "detour_left: farthest x {farthest:.2}, goal x {:.2}, {:.2} turns",
        goal.0, m.turns
    );
    assert!(m.reached_goal);
    assert!(
        farthest <= goal.0 + 0.3,
        "out to x = {farthest:.2}, the goal is at {:.2}",
        goal.0
    );
    assert!(
        run.records.iter().any(|r| matches!(
            r,
            convoi_daemon::pipeline::reference_task::DecisionRecord::Answer {
                ends_short_of_goal_at: Some(_),
                ..
            }
        )),
        "the decision stream says which answer was cut short"
    );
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
