use super::*;
use crate::frames::Pose2;
use crate::time::Stamp;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

fn iso(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn s(secs: f64) -> Stamp {
    Stamp::from_secs_f64(secs)
}

fn close(a: Pose2, b: Pose2) -> bool {
    (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9 && (a.yaw - b.yaw).abs() < 1e-9
}

/// map → odom → base_link → laser, as AMCL, the base driver and the URDF publish them.
fn robot() -> TfBuffer {
    let mut tf = TfBuffer::default();
    tf.set_transform("map", "odom", s(1.0), iso(10.0, 0.0, 0.0), false)
        .unwrap();
    tf.set_transform("odom", "base_link", s(1.0), iso(1.0, 0.0, 0.0), false)
        .unwrap();
    tf.set_transform("odom", "base_link", s(2.0), iso(2.0, 0.0, 0.0), false)
        .unwrap();
    tf.set_transform("base_link", "laser", Stamp::ZERO, iso(0.2, 0.0, 0.0), true)
        .unwrap();
    tf
}

#[test]
fn a_chain_composes_and_interpolates_between_stamps() {
    let tf = robot();
    // The laser's origin in map at 1.5 s: map→odom (only one sample, 1 s) is
    // not known at 1.5 s: tf2 refuses to extrapolate, and so do we.
    let e = tf
        .lookup("map", "laser", TimeQuery::At(s(1.5)))
        .expect_err("map → odom is known at 1.0 s only");
    assert!(matches!(e, TfError::Extrapolation { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("\"map\"") && text.contains("\"laser\"") && text.contains("\"odom\""),
        "{text}"
    );
    // In odom it interpolates: base_link at 1.5 m, the laser 0.2 m ahead.
    let (t, at) = tf.lookup("odom", "laser", TimeQuery::At(s(1.5))).unwrap();
    assert_eq!(at, Some(s(1.5)));
    assert!(
        close(planar(&t), Pose2::new(1.7, 0.0, 0.0)),
        "{:?}",
        planar(&t)
    );
    // Latest: the newest time all of map→odom and odom→base_link know, 1.0 s.
    let (t, at) = tf.lookup("map", "laser", TimeQuery::Latest).unwrap();
    assert_eq!(at, Some(s(1.0)));
    assert!(close(planar(&t), Pose2::new(11.2, 0.0, 0.0)));
    // The other way round is the inverse.
    let (back, _) = tf.lookup("laser", "map", TimeQuery::Latest).unwrap();
    let p = back * Point3::new(11.2, 0.0, 0.0);
    assert!(p.coords.norm() < 1e-9, "{p:?}");
    // A static chain holds at every time.
    let (t, at) = tf
        .lookup("base_link", "laser", TimeQuery::At(s(99.0)))
        .unwrap();
    assert_eq!(at, None);
    assert!(close(planar(&t), Pose2::new(0.2, 0.0, 0.0)));
    // Who is above whom.
    assert!(tf.is_ancestor("odom", "laser") && tf.is_ancestor("map", "odom"));
    assert!(!tf.is_ancestor("laser", "odom") && !tf.is_ancestor("odom", "nowhere"));
    // A frame to itself.
    let (t, _) = tf.lookup("odom", "/odom", TimeQuery::Latest).unwrap();
    assert!(close(planar(&t), Pose2::default()));
}

#[test]
fn a_goal_in_map_stays_put_in_map_when_localisation_jumps() {
    let mut tf = robot();
    let goal_in_map = Point3::new(15.0, 2.0, 0.0);
    let odom_from_map = |tf: &TfBuffer| tf.lookup("odom", "map", TimeQuery::Latest).unwrap().0;
    let before = odom_from_map(&tf) * goal_in_map;
    assert!((before - Point3::new(5.0, 2.0, 0.0)).norm() < 1e-9);
    // AMCL corrects by 0.5 m and 0.1 rad: the goal moves in odom, not in map.
    tf.set_transform("map", "odom", s(2.0), iso(10.5, 0.0, 0.1), false)
        .unwrap();
    let after = odom_from_map(&tf) * goal_in_map;
    let back = iso(10.5, 0.0, 0.1) * after;
    assert!((back - goal_in_map).norm() < 1e-9);
    assert!((after - before).norm() > 0.4, "{before:?} → {after:?}");
}

#[test]
fn what_cannot_be_looked_up_names_both_frames() {
    let mut tf = robot();
    let e = tf
        .lookup("odom", "base_scan", TimeQuery::Latest)
        .unwrap_err();
    assert_eq!(
        e,
        TfError::UnknownFrame {
            target: "odom".into(),
            source_frame: "base_scan".into(),
            missing: "base_scan".into()
        }
    );
    assert!(e.to_string().contains("\"base_scan\" to \"odom\""), "{e}");
    tf.set_transform("world", "sun", s(1.0), iso(0.0, 0.0, 0.0), true)
        .unwrap();
    let e = tf.lookup("map", "sun", TimeQuery::Latest).unwrap_err();
    assert!(matches!(e, TfError::NotConnected { .. }), "{e}");
    assert!(
        e.to_string().contains("\"world\"") && e.to_string().contains("\"map\""),
        "{e}"
    );
    // Fresh: map→odom from 1 s is 3 s old at 4 s; with 1 s tolerance it is refused.
    let e = tf.lookup_fresh("odom", "map", s(4.0), 1.0).unwrap_err();
    assert!(matches!(e, TfError::Stale { .. }), "{e}");
    assert!(e.to_string().contains("3.00 s old"), "{e}");
    assert!(tf.lookup_fresh("odom", "map", s(1.5), 1.0).is_ok());
    // A static chain is never old.
    assert!(tf.lookup_fresh("base_link", "laser", s(1e6), 1.0).is_ok());
}

#[test]
fn bad_transforms_are_refused_and_the_history_is_bounded() {
    let mut tf = robot();
    assert!(matches!(
        tf.set_transform("laser", "map", s(1.0), iso(0.0, 0.0, 0.0), false),
        Err(TfInsertError::Loop { .. })
    ));
    assert!(matches!(
        tf.set_transform("odom", "odom", s(1.0), iso(0.0, 0.0, 0.0), false),
        Err(TfInsertError::SelfParent(_))
    ));
    assert!(matches!(
        tf.set_transform("", "odom", s(1.0), iso(0.0, 0.0, 0.0), false),
        Err(TfInsertError::EmptyFrame { .. })
    ));
    assert!(matches!(
        tf.set_transform("odom", "x", s(1.0), iso(f64::NAN, 0.0, 0.0), false),
        Err(TfInsertError::NotFinite { .. })
    ));
    // 20 s after the newest odom → base_link sample, one from 1 s is too old.
    tf.set_transform("odom", "base_link", s(22.0), iso(3.0, 0.0, 0.0), false)
        .unwrap();
    assert!(matches!(
        tf.set_transform("odom", "base_link", s(1.5), iso(3.0, 0.0, 0.0), false),
        Err(TfInsertError::TooOld { .. })
    ));
    // The 1 s and 2 s samples are gone (more than 10 s behind).
    assert!(
        tf.lookup("odom", "base_link", TimeQuery::At(s(2.0)))
            .is_err()
    );
    // A flood: at most MAX_SAMPLES_PER_FRAME kept.
    for k in 0..(MAX_SAMPLES_PER_FRAME + 500) {
        tf.set_transform(
            "odom",
            "base_link",
            Stamp(22_000_000_000 + k as i64 * 1000),
            iso(3.0, 0.0, 0.0),
            false,
        )
        .unwrap();
    }
    let oldest_kept = Stamp(22_000_000_000 + 500 * 1000);
    assert!(
        tf.lookup("odom", "base_link", TimeQuery::At(oldest_kept))
            .is_ok()
    );
    assert!(
        tf.lookup(
            "odom",
            "base_link",
            TimeQuery::At(Stamp(oldest_kept.0 - 1000))
        )
        .is_err()
    );
    // Out of order within the history is sorted in.
    let mut tf = TfBuffer::default();
    tf.set_transform("odom", "b", s(2.0), iso(2.0, 0.0, 0.0), false)
        .unwrap();
    tf.set_transform("odom", "b", s(1.0), iso(1.0, 0.0, 0.0), false)
        .unwrap();
    let (t, _) = tf.lookup("odom", "b", TimeQuery::At(s(1.25))).unwrap();
    assert!(close(planar(&t), Pose2::new(1.25, 0.0, 0.0)));
    // A new parent replaces the old one.
    tf.set_transform("map", "b", s(3.0), iso(0.0, 0.0, 0.0), true)
        .unwrap();
    assert_eq!(tf.parent_of("b"), Some("map"));
    // A flood of frame names is bounded.
    let mut tf = TfBuffer::default();
    let mut refused = 0;
    for k in 0..(MAX_FRAMES + 10) {
        if tf
            .set_transform("root", &format!("f{k}"), s(1.0), iso(0.0, 0.0, 0.0), true)
            .is_err()
        {
            refused += 1;
        }
    }
    assert_eq!(refused, 11, "the root is one frame");
}
