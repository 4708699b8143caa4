//! Properties of scans → grids on generated scans (proptest), honest and
//! lying (issue #21 items 1 and 2): either the scan is refused with a reason
//! that names the field, or every obstacle cell lies where the scan's own
//! angles put its hits — beam i at `angle_min + i·angle_increment`, range r,
//! with `angle_max` agreeing on where the last beam is — and its `range_max`
//! reaches as far as the robot needs to stop.

mod common;

use convoi_core::grid::{GridBuilder, GridOptions};
use convoi_core::scan::{LaserScan, Reading, classify};
use proptest::prelude::*;

/// The range the generated robot needs to stop within (as `GridOptions::min_range_max`).
const STOP: f64 = 0.32;

/// One range: mostly finite (some below `range_min`, some beyond `range_max`), some special.
fn range() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => 0.0f32..12.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
    ]
}

/// How the header's `angle_max` relates to the `n` ranges.
#[derive(Debug, Clone, Copy)]
enum AngleMax {
    /// The last beam's angle.
    Honest,
    /// The angles of this many beams (e.g. twice or half `n`).
    Beams(f64),
    /// Any angle at all.
    Any(f32),
    /// Left at 0 (a JSON scan without it, a careless driver).
    Zero,
}

fn angle_max() -> impl Strategy<Value = AngleMax> {
    prop_oneof![
        4 => Just(AngleMax::Honest),
        3 => prop_oneof![Just(2.0), Just(0.5), Just(1.5), 0.1f64..4.0].prop_map(AngleMax::Beams),
        1 => (-4.0f32..4.0).prop_map(AngleMax::Any),
        1 => Just(AngleMax::Zero),
    ]
}

fn scan() -> impl Strategy<Value = LaserScan> {
    (
        -3.2f32..3.2,
        prop_oneof![0.002f32..0.05, -0.05f32..-0.002],
        prop::collection::vec(range(), 1..800),
        angle_max(),
        prop_oneof![Just(-2i64), Just(-1), Just(0), Just(0), Just(1), Just(2)],
        0.0f32..0.5,
        prop_oneof![0.01f32..0.4, 0.4f32..12.0, 0.4f32..12.0],
    )
        .prop_map(|(angle_min, inc, ranges, how, off, range_min, range_max)| {
            let n = ranges.len();
            let beams = |k: f64| angle_min + inc * (k - 1.0).max(0.0) as f32;
            let angle_max = match how {
                AngleMax::Honest => beams(n as f64 + off as f64),
                AngleMax::Beams(f) => beams((n as f64 * f).round()),
                AngleMax::Any(a) => a,
                AngleMax::Zero => 0.0,
            };
            LaserScan {
                angle_min,
                angle_max,
                angle_increment: inc,
                time_increment: 0.0,
                scan_time: 0.1,
                range_min,
                range_max: range_max.max(range_min + 0.001),
                ranges,
                intensities: vec![],
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn a_scan_is_refused_with_a_reason_or_its_hits_are_where_its_angles_say(s in scan()) {
        let mut b = GridBuilder::new(GridOptions { min_range_max: STOP, ..common::options(0.2) });
        let mut map = b.new_map();
        let result = b.build(&s, &mut map);
        let Ok(stats) = result else {
            let reason = result.unwrap_err().to_string();
            prop_assert!(reason.starts_with("LaserScan"), "{reason}");
            return Ok(());
        };
        // The header agrees with itself: the last beam, placed by the
        // increment, is where angle_max says (within the one beam of slack
        // and half a beam of rounding).
        let n = s.ranges.len() as f64;
        let last = s.angle_min as f64 + s.angle_increment as f64 * (n - 1.0);
        let off = (s.angle_max as f64 - last) / s.angle_increment.abs() as f64;
        prop_assert!(off.abs() <= 1.5 + 1e-3, "angle_max is {off:.2} beams from the last beam");
        // It reaches as far as the robot needs to stop.
        prop_assert!(s.range_max as f64 >= STOP, "range_max {}", s.range_max);

        // Every hit marks a cell at (or next to, for rounding) its point, and
        // every marked cell is at (or next to) a hit.
        let g = *map.geometry();
        let size = g.n();
        let mut expected = vec![false; size * size];
        for (i, &r) in s.ranges.iter().enumerate() {
            let Reading::Hit(r) = classify(r, s.range_min, s.range_max) else { continue };
            let a = s.angle_min as f64 + s.angle_increment as f64 * i as f64;
            let (x, y) = (r as f64 * a.cos(), r as f64 * a.sin());
            let Some((ix, iy)) = g.cell_of(x, y) else { continue };
            let near = neighbours(ix, iy, size).any(|(jx, jy)| map.occupied()[g.index(jx, jy)] != 0);
            prop_assert!(near, "beam {i} (r {r}, {a:.4} rad): no obstacle near ({x:.3}, {y:.3})");
            for (jx, jy) in neighbours(ix, iy, size) {
                expected[g.index(jx, jy)] = true;
            }
        }
        for (k, &o) in map.occupied().iter().enumerate() {
            prop_assert!(o == 0 || expected[k], "cell {:?} is marked but no hit is there", (k % size, k / size));
        }
        // Every hit beam is counted, inside the grid or out.
        let hit_beams = s.ranges.iter()
            .filter(|&&r| matches!(classify(r, s.range_min, s.range_max), Reading::Hit(_)))
            .count();
        prop_assert_eq!(stats.hits + stats.hits_outside, hit_beams);
    }
}

/// Cell `(ix, iy)` and its eight neighbours inside a grid of `n` × `n`.
fn neighbours(ix: usize, iy: usize, n: usize) -> impl Iterator<Item = (usize, usize)> {
    let xs = ix.saturating_sub(1)..=(ix + 1).min(n - 1);
    xs.flat_map(move |x| (iy.saturating_sub(1)..=(iy + 1).min(n - 1)).map(move |y| (x, y)))
}
