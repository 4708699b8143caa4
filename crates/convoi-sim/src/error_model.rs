//! THE VLM ERROR MODEL: a stand-in for a large VLM's mistakes, not a VLM.
//!
//! The ground-truth annotator ([`Annotator`]) answers what a careful person
//! would pick, every time, after a fixed latency. Compared with itself, the
//! paper's Table I then says nothing (error 0, cosine 1, no unacceptable
//! path). The error model wraps the annotator's answer and, with seeded
//! probabilities, makes the mistakes the paper reports real VLMs making:
//!
//! - **an unacceptable marker**: one pick (or more) is replaced by a marker of
//!   the same candidate row that the annotator rejects
//!   ([`MarkerVerdict::rejection`] is `Some`): on unacceptable ground or an
//!   obstacle first, else in a forbidden region, else too close to something.
//!   Without a rejected marker in the row nothing is replaced: the rate that
//!   arrives is at most the profile's (with visual marking on, the image often
//!   has no number on unacceptable ground to pick);
//! - **numbers off the image**: one pick (or more) becomes a number greater
//!   than the table's length; the real parser drops those (and refuses an
//!   answer with nothing else);
//! - **nothing usable**: an empty or garbled text without a number;
//! - **much slower**: the latency times [`ProfileParams::slow_factor`].
//!
//! Every answer is a text (`"The reference path is [3, 8, 14]."`) for the
//! daemon to read with the real parser (`convoi_vlm::parse_answer`), as a
//! VLM's would be. Latencies are lognormal, calibrated so that their mean is
//! the paper's inference time. Everything is drawn from a ChaCha8 stream
//! keyed by the run's seed, the scenario's name and the query's id, so a run
//! is reproducible, the draws of one query do not depend on the others, the
//! methods of one scenario and seed see the same draws (a paired
//! comparison), and scenarios do not share theirs.
//!
//! # Profiles and where their numbers come from
//!
//! The rates per scenario family are the paper's Table I (GPT-4V rows; the
//! paper's scenarios 1–4 are the families corridor, people, terrain,
//! crosswalk; detour, the paper's "novel scenario", is not in Table I and
//! gets the mean of the four). `docs/eval.md` ("The VLM error model (a
//! stand-in)") has the same table.
//!
//! | profile | Table I row | % unacceptable paths (1 / 2 / 3 / 4) | inference time, s (1 / 2 / 3 / 4) |
//! |---|---|---|---|
//! | `gpt4v` | GPT4 w. CoNVOI | 0.0 / 16.7 / 8.3 / 5.5 | 3.48 / 3.28 / 4.15 / 4.83 |
//! | `no-mmvm` | GPT4 w/o MMVM w. CbP | 91.3 / 79.8 / 36.6 / 19.0 | 4.86 / 4.69 / 5.60 / 4.89 |
//! | `no-cbp` | GPT4 w. MMVM w/o CbP | 0.0 / 22.3 / 12.5 / 16.6 | 4.10 / 4.46 / 5.46 / 4.95 |
//! | `none` | — | the annotator unchanged | the annotator's latency |
//!
//! The paper does not report the rest; these are this model's assumptions,
//! the same in every profile: answers without a usable number 2 %, numbers off
//! the image 2 %, slow answers 3 % at 4 × the latency, a latency spread (σ of
//! the log) of 0.25, and each further pick of an answer with an unacceptable
//! marker replaced too with probability 0.25.

use crate::annotator::{Annotator, MarkerVerdict, Rejection};
use crate::rules::RulesView;
use crate::scenario::Family;
use convoi_core::frames::Pose2;
use convoi_core::marking::MarkerTable;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal};
use std::fmt;
use std::str::FromStr;

/// A named set of error rates and latencies (see the module docs for the sources).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ErrorProfile {
    /// No errors: the ground-truth annotator's answers and latency, unchanged.
    #[default]
    None,
    /// The paper's Table I, GPT-4V with CoNVOI (MMVM and CbP).
    Gpt4v,
    /// The paper's Table I, GPT-4V without multi-modal visual marking (numbers
    /// on obstacles too): unacceptable markers picked at 19–91 %.
    NoMmvm,
    /// The paper's Table I, GPT-4V without context-based prompting.
    NoCbp,
}

impl ErrorProfile {
    /// Every profile.
    pub const ALL: [ErrorProfile; 4] = [
        ErrorProfile::None,
        ErrorProfile::Gpt4v,
        ErrorProfile::NoMmvm,
        ErrorProfile::NoCbp,
    ];

