//! The allowed range of every platform key, and the rules that tie keys together.

use super::platform::{PlatformConfig, ProviderKind, VlmSection};
use super::validate::{Checker, End::*, Problem};

/// Every problem with the values of `c` (types and unknown keys are checked while parsing).
pub fn validate_platform(c: &PlatformConfig) -> Vec<Problem> {
    let mut k = Checker::default();
    k.non_empty("platform.name", &c.platform.name);

    let r = &c.robot;
    k.range("robot.radius", r.radius, Excl(0.0), Incl(5.0));
    k.range(
        "robot.inflation_margin",
        r.inflation_margin,
        Incl(0.0),
        Incl(2.0),
    );
    k.range(
        "robot.max_linear_velocity",
        r.max_linear_velocity,
        Excl(0.0),
        Incl(10.0),
    );
    if r.max_linear_velocity > 0.0 {
        k.range(
            "robot.min_linear_velocity",
            r.min_linear_velocity,
            Incl(-r.max_linear_velocity),
            Excl(r.max_linear_velocity),
        );
    }
    k.range(
        "robot.max_angular_velocity",
        r.max_angular_velocity,
        Excl(0.0),
        Incl(10.0),
    );
    k.range(
        "robot.max_linear_acceleration",
        r.max_linear_acceleration,
        Excl(0.0),
        Incl(20.0),
    );
    k.range(
        "robot.max_angular_acceleration",
        r.max_angular_acceleration,
        Excl(0.0),
        Incl(50.0),
    );
    if let Some(fp) = &r.footprint {
        if fp.iter().flatten().any(|v| !v.is_finite()) {
            k.problem("robot.footprint", "every coordinate must be finite");
        } else if let Some(why) = super::polygon::polygon_problem(fp) {
            // A degenerate footprint would reach the planner and the simulator.
            k.problem("robot.footprint", why);
        } else if let Some(cr) = r.footprint_circumradius()
            && cr > r.radius + 1e-9
        {
            k.problem(
                "robot.radius",
                format!(
                    "{} is smaller than the footprint's circumscribed radius {cr:.3}: \
                     inflation by the radius would let the footprint's corners hit obstacles",
                    r.radius
                ),
            );
        }
    }

    let l = &c.lidar;
    k.range("lidar.x", l.x, Incl(-5.0), Incl(5.0));
    k.range("lidar.y", l.y, Incl(-5.0), Incl(5.0));
    k.range("lidar.yaw_deg", l.yaw_deg, Incl(-180.0), Incl(180.0));

    let g = &c.grid;
    k.count("grid.size", g.size, 10, 2000);
    k.range("grid.resolution", g.resolution, Incl(0.005), Incl(1.0));

    let p = &c.planner;
    // Below 1 Hz a control loop is no control loop (1e-300 used to pass and
    // make a simulated run never end).
    k.range("planner.rate_hz", p.rate_hz, Incl(1.0), Incl(1000.0));
    k.range("planner.horizon", p.horizon, Excl(0.0), Incl(20.0));
    // At least 5 ms: a rollout of horizon / dt steps stays bounded.
    k.range("planner.dt", p.dt, Incl(0.005), Incl(p.horizon.max(0.005)));
    if p.dt > 0.0 && p.horizon > 0.0 {
        let steps = p.horizon / p.dt;
        if steps > 1000.0 {
            k.problem(
                "planner.dt",
                format!(
                    "{}: horizon / dt = {steps:.0} steps, at most 1000 allowed",
                    p.dt
                ),
            );
        }
    }
    k.count("planner.linear_samples", p.linear_samples, 1, 500);
    k.count("planner.angular_samples", p.angular_samples, 1, 500);
    if p.linear_samples * p.angular_samples > 50_000 {
        k.problem(
            "planner.angular_samples",
            format!(
                "linear_samples × angular_samples = {}: at most 50000 allowed",
                p.linear_samples * p.angular_samples
            ),
        );
    }
    for (key, v) in [
        ("planner.alpha_heading", p.alpha_heading),
        ("planner.alpha_obstacle", p.alpha_obstacle),
        ("planner.alpha_velocity", p.alpha_velocity),
        ("planner.alpha_reference", p.alpha_reference),
    ] {
        k.range(key, v, Incl(0.0), Incl(1000.0));
    }
    k.range(
        "planner.theta_fov_deg",
        p.theta_fov_deg,
        Excl(0.0),
        Incl(180.0),
    );
    k.range(
        "planner.clearance_cap",
        p.clearance_cap,
        Excl(0.0),
        Incl(20.0),
    );
    k.range(
        "planner.goal_tolerance",
        p.goal_tolerance,
        Excl(0.0),
        Incl(10.0),
    );
    k.range("planner.stale_after", p.stale_after, Excl(0.0), Incl(10.0));

    // Fox et al.'s braking rule needs the rollout to reach the stopping distance.
    if r.max_linear_acceleration > 0.0 && p.horizon > 0.0 {
        let need = r.max_linear_velocity / (2.0 * r.max_linear_acceleration);
        if p.horizon + 1e-9 < need {
            k.problem(
                "planner.horizon",
                format!(
                    "{} s is shorter than robot.max_linear_velocity / (2·robot.max_linear_acceleration) \
                     = {need:.3} s: rollouts would not cover the stopping distance",
                    p.horizon
                ),
            );
        }
    }
    // The rollouts must stay inside the grid, where obstacles are known.
    let reach = r.max_linear_velocity * p.horizon + r.radius + r.inflation_margin;
    let half = (g.size / 2) as f64 * g.resolution;
    if g.size >= 10 && g.resolution > 0.0 && reach > half {
        k.problem(
            "grid.size",
            format!(
                "{} cells × {} m cover {half:.2} m around the robot, but rollouts reach \
                 max_linear_velocity × horizon + radius + inflation_margin = {reach:.2} m",
                g.size, g.resolution
            ),
        );
    }

    let m = &c.marking;
    if let Some(rows) = m.rows {
        k.count("marking.rows", rows, 1, 10);
    }
    k.count("marking.columns", m.columns, 1, 20);
    k.range("marking.row_spacing", m.row_spacing, Excl(0.0), Incl(20.0));
    k.range(
        "marking.column_spacing",
        m.column_spacing,
        Excl(0.0),
        Incl(20.0),
    );

    let f = &c.reference;
    k.range("reference.d_thresh", f.d_thresh, Excl(0.0), Incl(50.0));
    k.range("reference.t_query", f.t_query, Excl(0.0), Incl(120.0));
    k.count("reference.patch_size", f.patch_size as usize, 8, 2048);
    k.range(
        "reference.behind_after",
        f.behind_after,
        Excl(0.0),
        Incl(60.0),
    );
    k.count(
        "reference.max_extrapolations",
        f.max_extrapolations as usize,
        0,
        1000,
    );

    k.non_empty("contexts.catalogue", &c.contexts.catalogue);
    validate_vlm(&mut k, &c.vlm);
    super::camera::check_camera(&c.camera, &mut k);
    super::clip::check_clip(&c.clip, &mut k);
    super::ros::check_ros(&c.ros, &mut k);
    super::ros::check_realtime(&c.realtime, &mut k);
    super::record::check_record(&c.record, &mut k);
    super::live::check_live(&c.live, &mut k);
    super::goal::check_goal(&c.goal, &mut k);
    k.problems
}

