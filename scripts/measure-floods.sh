#!/usr/bin/env bash
# Message floods into `convoi run` over DDS on loopback (issue #14): scans at
# 10 kHz and as fast as Python can write them, goals at thousands per second,
# 20 MB camera images (raw rgb8, raw over convoi's 8192 px side limit, a valid
# 20 MB JPEG, 20 MB of garbage, a JPEG that would decode to 300 MB), and the
# baselines without a flood. Each run: `convoi run` (release build, the shipped
# TurtleBot 2 file pinned to 127.0.0.1 as the DDS tests pin it) against
# tests/dds/flood.py (Cyclone DDS, tests/dds/cyclone-lo.xml: interface lo, no
# multicast), which drives the robot for 5 s, floods for SECONDS, then drives 5 s
# more; convoi's RSS, threads and CPU time are sampled every second from
# /proc/PID/{status,stat}; then SIGTERM and its exit code. Prints one table
# (and writes it with the raw data into the run directory).
#
#   scripts/measure-floods.sh [SECONDS] [RUN...]
#   scripts/measure-floods.sh --summary DIR...   (the table again; with several
#                                                 directories, also their medians)
#
# SECONDS: length of each flood (default 30). RUN: any of the run names below
# (default all). The camera runs are convoi mode (a VLM stand-in on 127.0.0.1
# and the tiny generated CLIP models: plain DWA does not subscribe the camera),
# the others plain DWA.
#
# Environment: CONVOI_FLOOD_DOMAIN (default 230: above the tests' 150-229),
# CONVOI_FLOOD_RSS_LIMIT_MB (default 6000: convoi is killed, and the run marked,
# if its RSS goes beyond it), CONVOI_FLOOD_DIR (default: a new temp dir).
set -euo pipefail
cd "$(dirname "$0")/.."
# The table of one or more measurement directories (each: one row per run;
# with several, then the median of each figure over them, run by run).
summarize() { # DIR...
    "$CONVOI_DDS_PYTHON" - "$(getconf CLK_TCK)" "$@" <<'PY'
import json, os, statistics, sys
hz, dirs = int(sys.argv[1]), sys.argv[2:]

def read(path, default=None):
    try:
        return open(path).read().strip()
    except OSError:
        return default

def figures(o, pre, secs):
    """The figures of the run in directory o (None where they are missing)."""
    f = {}
    r = json.load(open(f"{o}/flood.json")) if os.path.exists(f"{o}/flood.json") else None
    samples = []  # (wall s, RSS MB, HWM MB, threads, convoi CPU s, machine busy s, machine total s)
    for line in (read(f"{o}/rss.txt", "") or "").splitlines():
        p = line.split()
        if len(p) >= 7:
            samples.append((float(p[0]), int(p[1]) / 1024, int(p[2]) / 1024, int(p[3]), int(p[4]) / hz, int(p[5]) / hz, int(p[6]) / hz))
    log = read(f"{o}/convoi.log", "") or ""
    f["exit"] = read(f"{o}/convoi-exit", "?") + (" (killed: RSS limit)" if read(f"{o}/rss.txt.killed") else "")
    # convoi's own lines (RustDDS and ros2-client log at warn in every run, flood or not)
    f["log_lines"] = sum(1 for l in log.splitlines() if "rustdds::" not in l and "ros2_client::" not in l)
    f["log_mb"] = len(log.encode()) / 1e6
    f["load"] = float((read(f"{o}/loadavg-start", "nan") or "nan").split()[0])
    if r is None:
        return f
    fl = r["flood"]
    f["kind"] = fl["kind"] + ("" if fl["target_rate_hz"] == "max" or fl["kind"] == "none" else f" @{int(fl['target_rate_hz'])}")
    if fl["kind"] != "none":
        f["achieved_hz"], f["achieved_mb_s"] = fl["achieved_hz"], fl["achieved_mb_per_s"]
    t0 = r["start_wall_time_s"]
    f_from, f_to = t0 + pre, t0 + pre + secs
    during = [s for s in samples if f_from <= s[0] <= f_to]
    mid = (f_from + f_to) / 2
    first = [s[1] for s in during if s[0] < mid]
    second = [s[1] for s in during if s[0] >= mid]
    if first and second:
        f["rss_growth_2nd_half"] = max(second) - max(first)
    if len(during) >= 2:
        a, b = during[0], during[-1]
        f["cpu"] = (b[4] - a[4]) / (b[0] - a[0]) * 100
        f["machine_busy"] = (b[5] - a[5]) / max(b[6] - a[6], 1e-9) * 100
    if samples:
        f["rss_start"] = next((s[1] for s in samples if s[0] >= f_from - 1.5), samples[0][1])
        f["rss_max"] = max(s[1] for s in samples)
        f["rss_end"] = samples[-1][1]
        f["threads_max"] = max(s[3] for s in samples)
    # the busiest threads during the flood (% of a core), by name
    th = {}
    for line in (read(f"{o}/rss.txt.threads", "") or "").splitlines():
        p = line.split()
        if len(p) == 4 and f_from <= float(p[0]) <= f_to:
            th.setdefault((p[1], p[2]), []).append((float(p[0]), int(p[3]) / hz))
    busy = {}
    for (tid, name), pts in th.items():
        if len(pts) >= 2 and pts[-1][0] > pts[0][0]:
            busy[name] = busy.get(name, 0.0) + (pts[-1][1] - pts[0][1]) / (pts[-1][0] - pts[0][0]) * 100
    f["threads_busy"] = ", ".join(f"{k} {v:.0f}" for k, v in sorted(busy.items(), key=lambda kv: -kv[1])[:3]) or None
    hwm = read(f"{o}/vmhwm")
    f["hwm"] = int(hwm) / 1024 if hwm else max((s[2] for s in samples), default=None)
    ph = r["phases"].get("during") or {}
    cv = ph.get("convoi") or {}
    tw = ph.get("twists") or {}
    last = r.get("last_status") or {}
    f["mode"] = last.get("mode")
    # The control figures as the last status before the end of the run gave
    # them (cumulative since convoi started; --stats-out also covers the shutdown).
    ctl = last.get("control") or {}
    pe = ctl.get("period_error_us") or {}
    f["pe_p50"], f["pe_p99"], f["pe_max"] = pe.get("p50_us"), pe.get("p99_us"), pe.get("max_us")
    f["missed"] = ctl.get("missed_periods")
    key = {"scan": "scans", "goal": "goals"}.get(fl["kind"], "images")
    if fl["kind"] != "none":
        f["took_in"] = (cv.get("received_per_s") or {}).get(key)
    f["dropped"] = (cv.get("received") or {}).get("dropped")
    age = cv.get("scan_age_s_max")
    f["scan_age_ms"] = age * 1000 if age is not None else None
    f["cmd_hz"] = tw.get("rate_hz")
    f["nonzero"], f["twists"] = tw.get("nonzero"), tw.get("count")
    f["stopped_no_scan"] = (cv.get("states") or {}).get("stopped: no recent scan", 0)
    return f

COLS = [
    ("run", None), ("mode", None), ("flood", None), ("written (msg/s · MB/s)", None), ("convoi accepted (msg/s)", None),
    ("dropped", None), ("period error p50 / p99 / max (µs)", None), ("missed periods", None), ("scan age max (ms)", None),
    ("RSS start / max / end (MB)", None), ("RSS growth, 2nd half of flood (MB)", None), ("VmHWM (MB)", None),
    ("convoi CPU (% of a core) · machine busy", None), ("busiest convoi threads (% of a core)", None), ("cmd_vel (Hz) · non-zero / all", None),
    ("statuses 'no recent scan'", None), ("exit", None), ("convoi's log lines (log MB)", None), ("load avg", None),
]

def n(x, d=0):
    if isinstance(x, str):
        return x
    return "?" if x is None else f"{x:.{d}f}"

def row(run, f):
    return "| " + " | ".join([
        run, str(f.get("mode") or "?"), str(f.get("kind", "no report")),
        "-" if "achieved_hz" not in f else f"{n(f['achieved_hz'])} · {n(f['achieved_mb_s'], 1)}",
        "-" if "took_in" not in f else n(f["took_in"], 1),
        n(f.get("dropped")),
        f"{n(f.get('pe_p50'))} / {n(f.get('pe_p99'))} / {n(f.get('pe_max'))}",
        n(f.get("missed")), n(f.get("scan_age_ms")),
        f"{n(f.get('rss_start'))} / {n(f.get('rss_max'))} / {n(f.get('rss_end'))}",
        n(f.get("rss_growth_2nd_half")), n(f.get("hwm")),
        f"{n(f.get('cpu'))} · {n(f.get('machine_busy'))} %", str(f.get("threads_busy") or "-"),
        f"{n(f.get('cmd_hz'), 1)} · {n(f.get('nonzero'))} / {n(f.get('twists'))}",
        n(f.get("stopped_no_scan")), str(f.get("exit")),
        f"{f.get('log_lines')} ({n(f.get('log_mb'), 1)})", n(f.get("load"), 1),
    ]) + " |"

def header():
    print("| " + " | ".join(c for c, _ in COLS) + " |")
    print("|" + "---|" * len(COLS))

all_figs = {}
for d in dirs:
    pre, secs = (float(x) for x in (read(f"{d}/params", "5 30") or "5 30").split()[:2])
    runs = (read(f"{d}/runs", "") or "").split() or sorted(x for x in os.listdir(d) if os.path.isdir(f"{d}/{x}"))
    print(f"\n{d}: {len(runs)} runs, each {pre:.0f} s driving, {secs:.0f} s flood, {pre:.0f} s driving\n")
    header()
    for run in runs:
        f = figures(f"{d}/{run}", pre, secs)
        all_figs.setdefault(run, []).append(f)
        print(row(run, f))
if len(dirs) > 1:
    print(f"\nMedians over {len(dirs)} measurements, figure by figure ({', '.join(dirs)}):\n")
    header()
    for run, fs in all_figs.items():
        med = {}
        for k in sorted({k for f in fs for k in f}):
            vals = [f.get(k) for f in fs]
            nums = [v for v in vals if isinstance(v, (int, float)) and not isinstance(v, bool) and v == v]
            if nums and len(nums) == len([v for v in vals if v is not None]):
                # the median of the runs that have the figure
                med[k] = statistics.median(nums)
            else:
                seen = []
                for v in vals:
                    if v is not None and str(v) not in seen:
                        seen.append(str(v))
                med[k] = " / ".join(seen) if seen else None
        print(row(run, med))
print("\nperiod error, missed periods: cumulative since convoi started, from its last status of the run;")
print("written: by flood.py (the camera floods by its writer process); accepted: put into convoi's slot (status 'received');")
print("accepted, dropped, scan age, cmd_vel, 'no recent scan': the flood window (convoi/status deltas); RSS start: at the flood's start;")
if len(dirs) > 1:
    print("medians: of the runs that have the figure; texts that differ between runs are all listed.")
print("RSS growth: the largest RSS of the flood's second half minus that of its first half (about 0 once it is bounded).")
PY
}

