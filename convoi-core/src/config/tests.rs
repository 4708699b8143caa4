use super::*;

#[test]
fn empty_file_is_the_paper_defaults() {
    let c = parse_platform("").unwrap();
    assert_eq!(c.grid.size, 200);
    assert_eq!(c.grid.resolution, 0.05);
    let p = c.planner_params();
    assert_eq!(
        (
            p.weights.heading,
            p.weights.obstacle,
            p.weights.velocity,
            p.weights.reference
        ),
        (10.0, 7.0, 1.0, 7.5)
    );
    assert_eq!(p.limits.v_max, 0.3);
    assert_eq!(c.marker_rows(), 3);
    assert_eq!(
        (
            c.marking.columns,
            c.marking.row_spacing,
            c.marking.column_spacing
        ),
        (6, 2.5, 2.0)
    );
    assert_eq!(
        (
            c.reference.d_thresh,
            c.reference.t_query,
            c.reference.patch_size
        ),
        (4.0, 5.0, 200)
    );
}

#[test]
fn every_unknown_key_is_reported() {
    let err = parse_platform("[robot]\nradiuss = 0.2\n[planner]\nalpha_x = 1\n[bogus]\na = 1\n")
        .unwrap_err();
    let keys: Vec<_> = err.problems().iter().map(|p| p.key.as_str()).collect();
    assert!(keys.contains(&"robot.radiuss"), "{keys:?}");
    assert!(keys.contains(&"planner.alpha_x"), "{keys:?}");
    assert!(keys.contains(&"bogus"), "{keys:?}");
}

#[test]
fn type_errors_name_the_key_and_line() {
    let err =
        parse_platform("[platform]\nname = \"x\"\n\n[robot]\nradius = \"wide\"\n").unwrap_err();
    let p = &err.problems()[0];
    assert_eq!(p.key, "robot.radius");
    assert!(p.message.contains("line 5"), "{}", p.message);
}

#[test]
fn value_problems_name_key_value_and_range() {
    let text =
        "[robot]\nradius = -1.0\n[planner]\ndt = 0.0\nalpha_heading = 2000\n[grid]\nsize = 3\n";
    let err = parse_platform(text).unwrap_err();
    let s = err.to_string();
    assert!(
        s.contains("robot.radius: -1 is out of range: allowed (0, 5]"),
        "{s}"
    );
    assert!(s.contains("planner.dt: 0 is out of range"), "{s}");
    assert!(
        s.contains("planner.alpha_heading: 2000 is out of range: allowed [0, 1000]"),
        "{s}"
    );
    assert!(
        s.contains("grid.size: 3 is out of range: allowed 10 to 2000"),
        "{s}"
    );
}

#[test]
fn cross_key_rules() {
    let err = parse_platform("[robot]\nmax_linear_velocity = 3.0\n[planner]\nhorizon = 2.0\n")
        .unwrap_err();
    assert!(err.to_string().contains("grid.size"), "{err}");
    let err = parse_platform("[robot]\nmax_linear_velocity = 2.0\nmax_linear_acceleration = 0.1\n[planner]\nhorizon = 1.0\ndt = 0.1\n[grid]\nresolution = 0.5\n").unwrap_err();
    assert!(err.to_string().contains("planner.horizon"), "{err}");
    let err = parse_platform(
        "[robot]\nradius = 0.3\nfootprint = [[0.5, 0.3], [-0.5, 0.3], [-0.5, -0.3], [0.5, -0.3]]\n",
    )
    .unwrap_err();
    assert!(err.to_string().contains("robot.radius"), "{err}");
}

#[test]
fn catalogue_rules() {
    let ok = "[[context]]\nname = \"corridor\"\ndescription = \"an indoor corridor\"\nbehaviour = \"stays close to the right wall\"\n";
    assert_eq!(parse_catalogue(ok).unwrap().context.len(), 1);
    assert_eq!(file_kind(ok), Some(FileKind::Catalogue));
    assert_eq!(file_kind("[robot]\nradius = 0.2"), Some(FileKind::Platform));
    let dup = format!("{ok}{ok}");
    assert!(
        parse_catalogue(&dup)
            .unwrap_err()
            .to_string()
            .contains("context[1].name")
    );
    let bad = "[[context]]\nname = \"\"\ncolour = 3\n";
    let s = parse_catalogue(bad).unwrap_err().to_string();
    assert!(
        s.contains("context[0].name")
            && s.contains("context[0].colour")
            && s.contains("context[0].behaviour"),
        "{s}"
    );
}

#[test]
fn a_type_error_does_not_hide_other_sections() {
    let err = parse_platform("[robot]\nwheel_count = 4\n[planner]\nno_admissible = \"panic\"\n")
        .unwrap_err();
    let s = err.to_string();
    assert!(s.contains("robot.wheel_count: unknown key"), "{s}");
    assert!(
        s.contains("planner.no_admissible: unknown variant `panic`"),
        "{s}"
    );
    assert!(s.contains("(line 4)"), "{s}");
}

#[test]
fn syntax_errors_give_the_line() {
    let err = parse_platform("[robot]\nradius = = 2\n").unwrap_err();
    assert_eq!(err.problems()[0].key, "line 2");
}