/// `[vlm]` and each `[[vlm.provider]]`. Messages about key sources never echo
/// the value: a key pasted into the wrong field must not be printed.
fn validate_vlm(k: &mut Checker, v: &VlmSection) {
    k.range("vlm.timeout_s", v.timeout_s, Excl(0.0), Incl(300.0));
    k.range(
        "vlm.min_interval_s",
        v.min_interval_s,
        Incl(0.0),
        Incl(3600.0),
    );
    k.count("vlm.max_retries", v.max_retries as usize, 0, 10);
    k.range(
        "vlm.backoff_initial_s",
        v.backoff_initial_s,
        Excl(0.0),
        Incl(60.0),
    );
    k.range(
        "vlm.retry_max_wait_s",
        v.retry_max_wait_s,
        Excl(0.0),
        Incl(300.0),
    );
    if v.backoff_initial_s > v.retry_max_wait_s && v.retry_max_wait_s > 0.0 {
        k.problem(
            "vlm.backoff_initial_s",
            format!(
                "{} is longer than vlm.retry_max_wait_s = {}: the first backoff must fit the longest wait",
                v.backoff_initial_s, v.retry_max_wait_s
            ),
        );
    }
    k.count("vlm.provider", v.provider.len(), 0, 16);
    for (i, p) in v.provider.iter().enumerate() {
        let key = |f: &str| format!("vlm.provider[{i}].{f}");
        if let Some(name) = &p.name {
            k.non_empty(&key("name"), name);
        }
        k.non_empty(&key("model"), &p.model);
        if p.kind == ProviderKind::Gemini
            && p.model
                .contains(|c: char| c == '/' || c == '?' || c == '#' || c.is_whitespace())
        {
            k.problem(
                key("model"),
                format!(
                    "\"{}\" cannot be a Gemini model name: it goes into the URL path \
                     (models/{{model}}:generateContent), so no '/', '?', '#' or spaces",
                    p.model
                ),
            );
        }
        if let Some(url) = &p.base_url {
            check_base_url(k, &key("base_url"), url);
        }
        if let Some(name) = &p.api_key_env {
            let valid = name
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && name.len() <= 128;
            if !valid || looks_like_a_key(name) {
                k.problem(
                    key("api_key_env"),
                    "must be the NAME of an environment variable (letters, digits and _, \
                     not starting with a digit, at most 128), not the key itself",
                );
            }
        }
        if let Some(name) = &p.api_key_credential {
            let valid = !name.is_empty()
                && name != "."
                && name != ".."
                && name.len() <= 255
                && !name.contains(|c: char| c == '/' || c.is_control());
            if !valid || looks_like_a_key(name) {
                k.problem(
                    key("api_key_credential"),
                    "must be the NAME of a systemd credential (a file name in \
                     $CREDENTIALS_DIRECTORY: no '/', not '.' or '..', at most 255 bytes), \
                     not the key itself",
                );
            }
        }
        k.count(&key("max_tokens"), p.max_tokens as usize, 1, 65536);
        if let Some(t) = p.temperature {
            k.range(&key("temperature"), t, Incl(0.0), Incl(2.0));
        }
        if p.max_tokens_key.is_some() && p.kind != ProviderKind::Openai {
            k.problem(key("max_tokens_key"), "applies only to kind = \"openai\"");
        }
    }
}

