//! The platform TOML: one file per robot, every tunable the paper names.
//!
//! Every section and key has the paper's default, so a file only needs what
//! differs; the shipped files spell everything out. Keys are snake_case;
//! lengths in metres, times in seconds, angles in degrees (suffix `_deg`).

use serde::{Deserialize, Serialize};

use crate::frames::Pose2;
use crate::grid::GridOptions;
use crate::planner::{NoAdmissiblePolicy, PlannerParams, VelocityLimits, Weights};

/// A whole platform file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct PlatformConfig {
    /// `[platform]`: what this robot is.
    pub platform: PlatformSection,
    /// `[robot]`: body and motion limits.
    pub robot: RobotSection,
    /// `[lidar]`: where the lidar sits and how its readings are read.
    pub lidar: LidarSection,
    /// `[grid]`: the occupancy grid O_t.
    pub grid: GridSection,
    /// `[planner]`: the DWA planner.
    pub planner: PlannerSection,
    /// `[marking]`: candidate grid for the marked image.
    pub marking: MarkingSection,
    /// `[reference]`: when to query, extrapolate and check patches.
    pub reference: ReferenceSection,
    /// `[contexts]`: the context catalogue.
    pub contexts: ContextsSection,
    /// `[vlm]`: the large VLM providers and how queries to them are paced.
    pub vlm: VlmSection,
    /// `[camera]`: intrinsics and pose of the camera (or a calibrated homography).
    pub camera: super::camera::CameraSection,
    /// `[clip]`: CLIP for context detection and the paved check (optional).
    pub clip: super::clip::ClipSection,
    /// `[ros]`: topics, frames, QoS and network of `convoi run`.
    pub ros: super::ros::RosSection,
    /// `[realtime]`: scheduling of the control thread on the robot.
    pub realtime: super::ros::RealtimeSection,
    /// `[record]`: MCAP recording of `convoi run`.
    pub record: super::record::RecordSection,
    /// `[live]`: the Foxglove live view.
    pub live: super::live::LiveSection,
    /// `[goal]`: when a goal is reached or fails, goals in other frames.
    pub goal: super::goal::GoalSection,
}

/// Indoors or outdoors: selects the paper's default number of marker rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum Environment {
    /// Corridors and rooms (l = 3).
    #[default]
    Indoor,
    /// Sidewalks, terrain, roads (l = 2).
    Outdoor,
}

config_words!(Environment {
    Indoor => "indoor",
    Outdoor => "outdoor",
});

/// `[platform]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlatformSection {
    /// A name for logs and recordings.
    pub name: String,
    /// Where the robot mostly drives.
    pub environment: Environment,
}

impl Default for PlatformSection {
    fn default() -> Self {
        Self {
            name: "robot".into(),
            environment: Environment::Indoor,
        }
    }
}

/// `[robot]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RobotSection {
    /// Radius of the circle that contains the robot, metres.
    pub radius: f64,
    /// Optional footprint polygon `[[x, y], …]` in the robot frame; `radius`
    /// must contain it.
    pub footprint: Option<Vec<[f64; 2]>>,
    /// Extra inflation beyond the radius, metres.
    pub inflation_margin: f64,
    /// Lowest linear velocity, m/s (0: never reverse).
    pub min_linear_velocity: f64,
    /// v_max, m/s.
    pub max_linear_velocity: f64,
    /// Largest angular speed, rad/s.
    pub max_angular_velocity: f64,
    /// Linear acceleration (and braking) limit, m/s².
    pub max_linear_acceleration: f64,
    /// Angular acceleration (and braking) limit, rad/s².
    pub max_angular_acceleration: f64,
}

impl Default for RobotSection {
    fn default() -> Self {
        Self {
            radius: 0.2,
            footprint: None,
            inflation_margin: 0.05,
            min_linear_velocity: 0.0,
            max_linear_velocity: 0.3,
            max_angular_velocity: 1.0,
            max_linear_acceleration: 0.5,
            max_angular_acceleration: 2.0,
        }
    }
}

impl RobotSection {
    /// Radius obstacles are inflated by: `radius + inflation_margin`.
    pub fn inflation_radius(&self) -> f64 {
        self.radius + self.inflation_margin
    }

