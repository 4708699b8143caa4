//! # convoi-sim
//!
//! The simulated world for `convoi demo`, `convoi eval` and closed-loop
//! tests: a deterministic 2-D world with the sensors a CoNVOI robot has,
//! good enough that the pipeline cannot tell it from a robot at the I/O seam.
//!
//! - [`Scenario`]: terrain regions with context labels, walls, obstacles,
//!   pedestrians, detour signs, start, goal and the reference route of a
//!   careful human teleoperator; parsed from TOML and validated
//!   (`docs/scenarios.md` documents every key). [`builtin_scenarios`] are the
//!   files of `config/scenarios/`, compiled in.
//! - [`World`]: a unicycle robot with the platform's limits, collisions,
//!   pedestrians, odometry with optional drift, a sim clock, the lidar
//!   ([`World::scan`], parry2d ray casts) and the camera ([`World::render`], a
//!   pinhole ray caster with the platform's `[camera]` model), all
//!   deterministic from [`SimOptions::seed`].
//! - [`Annotator`]: THE GROUND-TRUTH ANNOTATOR, a stand-in for a large VLM
//!   (and, through the world's ground truth, for CLIP). It is not a VLM. It
//!   picks by the scenario's rules ([`RulesView`]: acceptable ground and
//!   behaviour regions toward the goal) and cannot see the reference route.
//! - [`ErrorModel`]: THE VLM ERROR MODEL, a stand-in for a VLM's mistakes
//!   (not a VLM): it wraps the annotator's answers with seeded unacceptable
//!   picks, numbers off the image, unusable answers and slow ones, in
//!   profiles calibrated to the paper's Table I.
#![forbid(unsafe_code)]

mod annotator;
mod behaviour;
mod bodies;
mod camera;
mod error;
mod error_model;
pub mod faults;
pub mod geometry;
mod lidar;
mod people;
mod render_scale;
mod rules;
mod scenario;
mod top_down;
mod world;

pub use annotator::{Annotator, MarkerVerdict, Rejection};
pub use behaviour::{
    BEHAVIOUR_SAMPLE_STEP, Behaviour, CORRIDOR_MIN_PREFERRED_SHARE, ClosestApproach,
    MAX_FORBIDDEN_METRES, MAX_PLAIN_ROAD_METRES, PASSING_SIDE_MIN_PREFERRED_SHARE,
    TERRAIN_MIN_PREFERRED_SHARE, TimedPoint, Verdict, behaviour, min_preferred_share, verdict,
};
pub use bodies::Body;
pub use camera::PixelHit;
pub use error::ScenarioError;
pub use error_model::{
    ErrorModel, ErrorProfile, FamilyRates, Mistakes, ModelAnswer, ModelQuery, ProfileParams,
    answer_text,
};
pub use people::Person;
pub use render_scale::scale_camera;
pub use rules::RulesView;
pub use scenario::{
    Arrow, BUILTIN, BehaviourKind, BehaviourRegion, Family, GroundIndex, Group, Obstacle,
    PaintedLine, Region, Scenario, Sign, Terrain, WalkMode, Walker, Wall, builtin,
    builtin_scenarios, resolve, try_builtin_scenarios,
};
pub use top_down::{MapView, draw_disc, draw_path, draw_thick_line};
pub use world::{OdomDrift, Odometry, SimOptions, World};