if [ "${1:-}" = --summary ]; then
    shift
    [ "$#" -gt 0 ] || { echo "usage: scripts/measure-floods.sh --summary DIR..." >&2; exit 2; }
    # shellcheck source=scripts/dds-test-env.sh
    source scripts/dds-test-env.sh
    summarize "$@"
    exit 0
fi
secs="${1:-30}"
shift || true
all_runs=(baseline scan-10k scan-max goal-5k goal-max
    baseline-raw image-5hz image image-oversize image-75mb
    baseline-compressed compressed-jpeg compressed-garbage compressed-bomb)
if [ "$#" -gt 0 ]; then runs=("$@"); else runs=("${all_runs[@]}"); fi
domain="${CONVOI_FLOOD_DOMAIN:-230}"
rss_limit_kb=$(( ${CONVOI_FLOOD_RSS_LIMIT_MB:-6000} * 1024 ))
pre=5 post=5
total=$(( pre + secs + post ))
script_start=$(date +%s)

# Build (cargo waits for the build directory's lock itself; at most an hour).
timeout 3600 cargo build --release --locked -p convoi-daemon
convoi="$PWD/target/release/convoi"
# shellcheck source=scripts/dds-test-env.sh
source scripts/dds-test-env.sh
# shellcheck source=scripts/clip-test-env.sh
source scripts/clip-test-env.sh
export CYCLONEDDS_URI="file://$CONVOI_DDS_PEER_DIR/cyclone-lo.xml"
py="$CONVOI_DDS_PYTHON"
dir="${CONVOI_FLOOD_DIR:-$(mktemp -d /tmp/convoi-floods.XXXXXX)}"
mkdir -p "$dir"
echo "$pre $secs $post" > "$dir/params"
echo "${runs[*]}" > "$dir/runs"
echo "measure-floods: ${#runs[@]} runs of $pre + $secs + $post s on DDS domain $domain; output in $dir"

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