    /// Distance from the robot centre to the farthest footprint vertex, if a footprint is set.
    pub fn footprint_circumradius(&self) -> Option<f64> {
        self.footprint
            .as_ref()
            .map(|f| f.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max))
    }
}

/// `[lidar]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LidarSection {
    /// Lidar position ahead of the robot centre, metres.
    pub x: f64,
    /// Lidar position left of the robot centre, metres.
    pub y: f64,
    /// Lidar yaw relative to the robot, degrees.
    pub yaw_deg: f64,
    /// Treat −inf readings ("too close to measure", REP 117) as an obstacle at
    /// `range_min`; default false, like `laser_geometry`.
    pub too_close_is_obstacle: bool,
}

impl Default for LidarSection {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            yaw_deg: 0.0,
            too_close_is_obstacle: false,
        }
    }
}

/// `[grid]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GridSection {
    /// Cells per side (the paper's n).
    pub size: usize,
    /// Cell edge, metres.
    pub resolution: f64,
}

impl Default for GridSection {
    fn default() -> Self {
        Self {
            size: 200,
            resolution: 0.05,
        }
    }
}

/// `[planner]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlannerSection {
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Rollout horizon t_hor, seconds.
    pub horizon: f64,
    /// Rollout step Δt, seconds.
    pub dt: f64,
    /// Linear velocity samples.
    pub linear_samples: usize,
    /// Angular velocity samples.
    pub angular_samples: usize,
    /// α1, heading.
    pub alpha_heading: f64,
    /// α2, obstacle.
    pub alpha_obstacle: f64,
    /// α3, velocity.
    pub alpha_velocity: f64,
    /// α4, reference path.
    pub alpha_reference: f64,
    /// θ_fov of eq. 7, degrees: the reference cost applies while |θ_goal| ≤ θ_fov.
    pub theta_fov_deg: f64,
    /// Clearance beyond which obstacles add no cost, metres.
    pub clearance_cap: f64,
    /// Distance at which the goal counts as reached, metres.
    pub goal_tolerance: f64,
    /// Cross-track distance to the reference path that costs nothing, metres.
    pub reference_tolerance: f64,
    /// What to do when no velocity is admissible.
    pub no_admissible: NoAdmissiblePolicy,
    /// Inputs older than this stop the robot, seconds.
    pub stale_after: f64,
}

impl Default for PlannerSection {
    fn default() -> Self {
        let p = PlannerParams::default();
        Self {
            rate_hz: 1.0 / p.control_period,
            horizon: p.horizon,
            dt: p.dt,
            linear_samples: p.linear_samples,
            angular_samples: p.angular_samples,
            alpha_heading: p.weights.heading,
            alpha_obstacle: p.weights.obstacle,
            alpha_velocity: p.weights.velocity,
            alpha_reference: p.weights.reference,
            theta_fov_deg: p.theta_fov.to_degrees(),
            clearance_cap: p.clearance_cap,
            goal_tolerance: p.goal_tolerance,
            reference_tolerance: p.reference_tolerance,
            no_admissible: p.no_admissible,
            stale_after: 0.5,
        }
    }
}

/// `[marking]`: the l × m candidate grid of section IV-B.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MarkingSection {
    /// l, rows of candidates; `None` means 3 indoors, 2 outdoors.
    pub rows: Option<usize>,
    /// m, columns of candidates.
    pub columns: usize,
    /// d_row, metres between rows (and to the first row).
    pub row_spacing: f64,
    /// d_col, metres between columns.
    pub column_spacing: f64,
}

impl Default for MarkingSection {
    fn default() -> Self {
        Self {
            rows: None,
            columns: 6,
            row_spacing: 2.5,
            column_spacing: 2.0,
        }
    }
}