/// Whether a name field holds what looks like an API key pasted in: a
/// provider's key prefix, or a long mix of upper case, lower case and digits
/// (names like `OPENAI_API_KEY` or `openai-api-key` are neither). Such a value
/// is refused without being echoed, so it never reaches an error message.
fn looks_like_a_key(name: &str) -> bool {
    const PREFIXES: [&str; 9] = [
        "sk-", "sk_", "AIza", "ghp_", "gsk_", "xai-", "hf_", "Bearer", "key-",
    ];
    let mixed = name.len() >= 24
        && name.chars().any(|c| c.is_ascii_digit())
        && name.chars().any(|c| c.is_ascii_lowercase())
        && name.chars().any(|c| c.is_ascii_uppercase());
    PREFIXES.iter().any(|p| name.starts_with(p)) || mixed
}

/// `base_url` must be an http(s) URL with a host and without query or fragment.
fn check_base_url(k: &mut Checker, key: &str, url: &str) {
    if url.contains(['?', '#']) {
        // Not echoed: a query string is where a key might have been pasted.
        k.problem(
            key,
            "must not have a query string or fragment: the API key goes in \
             api_key_env or api_key_credential",
        );
        return;
    }
    let rest = url
        .strip_prefix("http://")
        .or_else(|| url.strip_prefix("https://"));
    // The value itself is never repeated: a key pasted here would be echoed
    // into logs and terminals. A URL's scheme is safe to show.
    const NOT_REPEATED: &str =
        "(the value is not repeated here: an API key goes in api_key_env or api_key_credential)";
    match rest {
        None => {
            let scheme = url.split_once("://").map(|(s, _)| s).filter(|s| {
                !s.is_empty()
                    && s.len() <= 10
                    && s.chars()
                        .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
            });
            k.problem(
                key,
                match scheme {
                    Some(s) => format!("must start with http:// or https://, not {s}://"),
                    None => format!("must start with http:// or https:// {NOT_REPEATED}"),
                },
            )
        }
        Some(r) if r.is_empty() || r.starts_with('/') => {
            k.problem(key, "has no host after http(s)://")
        }
        Some(r) if r.split('/').next().is_some_and(|host| host.contains('@')) => k.problem(
            key,
            "must not carry credentials (user:password@): the API key goes in \
             api_key_env or api_key_credential",
        ),
        Some(r) if r.contains(char::is_whitespace) => {
            k.problem(key, format!("contains whitespace {NOT_REPEATED}"))
        }
        Some(_) => {}
    }
}

/// Rewrites "unknown key" problems for keys that look like a pasted API key
/// (`api_key`, `key`, `token`, …) to say where the key goes instead.
pub(crate) fn explain_secret_keys(problems: &mut [Problem]) {
    for p in problems.iter_mut() {
        let last = p.key.rsplit('.').next().unwrap_or_default();
        let looks_secret = matches!(
            last,
            "api_key" | "apikey" | "key" | "token" | "api_token" | "secret" | "password"
        );
        if p.key.starts_with("vlm") && p.message == "unknown key" && looks_secret {
            p.message = "unknown key: the API key never goes in the config file; set \
                         api_key_env (an environment variable's name) or api_key_credential \
                         (a systemd credential's name)"
                .into();
        }
    }
}
