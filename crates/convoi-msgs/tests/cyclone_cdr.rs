//! The message types against Eclipse Cyclone DDS (the DDS of rmw_cyclonedds),
//! byte for byte: `tests/dds/cdr_golden.py` serializes one sample of every
//! ROS type with Cyclone DDS Python; each must encode to the same bytes here
//! (up to the 0–3 zero bytes that pad a payload to a multiple of 4), decode
//! from Cyclone's bytes to the same value, and Cyclone must decode the bytes
//! encoded here to the same value. The DDS type names must be the ones
//! `tests/dds/ros_msgs.py` gives (rmw_cyclonedds's), and every message type
//! `convoi_msgs::msgs` has must be covered.
//!
//! Needs `CONVOI_DDS_PYTHON` and `CONVOI_DDS_PEER_DIR`, which
//! `scripts/dds-test-env.sh` exports (scripts/test-all sources it).

use convoi_msgs::cdr;
use convoi_msgs::msgs::{self, RosMessage};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Debug;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// One ROS type: its names and what the tests do with it.
struct Case {
    /// The Rust type's name in `convoi_msgs::msgs` (as in `ros_message!`).
    rust: &'static str,
    /// `sensor_msgs/msg/LaserScan`.
    ros: String,
    /// `sensor_msgs::msg::dds_::LaserScan_`.
    dds: String,
    /// Encodes the golden value, compares with the golden bytes, decodes the
    /// golden bytes; returns the Rust encoding.
    against_golden: fn(&Golden) -> Result<Vec<u8>, String>,
    /// The golden value (JSON) encoded here.
    encode: fn(&Value) -> Result<Vec<u8>, String>,
    /// Compares Cyclone's decoding of the Rust bytes with the golden value.
    decoded_by_cyclone: fn(&Value, &Value) -> Result<(), String>,
}

fn case<T: RosMessage + PartialEq + Debug>(rust: &'static str) -> Case {
    Case {
        rust,
        ros: T::type_name(),
        dds: T::dds_type_name(),
        against_golden: against_golden::<T>,
        encode: encode::<T>,
        decoded_by_cyclone: decoded_by_cyclone::<T>,
    }
}

macro_rules! cases {
    ($($ty:ident),* $(,)?) => { vec![$(case::<msgs::$ty>(stringify!($ty))),*] };
}

/// Every `RosMessage` of `convoi_msgs::msgs` (checked against its
/// `ros_message!` list by `every_message_type_is_covered`).
fn cases() -> Vec<Case> {
    cases!(
        Time,
        Header,
        StringMsg,
        Vector3,
        Point,
        Quaternion,
        Pose,
        PoseStamped,
        PoseWithCovariance,
        Twist,
        TwistStamped,
        TwistWithCovariance,
        Transform,
        TransformStamped,
        LaserScan,
        Image,
        CompressedImage,
        RegionOfInterest,
        CameraInfo,
        Odometry,
        Path,
        TfMessage,
        Clock,
        Duration,
        Empty,
        SpeedLimit,
        KeyValue,
        DiagnosticStatus,
        DiagnosticArray,
        Log,
    )
}

/// One type's entry in cdr_golden.py's output.
struct Golden {
    ros: String,
    value: Value,
    typename: String,
    cdr: Vec<u8>,
}

// ---------------------------------------------------------------------------
// The Python side

fn env_path(var: &str) -> PathBuf {
    match std::env::var_os(var) {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => panic!(
            "{var} is not set: run scripts/test-all, or `source scripts/dds-test-env.sh` \
             in the repository root before `cargo test` (it installs Cyclone DDS for Python \
             into .venv/ and exports CONVOI_DDS_PYTHON and CONVOI_DDS_PEER_DIR)"
        ),
    }
}

