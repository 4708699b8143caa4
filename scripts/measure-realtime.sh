#!/usr/bin/env bash
# Measures `convoi run` on this machine: the control thread's period error
# (wake-up minus deadline) and the scan → cmd_vel latency (scan in its slot →
# first twist planned on it published), over N seconds (default 60) at the
# platform rate, while the pipeline's other work runs: `convoi sim serve`
# publishing scans, odometry and 640×360 JPEG frames over DDS (loopback),
# CLIP (the tiny generated test models: a stand-in for ViT-B/32, which cannot
# be downloaded here) classifying every frame, queries marked and sent to a
# VLM stand-in on 127.0.0.1, and one more core kept busy (a shell loop), as
# an on-robot driver or perception stack would. Runs three times: with
# SCHED_FIFO (realtime.priority = 80, as root), with SCHED_FIFO while
# recording everything to MCAP (`--record`: its overhead on the period
# error, and the bytes per minute of the recording), and without SCHED_FIFO
# (priority = 0). The FIFO runs with and without recording alternate ROUNDS
# times (default 3), so that the machine's drift over minutes falls on both
# alike; the last table compares their medians.
#
#   scripts/measure-realtime.sh [SECONDS] [ROUNDS]
#
# CONVOI_BIN measures that binary instead of building one (into
# $CARGO_TARGET_DIR, or ./target, as cargo does).
# CONVOI_MEASURE_RECORD_DIR puts the recordings elsewhere (e.g. /dev/shm, to
# tell the file system's share of the overhead from the recorder's).
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
rounds="${2:-3}"
# shellcheck source=scripts/clip-test-env.sh
source scripts/clip-test-env.sh
if [ -n "${CONVOI_BIN:-}" ]; then
    convoi="$CONVOI_BIN"
else
    cargo build --release --locked -p convoi-daemon
    convoi="${CARGO_TARGET_DIR:-$PWD/target}/release/convoi"
fi
dir="$(mktemp -d)"
record_base="${CONVOI_MEASURE_RECORD_DIR:-$dir}"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

# The VLM stand-in: answers every chat completion with marker 1, for at most secs × 3.
port_file="$dir/port"
.venv/bin/python scripts/vlm-stand-in.py "$port_file" "$((secs * 3))" &
pids+=($!)
for _ in $(seq 50); do [ -s "$port_file" ] && break; sleep 0.1; done
port="$(cat "$port_file")"

runs=()
for r in $(seq "$rounds"); do runs+=("fifo-$r" "record-$r"); done
runs+=(normal-1)
for run in "${runs[@]}"; do
    mode="${run%-*}"
    prio=80; [ "$mode" = normal ] && prio=0
    record=(); [ "$mode" = record ] && record=(--record "$record_base/recording-$run")
    sed -e "s|catalogue = \"contexts/default.toml\"|catalogue = \"$PWD/config/contexts/default.toml\"|" \
        -e "s|^base_url = \"https://api.openai.com/v1\"|base_url = \"http://127.0.0.1:$port/v1\"|" \
        -e "s|^api_key_env = \"OPENAI_API_KEY\"|api_key_env = \"CONVOI_MEASURE_KEY\"|" \
        -e "s|^# vision_model = .*|vision_model = \"$CONVOI_CLIP_TEST_MODELS/vision.onnx\"|" \
        -e "s|^# text_model = .*|text_model = \"$CONVOI_CLIP_TEST_MODELS/text.onnx\"|" \
        -e 's|^interfaces = \[\]|interfaces = ["127.0.0.1"]|' \
        -e 's|^image_transport = "raw"|image_transport = "compressed"|' \
        -e "s|^priority = 80 |priority = $prio |" \
        config/turtlebot2.toml > "$dir/$run.toml"
    export ROS_DOMAIN_ID=$((180 + RANDOM % 40))
    "$convoi" sim serve --config "$dir/$run.toml" --duration "$((secs + 30))" > "$dir/$run-sim.log" 2>&1 &
    pids+=($!)
    timeout "$((secs + 5))" sh -c 'while :; do :; done' &
    pids+=($!)
    CONVOI_MEASURE_KEY=stand-in "$convoi" run --config "$dir/$run.toml" --exit-after "$secs" "${record[@]}" \
        --stats-out "$dir/$run.json" > "$dir/$run-run.log" 2>&1
    grep -m1 'real time:' "$dir/$run-run.log" | sed 's/^.*real time:/  real time:/' || true
    cleanup; pids=("${pids[0]}")
done
.venv/bin/python - "$dir" "$rounds" "$record_base" <<'PY'
import glob, json, os, statistics, sys
d, rounds, rec = sys.argv[1], int(sys.argv[2]), sys.argv[3]
names = {"fifo": "SCHED_FIFO 80, memory locked", "record": "SCHED_FIFO 80, recording to MCAP", "normal": "SCHED_OTHER"}
print("| run | scheduler | periods | missed | period error p50 / p99 / max (µs) | step p50 / p99 (µs) | scan → cmd_vel p50 / p99 / max (ms) | queries |")
print("|---|---|---|---|---|---|---|---|")
runs = [f"{m}-{r}" for r in range(1, rounds + 1) for m in ("fifo", "record")] + ["normal-1"]
p99 = {"fifo": [], "record": []}
for run in runs:
    mode = run.rsplit("-", 1)[0]
    s = json.load(open(f"{d}/{run}.json"))
    e, st, l = s["period_error_us"], s["step_us"], s["scan_to_cmd_vel_us"]
    if mode in p99:
        p99[mode].append(e["p99_us"])
    print(f"| {run} | {names[mode]} | {s['cycles']} | {s['missed_periods']} | {e['p50_us']:.0f} / {e['p99_us']:.0f} / {e['max_us']:.0f} "
          f"| {st['p50_us']:.0f} / {st['p99_us']:.0f} | {l['p50_us']/1000:.1f} / {l['p99_us']/1000:.1f} / {l['max_us']/1000:.1f} | {s['queries']} |")
f, r = statistics.median(p99["fifo"]), statistics.median(p99["record"])
print(f"\nperiod error p99, median of {rounds} runs each: SCHED_FIFO {f:.0f} µs, SCHED_FIFO recording {r:.0f} µs "
      f"(difference {r - f:+.0f} µs; the runs of each: {[round(x) for x in p99['fifo']]} and {[round(x) for x in p99['record']]})")
sizes = []
for run in runs:
    if run.startswith("record"):
        for f_ in glob.glob(f"{rec}/recording-{run}/*.mcap"):
            sizes.append((os.path.getsize(f_), json.load(open(f"{d}/{run}.json"))["seconds"]))
if sizes:
    mb_min = statistics.median(b / s * 60 / 1e6 for b, s in sizes)
    print(f"recording: {mb_min:.1f} MB per minute (median of {len(sizes)} recordings)")
PY
echo "(logs and stats in $dir)"
