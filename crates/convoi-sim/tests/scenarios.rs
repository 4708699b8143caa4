//! Every shipped scenario loads and is designed as the docs say; bad files are
//! rejected with the key named.

use convoi_core::config::parse_catalogue;
use convoi_sim::{BUILTIN, Family, Scenario, try_builtin_scenarios};
use std::path::Path;

fn catalogue_names() -> Vec<String> {
    let text = include_str!("../../../config/contexts/default.toml");
    match parse_catalogue(text) {
        Ok(c) => c.context.into_iter().map(|c| c.name).collect(),
        Err(e) => panic!("default catalogue: {e}"),
    }
}

#[test]
fn every_shipped_scenario_loads() {
    let all = try_builtin_scenarios().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(all.len(), BUILTIN.len());
    let contexts = catalogue_names();
    for family in Family::ALL {
        let n = all.iter().filter(|(_, s)| s.family() == family).count();
        assert!(n >= 2, "{family}: {n} variants");
    }
    for (name, s) in &all {
        assert_eq!(name, s.name());
        // The files on disk are the embedded ones.
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios")
            .join(format!("{name}.toml"));
        let loaded = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(loaded.reference_route(), s.reference_route());
        for r in s.regions() {
            assert!(
                contexts.contains(&r.context),
                "{name}: context {}",
                r.context
            );
        }
        let st = s.start();
        let g = s.goal();
        let d = (g.0 - st.x).hypot(g.1 - st.y);
        // The two straight runs that measure extrapolation are longer
        // (docs/scenarios.md): 20 m before any turn.
        let straight = ["corridor_right", "terrain_straight"].contains(&name.as_ref());
        let (far, long) = if straight { (23.0, 90.0) } else { (15.0, 60.0) };
        assert!((8.0..=far).contains(&d), "{name}: goal {d:.1} m away");
        // Drivable at 0.3 m/s in 20–60 s (the straight runs: up to 90 s).
        let t = s.reference_length() / 0.3;
        assert!(
            (20.0..=long).contains(&t),
            "{name}: {t:.0} s along the route"
        );
        assert_eq!(s.context_at(st.x, st.y), Some(s.family().name()));
    }
}

/// Plain goal-seeking violates the behaviour: the straight line from start
/// to goal is unacceptable somewhere (terrain, crosswalk), passes between a
/// group, is blocked, or (corridor) keeps to the wrong side.
#[test]
fn the_straight_line_breaks_the_rule() {
    for (name, s) in try_builtin_scenarios().unwrap_or_else(|e| panic!("{e}")) {
        let a = (s.start().x, s.start().y);
        let b = s.goal();
        let broken = match s.family() {
            Family::Terrain | Family::Crosswalk => s.unacceptable_length(a, b) > 1.0,
            Family::People => s.passes_between_group(a, b),
            Family::Detour => s.segment_blocked(a, b),
            Family::Corridor => {
                // Half-way along, the route is right of the straight line by > 0.5 m.
                let route = s.reference_route();
                let mid = route[route.len() / 2 - 1];
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let right = ((mid.0 - a.0) * dy - (mid.1 - a.1) * dx) / dx.hypot(dy);
                right > 0.5
            }
        };
        assert!(
            broken,
            "{name}: plain goal-seeking would not break the rule"
        );
    }
}

fn problems(text: &str) -> Vec<String> {
    match Scenario::from_toml(text) {
        Ok(_) => vec![],
        Err(e) => e.problems().iter().map(|p| p.to_string()).collect(),
    }
}

const GOOD: &str = r#"
name = "tiny"
family = "corridor"
start = { x = 0.0, y = 0.0, yaw_deg = 0.0 }
goal = { x = 5.0, y = 0.0 }
reference_route = [[0.0, 0.0], [5.0, 0.0]]

[[region]]
terrain = "indoor_floor"
context = "corridor"
polygon = [[-1.0, -2.0], [6.0, -2.0], [6.0, 2.0], [-1.0, 2.0]]
"#;