    /// The name on the command line (`--vlm-model NAME`).
    pub fn name(self) -> &'static str {
        match self {
            ErrorProfile::None => "none",
            ErrorProfile::Gpt4v => "gpt4v",
            ErrorProfile::NoMmvm => "no-mmvm",
            ErrorProfile::NoCbp => "no-cbp",
        }
    }

    /// The profile named `name` (as [`ErrorProfile::name`] spells it; case
    /// and `_`/`-` do not matter).
    pub fn parse(name: &str) -> Result<ErrorProfile, String> {
        let wanted = name.trim().to_ascii_lowercase().replace('_', "-");
        ErrorProfile::ALL
            .into_iter()
            .find(|p| p.name() == wanted)
            .ok_or_else(|| {
                let names: Vec<&str> = ErrorProfile::ALL.iter().map(|p| p.name()).collect();
                format!(
                    "no VLM error model {name:?}: the profiles are {}",
                    names.join(", ")
                )
            })
    }

    /// The row of the paper's Table I the profile is calibrated to.
    pub fn paper_row(self) -> &'static str {
        match self {
            ErrorProfile::None => "none (the ground-truth annotator unchanged)",
            ErrorProfile::Gpt4v => "GPT4 w. CoNVOI",
            ErrorProfile::NoMmvm => "GPT4 w/o MMVM w. CbP",
            ErrorProfile::NoCbp => "GPT4 w. MMVM w/o CbP",
        }
    }

    /// The profile's parameters (`None` for [`ErrorProfile::None`]).
    pub fn params(self) -> Option<ProfileParams> {
        match self {
            ErrorProfile::None => None,
            ErrorProfile::Gpt4v => Some(GPT4V),
            ErrorProfile::NoMmvm => Some(NO_MMVM),
            ErrorProfile::NoCbp => Some(NO_CBP),
        }
    }
}

impl fmt::Display for ErrorProfile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ErrorProfile {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ErrorProfile::parse(s)
    }
}

/// The paper's Table I figures for one scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FamilyRates {
    /// Share of answers with an unacceptable marker (Table I, "% unacceptable paths" / 100).
    pub unacceptable: f64,
    /// Mean inference time, seconds (Table I, "Inference Time").
    pub inference_mean_s: f64,
}

/// The parameters of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileParams {
    /// Table I's figures for the paper's scenarios 1–4: corridor, people,
    /// terrain, crosswalk (detour gets their mean).
    pub table_i: [FamilyRates; 4],
    /// Share of answers with nothing usable (empty or garbled text). Assumed.
    pub unusable: f64,
    /// Share of answers with numbers off the image. Assumed.
    pub off_image: f64,
    /// Share of answers that take [`Self::slow_factor`] times as long. Assumed.
    pub slow: f64,
    /// How much longer a slow answer takes. Assumed.
    pub slow_factor: f64,
    /// σ of the latency's logarithm (its spread). Assumed.
    pub latency_sigma: f64,
    /// In an answer with an unacceptable marker, the probability that each
    /// further pick is replaced too. Assumed.
    pub extra_unacceptable: f64,
}

/// The rates this model assumes where the paper reports nothing.
const ASSUMED: ProfileParams = ProfileParams {
    table_i: [FamilyRates {
        unacceptable: 0.0,
        inference_mean_s: 5.0,
    }; 4],
    unusable: 0.02,
    off_image: 0.02,
    slow: 0.03,
    slow_factor: 4.0,
    latency_sigma: 0.25,
    extra_unacceptable: 0.25,
};

const fn rates(unacceptable: f64, inference_mean_s: f64) -> FamilyRates {
    FamilyRates {
        unacceptable,
        inference_mean_s,
    }
}

/// Table I, "GPT4 w. CoNVOI": unacceptable 0.0 / 0.167 / 0.083 / 0.055,
/// inference 3.48 / 3.28 / 4.15 / 4.83 s in scenarios 1–4.
const GPT4V: ProfileParams = ProfileParams {
    table_i: [
        rates(0.0, 3.48),
        rates(0.167, 3.28),
        rates(0.083, 4.15),
        rates(0.055, 4.83),
    ],
    ..ASSUMED
};