# The VLM stand-in for the camera runs: answers every chat completion with
# marker 1; it stops by itself after the whole measurement's length.
port_file="$dir/vlm-port"
rm -f "$port_file"
"$py" scripts/vlm-stand-in.py "$port_file" "$(( ${#runs[@]} * (total + 90) ))" &
pids+=($!)
for _ in $(seq 100); do [ -s "$port_file" ] && break; sleep 0.1; done
[ -s "$port_file" ] || { echo "measure-floods: the VLM stand-in did not start" >&2; exit 1; }
vlm_url="http://127.0.0.1:$(cat "$port_file")"

# The platform file of a run, as convoi-daemon/tests/common/dds.rs robot_config()
# writes it: the shipped TurtleBot 2 file, catalogue path absolute, [ros]
# interfaces = ["127.0.0.1"] and image_transport, [realtime] lock_memory = false;
# for the camera runs [vlm] is the stand-in and [clip] the tiny test models.
write_config() { # OUT TRANSPORT VLM_URL(or "")
    "$py" - "$@" <<'PY'
import os, sys
out, transport, vlm_url = sys.argv[1], sys.argv[2], sys.argv[3]
root = os.getcwd()
text = open("config/turtlebot2.toml").read().replace(
    'catalogue = "contexts/default.toml"', f'catalogue = "{root}/config/contexts/default.toml"')

def set_key(text, section, key, value):
    header, line = f"[{section}]", f"{key} = {value}"
    lines = text.splitlines()
    starts = [i for i, l in enumerate(lines) if l.strip() == header]
    if not starts:
        return "\n".join(lines + ["", header, line]) + "\n"
    s = starts[0]
    e = next((i for i in range(s + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines))
    for i in range(s + 1, e):
        l = lines[i]
        if "=" in l and l.split("=", 1)[0].strip() == key and not l.lstrip().startswith("#"):
            lines[i] = line
            break
    else:
        lines.insert(s + 1, line)
    return "\n".join(lines) + "\n"

def replace_vlm(text, section):
    start = text.index("\n[vlm]") + 1
    end = len(text)
    i = start
    while True:
        j = text.find("\n[", i)
        if j < 0:
            break
        if not text[j + 1:].startswith("[vlm") and not text[j + 1:].startswith("[[vlm"):
            end = j + 1
            break
        i = j + 1
    return text[:start] + section + "\n" + text[end:]

if vlm_url:
    text = replace_vlm(text, "[vlm]\ntimeout_s = 5.0\nmin_interval_s = 0.0\nmax_retries = 0\n\n[[vlm.provider]]\n"
                       f'name = "local test"\nbase_url = "{vlm_url}/v1"\nmodel = "gpt-4o"\napi_key_env = "CONVOI_FLOOD_VLM_KEY"\n')
    models = os.environ["CONVOI_CLIP_TEST_MODELS"]
    text = set_key(text, "clip", "vision_model", f'"{models}/vision.onnx"')
    text = set_key(text, "clip", "text_model", f'"{models}/text.onnx"')
text = set_key(text, "ros", "interfaces", '["127.0.0.1"]')
text = set_key(text, "ros", "image_transport", f'"{transport}"')
text = set_key(text, "realtime", "lock_memory", "false")
assert '\ninterfaces = ["127.0.0.1"]' in text, "DDS must stay on loopback"
open(out, "w").write(text)
PY
}

# Samples PID every second until it is gone or SECONDS pass: wall time, VmRSS,
# VmHWM (kB), threads, utime+stime (ticks), and the machine's busy and total
# ticks (/proc/stat), one line each; each thread's CPU time into OUT.threads. Kills PID (and says so) beyond the RSS limit.
sample() { # PID OUT SECONDS
    local pid=$1 out=$2 end=$(( $(date +%s) + $3 ))
    while [ -r "/proc/$pid/status" ] && [ "$(date +%s)" -lt "$end" ]; do
        local rss hwm thr cpu sys
        rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
        [ -n "$rss" ] || break
        hwm=$(awk '/^VmHWM:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
        thr=$(awk '/^Threads:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
        cpu=$(awk '{print $14 + $15}' "/proc/$pid/stat" 2>/dev/null || true)
        sys=$(awk '/^cpu / {print $2 + $3 + $4 + $7 + $8, $2 + $3 + $4 + $5 + $6 + $7 + $8}' /proc/stat)
        local now
        now=$(date +%s.%N)
        echo "$now $rss $hwm $thr $cpu $sys" >> "$out"
        # per thread: wall time, tid, name, utime+stime (ticks)
        cat "/proc/$pid/task/"*/stat 2>/dev/null | awk -v t="$now" '{
            i = index($0, " ("); j = match($0, /\) [A-Z] /);
            if (i && j) { tid = substr($0, 1, i - 1); comm = substr($0, i + 2, j - i - 2);
                split(substr($0, j + 2), f, " "); gsub(/ /, "_", comm); print t, tid, comm, f[12] + f[13] } }' >> "$out.threads"
        if [ "$rss" -gt "$rss_limit_kb" ]; then
            echo "RSS $rss kB over the limit of $rss_limit_kb kB: killed" >> "$out.killed"
            kill -KILL "$pid" 2>/dev/null || true
            break
        fi
        sleep 1
    done
}

for run in "${runs[@]}"; do
    flood=none rate=0 transport=none camera=none vlm="" extra=()
    case "$run" in
        baseline) ;;
        scan-10k) flood=scan rate=10000 ;;
        scan-max) flood=scan ;;
        goal-5k) flood=goal rate=5000 ;;
        goal-max) flood=goal ;;
        baseline-raw) transport=raw camera=raw ;;
        image-5hz) flood=image rate=5 transport=raw ;;
        image | image-oversize) flood=$run transport=raw ;;
        image-75mb) flood=image transport=raw extra=(--image-size 5000x5000) ;;
        baseline-compressed) transport=compressed camera=compressed ;;
        compressed-jpeg | compressed-garbage | compressed-bomb) flood=$run transport=compressed ;;
        *) echo "measure-floods: unknown run $run (runs: ${all_runs[*]})" >&2; exit 2 ;;
    esac
    [ "$transport" = none ] || vlm="$vlm_url"
    out="$dir/$run"
    mkdir -p "$out"
    write_config "$out/robot.toml" "$transport" "$vlm"
    cat /proc/loadavg > "$out/loadavg-start"
    env -u OPENAI_API_KEY -u GEMINI_API_KEY -u CREDENTIALS_DIRECTORY -u NOTIFY_SOCKET -u WATCHDOG_USEC -u WATCHDOG_PID \
        ROS_DOMAIN_ID="$domain" RUST_LOG=info,rustdds=warn NO_COLOR=1 CONVOI_FLOOD_VLM_KEY=stand-in \
        "$convoi" run --config "$out/robot.toml" --exit-after "$(( total + 60 ))" --stats-out "$out/convoi-stats.json" \
        > "$out/convoi.log" 2>&1 &
    cpid=$!
    pids+=("$cpid")
    activated=0
    for _ in $(seq 300); do
        if grep -q "activated: subscribed" "$out/convoi.log"; then activated=1; break; fi
        kill -0 "$cpid" 2>/dev/null || break
        sleep 0.1
    done
    if [ "$activated" != 1 ] || ! grep -q "interfaces=\[127.0.0.1\]" "$out/convoi.log"; then
        echo "measure-floods: $run: convoi was not activated on 127.0.0.1 within 30 s" >&2
        tail -20 "$out/convoi.log" >&2
        exit 1
    fi
    sample "$cpid" "$out/rss.txt" "$(( total + 30 ))" &
    spid=$!
    pids+=("$spid")
    echo "measure-floods: $run: flood $flood at ${rate/#0/max} msg/s, camera $transport, convoi pid $cpid"
    frc=0
    timeout "$(( total + 60 ))" "$py" "$CONVOI_DDS_PEER_DIR/flood.py" --domain "$domain" --duration "$total" \
        --flood "$flood" --rate "$rate" --flood-start "$pre" --flood-end "$(( pre + secs ))" --camera "$camera" \
        "${extra[@]}" --report "$out/flood.json" > "$out/flood.log" 2>&1 || frc=$?
    echo "$frc" > "$out/flood-exit"
    awk '/^VmHWM:/ {print $2}' "/proc/$cpid/status" > "$out/vmhwm" 2>/dev/null || true
    cat /proc/loadavg > "$out/loadavg-end"
    kill -TERM "$cpid" 2>/dev/null || true
    for _ in $(seq 150); do kill -0 "$cpid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$cpid" 2>/dev/null && { echo "measure-floods: $run: convoi did not exit within 15 s of SIGTERM" >&2; kill -KILL "$cpid" 2>/dev/null || true; }
    crc=0
    wait "$cpid" || crc=$?
    echo "$crc" > "$out/convoi-exit"
    kill "$spid" 2>/dev/null || true
    wait "$spid" 2>/dev/null || true
    pids=("${pids[0]}")
    tail -2 "$out/flood.log" | head -1 | cut -c1-220
done

summarize "$dir" | tee "$dir/summary.md"
echo "measure-floods: $(( $(date +%s) - script_start )) s in all; logs, reports and samples in $dir"
