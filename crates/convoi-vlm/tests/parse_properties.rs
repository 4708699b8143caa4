//! Properties of the answer parser: total on any input, lists round-trip,
//! out-of-range numbers are always reported.

use convoi_vlm::{MAX_MARKERS, ParseError, parse_answer};
use proptest::prelude::*;

/// A marker count and a list of distinct markers on the image, in random order.
fn markers_and_list() -> impl Strategy<Value = (u32, Vec<u32>)> {
    (1u32..=60).prop_flat_map(|n| {
        (
            Just(n),
            proptest::sample::subsequence((1..=n).collect::<Vec<_>>(), 1..=(n as usize).min(12))
                .prop_shuffle(),
        )
    })
}

fn join(list: &[u32], sep: &str) -> String {
    list.iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(sep)
}

/// The shapes models answer in.
fn formats(list: &[u32]) -> Vec<String> {
    let json = format!("[{}]", join(list, ", "));
    let prose = match list {
        [one] => format!("I'd go to {one}."),
        [init @ .., last] => format!("I'd go {}, and then {last}.", join(init, ", then ")),
        [] => String::new(),
    };
    vec![
        json.clone(),
        format!("[{}]", join(list, ",")),
        format!("```json\n{json}\n```"),
        format!("Sure! Here is the path:\n```\n{}\n```", join(list, ", ")),
        format!("{{\"path\": {json}, \"reason\": \"keeps right\"}}"),
        format!("The robot should follow {json}."),
        prose,
        join(list, " "),
        format!("<think>option [1] is grass</think>{json}"),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>(), markers in 0u32..=(MAX_MARKERS + 5)) {
        let _ = parse_answer(&text, markers);
    }

    #[test]
    fn answer_like_text_never_panics(
        text in r"[\[\]{}0-9 ,.\-–to`\n\x22a-z:<>/]{0,200}",
        markers in 1u32..=40,
    ) {
        match parse_answer(&text, markers) {
            Ok(p) => {
                prop_assert!(!p.numbers.is_empty());
                prop_assert!(p.numbers.iter().all(|&n| (1..=markers).contains(&n)));
                let mut seen = p.numbers.clone();
                seen.sort_unstable();
                seen.dedup();
                prop_assert_eq!(seen.len(), p.numbers.len(), "a marker kept twice");
                prop_assert!(p.dropped.iter().all(|&d| d < 1 || d > i64::from(markers)));
            }
            Err(ParseError::NoneValid { dropped, .. }) => prop_assert!(!dropped.is_empty()),
            Err(_) => {}
        }
    }

    #[test]
    fn a_formatted_list_round_trips((markers, list) in markers_and_list()) {
        for text in formats(&list) {
            let parsed = parse_answer(&text, markers);
            prop_assert_eq!(
                parsed.as_ref().map(|p| p.numbers.clone()),
                Ok(list.clone()),
                "text: {:?}", text
            );
            let p = parsed.unwrap();
            prop_assert!(p.dropped.is_empty() && p.repeated.is_empty(), "{:?}", text);
        }
    }

    #[test]
    fn out_of_range_numbers_are_always_reported(
        (markers, list) in markers_and_list(),
        extra in proptest::collection::vec(prop_oneof![Just(0i64), -1000i64..0, 61i64..100_000], 1..6),
        positions in proptest::collection::vec(any::<prop::sample::Index>(), 6),
    ) {
        let mut mixed: Vec<i64> = list.iter().map(|&v| i64::from(v)).collect();
        for (e, at) in extra.iter().zip(&positions) {
            mixed.insert(at.index(mixed.len() + 1), *e);
        }
        let text = format!("[{}]", mixed.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "));
        let p = parse_answer(&text, markers).expect("valid numbers remain");
        prop_assert_eq!(&p.numbers, &list, "{}", text);
        for e in &extra {
            prop_assert!(p.dropped.contains(e), "{} not reported in {:?} ({})", e, p.dropped, text);
        }

        // With only out-of-range numbers the answer is an error that names them.
        let text = format!("[{}]", extra.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "));
        match parse_answer(&text, markers) {
            Err(ParseError::NoneValid { dropped, .. }) => {
                for e in &extra {
                    prop_assert!(dropped.contains(e));
                }
            }
            other => prop_assert!(false, "{:?} gave {:?}", text, other),
        }
    }

    #[test]
    fn ranges_expand_in_the_written_direction(
        (markers, a, b) in (2u32..=60).prop_flat_map(|n| (Just(n), 1..=n, 1..=n)),
    ) {
        prop_assume!(a != b);
        let expected: Vec<u32> = if a < b { (a..=b).collect() } else { (b..=a).rev().collect() };
        for text in [format!("{a}-{b}"), format!("{a} to {b}"), format!("[{a}..{b}]")] {
            prop_assert_eq!(parse_answer(&text, markers).map(|p| p.numbers), Ok(expected.clone()), "{}", text);
        }
    }
}