#[test]
fn bad_files_name_the_key() {
    assert!(problems(GOOD).is_empty(), "{:?}", problems(GOOD));
    let cases: &[(&str, &str, &str)] = &[
        ("name = \"tiny\"", "name = \"\"", "name"),
        ("family = \"corridor\"", "family = \"hallway\"", "family"),
        (
            "terrain = \"indoor_floor\"",
            "terrain = \"lava\"",
            "region[0].terrain",
        ),
        (
            "context = \"corridor\"\n",
            "context = \"corridor\"\nspeed = 3\n",
            "region[0].speed",
        ),
        (
            "[[-1.0, -2.0], [6.0, -2.0], [6.0, 2.0], [-1.0, 2.0]]",
            "[[-1.0, -2.0], [6.0, -2.0]]",
            "region[0].polygon",
        ),
        (
            "goal = { x = 5.0, y = 0.0 }",
            "goal = { x = 9.0, y = 0.0 }",
            "goal",
        ),
        (
            "[[0.0, 0.0], [5.0, 0.0]]",
            "[[1.0, 1.0], [5.0, 0.0]]",
            "reference_route[0]",
        ),
        ("yaw_deg = 0.0", "yaw_deg = \"east\"", "start.yaw_deg"),
        (
            "[[region]]",
            "[[walker]]\npath = [[0.0, 1.0], [4.0, 1.0]]\nspeed = -1.0\n\n[[region]]",
            "walker[0].speed",
        ),
        (
            "[[region]]",
            "[[obstacle]]\npolygon = [[2.0, -0.5], [3.0, -0.5], [3.0, 0.5], [2.0, 0.5]]\n\n[[region]]",
            "reference_route[1]",
        ),
        (
            "[[region]]",
            "[[group]]\nmembers = [[2.5, 1.0], [2.5, -1.0]]\n\n[[region]]",
            "reference_route[1]",
        ),
        (
            "[[region]]",
            "[[sign]]\nx = 1.0\ny = 1.0\nfacing_deg = 0\narrow = \"up\"\n\n[[region]]",
            "sign[0].arrow",
        ),
    ];
    for (from, to, key) in cases {
        assert!(GOOD.contains(from), "{from}");
        let text = GOOD.replacen(from, to, 1);
        let err = match Scenario::from_toml(&text) {
            Ok(_) => panic!("accepted with {to}"),
            Err(e) => e,
        };
        assert!(
            err.names_key(key),
            "{to}: expected a problem with {key}, got:\n{err}"
        );
    }
    let syntax = problems("name = \n");
    assert!(syntax[0].starts_with("line 1"), "{syntax:?}");
    let missing = problems("");
    for key in [
        "name",
        "family",
        "start",
        "goal",
        "region",
        "reference_route",
    ] {
        assert!(
            missing.iter().any(|p| p.starts_with(key)),
            "{key}: {missing:?}"
        );
    }
}

#[test]
fn unreadable_file_names_it() {
    let err = Scenario::load(Path::new("/nonexistent/x.toml"))
        .err()
        .map(|e| e.to_string());
    assert!(err.is_some_and(|e| e.contains("/nonexistent/x.toml")));
}

#[test]
fn degenerate_polygons_say_what_is_wrong_with_them() {
    let with = |poly: &str| {
        GOOD.replacen(
            "[[-1.0, -2.0], [6.0, -2.0], [6.0, 2.0], [-1.0, 2.0]]",
            poly,
            1,
        )
    };
    // A bow tie has no net area, but what is wrong is the crossing (it used
    // to be told that its points lie on a line).
    let bow = problems(&with(
        "[[-1.0, -2.0], [6.0, 2.0], [6.0, -2.0], [-1.0, 2.0]]",
    ));
    assert!(
        bow.iter()
            .any(|p| p.contains("region[0].polygon") && p.contains("crosses itself")),
        "{bow:?}"
    );
    let repeated = problems(&with(
        "[[-1.0, -2.0], [6.0, -2.0], [6.0, -2.0], [-1.0, 2.0]]",
    ));
    assert!(
        repeated.iter().any(|p| p.contains("repeats point")),
        "{repeated:?}"
    );
    let flat = problems(&with("[[-1.0, 0.0], [2.0, 0.0], [6.0, 0.0]]"));
    assert!(flat.iter().any(|p| p.contains("lie on a line")), "{flat:?}");
}

#[test]
fn a_scenario_with_too_many_bodies_is_refused_before_it_renders() {
    // 200,000 walls used to load and then render for 25 s a frame.
    let mut text = GOOD.to_string();
    for i in 0..200_000 {
        let y = 1.5 + (i % 10) as f64 * 0.01;
        text.push_str(&format!(
            "[[wall]]\npoints = [[{x}, {y}], [{x2}, {y}]]\n",
            x = (i / 10) as f64 * 0.001,
            x2 = (i / 10) as f64 * 0.001 + 0.001
        ));
    }
    let p = problems(&text);
    assert!(
        p.iter()
            .any(|m| m.starts_with("wall") && m.contains("200000 wall segments: at most 2000")),
        "{p:?}"
    );
    // At the bound it loads.
    let mut text = GOOD.to_string();
    for i in 0..2_000 {
        text.push_str(&format!(
            "[[wall]]\npoints = [[{x}, 1.9], [{x2}, 1.9]]\n",
            x = i as f64 * 0.002,
            x2 = i as f64 * 0.002 + 0.001
        ));
    }
    assert!(problems(&text).is_empty(), "{:?}", problems(&text));
}
