#!/usr/bin/env python3
"""A minimal robot on ROS 2 / DDS (Eclipse Cyclone DDS) that floods one of convoi's inputs.

The robot part: odometry at 50 Hz (pose integrated from the received cmd_vel),
a goal (latched, repeated in the first 2 s), laser scans at 10 Hz in a straight
corridor (walls at y = +-half_width), and with --camera a 1280x720 camera at
2 Hz (raw rgb8 or JPEG). Enough for convoi to drive toward the goal.

The flood, from --flood-start to --flood-end (seconds since start), at --rate
messages per second (0: as fast as this process can write):

  scan                 sensor_msgs/LaserScan, the current corridor scan with a fresh
                       stamp each time (it replaces the 10 Hz scans while it lasts);
                       with --bad-every N every Nth one is in frame "not_laser", which
                       convoi must drop (and count, and log once)
  goal                 geometry_msgs/PoseStamped, alternating between the goal and a
                       point 1 cm beside it (each one a new goal to convoi)
  image                sensor_msgs/Image rgb8 --image-size (default 2600x2600, 20.3 MB)
  image-oversize       sensor_msgs/Image rgb8 10000x700 (21 MB): wider than convoi's
                       8192 px limit, so convoi must refuse it
  compressed-jpeg      sensor_msgs/CompressedImage: a valid 4096x4096 JPEG of noise
                       (19.7 MB; 50 MB decoded, under convoi's 64 MiB limit)
  compressed-garbage   sensor_msgs/CompressedImage "jpeg": 20 MB of random bytes
                       between a JPEG start marker and an end marker
  compressed-bomb      sensor_msgs/CompressedImage: a valid 10000x10000 JPEG of one
                       colour (1.6 MB; 300 MB decoded: beyond both limits)
  none                 no flood (a baseline)

The camera floods are written by a second process (this script with
--writer-child, its own DDS participant), so that a 20-75 MB write, which takes
this process tens of milliseconds or more, never delays the robot's odometry
and scans. Every flood message is serialized once by Cyclone's own IDL classes
(ros_msgs.py) and written again with only the stamp patched (it sits right
after the CDR header), as peer.py does with its camera frames: Python's
per-message serialization would otherwise be the bottleneck.

It listens to convoi/status (std_msgs/String, JSON once a second) and cmd_vel
and writes a JSON report at exit: the flood's achieved rate, every status
message with its arrival time, and the twists per phase (before, during,
after the flood). Times are seconds since the run started (once the writer
process, if any, is ready).

DDS: ROS topic "x" is DDS topic "rt/x"; without CYCLONEDDS_URI it uses
cyclone-lo.xml beside this file (loopback only).
"""

import argparse
import io
import json
import math
import os
import select
import signal
import struct
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in tests/dds
sys.path.insert(0, HERE)
os.environ.setdefault("CYCLONEDDS_URI", "file://" + os.path.join(HERE, "cyclone-lo.xml"))

import numpy as np  # noqa: E402
from cyclonedds._clayer import ddspy_write  # noqa: E402
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl._support import Endianness  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

import ros_msgs as m  # noqa: E402
from peer_common import finite, qos, yaw_quaternion  # noqa: E402

ODOM_HZ = 50.0
SCAN_HZ = 10.0
CAMERA_HZ = 2.0
TWIST_TIMEOUT_S = 0.5  # a twist older than this counts as zero
ZERO_EPS = 1e-6
BEAMS = 360
RANGE_MAX = 30.0

CAMERA_FLOODS = ("image", "image-oversize", "compressed-jpeg", "compressed-garbage", "compressed-bomb")
KINDS = (
    "none",
    "scan",
    "goal",
    "image",
    "image-oversize",
    "compressed-jpeg",
    "compressed-garbage",
    "compressed-bomb",
)


def cdr(msg):
    """The sample as DataWriter.write sends it: XCDR1 little endian, padded to 4."""
    ser = msg.serialize(endianness=Endianness.Little, use_version_2=False)
    assert ser[:4] == b"\x00\x01\x00\x00", ser[:4]
    return bytearray(ser.ljust((len(ser) + 3) & ~3, b"\0"))