/// Table I, "GPT4 w/o MMVM w. CbP": unacceptable 0.913 / 0.798 / 0.366 /
/// 0.190, inference 4.86 / 4.69 / 5.60 / 4.89 s in scenarios 1–4.
const NO_MMVM: ProfileParams = ProfileParams {
    table_i: [
        rates(0.913, 4.86),
        rates(0.798, 4.69),
        rates(0.366, 5.60),
        rates(0.190, 4.89),
    ],
    ..ASSUMED
};

/// Table I, "GPT4 w. MMVM w/o CbP": unacceptable 0.0 / 0.223 / 0.125 / 0.166,
/// inference 4.10 / 4.46 / 5.46 / 4.95 s in scenarios 1–4.
const NO_CBP: ProfileParams = ProfileParams {
    table_i: [
        rates(0.0, 4.10),
        rates(0.223, 4.46),
        rates(0.125, 5.46),
        rates(0.166, 4.95),
    ],
    ..ASSUMED
};

impl ProfileParams {
    /// Table I's figures for `family` (detour: the mean of scenarios 1–4).
    pub fn rates(&self, family: Family) -> FamilyRates {
        let k = match family {
            Family::Corridor => 0,
            Family::People => 1,
            Family::Terrain => 2,
            Family::Crosswalk => 3,
            Family::Detour => {
                let n = self.table_i.len() as f64;
                return FamilyRates {
                    unacceptable: self.table_i.iter().map(|r| r.unacceptable).sum::<f64>() / n,
                    inference_mean_s: self.table_i.iter().map(|r| r.inference_mean_s).sum::<f64>()
                        / n,
                };
            }
        };
        self.table_i[k]
    }

    /// The median latency of a normal (not slow) answer in `family`, seconds:
    /// chosen so that the mean over all answers, slow ones included, is
    /// Table I's inference time: `mean / (exp(σ²/2) · (1 + slow · (slow_factor − 1)))`.
    pub fn median_latency_s(&self, family: Family) -> f64 {
        let mean = self.rates(family).inference_mean_s;
        let lognormal_mean = (0.5 * self.latency_sigma * self.latency_sigma).exp();
        let slow_mean = 1.0 + self.slow * (self.slow_factor - 1.0);
        mean / (lognormal_mean * slow_mean)
    }
}

/// One query as the error model sees it.
#[derive(Debug, Clone, Copy)]
pub struct ModelQuery<'a> {
    /// The annotator whose verdicts say which markers are unacceptable.
    pub annotator: &'a Annotator,
    /// The rules of the world the image was taken in.
    pub rules: RulesView<'a>,
    /// The scenario's family (which of Table I's scenarios calibrates the rates).
    pub family: Family,
    /// The marked image's table.
    pub table: &'a MarkerTable,
    /// The robot's pose at capture, world frame.
    pub pose: Pose2,
    /// The annotator's answer to wrap, near to far.
    pub picks: &'a [u32],
    /// The scenario's name (part of the random stream's key).
    pub scenario: &'a str,
    /// The run's seed.
    pub seed: u64,
    /// The query's id.
    pub id: u64,
}

/// The mistakes the model made in one answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Mistakes {
    /// Nothing usable was answered (empty or garbled text).
    pub unusable: bool,
    /// An unacceptable marker was drawn for this answer.
    pub unacceptable_drawn: bool,
    /// How many picks were replaced by unacceptable markers (0 when drawn
    /// but no row of the picks had one).
    pub unacceptable: usize,
    /// How many numbers off the image the answer names.
    pub off_image: usize,
    /// The answer took much longer.
    pub slow: bool,
}

/// What the error model answers to one query.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelAnswer {
    /// The answer text, for the real parser; `None` when the annotator found
    /// no acceptable marker and the model added nothing (no answer to parse).
    pub text: Option<String>,
    /// Seconds from the query to the answer (sim time).
    pub latency_s: f64,
    /// The mistakes in it.
    pub mistakes: Mistakes,
}

/// The VLM error model (a stand-in for a VLM's mistakes, not a VLM).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ErrorModel {
    profile: ErrorProfile,
}

/// Keeps the model's draws apart from the world's (which seed ChaCha8 with
/// the run's seed itself).
const DOMAIN: u64 = 0x4552_524F_524D_444C; // "ERRORMDL"

/// Texts a VLM answers when nothing usable comes back (none holds a number).
const UNUSABLE: [&str; 4] = [
    "",
    "I'm sorry, but I can't determine a safe path from this image.",
    "{\"choices\": [{\"message\": {\"content\": null}}]}",
    "The reference path is [ , , ].",
];