/// `[reference]`: querying and extrapolation (sections IV-D, IV-E).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ReferenceSection {
    /// d_thresh, metres: query or extrapolate once the last reference point is this close.
    pub d_thresh: f64,
    /// t_query, seconds: the expected VLM answer time.
    pub t_query: f64,
    /// n_pat, pixels: side of the patch checked for pavement.
    pub patch_size: u32,
    /// Extrapolated points allowed on one VLM answer before the VLM is asked
    /// again although the context held (a fresh look at the scene every
    /// `max_extrapolations × marking.row_spacing` metres); 0 never extrapolates.
    pub max_extrapolations: u32,
    /// Predictive querying (beyond the paper): the path also runs out
    /// within v · t̂ (the speed times the measured answer time) when that
    /// exceeds d_thresh, so a VLM slower than d_thresh allows for still
    /// answers before the path ends. false: the paper's fixed d_thresh.
    pub predictive: bool,
    /// Seconds the reference path may lie behind the robot (nothing from
    /// its point nearest the robot on is ahead of it) before it is dropped
    /// and a new one asked for, however far its last point (beyond the
    /// paper, whose rule kept such a path for ever).
    pub behind_after: f64,
    /// The answer check (beyond the paper, `convoi_core::answer_check`):
    /// each answer's markers are checked (paved where the context asks for
    /// it, in order, no reversal, no zig-zag) before the path is driven, and
    /// a failed answer is asked again once with the failing markers left
    /// out. false: every parsable answer is driven, as in the paper.
    pub check_answers: bool,
}

impl Default for ReferenceSection {
    fn default() -> Self {
        Self {
            d_thresh: 4.0,
            t_query: 5.0,
            patch_size: 200,
            max_extrapolations: 8,
            predictive: true,
            behind_after: 3.0,
            check_answers: true,
        }
    }
}

/// `[contexts]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContextsSection {
    /// Path of the context catalogue, relative to the platform file.
    pub catalogue: String,
}

impl Default for ContextsSection {
    fn default() -> Self {
        Self {
            catalogue: "contexts/default.toml".into(),
        }
    }
}

/// `[vlm]`: the large VLM of section IV-C, queried over HTTP.
///
/// The providers are tried in order (failover). No provider is valid: the
/// simulator answers with a ground-truth annotator instead. The API key is
/// never a config value: each provider names where to read it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VlmSection {
    /// Per-request timeout, seconds (connect to last byte of the answer).
    pub timeout_s: f64,
    /// Least time between the starts of two queries, seconds (rate limit).
    pub min_interval_s: f64,
    /// Retries of one provider after a 429 or 5xx answer, before failing over.
    pub max_retries: u32,
    /// First backoff after a 429/5xx without Retry-After, seconds; doubles on each retry.
    pub backoff_initial_s: f64,
    /// Longest single wait before a retry, seconds: a longer Retry-After fails over instead.
    pub retry_max_wait_s: f64,
    /// The "no CbP" ablation: one detailed prompt for every context instead of
    /// the context's behaviour prompt.
    pub no_cbp: bool,
    /// `[[vlm.provider]]`: the providers, in the order they are tried.
    /// `convoi run` refuses to start without a usable VLM (no provider, or
    /// no key for any) instead of running as plain DWA.
    pub required: bool,
    pub provider: Vec<VlmProviderEntry>,
}

impl Default for VlmSection {
    fn default() -> Self {
        Self {
            timeout_s: 10.0,
            min_interval_s: 1.0,
            max_retries: 2,
            backoff_initial_s: 0.5,
            retry_max_wait_s: 10.0,
            no_cbp: false,
            required: false,
            provider: Vec::new(),
        }
    }
}

/// Which HTTP API a provider speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum ProviderKind {
    /// OpenAI chat completions (`POST {base_url}/chat/completions`); also vLLM,
    /// Ollama, llama.cpp server and other OpenAI-compatible servers.
    #[default]
    Openai,
    /// Google Gemini (`POST {base_url}/v1beta/models/{model}:generateContent`).
    Gemini,
}

config_words!(ProviderKind {
    Openai => "openai",
    Gemini => "gemini",
});

impl ProviderKind {
    /// The public endpoint used when `base_url` is not set.
    pub fn default_base_url(self) -> &'static str {
        match self {
            ProviderKind::Openai => "https://api.openai.com/v1",
            ProviderKind::Gemini => "https://generativelanguage.googleapis.com",
        }
    }
}

/// Which request field of an OpenAI-compatible server carries `max_tokens`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum MaxTokensKey {
    /// `max_tokens`: vLLM, Ollama, llama.cpp and OpenAI's non-reasoning models.
    #[default]
    MaxTokens,
    /// `max_completion_tokens`: OpenAI's reasoning models, which reject `max_tokens`.
    MaxCompletionTokens,
}

