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
fn behind_after_is_checked() {
    assert_eq!(
        parse_platform("").map(|c| c.reference.behind_after),
        Ok(3.0)
    );
    for bad in ["0.0", "-1.0", "61.0", "nan"] {
        let err = parse_platform(&format!("[reference]\nbehind_after = {bad}\n")).unwrap_err();
        assert!(
            err.to_string().contains("reference.behind_after: ")
                && err.to_string().contains("allowed (0, 60]"),
            "{bad}: {err}"
        );
    }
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
        s.contains("planner.no_admissible: unknown value `panic`"),
        "{s}"
    );
    assert!(s.contains("(line 4)"), "{s}");
}

#[test]
fn every_type_error_of_a_section_is_reported_and_the_rest_still_read() {
    // serde stops at a section's first type error: each is set aside and
    // the section read again, so all are named and the other keys checked.
    let text = "[ros]\nscan_topic = 5\nodom_topic = 6\nnode_name = \"\"\n\
                [[vlm.provider]]\nmodel = 7\nmax_tokens = \"many\"\n\
                [robot]\nfootprint = [[0.1, \"a\"]]\nradius = -1.0\n";
    let read = read_platform(text);
    let keys: Vec<&str> = read.problems.iter().map(|p| p.key.as_str()).collect();
    for key in [
        "ros.scan_topic",
        "ros.odom_topic",
        "vlm.provider[0].model",
        "vlm.provider[0].max_tokens",
        "robot.footprint[0][1]",
        "robot.radius",
    ] {
        assert!(keys.contains(&key), "{key} missing from {keys:?}");
    }
    assert_eq!(
        read.unreadable,
        [
            "robot.footprint[0][1]",
            "ros.odom_topic",
            "ros.scan_topic",
            "vlm.provider[0].max_tokens",
            "vlm.provider[0].model"
        ],
        "{keys:?}"
    );
    let msg = |key: &str| {
        read.problems
            .iter()
            .find(|p| p.key == key)
            .map(|p| p.message.clone())
            .unwrap_or_default()
    };
    assert_eq!(
        msg("ros.odom_topic"),
        "invalid type: integer `6`, expected a string (line 3)"
    );
    // The keys that did read are kept and checked; the unreadable ones
    // hold their defaults, which raise nothing (no "model must not be empty").
    let cfg = read.config.expect("TOML");
    assert_eq!(cfg.vlm.provider.len(), 1);
    assert_eq!(cfg.robot.radius, -1.0);
    assert!(keys.contains(&"ros.node_name"), "{keys:?}");
    assert!(
        msg("vlm.provider[0].model").starts_with("invalid type: integer `7`"),
        "{keys:?}"
    );
    assert_eq!(
        keys.iter()
            .filter(|k| **k == "vlm.provider[0].model")
            .count(),
        1,
        "{keys:?}"
    );
    let err = parse_platform(text).unwrap_err();
    assert_eq!(err.problems(), read.problems.as_slice());
}

#[test]
fn syntax_errors_give_the_line() {
    let err = parse_platform("[robot]\nradius = = 2\n").unwrap_err();
    assert_eq!(err.problems()[0].key, "line 2");
}

#[test]
fn vlm_defaults_and_providers() {
    let c = parse_platform("").unwrap();
    assert_eq!(
        (
            c.vlm.timeout_s,
            c.vlm.max_retries,
            c.vlm.no_cbp,
            c.vlm.provider.len()
        ),
        (10.0, 2, false, 0)
    );
    let text = "[vlm]\ntimeout_s = 5.0\n\n[[vlm.provider]]\nkind = \"gemini\"\nmodel = \"gemini-2.5-flash\"\napi_key_env = \"GEMINI_API_KEY\"\n\n[[vlm.provider]]\nbase_url = \"http://127.0.0.1:8000/v1/\"\nmodel = \"Qwen/Qwen2.5-VL-7B-Instruct\"\n";
    let c = parse_platform(text).unwrap();
    let [g, local] = &c.vlm.provider[..] else {
        panic!("{:?}", c.vlm.provider)
    };
    assert_eq!(g.kind, ProviderKind::Gemini);
    assert_eq!(g.base_url(), "https://generativelanguage.googleapis.com");
    assert_eq!(g.label(), "gemini gemini-2.5-flash");
    assert_eq!(g.max_tokens, VlmProviderEntry::DEFAULT_MAX_TOKENS);
    assert_eq!(local.kind, ProviderKind::Openai);
    assert_eq!(local.base_url(), "http://127.0.0.1:8000/v1");
    assert_eq!(local.api_key_env, None);
}