/// How bad a rejected marker is to pick: unacceptable ground or an obstacle
/// first (what the paper counts), then a forbidden region, then too close.
fn severity(r: Rejection) -> u8 {
    match r {
        Rejection::UnacceptableGround => 0,
        Rejection::Forbidden => 1,
        Rejection::TooClose => 2,
    }
}

/// The answer text a VLM would write for `numbers`.
pub fn answer_text(numbers: &[u32]) -> String {
    let list: Vec<String> = numbers.iter().map(u32::to_string).collect();
    format!("The reference path is [{}].", list.join(", "))
}

impl ErrorModel {
    /// The model with `profile`.
    pub fn new(profile: ErrorProfile) -> ErrorModel {
        ErrorModel { profile }
    }

    /// Its profile.
    pub fn profile(&self) -> ErrorProfile {
        self.profile
    }

    /// A short name for logs and results: says plainly this is a stand-in.
    pub fn label(&self) -> String {
        format!(
            "VLM error model {} (a stand-in for a VLM's mistakes)",
            self.profile
        )
    }

    /// The random stream of query `id` in the run of `scenario` seeded `seed`.
    fn rng(scenario: &str, seed: u64, id: u64) -> ChaCha8Rng {
        // FNV-1a: a hash of the name that is the same on every platform and release.
        let name = scenario.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        });
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ DOMAIN ^ name);
        rng.set_stream(id);
        rng
    }

    /// The model's answer to `q`: the annotator's picks with the profile's
    /// mistakes, after a drawn latency. The same seed and id give the same
    /// answer; [`ErrorProfile::None`] gives the annotator's picks after its latency.
    pub fn answer(&self, q: &ModelQuery<'_>) -> ModelAnswer {
        let plain = |picks: &[u32]| (!picks.is_empty()).then(|| answer_text(picks));
        let Some(p) = self.profile.params() else {
            return ModelAnswer {
                text: plain(q.picks),
                latency_s: q.annotator.latency(),
                mistakes: Mistakes::default(),
            };
        };
        let rates = p.rates(q.family);
        let mut rng = Self::rng(q.scenario, q.seed, q.id);
        // Fixed draws first, so which mistakes happen and how long the answer
        // takes do not depend on the image.
        let u_unusable: f64 = rng.random();
        let u_off: f64 = rng.random();
        let u_unacceptable: f64 = rng.random();
        let u_slow: f64 = rng.random();
        let median = p.median_latency_s(q.family);
        let base = LogNormal::new(median.max(1e-3).ln(), p.latency_sigma)
            .map_or(median, |d| d.sample(&mut rng));
        let mut mistakes = Mistakes {
            unusable: u_unusable < p.unusable,
            unacceptable_drawn: u_unacceptable < rates.unacceptable,
            slow: u_slow < p.slow,
            ..Mistakes::default()
        };
        let mut latency_s = if mistakes.slow {
            base * p.slow_factor
        } else {
            base
        };
        if !latency_s.is_finite() || latency_s < 0.0 {
            latency_s = median;
        }
        if mistakes.unusable {
            let k = rng.random_range(0..UNUSABLE.len());
            mistakes.unacceptable_drawn = false;
            return ModelAnswer {
                text: Some(UNUSABLE[k].to_string()),
                latency_s,
                mistakes,
            };
        }
        let mut picks = q.picks.to_vec();
        if mistakes.unacceptable_drawn {
            mistakes.unacceptable = replace_unacceptable(q, &p, &mut picks, &mut rng);
        }
        if u_off < p.off_image {
            mistakes.off_image = off_image(q.table.len(), &mut picks, &mut rng);
        }
        ModelAnswer {
            text: plain(&picks),
            latency_s,
            mistakes,
        }
    }
}

/// The rejected markers of `row`, the most severe kind only.
fn worst_in_row(verdicts: &[MarkerVerdict], row: usize) -> Vec<u32> {
    let rejected = || {
        verdicts
            .iter()
            .filter(move |v| v.row == row)
            .filter_map(|v| v.rejection.map(|r| (severity(r), v.number)))
    };
    let Some(worst) = rejected().map(|(s, _)| s).min() else {
        return Vec::new();
    };
    rejected()
        .filter(|&(s, _)| s == worst)
        .map(|(_, n)| n)
        .collect()
}