def stamp_now():
    return m.stamp_from_ns(time.time_ns())


def patch_stamp(buf):
    """Header.stamp (int32 sec, uint32 nanosec) sits right after the 4-byte CDR header."""
    ns = time.time_ns()
    struct.pack_into("<iI", buf, 4, ns // 1_000_000_000, ns % 1_000_000_000)


def corridor_ranges(x, y, yaw, half_width, n=BEAMS):
    """Ranges of n beams over 360 degrees from (x, y, yaw) to walls at y = +-half_width (inf: none)."""
    angles = -math.pi + (2.0 * math.pi / n) * np.arange(n) + yaw
    s = np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(s > 1e-9, (half_width - y) / s, np.inf)
        down = np.where(s < -1e-9, (-half_width - y) / s, np.inf)
    dist = np.minimum(up, down)
    return np.where(dist <= RANGE_MAX, np.maximum(dist, 0.1), np.inf).astype(np.float32)


def pattern_rgb(width, height):
    """A cheap, not flat, rgb8 picture: gradients and stripes (uint8 HxWx3)."""
    xs = (np.arange(width, dtype=np.uint32) * 255 // max(width - 1, 1)).astype(np.uint8)
    ys = (np.arange(height, dtype=np.uint32) * 255 // max(height - 1, 1)).astype(np.uint8)
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:, :, 0] = xs[None, :]
    img[:, :, 1] = ys[:, None]
    img[:, :, 2] = ((np.arange(height)[:, None] // 32 + np.arange(width)[None, :] // 32) % 2 * 120 + 60).astype(np.uint8)
    return img


def jpeg_bytes(img, quality):
    from PIL import Image as PILImage

    buf = io.BytesIO()
    PILImage.fromarray(img, "RGB").save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def image_msg(img, frame):
    h, w, _ = img.shape
    return m.Image(
        header=m.Header(stamp=stamp_now(), frame_id=frame),
        height=h,
        width=w,
        encoding="rgb8",
        is_bigendian=0,
        step=w * 3,
        data=img.tobytes(),
    )


def compressed_msg(data, frame):
    return m.CompressedImage(header=m.Header(stamp=stamp_now(), frame_id=frame), format="jpeg", data=data)


def camera_flood_message(args):
    """The serialized flood message of a camera flood and what it is."""
    kind, frame = args.flood, args.camera_frame
    if kind == "image":
        w, h = args.image_size
        buf = cdr(image_msg(pattern_rgb(w, h), frame))
        return buf, f"Image rgb8 {w}x{h}, {len(buf)} bytes"
    if kind == "image-oversize":
        w, h = 10000, 700
        buf = cdr(image_msg(pattern_rgb(w, h), frame))
        return buf, f"Image rgb8 {w}x{h} (over the 8192 px side limit), {len(buf)} bytes"
    if kind == "compressed-jpeg":
        rng = np.random.default_rng(1)
        data = jpeg_bytes(rng.integers(0, 256, (4096, 4096, 3), dtype=np.uint8), 95)
        buf = cdr(compressed_msg(data, frame))
        return buf, f"CompressedImage jpeg 4096x4096 noise q95, {len(data)} bytes of JPEG"
    if kind == "compressed-garbage":
        rng = np.random.default_rng(2)
        data = b"\xff\xd8\xff\xe0" + rng.integers(0, 256, 20_000_000 - 6, dtype=np.uint8).tobytes() + b"\xff\xd9"
        buf = cdr(compressed_msg(data, frame))
        return buf, f"CompressedImage 'jpeg' of random bytes between FF D8 FF E0 and FF D9, {len(data)} bytes"
    if kind == "compressed-bomb":
        from PIL import Image as PILImage

        out = io.BytesIO()
        PILImage.new("RGB", (10000, 10000), (90, 90, 90)).save(out, format="JPEG", quality=75)
        data = out.getvalue()
        buf = cdr(compressed_msg(data, frame))
        return buf, f"CompressedImage jpeg 10000x10000 one colour (300 MB decoded), {len(data)} bytes"
    raise SystemExit(f"flood.py: {kind} is not a camera flood")


def camera_flood_child(args):
    """--writer-child: prepares the camera flood, says {"ready": ...} on stdout, waits
    for "go END" on stdin (END: wall-clock time), writes until END or SIGTERM at
    --rate, then prints its counts as one JSON line."""
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    dp = DomainParticipant(args.domain)
    if args.flood.startswith("compressed"):
        topic, cls = "camera/image_raw/compressed", m.CompressedImage
    else:
        topic, cls = "camera/image_raw", m.Image
    w = DataWriter(dp, Topic(dp, m.dds_topic(topic), cls), qos=qos("best_effort", depth=5))
    t = time.monotonic()
    buf, what = camera_flood_message(args)
    print(json.dumps({"ready": True, "what": what, "prepare_s": round(time.monotonic() - t, 3)}), flush=True)
    parts = sys.stdin.readline().split()
    end = float(parts[1]) if len(parts) == 2 and parts[0] == "go" else 0.0
    matched = len(w.get_matched_subscriptions())
    sent = nbytes = errors = 0
    first = last = None
    start = time.time()
    while stop["signal"] is None:
        now = time.time()
        if now >= end:
            break
        if args.rate > 0 and sent >= (now - start) * args.rate:
            time.sleep(min(end - now, 1.0 / args.rate))
            continue
        patch_stamp(buf)
        if ddspy_write(w._ref, bytes(buf)) < 0:
            errors += 1
        sent += 1
        nbytes += len(buf)
        first = now if first is None else first
        last = time.time()
    print(
        json.dumps(
            {
                "messages": sent,
                "bytes": nbytes,
                "write_errors": errors,
                "first_wall": first,
                "last_wall": last,
                "matched_subscriptions_at_go": matched,
                "stopped_by": stop["signal"],
            }
        ),
        flush=True,
    )
    return 0


class Flood:
    def __init__(self, args):
        self.args = args
        self.t0 = time.monotonic()
        self.wall_t0 = time.time()
        self.x, self.y, self.yaw = 0.0, 0.0, 0.0
        self.last_twist = None  # (t, v, w)
        self.twists = []  # (t, v, w), all of them (10 Hz: small)
        self.statuses = []  # (t, parsed status)
        self.status_errors = 0
        self.counts = {"odom": 0, "scans": 0, "goals": 0, "camera": 0}
        self.flood_sent = 0
        self.flood_bytes = 0
        self.flood_errors = 0
        self.flood_bad = 0  # of them in the wrong frame (--bad-every)
        self.flood_first = None
        self.flood_last = None
        self.loop_stalls = []  # (t, seconds) iterations of the loop longer than 0.1 s
        self.child = None  # the camera flood's writer process
        self.child_ready = None
        self.child_result = None
        self.child_told = False
        kind = args.flood
        if kind in CAMERA_FLOODS:
            cmd = [sys.executable, os.path.abspath(__file__), "--writer-child", "--domain", str(args.domain)]
            cmd += ["--flood", kind, "--rate", str(args.rate), "--camera-frame", args.camera_frame]
            cmd += ["--image-size", f"{args.image_size[0]}x{args.image_size[1]}"]
            self.child = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.dp = DomainParticipant(args.domain)
        self.waitset = WaitSet(self.dp)

        def writer(topic, cls, q):
            return DataWriter(self.dp, Topic(self.dp, m.dds_topic(topic), cls), qos=q)

        def reader(topic, cls, q):
            r = DataReader(self.dp, Topic(self.dp, m.dds_topic(topic), cls), qos=q)
            self.waitset.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
            return r

        self.scan_w = writer("scan", m.LaserScan, qos("best_effort", depth=5))
        self.odom_w = writer("odom", m.Odometry, qos("reliable", depth=10))
        self.goal_w = writer("goal_pose", m.PoseStamped, qos("reliable", "transient_local", depth=1))
        self.camera_kind = None  # "raw" or "compressed": the camera topic this run publishes on
        if kind in ("image", "image-oversize") or args.camera == "raw":
            self.camera_kind = "raw"
        elif kind.startswith("compressed") or args.camera == "compressed":
            self.camera_kind = "compressed"
        if kind in CAMERA_FLOODS and args.camera not in ("none", self.camera_kind):
            raise SystemExit(f"flood.py: --flood {kind} publishes on the {self.camera_kind} camera topic; --camera {args.camera} contradicts it")
        self.camera_w = None
        if self.camera_kind == "raw":
            self.camera_w = writer("camera/image_raw", m.Image, qos("best_effort", depth=5))
        elif self.camera_kind == "compressed":
            self.camera_w = writer("camera/image_raw/compressed", m.CompressedImage, qos("best_effort", depth=5))
        self.cmd_r = reader("cmd_vel", m.Twist, qos("reliable", depth=10))
        # best effort: matches convoi's reliable writer
        self.status_r = reader(args.status_topic, m.String, qos("best_effort", depth=10))

        self.scan_cdr = self.bad_scan_cdr = None
        self._serialize_scan()
        self.goal_cdrs = [self._goal_cdr(args.goal[0], args.goal[1])]
        # the normal camera (before and after an image flood, or the whole run with --camera)
        self.camera_cdr = None
        if self.camera_kind is not None:
            img = pattern_rgb(1280, 720)
            if self.camera_kind == "raw":
                self.camera_cdr = cdr(image_msg(img, args.camera_frame))
            else:
                self.camera_cdr = cdr(compressed_msg(jpeg_bytes(img, 80), args.camera_frame))
        t = time.monotonic()
        self.flood_what = self._prepare_flood()
        self.prepare_s = time.monotonic() - t

    # --- messages -------------------------------------------------------------

    def _goal_cdr(self, gx, gy):
        return cdr(
            m.PoseStamped(
                header=m.Header(stamp=stamp_now(), frame_id="odom"),
                pose=m.Pose(position=m.Point(x=gx, y=gy, z=0.0), orientation=yaw_quaternion(math.atan2(gy, gx))),
            )
        )

    def _serialize_scan(self):
        self.scan_cdr = self._scan_cdr(self.args.scan_frame)
        if self.args.bad_every:
            self.bad_scan_cdr = self._scan_cdr("not_laser")

    def _scan_cdr(self, frame):
        ranges = corridor_ranges(self.x, self.y, self.yaw, self.args.half_width)
        inc = 2.0 * math.pi / BEAMS
        msg = m.LaserScan(
            header=m.Header(stamp=stamp_now(), frame_id=frame),
            angle_min=-math.pi,
            angle_max=-math.pi + inc * (BEAMS - 1),
            angle_increment=inc,
            time_increment=(1.0 / SCAN_HZ) / BEAMS,
            scan_time=1.0 / SCAN_HZ,
            range_min=0.1,
            range_max=RANGE_MAX,
            ranges=ranges.tolist(),
            intensities=np.where(np.isfinite(ranges), 100.0, 0.0).astype(np.float32).tolist(),
        )
        return cdr(msg)

    def _prepare_flood(self):
        kind = self.args.flood
        if kind == "none":
            return "nothing"
        if kind == "scan":
            return f"LaserScan {BEAMS} beams, {len(self.scan_cdr)} bytes"
        if kind == "goal":
            gx, gy = self.args.goal
            self.goal_cdrs.append(self._goal_cdr(gx, gy + 0.01))
            return f"PoseStamped alternating ({gx}, {gy}) and ({gx}, {gy + 0.01}), {len(self.goal_cdrs[0])} bytes"
        if kind in CAMERA_FLOODS:
            return "(written by the --writer-child process)"
        raise SystemExit(f"flood.py: unknown --flood {kind}")

    # --- time -----------------------------------------------------------------

    def now(self):
        return time.monotonic() - self.t0

    def flooding(self, t):
        a = self.args
        return a.flood != "none" and a.flood_start <= t < a.flood_end

    # --- inputs ---------------------------------------------------------------

    def poll(self):
        t = self.now()
        for tw in self.cmd_r.take(N=64):
            if isinstance(tw, InvalidSample):
                continue
            v, w = float(tw.linear.x), float(tw.angular.z)
            self.twists.append((round(t, 4), v, w))
            self.last_twist = (t, v, w)
        for s in self.status_r.take(N=16):
            if isinstance(s, InvalidSample):
                continue
            try:
                self.statuses.append((round(t, 3), json.loads(s.data)))
            except ValueError:
                self.status_errors += 1

    def command(self, t):
        if self.last_twist is None or t - self.last_twist[0] > TWIST_TIMEOUT_S:
            return 0.0, 0.0
        return self.last_twist[1], self.last_twist[2]

    # --- outputs --------------------------------------------------------------

    def write(self, writer, buf):
        patch_stamp(buf)
        return ddspy_write(writer._ref, bytes(buf))

    def step_odom(self, t, dt):
        v, w = self.command(t)
        self.x += v * math.cos(self.yaw) * dt
        self.y += v * math.sin(self.yaw) * dt
        self.yaw = math.atan2(math.sin(self.yaw + w * dt), math.cos(self.yaw + w * dt))
        cov = [0.0] * 36
        for i, var in enumerate((1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2)):
            cov[i * 7] = var
        self.odom_w.write(
            m.Odometry(
                header=m.Header(stamp=stamp_now(), frame_id="odom"),
                child_frame_id="base_link",
                pose=m.PoseWithCovariance(
                    pose=m.Pose(position=m.Point(x=self.x, y=self.y, z=0.0), orientation=yaw_quaternion(self.yaw)),
                    covariance=cov,
                ),
                twist=m.TwistWithCovariance(
                    twist=m.Twist(linear=m.Vector3(x=v), angular=m.Vector3(z=w)),
                    covariance=cov,
                ),
            )
        )
        self.counts["odom"] += 1

    def flood_one(self):
        """One flood message; returns its size in bytes."""
        kind = self.args.flood
        if kind == "scan":
            n = self.args.bad_every
            bad = n > 0 and self.flood_sent % n == n - 1
            buf, w = (self.bad_scan_cdr if bad else self.scan_cdr), self.scan_w
            self.flood_bad += bad
        else:
            buf, w = self.goal_cdrs[self.flood_sent % 2], self.goal_w
        if self.write(w, buf) < 0:
            self.flood_errors += 1
        return len(buf)

    # --- run ------------------------------------------------------------------

    def run(self):
        a = self.args
        stop = {"signal": None}

        def on_signal(signum, _frame):
            stop["signal"] = signum

        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)
        if self.child is not None:
            self.child_ready = self._child_line(120.0)
            if not (self.child_ready or {}).get("ready"):
                raise SystemExit(f"flood.py: the camera flood's writer did not get ready: {self.child_ready}")
            self.flood_what = self.child_ready["what"]
            self.prepare_s = self.child_ready["prepare_s"]
            print(f"flood: writer process ready: {self.flood_what} (prepared in {self.prepare_s:.2f} s)", file=sys.stderr, flush=True)
        # the run's clock starts now, with everything prepared
        self.t0 = time.monotonic()
        self.wall_t0 = time.time()
        odom_period, scan_period, camera_period = 1.0 / ODOM_HZ, 1.0 / SCAN_HZ, 1.0 / CAMERA_HZ
        next_odom = next_scan = next_camera = next_poll = 0.0
        next_progress = 1.0
        goal_times = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0]
        last_odom_t = self.now()
        last_iter = self.now()
        self.exit_reason = "duration"
        camera_floods = a.flood in CAMERA_FLOODS
        while True:
            t = self.now()
            if t - last_iter > 0.1:
                self.loop_stalls.append((round(last_iter, 3), round(t - last_iter, 3)))
            last_iter = t
            if t >= a.duration:
                break
            if stop["signal"] is not None:
                self.exit_reason = f"signal {stop['signal']}"
                break
            flooding = self.flooding(t)
            if t >= next_poll:
                self.poll()
                next_poll = t + 0.01
            if goal_times and t >= goal_times[0]:
                self.write(self.goal_w, self.goal_cdrs[0])
                self.counts["goals"] += 1
                while goal_times and goal_times[0] <= t:
                    goal_times.pop(0)
            if t >= next_odom:
                self.step_odom(t, t - last_odom_t)
                last_odom_t = t
                next_odom = max(next_odom + odom_period, t + odom_period / 4)
            if t >= next_scan:
                # the corridor from the current pose; the scan flood writes this one
                self._serialize_scan()
                if not (flooding and a.flood == "scan"):
                    self.write(self.scan_w, self.scan_cdr)
                    self.counts["scans"] += 1
                next_scan = max(next_scan + scan_period, t + scan_period / 4)
            if self.camera_w is not None and t >= next_camera and not (flooding and camera_floods):
                self.write(self.camera_w, self.camera_cdr)
                self.counts["camera"] += 1
                next_camera = max(next_camera + camera_period, t + 0.1)
            if t >= next_progress:
                self.progress(t)
                next_progress += 1.0
            due = min(next_poll, next_odom, next_scan, next_progress, a.duration)
            if flooding and camera_floods:
                if not self.child_told:
                    self.child_told = True
                    try:
                        self.child.stdin.write(f"go {self.wall_t0 + a.flood_end}\n")
                        self.child.stdin.flush()
                    except OSError as e:
                        print(f"flood.py: the camera flood's writer is gone: {e}", file=sys.stderr, flush=True)
            if flooding and not camera_floods:
                if self.flood_first is None:
                    self.flood_first = t
                # write until the next duty (at most 50 ms), paced to --rate
                end = min(due, t + 0.05)
                while True:
                    now = self.now()
                    if now >= end or not self.flooding(now):
                        break
                    if a.rate > 0 and self.flood_sent >= (now - self.flood_first) * a.rate:
                        time.sleep(min(end - now, 1.0 / a.rate))
                        continue
                    self.flood_bytes += self.flood_one()
                    self.flood_sent += 1
                    self.flood_last = self.now()
            else:
                wait = due - self.now()
                if wait > 0:
                    self.waitset.wait(duration(seconds=min(wait, 0.01)))
        self.duration_s = self.now()
        if self.child is not None:
            self._finish_child()
        self.progress(self.duration_s, final=True)

    def _child_line(self, timeout):
        """One JSON line from the writer process, or None after timeout (or if it ended)."""
        ready, _, _ = select.select([self.child.stdout], [], [], timeout)
        if not ready:
            return None
        line = self.child.stdout.readline()
        try:
            return json.loads(line) if line else None
        except ValueError:
            return {"unparsed": line}

    def _finish_child(self):
        if not self.child_told:
            try:
                self.child.stdin.write("go 0\n")
            except OSError:
                pass
        elif self.child.poll() is None and time.time() < self.wall_t0 + self.args.flood_end:
            self.child.send_signal(signal.SIGTERM)  # this run ended early
        try:
            self.child.stdin.close()
        except OSError:
            pass
        self.child_result = self._child_line(60.0)
        try:
            self.child.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.child.kill()
            self.child.wait()
        r = self.child_result or {}
        self.flood_sent = r.get("messages", 0)
        self.flood_bytes = r.get("bytes", 0)
        self.flood_errors = r.get("write_errors", 0)
        if r.get("first_wall") is not None:
            self.flood_first = r["first_wall"] - self.wall_t0
            self.flood_last = r["last_wall"] - self.wall_t0

    def progress(self, t, final=False):
        last = self.statuses[-1][1] if self.statuses else {}
        ctl = last.get("control", {})
        pe = ctl.get("period_error_us", {})
        print(
            f"flood: {'end' if final else 't'}={t:.1f}s {self.args.flood} sent={self.flood_sent} "
            f"pose=({self.x:.2f},{self.y:.2f}) cmd=({self.command(t)[0]:.2f},{self.command(t)[1]:.2f}) "
            f"twists={len(self.twists)} statuses={len(self.statuses)} "
            f"convoi: state={last.get('state')!r} received={last.get('received')} "
            f"missed={ctl.get('missed_periods')} period_error p99/max={pe.get('p99_us')}/{pe.get('max_us')} us "
            f"subs(scan/odom/goal/camera)={len(self.scan_w.get_matched_subscriptions())}/"
            f"{len(self.odom_w.get_matched_subscriptions())}/{len(self.goal_w.get_matched_subscriptions())}/"
            f"{len(self.camera_w.get_matched_subscriptions()) if self.camera_w is not None else '-'}",
            file=sys.stderr,
            flush=True,
        )

    # --- report ---------------------------------------------------------------

    def twist_phase(self, t_from, t_to):
        tw = [x for x in self.twists if t_from <= x[0] < t_to]
        span = max(t_to - t_from, 1e-9)
        nonzero = [x for x in tw if abs(x[1]) > ZERO_EPS or abs(x[2]) > ZERO_EPS]
        gaps = [b[0] - a_[0] for a_, b in zip(tw, tw[1:])]
        return {
            "from_s": round(t_from, 3),
            "to_s": round(t_to, 3),
            "count": len(tw),
            "rate_hz": round(len(tw) / span, 3),
            "nonzero": len(nonzero),
            "max_gap_s": round(max(gaps), 4) if gaps else None,
        }

    def status_phase(self, t_from, t_to):
        """What convoi's counters did from the last status before t_from to the last one before t_to."""
        before = [(t, s) for t, s in self.statuses if t <= t_from]
        within = [(t, s) for t, s in self.statuses if t_from < t <= t_to]
        if not within:
            return None
        t_first, first = before[-1] if before else within[0]
        t_last, last = within[-1]
        span = t_last - t_first

        def delta(*path):
            a_, b = first, last
            for k in path:
                a_, b = (a_ or {}).get(k), (b or {}).get(k)
            return b - (a_ or 0) if isinstance(b, (int, float)) else None

        ages = [s["input_age_s"]["scan"] for _, s in within if (s.get("input_age_s") or {}).get("scan") is not None]
        states = {}
        for _, s in within:
            states[s.get("state")] = states.get(s.get("state"), 0) + 1
        rec = {k: delta("received", k) for k in ("scans", "odom", "images", "goals", "dropped")}
        return {
            "statuses": len(within),
            "span_s": round(span, 3),
            "control_cycles": delta("control", "cycles"),
            "missed_periods": delta("control", "missed_periods"),
            "received": rec,
            "received_per_s": {k: (round(v / span, 1) if span > 0 and v is not None else None) for k, v in rec.items()},
            "cmd_vel_published": delta("cmd_vel_published"),
            "scan_age_s_max": max(ages) if ages else None,
            "states": states,
        }

    def report(self):
        a = self.args
        fl_from = a.flood_start if a.flood != "none" else None
        fl_to = min(a.flood_end, self.duration_s) if a.flood != "none" else None
        flood_span = (self.flood_last - self.flood_first) if self.flood_first is not None and self.flood_last else None
        last = self.statuses[-1][1] if self.statuses else None
        phases = {}
        # the same phases for a baseline (--flood none): comparable windows
        bounds = [
            ("before", 0.0, a.flood_start),
            ("during", a.flood_start, min(a.flood_end, self.duration_s)),
            ("after", a.flood_end, self.duration_s),
        ]
        for name, lo, hi in bounds:
            if hi > lo:
                phases[name] = {"twists": self.twist_phase(lo, hi), "convoi": self.status_phase(lo, hi)}
        return {
            "flood": {
                "kind": a.flood,
                "what": self.flood_what,
                "target_rate_hz": a.rate or "max",
                "start_s": fl_from,
                "end_s": fl_to,
                "messages": self.flood_sent,
                "bytes": self.flood_bytes,
                "write_errors": self.flood_errors,
                "wrong_frame": self.flood_bad,
                "achieved_hz": round(self.flood_sent / flood_span, 1) if flood_span else None,
                "achieved_mb_per_s": round(self.flood_bytes / flood_span / 1e6, 1) if flood_span else None,
                "prepare_s": round(self.prepare_s, 3),
                "writer_process": self.child_result,
            },
            "camera": self.camera_kind,
            "published": self.counts,
            "phases": phases,
            "twist_count": len(self.twists),
            "twists_nonzero": sum(1 for x in self.twists if abs(x[1]) > ZERO_EPS or abs(x[2]) > ZERO_EPS),
            "final_pose": {"x": self.x, "y": self.y, "yaw": self.yaw},
            "status_count": len(self.statuses),
            "status_errors": self.status_errors,
            "statuses": [{"t": t, "status": s} for t, s in self.statuses],
            "last_status": last,
            "loop_stalls": self.loop_stalls[:200],
            "start_wall_time_s": self.wall_t0,
            "duration": self.duration_s,
            "exit_reason": self.exit_reason,
        }


def parse_pair(text, conv=float):
    parts = [conv(p) for p in text.replace("x", ",").split(",")]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected two numbers, got {text!r}")
    return tuple(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")), help="DDS domain id")
    ap.add_argument("--duration", type=float, default=40.0, help="the whole run, s (wall clock)")
    ap.add_argument("--flood", choices=KINDS, default="scan")
    ap.add_argument("--rate", type=float, default=0.0, help="flood messages per second; 0: as fast as possible")
    ap.add_argument("--flood-start", type=float, default=5.0, help="s after start")
    ap.add_argument("--flood-end", type=float, default=35.0, help="s after start")
    ap.add_argument("--bad-every", type=int, default=0, metavar="N", help="--flood scan: every Nth scan in a wrong frame (0: none)")
    ap.add_argument("--camera", choices=("none", "raw", "compressed"), default="none", help="a 1280x720 camera at 2 Hz (outside an image flood)")
    ap.add_argument("--image-size", type=lambda s: parse_pair(s, int), default=(2600, 2600), metavar="WxH", help="of --flood image")
    ap.add_argument("--goal", type=parse_pair, default=(100.0, 0.0), metavar="X,Y", help="odom frame; far, so that it drives all run")
    ap.add_argument("--half-width", type=float, default=1.5, help="corridor walls at y = +-this, m")
    ap.add_argument("--scan-frame", default="laser")
    ap.add_argument("--camera-frame", default="camera")
    ap.add_argument("--status-topic", default="convoi/status")
    ap.add_argument("--report", help="JSON report written at exit")
    ap.add_argument("--writer-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if not (0 < args.duration <= 3600):
        ap.error("--duration must be in (0, 3600]")
    if not (0 <= args.flood_start <= args.flood_end):
        ap.error("need 0 <= --flood-start <= --flood-end")
    if args.rate < 0 or args.bad_every < 0:
        ap.error("--rate and --bad-every must be >= 0")

    if args.writer_child:
        return camera_flood_child(args)
    fl = Flood(args)
    print(f"flood: {args.flood}: {fl.flood_what} (prepared in {fl.prepare_s:.2f} s)", file=sys.stderr, flush=True)
    fl.exit_reason = "error"
    fl.duration_s = 0.0
    try:
        fl.run()
    finally:
        if fl.child is not None and fl.child.poll() is None:
            fl.child.kill()
            fl.child.wait()
        if args.report:
            tmp = args.report + ".tmp"
            with open(tmp, "w") as f:
                json.dump(finite(fl.report()), f, indent=1)
            os.replace(tmp, args.report)
    return 0 if fl.exit_reason == "duration" else 1


if __name__ == "__main__":
    sys.exit(main())