#[test]
fn vlm_problems_name_key_value_and_range() {
    let text = "[vlm]\ntimeout_s = 0.0\nmax_retries = 11\nbackoff_initial_s = 20.0\nretry_max_wait_s = 5.0\n\n[[vlm.provider]]\nkind = \"gemini\"\nmodel = \"models/gemini\"\nbase_url = \"ftp://x\"\nmax_tokens = 0\ntemperature = 3.0\nmax_tokens_key = \"max_tokens\"\n";
    let s = parse_platform(text).unwrap_err().to_string();
    for expected in [
        "vlm.timeout_s: 0 is out of range: allowed (0, 300]",
        "vlm.max_retries: 11 is out of range: allowed 0 to 10",
        "vlm.backoff_initial_s: 20 is longer than vlm.retry_max_wait_s",
        "vlm.provider[0].model: \"models/gemini\" cannot be a Gemini model name",
        "vlm.provider[0].base_url: must start with http:// or https://, not ftp://",
        "vlm.provider[0].max_tokens: 0 is out of range: allowed 1 to 65536",
        "vlm.provider[0].temperature: 3 is out of range: allowed [0, 2]",
        "vlm.provider[0].max_tokens_key: applies only to kind = \"openai\"",
    ] {
        assert!(s.contains(expected), "missing {expected:?} in:\n{s}");
    }
    let err = parse_platform("[[vlm.provider]]\nkind = \"claude\"\nmodel = \"x\"\n").unwrap_err();
    assert!(
        err.to_string().contains(
            "vlm.provider[0].kind: unknown value `claude`: expected `openai` or `gemini`"
        ),
        "{err}"
    );
}