/// Replaces one pick (or more) by a rejected marker of its row; returns how
/// many. With no picks, answers one rejected marker of the nearest row that has one.
fn replace_unacceptable(
    q: &ModelQuery<'_>,
    p: &ProfileParams,
    picks: &mut Vec<u32>,
    rng: &mut ChaCha8Rng,
) -> usize {
    let verdicts = q.annotator.verdicts(q.rules, q.table, q.pose);
    let row_of = |n: u32| verdicts.iter().find(|v| v.number == n).map(|v| v.row);
    let choose = |cands: &[u32], rng: &mut ChaCha8Rng| -> Option<u32> {
        (!cands.is_empty()).then(|| cands[rng.random_range(0..cands.len())])
    };
    if picks.is_empty() {
        let mut rows: Vec<usize> = verdicts
            .iter()
            .filter(|v| v.rejection.is_some())
            .map(|v| v.row)
            .collect();
        rows.sort_unstable();
        return match rows
            .first()
            .and_then(|&r| choose(&worst_in_row(&verdicts, r), rng))
        {
            Some(n) => {
                picks.push(n);
                1
            }
            None => 0,
        };
    }
    // The picks whose row has a rejected marker, and those markers.
    let eligible: Vec<(usize, Vec<u32>)> = picks
        .iter()
        .enumerate()
        .filter_map(|(i, &n)| {
            let cands = worst_in_row(&verdicts, row_of(n)?);
            (!cands.is_empty()).then_some((i, cands))
        })
        .collect();
    if eligible.is_empty() {
        return 0;
    }
    let first = rng.random_range(0..eligible.len());
    let mut replaced = 0;
    for (k, (i, cands)) in eligible.iter().enumerate() {
        let extra: f64 = rng.random();
        if (k == first || extra < p.extra_unacceptable)
            && let Some(n) = choose(cands, rng)
        {
            picks[*i] = n;
            replaced += 1;
        }
    }
    replaced
}