config_words!(MaxTokensKey {
    MaxTokens => "max_tokens",
    MaxCompletionTokens => "max_completion_tokens",
});

/// `[[vlm.provider]]`: one VLM endpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VlmProviderEntry {
    /// A label for logs and results; default `kind model`.
    pub name: Option<String>,
    /// The API this endpoint speaks.
    pub kind: ProviderKind,
    /// Endpoint root, e.g. `http://127.0.0.1:8000/v1` for a local vLLM;
    /// default: the public OpenAI or Gemini endpoint.
    pub base_url: Option<String>,
    /// Model name, e.g. `gpt-4o` or `gemini-2.5-flash`.
    pub model: String,
    /// Name of the environment variable holding the API key (not the key).
    pub api_key_env: Option<String>,
    /// Name of the systemd credential (`LoadCredential=NAME:…`) holding the API
    /// key, read from `$CREDENTIALS_DIRECTORY/NAME`; tried before `api_key_env`.
    pub api_key_credential: Option<String>,
    /// Most tokens the model may generate (thinking models count their thoughts).
    pub max_tokens: u32,
    /// Sampling temperature; not sent when unset (some reasoning models accept only their default).
    pub temperature: Option<f64>,
    /// OpenAI kind only: the request field for `max_tokens`.
    pub max_tokens_key: Option<MaxTokensKey>,
}

impl Default for VlmProviderEntry {
    fn default() -> Self {
        Self {
            name: None,
            kind: ProviderKind::default(),
            base_url: None,
            model: String::new(),
            api_key_env: None,
            api_key_credential: None,
            max_tokens: Self::DEFAULT_MAX_TOKENS,
            temperature: None,
            max_tokens_key: None,
        }
    }
}

impl VlmProviderEntry {
    /// Default of [`VlmProviderEntry::max_tokens`].
    pub const DEFAULT_MAX_TOKENS: u32 = 512;

    /// The endpoint root without a trailing `/`.
    pub fn base_url(&self) -> &str {
        self.base_url
            .as_deref()
            .unwrap_or(self.kind.default_base_url())
            .trim_end_matches('/')
    }

    /// The label used in logs and results.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => n.clone(),
            None => {
                let kind = match self.kind {
                    ProviderKind::Openai => "openai",
                    ProviderKind::Gemini => "gemini",
                };
                format!("{kind} {}", self.model)
            }
        }
    }
}

impl PlatformConfig {
    /// l, the number of marker rows (explicit, or by environment).
    pub fn marker_rows(&self) -> usize {
        self.marking
            .rows
            .unwrap_or(match self.platform.environment {
                Environment::Indoor => 3,
                Environment::Outdoor => 2,
            })
    }

    /// The planner parameters.
    pub fn planner_params(&self) -> PlannerParams {
        let (r, p) = (&self.robot, &self.planner);
        PlannerParams {
            limits: VelocityLimits {
                v_min: r.min_linear_velocity,
                v_max: r.max_linear_velocity,
                w_max: r.max_angular_velocity,
                a_v: r.max_linear_acceleration,
                a_w: r.max_angular_acceleration,
            },
            weights: Weights {
                heading: p.alpha_heading,
                obstacle: p.alpha_obstacle,
                velocity: p.alpha_velocity,
                reference: p.alpha_reference,
            },
            linear_samples: p.linear_samples,
            angular_samples: p.angular_samples,
            horizon: p.horizon,
            dt: p.dt,
            control_period: 1.0 / p.rate_hz,
            theta_fov: p.theta_fov_deg.to_radians(),
            clearance_cap: p.clearance_cap,
            goal_tolerance: p.goal_tolerance,
            reference_tolerance: p.reference_tolerance,
            no_admissible: p.no_admissible,
        }
    }

    /// How scans become O_t.
    pub fn grid_options(&self) -> GridOptions {
        GridOptions {
            n: self.grid.size,
            resolution: self.grid.resolution,
            inflation_radius: self.robot.inflation_radius(),
            lidar_extrinsic: Pose2::new(
                self.lidar.x,
                self.lidar.y,
                self.lidar.yaw_deg.to_radians(),
            ),
            too_close_is_obstacle: self.lidar.too_close_is_obstacle,
            min_range_max: self.planner_params().stopping_range(self.robot.radius),
        }
    }
}