/// `$CONVOI_DDS_PYTHON $CONVOI_DDS_PEER_DIR/cdr_golden.py ARGS` with `stdin`,
/// bounded to 60 s: (exit code, stdout, stderr).
fn cdr_golden(args: &[&str], stdin: &str) -> (Option<i32>, String, String) {
    let python = env_path("CONVOI_DDS_PYTHON");
    let dir = env_path("CONVOI_DDS_PEER_DIR");
    let mut child = Command::new(&python)
        .arg(dir.join("cdr_golden.py"))
        .args(args)
        .env(
            "CYCLONEDDS_URI",
            format!("file://{}", dir.join("cyclone-lo.xml").display()),
        )
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
    let mut input = child.stdin.take().expect("stdin");
    let text = stdin.to_string();
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(text.as_bytes());
    });
    // Read the pipes on threads so that a full pipe cannot stall the child.
    let read = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = read(Box::new(child.stdout.take().expect("stdout")));
    let err = read(Box::new(child.stderr.take().expect("stderr")));
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        match child.try_wait().expect("wait") {
            Some(s) => break s,
            None if Instant::now() > deadline => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("cdr_golden.py {args:?} did not finish within 60 s");
            }
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let _ = writer.join();
    (
        status.code(),
        out.join().unwrap_or_default(),
        err.join().unwrap_or_default(),
    )
}

fn from_hex(text: &str) -> Vec<u8> {
    let digits: Vec<u8> = text.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    assert!(digits.len().is_multiple_of(2), "odd-length hex {text:?}");
    digits
        .chunks(2)
        .map(|p| u8::from_str_radix(std::str::from_utf8(p).expect("ascii"), 16).expect("hex"))
        .collect()
}

fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// cdr_golden.py's output, read once per test process.
fn golden() -> &'static BTreeMap<String, Golden> {
    static GOLDEN: OnceLock<BTreeMap<String, Golden>> = OnceLock::new();
    GOLDEN.get_or_init(|| {
        let (code, out, err) = cdr_golden(&[], "");
        assert_eq!(code, Some(0), "cdr_golden.py failed:\n{err}");
        let json: BTreeMap<String, Value> = serde_json::from_str(&out)
            .unwrap_or_else(|e| panic!("cdr_golden.py output: {e}\n{out}"));
        json.into_iter()
            .map(|(ros, entry)| {
                let value = entry["value"].clone();
                assert!(value.is_object(), "{ros}: no \"value\" object");
                let typename = entry["typename"]
                    .as_str()
                    .unwrap_or_else(|| panic!("{ros}: no \"typename\""))
                    .to_string();
                let cdr = from_hex(
                    entry["cdr"]
                        .as_str()
                        .unwrap_or_else(|| panic!("{ros}: no \"cdr\"")),
                );
                (
                    ros.clone(),
                    Golden {
                        ros,
                        value,
                        typename,
                        cdr,
                    },
                )
            })
            .collect()
    })
}

// ---------------------------------------------------------------------------
// The checks of one type

/// `a` and `b` are the same bytes up to 0–3 trailing zero bytes on one side.
fn same_up_to_padding(a: &[u8], b: &[u8]) -> bool {
    let (short, long) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    long.len() - short.len() <= 3
        && long[..short.len()] == *short
        && long[short.len()..].iter().all(|&x| x == 0)
}

/// Where two byte strings first differ, for the failure message.
fn first_difference(a: &[u8], b: &[u8]) -> String {
    match a.iter().zip(b).position(|(x, y)| x != y) {
        Some(i) => format!(
            "first difference at byte {i} (body offset {}): rust {:02x}, cyclone {:02x}",
            i as isize - 4,
            a[i],
            b[i]
        ),
        None => format!("lengths {} (rust) and {} (cyclone)", a.len(), b.len()),
    }
}

fn encode<T: RosMessage>(value: &Value) -> Result<Vec<u8>, String> {
    let value: T = serde_json::from_value(value.clone())
        .map_err(|e| format!("the golden value does not deserialize: {e}"))?;
    cdr::encode(&value).map_err(|e| format!("cdr::encode: {e}"))
}