#[test]
fn an_api_key_in_the_config_is_refused_without_echoing_it() {
    let key = "sk-proj-ABCdef0123456789";
    for text in [
        format!("[[vlm.provider]]\nmodel = \"gpt-4o\"\napi_key = \"{key}\"\n"),
        format!("[[vlm.provider]]\nmodel = \"gpt-4o\"\napi_key_env = \"{key}\"\n"),
        format!("[[vlm.provider]]\nmodel = \"gpt-4o\"\napi_key_credential = \"a/{key}\"\n"),
        // A valid file name, but a key: it used to reach the "no API key
        // found: credential file …/sk-proj-… does not exist" message.
        format!("[[vlm.provider]]\nmodel = \"gpt-4o\"\napi_key_credential = \"{key}\"\n"),
        format!(
            "[[vlm.provider]]\nmodel = \"gpt-4o\"\nbase_url = \"https://x.example/v1?key={key}\"\n"
        ),
    ] {
        let s = parse_platform(&text).unwrap_err().to_string();
        assert!(!s.contains(key), "the key is echoed: {s}");
        assert!(
            s.contains("api_key_env") || s.contains("api_key_credential"),
            "{s}"
        );
    }
    // A Gemini-style key is a valid variable or file name: refused all the same.
    let gemini = "AIzaSyA1b2C3d4E5f6G7h8I9j0";
    for field in ["api_key_env", "api_key_credential"] {
        let s = parse_platform(&format!(
            "[[vlm.provider]]\nmodel = \"gpt-4o\"\n{field} = \"{gemini}\"\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(!s.contains(gemini) && s.contains(field), "{s}");
    }
    // Names are still names.
    for ok in ["OPENAI_API_KEY", "GEMINI_API_KEY_2", "openai-api-key"] {
        parse_platform(&format!(
            "[[vlm.provider]]\nmodel = \"gpt-4o\"\napi_key_env = \"{}\"\napi_key_credential = \"{ok}\"\n",
            ok.replace('-', "_")
        ))
        .unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
    let s = parse_platform("[[vlm.provider]]\nmodel = \"m\"\napi_key = \"x\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        s.contains("vlm.provider[0].api_key: unknown key: the API key never goes in the config"),
        "{s}"
    );
}

#[test]
fn prompt_texts_have_defaults_and_are_checked() {
    let ok = "[[context]]\nname = \"corridor\"\ndescription = \"an indoor corridor\"\nbehaviour = \"stays close to the right wall\"\n";
    let cat = parse_catalogue(ok).unwrap();
    assert_eq!(cat.prompt, PromptSection::default());
    assert!(cat.prompt.template.contains(BEHAVIOUR_PLACEHOLDER));
    let bad = format!(
        "{ok}[prompt]\ntemplate = \"Pick numbers.\"\nnew_task = \"\"\nanswer_format = \"Answer with {{format}} for {{markers}} markers, like {{\\\"path\\\": [1]}}.\"\nno_cbp = \"Go {{behaviour}}.\"\ncolour = 1\n"
    );
    let s = parse_catalogue(&bad).unwrap_err().to_string();
    for expected in [
        "prompt.template: contains {behaviour} 0 times: it must appear exactly once",
        "prompt.new_task: must not be empty",
        "prompt.answer_format: unknown placeholder {format}: allowed here {markers}",
        "prompt.no_cbp: unknown placeholder {behaviour}",
        "prompt.colour: unknown key",
    ] {
        assert!(s.contains(expected), "missing {expected:?} in:\n{s}");
    }
    assert!(!s.contains("path"), "JSON braces are not placeholders: {s}");
}

#[test]
fn clip_section_layouts_and_problems() {
    // No [clip]: context detection off.
    assert_eq!(parse_platform("").unwrap().clip.models(), ClipModels::None);
    let c = parse_platform("[clip]\nvision_model = \"v.onnx\"\ntext_model = \"t.onnx\"\n").unwrap();
    assert_eq!(
        c.clip.models(),
        ClipModels::Separate {
            vision: "v.onnx",
            text: "t.onnx"
        }
    );
    assert_eq!(c.clip.intra_op_threads, 1);
    assert_eq!(c.clip.execution_provider, ClipExecutionProvider::Cpu);
    assert_eq!(c.clip.precision, ClipPrecision::F32);
    let c = parse_platform("[clip]\nexecution_provider = \"openvino\"\nprecision = \"bf16\"\n")
        .unwrap();
    assert_eq!(c.clip.execution_provider, ClipExecutionProvider::Openvino);
    assert_eq!(c.clip.precision, ClipPrecision::Bf16);
    let err = parse_platform("[clip]\nprecision = \"bf16\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("clip.precision") && err.contains("openvino"),
        "{err}"
    );
    let err = parse_platform("[clip]\nexecution_provider = \"cuda\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("execution_provider") && err.contains("cuda"),
        "{err}"
    );
    let c =
        parse_platform("[clip]\nmodel = \"clip.onnx\"\n[clip.names]\npixel_values = \"image\"\n")
            .unwrap();
    assert_eq!(c.clip.models(), ClipModels::Combined("clip.onnx"));
    assert_eq!(c.clip.names.pixel_values.as_deref(), Some("image"));

    let err = parse_platform(
        "[clip]\nmodel = \"a.onnx\"\nvision_model = \"v.onnx\"\nintra_op_threads = 0\npaved_threshold = 1.0\n[clip.names]\npixel_value = \"x\"\n",
    )
    .unwrap_err()
    .to_string();
    for needle in [
        "clip.model",
        "one layout",
        "clip.intra_op_threads",
        "clip.paved_threshold",
        "clip.names.pixel_value",
    ] {
        assert!(err.contains(needle), "{needle} missing in: {err}");
    }
    let err = parse_platform("[clip]\nvision_model = \"v.onnx\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("clip.text_model") && err.contains("missing"),
        "{err}"
    );
}

#[test]
fn ros_and_realtime_defaults_follow_the_ros_conventions() {
    let c = parse_platform("").unwrap();
    assert_eq!(c.ros.scan_topic, "scan");
    assert_eq!(c.ros.goal_topic, "goal_pose");
    assert_eq!(c.ros.cmd_vel_topic, "cmd_vel");
    assert_eq!(c.ros.cmd_vel_type, CmdVelType::Twist);
    assert_eq!(c.ros.image_transport, ImageTransport::Raw);
    assert_eq!(
        c.ros.compressed_image_topic(),
        "camera/image_raw/compressed"
    );
    assert_eq!(c.ros.extrinsics, Extrinsics::Config);
    assert!(c.ros.interfaces.is_empty());
    assert_eq!(c.realtime.priority, 80);
    let c = parse_platform(
        "[ros]\ninterfaces = [\"127.0.0.1\", \"::1\"]\ncmd_vel_type = \"twist_stamped\"\nimage_transport = \"compressed\"\n",
    )
    .unwrap();
    assert_eq!(c.ros.interface_addrs().unwrap().len(), 2);
    assert_eq!(c.ros.cmd_vel_type, CmdVelType::TwistStamped);
}

#[test]
fn ros_and_realtime_problems_name_key_and_value() {
    let err = parse_platform(
        "[ros]\ndomain_id = 300\nnamespace = \"robot1\"\nnode_name = \"my-node\"\n\
         interfaces = [\"eth0\"]\nscan_topic = \"2scan\"\nodom_topic = \"a//b\"\n\
         base_frame = \"odom\"\nimage_max_age_s = 0.0\n\
         [realtime]\npriority = 120\n",
    )
    .unwrap_err();
    let text = err.to_string();
    for want in [
        "ros.domain_id: 300 is out of range: allowed 0 to 232",
        "ros.namespace: must start with `/`",
        "ros.node_name: \"my-node\" is not a ROS node name",
        "ros.interfaces[0]: \"eth0\" is not an IP address",
        "ros.scan_topic: \"2scan\" is not a ROS topic name",
        "ros.odom_topic: \"a//b\" is not a ROS topic name",
        "ros.base_frame: must differ from ros.odom_frame",
        "ros.image_max_age_s: 0 is out of range",
        "realtime.priority: 120 is out of range: allowed 0 to 99",
    ] {
        assert!(text.contains(want), "{want:?} missing from:\n{text}");
    }
    // A type error in [ros] names its key and line, and does not hide [realtime].
    let err = parse_platform("[ros]\ncmd_vel_type = \"twist3d\"\n[realtime]\ncpus = [100000]\n")
        .unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("ros.cmd_vel_type: unknown value `twist3d`: expected `twist` or `twist_stamped` (line 2)"),
        "{text}"
    );
    assert!(
        text.contains("realtime.cpus[0]: 100000 is out of range"),
        "{text}"
    );
}

#[test]
fn record_rotation_and_exclusions_are_checked() {
    let ok = parse_platform(
        "[record]\nmax_file_mb = 512\nmax_file_minutes = 10\nexclude = [\"/convoi/status\"]\n",
    )
    .unwrap();
    assert_eq!(ok.record.max_file_bytes(), Some(512_000_000));
    assert_eq!(ok.record.max_file_seconds(), Some(600.0));
    assert_eq!(parse_platform("").unwrap().record.max_file_bytes(), None);
    let err = parse_platform(
        "[record]\nmax_file_mb = 0.5\nmax_file_minutes = -1\nexclude = [\"convoi/status\", \"/a b\"]\n",
    )
    .unwrap_err();
    let s = err.to_string();
    assert!(s.contains("record.max_file_mb: 0.5 MB is too small"), "{s}");
    assert!(
        s.contains("record.max_file_minutes: -1 is out of range"),
        "{s}"
    );
    assert!(
        s.contains("record.exclude[0]: \"convoi/status\" is not an absolute topic name"),
        "{s}"
    );
    assert!(s.contains("record.exclude[1]"), "{s}");
}

#[test]
fn record_rotation_has_lower_bounds() {
    // 0.00001 minutes made 280 files in 5 s; 2 MB is a second of camera.
    let err =
        parse_platform("[record]\nmax_file_mb = 2\nmax_file_minutes = 0.00001\n").unwrap_err();
    let s = err.to_string();
    assert!(
        s.contains("record.max_file_minutes: 1e-5 minutes is too short")
            && s.contains("allowed 0 (no limit) or at least 1"),
        "{s}"
    );
    assert!(
        s.contains("record.max_file_mb: 2 MB is too small")
            && s.contains("allowed 0 (no limit) or at least 10"),
        "{s}"
    );
    let ok = parse_platform("[record]\nmax_file_mb = 10\nmax_file_minutes = 1\n").unwrap();
    assert_eq!(ok.record.max_file_seconds(), Some(60.0));
}

#[test]
fn one_topic_for_two_roles_is_refused() {
    // convoi would read its own twists as scans.
    let err =
        parse_platform("[ros]\nodom_topic = \"scan\"\ncmd_vel_topic = \"/scan\"\n").unwrap_err();
    let s = err.to_string();
    assert!(
        s.contains(
            "ros.odom_topic: \"/scan\" is also ros.scan_topic: each role needs a topic of its own"
        ),
        "{s}"
    );
    assert!(
        s.contains("ros.cmd_vel_topic: \"/scan\" is also ros.scan_topic"),
        "{s}"
    );
    // In a namespace, a relative name and its absolute form are one topic.
    let err = parse_platform(
        "[ros]\nnamespace = \"/r1\"\nimage_transport = \"compressed\"\nstatus_topic = \"/r1/camera/image_raw/compressed\"\n",
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("ros.status_topic: \"/r1/camera/image_raw/compressed\" is also ros.image_topic (+ /compressed)"),
        "{err}"
    );
    // Without a camera its topic is free, and the defaults are all distinct.
    parse_platform("[ros]\nimage_transport = \"none\"\nstatus_topic = \"camera/image_raw\"\n")
        .unwrap();
    parse_platform("").unwrap();
}

#[test]
fn the_live_view_is_off_unless_an_address_is_given() {
    assert_eq!(parse_platform("").unwrap().live.address(), None);
    let on = parse_platform("[live]\nlisten = \"127.0.0.1:8765\"\n").unwrap();
    assert_eq!(on.live.address(), Some("127.0.0.1:8765".parse().unwrap()));
    let err = parse_platform("[live]\nlisten = \"localhost\"\n").unwrap_err();
    assert!(
        err.to_string()
            .contains("live.listen: \"localhost\" is not an address with a port"),
        "{err}"
    );
}

#[test]
fn goals_from_the_live_view_are_off_by_default_and_refused_beyond_loopback() {
    let default = parse_platform("[live]\nlisten = \"127.0.0.1:8765\"\n").unwrap();
    assert!(!default.live.accept_goals && !default.live.accept_goals_beyond_loopback);
    let on = parse_platform("[live]\nlisten = \"127.0.0.1:8765\"\naccept_goals = true\n").unwrap();
    assert!(on.live.accept_goals);
    let err =
        parse_platform("[live]\nlisten = \"0.0.0.0:8765\"\naccept_goals = true\n").unwrap_err();
    assert!(
        err.to_string()
            .contains("live.accept_goals: refused with live.listen = \"0.0.0.0:8765\""),
        "{err}"
    );
    parse_platform(
        "[live]\nlisten = \"0.0.0.0:8765\"\naccept_goals = true\naccept_goals_beyond_loopback = true\n",
    )
    .unwrap();
}

#[test]
fn a_degenerate_footprint_is_a_config_error() {
    // Zero area: it passed before and panicked later in the simulator's convex hull.
    for (footprint, says) in [
        ("[[0, 0], [0, 0], [0, 0]]", "repeats point"),
        (
            "[[0.2, 0.2], [-0.2, -0.2], [0.2, -0.2], [-0.2, 0.2]]",
            "crosses itself",
        ),
        ("[[0.1, 0.0], [0.0, 0.0], [-0.1, 0.0]]", "lie on a line"),
    ] {
        let err = parse_platform(&format!("[robot]\nfootprint = {footprint}\n")).unwrap_err();
        assert!(
            err.to_string().contains("robot.footprint") && err.to_string().contains(says),
            "{footprint}: {err}"
        );
    }
    assert!(parse_platform("[robot]\nradius = 0.4\nfootprint = [[0.2, 0.2], [-0.2, 0.2], [-0.2, -0.2], [0.2, -0.2]]\n").is_ok());
}

#[test]
fn a_control_rate_below_one_hertz_is_refused() {
    let err = parse_platform("[planner]\nrate_hz = 1e-300\n").unwrap_err();
    assert!(
        err.to_string()
            .contains("planner.rate_hz: 1e-300 is out of range: allowed [1, 1000]"),
        "{err}"
    );
    assert!(parse_platform("[planner]\nrate_hz = 1.0\n").is_ok());
}

#[test]
fn a_key_pasted_into_base_url_is_not_echoed() {
    const KEY: &str = "sk-proj-pasted5ecret77";
    for url in [
        KEY.to_string(),
        format!("https://api.openai.com/v1 {KEY}"),
        format!("http://{KEY}@api.openai.com/v1"),
        format!("https://api.openai.com/v1?key={KEY}"),
        format!("{KEY}://x"),
        format!("http:///{KEY}"),
    ] {
        let text = format!(
            "[[vlm.provider]]\nname = \"p\"\nmodel = \"gpt-4o\"\nbase_url = \"{url}\"\napi_key_env = \"K\"\n"
        );
        let err = parse_platform(&text).expect_err(&url).to_string();
        assert!(err.contains("vlm.provider[0].base_url"), "{url}: {err}");
        assert!(!err.contains("pasted5ecret"), "the key is echoed: {err}");
    }
}

#[test]
fn word_values_name_the_type_or_the_words_allowed() {
    // `environment = 5` used to read "invalid type: unit variant, expected string only".
    let err = parse_platform("[platform]\nenvironment = 5\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("platform.environment")
            && err.contains("integer `5`")
            && err.contains("expected a string")
            && !err.contains("unit variant"),
        "{err}"
    );
    let err = parse_platform("[platform]\nenvironment = \"moon\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown value `moon`: expected `indoor` or `outdoor`"),
        "{err}"
    );
    let err = parse_platform("[ros]\nimage_transport = true\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("boolean `true`"), "{err}");
}

#[test]
fn every_word_reads_back_as_it_is_written() {
    fn round_trip<T>(words: &[&str])
    where
        T: serde::Serialize + TryFrom<String, Error = String> + PartialEq + std::fmt::Debug,
    {
        for &w in words {
            let v = T::try_from(w.to_string()).unwrap();
            assert_eq!(serde_json::to_value(&v).unwrap(), serde_json::json!(w));
        }
    }
    round_trip::<Environment>(Environment::WORDS);
    round_trip::<ProviderKind>(ProviderKind::WORDS);
    round_trip::<MaxTokensKey>(MaxTokensKey::WORDS);
    round_trip::<ClipExecutionProvider>(ClipExecutionProvider::WORDS);
    round_trip::<ClipPrecision>(ClipPrecision::WORDS);
    round_trip::<ImageTransport>(ImageTransport::WORDS);
    round_trip::<CmdVelType>(CmdVelType::WORDS);
    round_trip::<Extrinsics>(Extrinsics::WORDS);
    round_trip::<crate::planner::NoAdmissiblePolicy>(crate::planner::NoAdmissiblePolicy::WORDS);
}

#[test]
fn scenario_files_are_told_from_platform_files() {
    let scenario = "name = \"s\"\nfamily = \"corridor\"\nstart = { x = 0.0, y = 0.0 }\ngoal = { x = 5.0, y = 0.0 }\n[[wall]]\npoints = [[0.0, 1.0], [5.0, 1.0]]\n";
    assert_eq!(file_kind(scenario), Some(FileKind::Scenario));
    for shipped in [
        include_str!("../../../config/scenarios/corridor_right.toml"),
        include_str!("../../../config/scenarios/crosswalk.toml"),
        include_str!("../../../config/scenarios/detour_left.toml"),
    ] {
        assert_eq!(file_kind(shipped), Some(FileKind::Scenario));
    }
    assert_eq!(
        file_kind(include_str!("../../../config/turtlebot2.toml")),
        Some(FileKind::Platform)
    );
    // A platform file with one key mistyped at the top level is still one.
    assert_eq!(
        file_kind("goal = 3\n[robot]\nradius = 0.2\n[planner]\ndt = 0.1\n"),
        Some(FileKind::Platform)
    );
    // The list of sections is the parser's: each is known to it.
    for section in PLATFORM_SECTIONS {
        let problems = parse_platform(&format!("[{section}]\n"))
            .err()
            .map(|e| e.problems().to_vec())
            .unwrap_or_default();
        assert!(
            !problems.iter().any(|p| p.message == "unknown section"),
            "{section}: {problems:?}"
        );
    }
}