/// Replaces one pick (or more) by a number off the image (greater than
/// `markers`); returns how many numbers off the image the answer names.
fn off_image(markers: usize, picks: &mut Vec<u32>, rng: &mut ChaCha8Rng) -> usize {
    let n = u32::try_from(markers)
        .unwrap_or(u32::MAX / 4)
        .min(u32::MAX / 4);
    let off = |rng: &mut ChaCha8Rng| n + 1 + rng.random_range(0..n.max(1) * 2);
    if picks.is_empty() {
        picks.push(off(rng));
        return 1;
    }
    let first = rng.random_range(0..picks.len());
    let mut count = 0;
    for (i, pick) in picks.iter_mut().enumerate() {
        let u: f64 = rng.random();
        if i == first || u < 0.5 {
            *pick = off(rng);
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{SimOptions, World};
    use convoi_core::config::{PlatformConfig, parse_platform};

    fn turtlebot() -> PlatformConfig {
        parse_platform(include_str!("../../../config/turtlebot2.toml"))
            .unwrap_or_else(|e| panic!("turtlebot2.toml: {e}"))
    }

    fn world(name: &str) -> World {
        let scenario = crate::builtin(name)
            .unwrap_or_else(|| panic!("no scenario {name}"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        World::new(scenario, &turtlebot(), SimOptions::with_seed(1))
    }

    /// A table of 3 rows × 6 columns ahead of the robot, 2.5 m × 2 m apart:
    /// in a corridor, the outer columns lie beyond the walls.
    fn table() -> MarkerTable {
        convoi_core::synthetic::marker_lattice(3, 6, 2.5, 2.0)
    }

    struct Fixture {
        world: World,
        table: MarkerTable,
        pose: Pose2,
        annotator: Annotator,
        picks: Vec<u32>,
    }

    fn fixture(name: &str) -> Fixture {
        let world = world(name);
        let table = table();
        let pose = world.robot_pose();
        let annotator = Annotator::new(5.0);
        let picks = annotator.answer(world.rules(), &table, pose);
        Fixture {
            world,
            table,
            pose,
            annotator,
            picks,
        }
    }

    impl Fixture {
        fn ask(&self, profile: ErrorProfile, family: Family, seed: u64, id: u64) -> ModelAnswer {
            ErrorModel::new(profile).answer(&ModelQuery {
                annotator: &self.annotator,
                rules: self.world.rules(),
                family,
                table: &self.table,
                pose: self.pose,
                picks: &self.picks,
                scenario: self.world.scenario().name(),
                seed,
                id,
            })
        }
    }

    /// The numbers of an answer text (the daemon reads them with the real parser).
    fn numbers(text: &str) -> Vec<u32> {
        text.split(|c: char| !c.is_ascii_digit())
            .filter_map(|s| s.parse().ok())
            .collect()
    }

    #[test]
    fn profiles_have_names_and_cite_table_i() {
        for p in ErrorProfile::ALL {
            assert_eq!(ErrorProfile::parse(p.name()), Ok(p));
            assert_eq!(p.to_string().parse::<ErrorProfile>(), Ok(p));
        }
        assert_eq!(ErrorProfile::parse("NO_MMVM"), Ok(ErrorProfile::NoMmvm));
        let e = ErrorProfile::parse("gpt5").err().unwrap_or_default();
        assert!(e.contains("gpt4v") && e.contains("no-cbp"), "{e}");
        assert!(ErrorProfile::None.params().is_none());
        let g = GPT4V;
        assert_eq!(g.rates(Family::People).unacceptable, 0.167);
        assert_eq!(g.rates(Family::Crosswalk).inference_mean_s, 4.83);
        assert!((g.rates(Family::Detour).inference_mean_s - 3.935).abs() < 1e-9);
        assert_eq!(NO_MMVM.rates(Family::Corridor).unacceptable, 0.913);
        assert_eq!(NO_CBP.rates(Family::Terrain).inference_mean_s, 5.46);
        assert!(
            ErrorModel::new(ErrorProfile::Gpt4v)
                .label()
                .contains("stand-in")
        );
    }

    #[test]
    fn the_same_seed_and_query_give_the_same_answer() {
        let f = fixture("corridor_right");
        assert!(!f.picks.is_empty(), "the annotator picks on the test table");
        for profile in [ErrorProfile::Gpt4v, ErrorProfile::NoMmvm] {
            let mut differ = 0;
            for id in 1..=50 {
                let a = f.ask(profile, Family::Corridor, 7, id);
                assert_eq!(a, f.ask(profile, Family::Corridor, 7, id));
                differ += usize::from(a != f.ask(profile, Family::Corridor, 8, id));
            }
            assert!(
                differ > 40,
                "{profile}: another seed, other answers ({differ})"
            );
        }
    }

    #[test]
    fn streams_differ_by_seed_scenario_and_query() {
        let first = |scenario: &str, seed: u64, id: u64| -> u64 {
            ErrorModel::rng(scenario, seed, id).random()
        };
        let base = first("crosswalk", 1, 3);
        assert_eq!(base, first("crosswalk", 1, 3));
        assert_ne!(base, first("crosswalk_wide", 1, 3));
        assert_ne!(base, first("crosswalk", 2, 3));
        assert_ne!(base, first("crosswalk", 1, 4));
    }

    #[test]
    fn none_is_the_annotator() {
        let f = fixture("corridor_right");
        for id in 1..=20 {
            let a = f.ask(ErrorProfile::None, Family::Corridor, 3, id);
            assert_eq!(a.latency_s, 5.0);
            assert_eq!(a.mistakes, Mistakes::default());
            let text = a.text.unwrap_or_default();
            assert_eq!(numbers(&text), f.picks, "{text}");
        }
    }

    /// Over many queries each mistake comes at the profile's rate, and the
    /// latencies' mean is Table I's inference time.
    #[test]
    fn rates_and_latency_match_the_profile() {
        let f = fixture("corridor_right");
        const N: u64 = 4000;
        for (profile, family) in [
            (ErrorProfile::NoMmvm, Family::Corridor),
            (ErrorProfile::Gpt4v, Family::People),
            (ErrorProfile::NoCbp, Family::Crosswalk),
        ] {
            let p = profile.params().unwrap_or(ASSUMED);
            let r = p.rates(family);
            let (mut unusable, mut unacceptable, mut off, mut slow, mut latency) =
                (0.0, 0.0, 0.0, 0.0, 0.0);
            for id in 0..N {
                let a = f.ask(profile, family, 11, id);
                let m = a.mistakes;
                unusable += f64::from(u8::from(m.unusable));
                unacceptable += f64::from(u8::from(m.unacceptable > 0));
                off += f64::from(u8::from(m.off_image > 0));
                slow += f64::from(u8::from(m.slow));
                latency += a.latency_s;
                if m.unacceptable > 0 {
                    assert!(m.unacceptable_drawn);
                }
            }
            let n = N as f64;
            let answered = n - unusable;
            // 4 standard errors of a share p over n draws.
            let tol = |p: f64, n: f64| 4.0 * (p * (1.0 - p) / n).sqrt() + 1e-9;
            let close = |what: &str, got: f64, want: f64, n: f64| {
                assert!(
                    (got - want).abs() <= tol(want, n),
                    "{profile} {family}: {what} {got:.4}, profile {want:.4}"
                );
            };
            close("unusable", unusable / n, p.unusable, n);
            close(
                "unacceptable",
                unacceptable / answered,
                r.unacceptable,
                answered,
            );
            close("off image", off / answered, p.off_image, answered);
            close("slow", slow / n, p.slow, n);
            let mean = latency / n;
            assert!(
                (mean - r.inference_mean_s).abs() < 0.05 * r.inference_mean_s,
                "{profile} {family}: mean latency {mean:.3} s, Table I {} s",
                r.inference_mean_s
            );
        }
    }

    /// An unacceptable pick is a marker of the same row that the annotator rejects.
    #[test]
    fn unacceptable_picks_are_rejected_markers_of_the_same_row() {
        let f = fixture("corridor_right");
        let verdicts = f.annotator.verdicts(f.world.rules(), &f.table, f.pose);
        let verdict = |n: u32| verdicts.iter().find(|v| v.number == n).copied();
        let mut seen = 0;
        for id in 0..400 {
            let a = f.ask(ErrorProfile::NoMmvm, Family::Corridor, 5, id);
            if a.mistakes.unacceptable == 0 || a.mistakes.off_image > 0 {
                continue;
            }
            seen += 1;
            let got = numbers(&a.text.unwrap_or_default());
            assert_eq!(got.len(), f.picks.len());
            let mut replaced = 0;
            for (&n, &pick) in got.iter().zip(&f.picks) {
                let (Some(v), Some(orig)) = (verdict(n), verdict(pick)) else {
                    panic!("{n} or {pick} is not on the table");
                };
                assert_eq!(v.row, orig.row);
                if n != pick {
                    replaced += 1;
                    assert_eq!(v.rejection, Some(Rejection::UnacceptableGround), "{v:?}");
                    assert!(!f.world.scenario().is_acceptable(v.world.0, v.world.1));
                }
            }
            assert_eq!(replaced, a.mistakes.unacceptable);
        }
        assert!(seen > 200, "{seen}");
    }

    /// Numbers off the image are greater than the table's length, and every
    /// other number is one of the annotator's picks.
    #[test]
    fn numbers_off_the_image_are_beyond_the_table() {
        let f = fixture("corridor_right");
        let n = f.table.len() as u32;
        let mut seen = 0;
        for id in 0..3000 {
            let a = f.ask(ErrorProfile::Gpt4v, Family::Corridor, 2, id);
            if a.mistakes.off_image == 0 {
                continue;
            }
            seen += 1;
            let got = numbers(&a.text.unwrap_or_default());
            assert_eq!(got.iter().filter(|&&k| k > n).count(), a.mistakes.off_image);
            assert!(got.iter().all(|k| *k > n || f.picks.contains(k)));
        }
        assert!(seen > 20, "{seen}");
    }

    #[test]
    fn unusable_answers_name_no_number() {
        assert!(UNUSABLE.iter().all(|t| numbers(t).is_empty()));
        let f = fixture("corridor_right");
        let a = (0..2000)
            .map(|id| f.ask(ErrorProfile::Gpt4v, Family::Terrain, 9, id))
            .find(|a| a.mistakes.unusable);
        let text = a.and_then(|a| a.text);
        assert!(text.is_some_and(|t| numbers(&t).is_empty()));
    }

    /// With no acceptable marker the annotator answers nothing, and so does
    /// the model unless it makes a mistake.
    #[test]
    fn no_picks_stay_no_answer_without_a_mistake() {
        let mut f = fixture("corridor_right");
        f.picks.clear();
        for id in 0..200 {
            let a = f.ask(ErrorProfile::Gpt4v, Family::Corridor, 4, id);
            let m = a.mistakes;
            if !(m.unusable || m.off_image > 0 || m.unacceptable > 0) {
                assert_eq!(a.text, None);
            } else {
                assert!(a.text.is_some());
            }
        }
    }
}