fn against_golden<T: RosMessage + PartialEq + Debug>(g: &Golden) -> Result<Vec<u8>, String> {
    let value: T = serde_json::from_value(g.value.clone())
        .map_err(|e| format!("the golden value does not deserialize: {e}"))?;
    // JSON → Rust → JSON keeps the fields (no field missed by serde).
    let back: T = serde_json::from_value(serde_json::to_value(&value).map_err(|e| e.to_string())?)
        .map_err(|e| format!("the value does not go back through JSON: {e}"))?;
    if back != value {
        return Err(format!(
            "JSON round trip changed the value: {back:?} != {value:?}"
        ));
    }
    let ours = cdr::encode(&value).map_err(|e| format!("cdr::encode: {e}"))?;
    if !same_up_to_padding(&ours, &g.cdr) {
        return Err(format!(
            "cdr::encode differs from Cyclone's bytes beyond 0-3 zero padding bytes: {}\n  rust:    {}\n  cyclone: {}",
            first_difference(&ours, &g.cdr),
            to_hex(&ours),
            to_hex(&g.cdr)
        ));
    }
    // Cyclone's bytes decode to the value, as written and padded as on the wire.
    let name: &'static str = Box::leak(g.ros.clone().into_boxed_str());
    let mut padded = g.cdr.clone();
    padded.resize((padded.len() + 3) & !3, 0);
    for (what, bytes) in [("golden", &g.cdr), ("golden, padded to 4", &padded)] {
        let decoded: T = cdr::decode(bytes, name)
            .map_err(|e| format!("cdr::decode of the {what} bytes: {e}"))?;
        if decoded != value {
            return Err(format!(
                "cdr::decode of the {what} bytes gives\n  {decoded:?}\nnot the golden value\n  {value:?}"
            ));
        }
    }
    Ok(ours)
}

fn decoded_by_cyclone<T: RosMessage + PartialEq + Debug>(
    cyclone: &Value,
    golden: &Value,
) -> Result<(), String> {
    let got: T = serde_json::from_value(cyclone.clone())
        .map_err(|e| format!("Cyclone's decoding does not deserialize: {e}\n  {cyclone}"))?;
    let want: T = serde_json::from_value(golden.clone()).map_err(|e| e.to_string())?;
    if got != want {
        return Err(format!(
            "Cyclone decodes the Rust bytes to\n  {got:?}\nnot\n  {want:?}"
        ));
    }
    Ok(())
}

fn fail_on(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{} failure(s):\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

// ---------------------------------------------------------------------------
// The tests

#[test]
fn rust_encodes_and_decodes_cyclones_golden_bytes() {
    let golden = golden();
    let mut failures = Vec::new();
    for c in cases() {
        match golden.get(&c.ros) {
            None => failures.push(format!("{}: not in cdr_golden.py's output", c.ros)),
            Some(g) => {
                if let Err(e) = (c.against_golden)(g) {
                    failures.push(format!("{} (msgs::{}): {e}", c.ros, c.rust));
                }
            }
        }
    }
    fail_on(failures);
}

#[test]
fn cyclone_decodes_the_rust_encoding_of_every_type() {
    let golden = golden();
    let cases = cases();
    let mut failures = Vec::new();
    let mut request = BTreeMap::new();
    for c in &cases {
        let Some(g) = golden.get(&c.ros) else {
            failures.push(format!("{}: not in cdr_golden.py's output", c.ros));
            continue;
        };
        let value = g.value.clone();
        // Encode the golden value here (whether or not the bytes equal the
        // golden ones: that is the other test) and ask Cyclone.
        match (c.encode)(&g.value) {
            Ok(ours) => {
                request.insert(c.ros.clone(), (to_hex(&ours), value));
            }
            Err(e) => failures.push(format!("{}: cannot encode for Cyclone: {e}", c.ros)),
        }
    }
    let input: BTreeMap<&String, &String> = request.iter().map(|(k, (h, _))| (k, h)).collect();
    let (code, out, err) = cdr_golden(
        &["--decode-batch"],
        &serde_json::to_string(&input).expect("json"),
    );
    let results: BTreeMap<String, Value> = serde_json::from_str(&out).unwrap_or_else(|e| {
        panic!("cdr_golden.py --decode-batch (exit {code:?}): {e}\nstdout: {out}\nstderr: {err}")
    });
    for c in &cases {
        let Some((hex, golden_value)) = request.get(&c.ros) else {
            continue;
        };
        match results.get(&c.ros) {
            None => failures.push(format!(
                "{}: no result from cdr_golden.py --decode-batch",
                c.ros
            )),
            Some(r) if r.get("error").is_some() => failures.push(format!(
                "{}: Cyclone rejects the Rust bytes: {}\n  rust: {hex}",
                c.ros, r["error"]
            )),
            Some(r) => {
                if let Err(e) = (c.decoded_by_cyclone)(&r["value"], golden_value) {
                    failures.push(format!("{} (msgs::{}): {e}\n  rust: {hex}", c.ros, c.rust));
                }
            }
        }
    }
    if failures.is_empty() {
        assert_eq!(code, Some(0), "cdr_golden.py --decode-batch failed:\n{err}");
    }
    fail_on(failures);
}

#[test]
fn dds_type_names_are_rmw_cyclonedds_names() {
    let golden = golden();
    let mut failures = Vec::new();
    for c in cases() {
        match golden.get(&c.ros) {
            None => failures.push(format!("{}: not in cdr_golden.py's output", c.ros)),
            Some(g) if g.typename != c.dds => failures.push(format!(
                "msgs::{}: dds_type_name() is {:?}, ros_msgs.py (rmw_cyclonedds) names it {:?}",
                c.rust, c.dds, g.typename
            )),
            Some(_) => {}
        }
    }
    fail_on(failures);
}

/// The types `ros_message!( … )` in src/msgs/mod.rs gives a `RosMessage` impl.
fn ros_message_impls() -> BTreeSet<String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src/msgs/mod.rs");
    let text = std::fs::read_to_string(&path).expect("read src/msgs/mod.rs");
    let mut impls = BTreeSet::new();
    // The macro's invocation, not its definition: `ros_message!(` at the start of a line.
    let start = text
        .find("\nros_message!(")
        .unwrap_or_else(|| panic!("no `ros_message!(` invocation in {}", path.display()));
    let body = &text[start..];
    let body = &body[..body.find(");").expect("end of ros_message!( … );")];
    for line in body.lines().skip(1) {
        if let Some((ty, _)) = line.split_once("=>") {
            impls.insert(ty.trim().to_string());
        }
    }
    // Any other `impl RosMessage for X` (outside the macro) counts too.
    for line in text.lines() {
        if let Some(rest) = line.trim().strip_prefix("impl RosMessage for ") {
            let ty: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            impls.insert(ty);
        }
    }
    assert!(
        !impls.is_empty(),
        "no RosMessage impls found in {}",
        path.display()
    );
    impls
}

#[test]
fn every_message_type_is_covered() {
    let impls = ros_message_impls();
    let cases = cases();
    let tested: BTreeSet<String> = cases.iter().map(|c| c.rust.to_string()).collect();
    let golden = golden();
    let mut failures = Vec::new();
    for ty in impls.difference(&tested) {
        failures.push(format!(
            "msgs::{ty} is a RosMessage (src/msgs/mod.rs) but not in this test's cases()"
        ));
    }
    for ty in tested.difference(&impls) {
        failures.push(format!(
            "cases() has msgs::{ty}, which src/msgs/mod.rs does not list"
        ));
    }
    for c in &cases {
        if !golden.contains_key(&c.ros) {
            failures.push(format!(
                "msgs::{} ({}) has no golden sample in tests/dds/cdr_golden.py (add it to ros_msgs.py and golden_values())",
                c.rust, c.ros
            ));
        }
    }
    let ros_names: BTreeSet<&String> = cases.iter().map(|c| &c.ros).collect();
    for name in golden.keys() {
        if !ros_names.contains(name) {
            failures.push(format!("cdr_golden.py has {name}, which no msgs type is"));
        }
    }
    fail_on(failures);
}
