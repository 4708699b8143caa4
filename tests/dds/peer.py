#!/usr/bin/env python3
"""A simulated robot on ROS 2 / DDS (Eclipse Cyclone DDS), the peer of the convoi tests.

It plays the robot's hardware: a lidar (sensor_msgs/LaserScan on "scan"), wheel
odometry (nav_msgs/Odometry on "odom", pose integrated from the received
geometry_msgs/Twist on "cmd_vel"), optionally a camera, and a goal like RViz's
(geometry_msgs/PoseStamped on "goal_pose"). It listens to what convoi publishes
for people ("convoi/reference_path", "convoi/marked_image/compressed",
"convoi/context", "convoi/status") and writes a JSON report at exit.

World: a straight corridor along +x with walls at y = +-half_width, plus
optional round obstacles. The robot is a unicycle; the laser sits at its centre.

Exits by itself: when the robot is within --goal-tolerance of the goal and the
command has been zero for 0.5 s, or at --duration (wall clock), or on
SIGINT/SIGTERM; the report is written in every case. Progress: one line per
second on stderr.

DDS: ROS topic "x" is DDS topic "rt/x", types are named as rmw_cyclonedds names
them (ros_msgs.py). Without CYCLONEDDS_URI in the environment it uses
cyclone-lo.xml beside this file (loopback only).
"""

import argparse
import json
import math
import os
import signal
import struct
import sys
import time
from collections import deque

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
IMAGE_HZ = 2.0
TWIST_TIMEOUT_S = 0.5  # a twist older than this counts as zero
STOPPED_FOR_S = 0.5  # at the goal, zero command for this long ends the run
ZERO_EPS = 1e-6
MAX_TWIST_LOG = 2000


def parse_xy(text, n=2, name="value"):
    parts = [float(p) for p in text.split(",")]
    if len(parts) != n:
        raise argparse.ArgumentTypeError(f"{name}: expected {n} comma-separated numbers, got {text!r}")
    return tuple(parts)


def quaternion_yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class World:
    def __init__(self, half_width, obstacles):
        self.half_width = half_width
        self.obstacles = obstacles  # [(x, y, r)]

    def clearance(self, x, y):
        """Distance from (x, y) to the nearest wall or obstacle surface (negative inside)."""
        d = self.half_width - abs(y)
        for ox, oy, r in self.obstacles:
            d = min(d, math.hypot(x - ox, y - oy) - r)
        return d

    def cast(self, x, y, angles):
        """Distance along each world-frame angle to the first wall or obstacle (inf: none)."""
        c, s = np.cos(angles), np.sin(angles)
        dist = np.full(angles.shape, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            for wall in (self.half_width, -self.half_width):
                tw = (wall - y) / s
                dist = np.where((tw > 0) & np.isfinite(tw), np.minimum(dist, tw), dist)
        for ox, oy, r in self.obstacles:
            # |p + t d - o|^2 = r^2  ->  t^2 + 2 b t + k = 0
            px, py = x - ox, y - oy
            b = px * c + py * s
            k = px * px + py * py - r * r
            disc = b * b - k
            with np.errstate(invalid="ignore"):
                root = np.sqrt(disc)
            t1 = -b - root
            t2 = -b + root
            t = np.where(t1 > 0, t1, t2)  # t2 > 0 > t1: the robot is inside the circle
            hit = (disc >= 0) & (t > 0)
            dist = np.where(hit, np.minimum(dist, t), dist)
        return dist


def synthetic_image(width=1280, height=720):
    """A corridor seen from the robot: sky, two walls converging, grey floor in the bottom half."""
    img = np.zeros((height, width, 3), dtype=np.uint8)
    img[:, :] = (180, 200, 230)  # far end / ceiling
    yy, xx = np.mgrid[0:height, 0:width]
    horizon = height // 2
    cx = width / 2
    # walls: wedges that widen away from the vanishing point
    spread = np.abs(xx - cx) / cx  # 0 at the centre, 1 at the edges
    rows = np.abs(yy - horizon) / horizon
    wall = spread > (1.0 - rows) * 0.35 + 0.15
    img[wall & (xx < cx)] = (150, 90, 60)
    img[wall & (xx >= cx)] = (120, 70, 50)
    floor = yy >= horizon
    img[floor & ~wall] = (128, 128, 128)
    # darker floor stripes, 32 rows each, so the picture is not flat
    img[floor & ~wall & ((yy // 32) % 2 == 0)] = (110, 110, 110)
    return img


class Peer:
    def __init__(self, args):
        self.args = args
        self.world = World(args.half_width, args.obstacle)
        self.t0 = time.monotonic()
        self.wall_t0 = time.time()
        self.x, self.y, self.yaw = args.start
        self.gx, self.gy = args.goal
        self.min_clearance = self.world.clearance(self.x, self.y)

        # commands
        self.twist_count = 0
        self.twists = deque(maxlen=MAX_TWIST_LOG)
        self.last_twist = None  # (t, v, w)
        self.zero_since = 0.0  # time since which the effective command is zero (None: moving)
        self.reached_goal = False

        # scans
        self.scans_published = 0
        self.last_scan_t = None
        self.scans_stopped = False

        # convoi's outputs
        self.paths_received = 0
        self.last_path = None
        self.marked_images_received = 0
        self.last_marked_image = None
        self.contexts_received = 0
        self.last_context = None
        self.status_received = 0
        self.last_status = None
        self.odom_published = 0
        self.images_published = 0
        self.goals_published = 0

        self._make_dds()
        if self.image_w is not None:
            self._prepare_image()

    # --- DDS entities -------------------------------------------------------

    def _make_dds(self):
        a = self.args
        self.dp = DomainParticipant(a.domain)

        def writer(topic, cls, q):
            return DataWriter(self.dp, Topic(self.dp, m.dds_topic(topic), cls), qos=q)

        def reader(topic, cls, q):
            r = DataReader(self.dp, Topic(self.dp, m.dds_topic(topic), cls), qos=q)
            cond = ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any)
            self.waitset.attach(cond)
            return r

        self.waitset = WaitSet(self.dp)
        # sensor data: ROS's sensor-data profile (best effort, keep last 5) unless asked otherwise
        self.scan_w = writer("scan", m.LaserScan, qos(a.scan_reliability, depth=5))
        self.odom_w = writer("odom", m.Odometry, qos(a.odom_reliability, depth=10))
        # like RViz's goal tool, but transient-local so that a late joiner gets it
        self.goal_w = writer("goal_pose", m.PoseStamped, qos("reliable", "transient_local", depth=1))
        self.image_w = None
        if a.image == "raw":
            self.image_w = writer("camera/image_raw", m.Image, qos(a.image_reliability, depth=5))
        elif a.image == "compressed":
            self.image_w = writer("camera/image_raw/compressed", m.CompressedImage, qos(a.image_reliability, depth=5))
        self.tf_w = self.tf_static_w = None
        if a.tf:
            self.tf_w = writer("tf", m.TFMessage, qos("reliable", depth=100))
            self.tf_static_w = writer("tf_static", m.TFMessage, qos("reliable", "transient_local", depth=1))

        self.cmd_r = reader("cmd_vel", m.Twist, qos(a.cmd_vel_reliability, depth=10))
        # best-effort readers match both best-effort and reliable writers
        self.path_r = reader("convoi/reference_path", m.Path, qos("best_effort", depth=5))
        self.marked_r = reader("convoi/marked_image/compressed", m.CompressedImage, qos("best_effort", depth=2))
        self.context_r = reader("convoi/context", m.String, qos("best_effort", depth=10))
        self.status_r = reader("convoi/status", m.String, qos("best_effort", depth=10))

    # --- time ---------------------------------------------------------------

    def now(self):
        return time.monotonic() - self.t0

    @staticmethod
    def stamp():
        return m.stamp_from_ns(time.time_ns())

    # --- inputs -------------------------------------------------------------

    @staticmethod
    def _take(reader, n=64):
        return [s for s in reader.take(N=n) if not isinstance(s, InvalidSample)]

    def poll_inputs(self):
        t = self.now()
        for tw in self._take(self.cmd_r):
            v, w = float(tw.linear.x), float(tw.angular.z)
            self.twist_count += 1
            self.twists.append([round(t, 4), v, w])
            self.last_twist = (t, v, w)
        for p in self._take(self.path_r):
            self.paths_received += 1
            self.last_path = {
                "frame_id": p.header.frame_id,
                "stamp": m.stamp_to_s(p.header.stamp),
                "poses": [
                    [ps.pose.position.x, ps.pose.position.y, quaternion_yaw(ps.pose.orientation)] for ps in p.poses
                ],
            }
        for img in self._take(self.marked_r, 4):
            self.marked_images_received += 1
            self.last_marked_image = {
                "format": img.format,
                "bytes": len(img.data),
                "frame_id": img.header.frame_id,
                "size": image_size(img.data),
            }
        for s in self._take(self.context_r):
            self.contexts_received += 1
            self.last_context = s.data
        for s in self._take(self.status_r):
            self.status_received += 1
            self.last_status = s.data

    def command(self, t):
        """The effective (v, w): the newest twist, zero once it is older than 0.5 s."""
        if self.last_twist is None or t - self.last_twist[0] > TWIST_TIMEOUT_S:
            return 0.0, 0.0
        return self.last_twist[1], self.last_twist[2]

    # --- outputs ------------------------------------------------------------

    def step_odom(self, t, dt):
        v, w = self.command(t)
        self.x += v * math.cos(self.yaw) * dt
        self.y += v * math.sin(self.yaw) * dt
        self.yaw = math.atan2(math.sin(self.yaw + w * dt), math.cos(self.yaw + w * dt))
        self.min_clearance = min(self.min_clearance, self.world.clearance(self.x, self.y))

        stamp = self.stamp()
        pose_cov = [0.0] * 36
        twist_cov = [0.0] * 36
        for i, var in enumerate((1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2)):
            pose_cov[i * 7] = var
            twist_cov[i * 7] = var
        odom = m.Odometry(
            header=m.Header(stamp=stamp, frame_id="odom"),
            child_frame_id="base_link",
            pose=m.PoseWithCovariance(
                pose=m.Pose(position=m.Point(x=self.x, y=self.y, z=0.0), orientation=yaw_quaternion(self.yaw)),
                covariance=pose_cov,
            ),
            twist=m.TwistWithCovariance(
                twist=m.Twist(linear=m.Vector3(x=v, y=0.0, z=0.0), angular=m.Vector3(x=0.0, y=0.0, z=w)),
                covariance=twist_cov,
            ),
        )
        self.odom_w.write(odom)
        self.odom_published += 1
        if self.tf_w is not None:
            self.tf_w.write(
                m.TFMessage(
                    transforms=[
                        m.TransformStamped(
                            header=m.Header(stamp=stamp, frame_id="odom"),
                            child_frame_id="base_link",
                            transform=m.Transform(
                                translation=m.Vector3(x=self.x, y=self.y, z=0.0), rotation=yaw_quaternion(self.yaw)
                            ),
                        )
                    ]
                )
            )

        # goal: reached once within tolerance with a zero command for 0.5 s
        moving = abs(v) > ZERO_EPS or abs(w) > ZERO_EPS
        if moving:
            self.zero_since = None
        elif self.zero_since is None:
            self.zero_since = t
        near = math.hypot(self.x - self.gx, self.y - self.gy) <= self.args.goal_tolerance
        if near and self.zero_since is not None and t - self.zero_since >= STOPPED_FOR_S:
            self.reached_goal = True

    def publish_scan(self, t):
        a = self.args
        n = a.beams
        inc = 2.0 * math.pi / n
        angle_min = -math.pi
        local = angle_min + inc * np.arange(n)
        dist = self.world.cast(self.x, self.y, local + self.yaw)
        hit = np.isfinite(dist) & (dist <= a.range_max)
        no_return = {"inf": math.inf, "nan": math.nan, "max": a.range_max + 1.0}[a.no_return]
        ranges = np.where(hit, np.maximum(dist, a.range_min), no_return).astype(np.float32)
        intensities = np.where(hit, 100.0, 0.0).astype(np.float32)
        scan_time = 1.0 / a.scan_hz
        msg = m.LaserScan(
            header=m.Header(stamp=self.stamp(), frame_id=a.scan_frame),
            angle_min=angle_min,
            angle_max=angle_min + inc * (n - 1),
            angle_increment=inc,
            time_increment=scan_time / n,
            scan_time=scan_time,
            range_min=a.range_min,
            range_max=a.range_max,
            ranges=ranges.tolist(),
            intensities=intensities.tolist(),
        )
        self.scan_w.write(msg)
        self.scans_published += 1
        self.last_scan_t = t

    def publish_goal(self):
        yaw = math.atan2(self.gy - self.args.start[1], self.gx - self.args.start[0])
        self.goal_w.write(
            m.PoseStamped(
                header=m.Header(stamp=self.stamp(), frame_id="odom"),
                pose=m.Pose(position=m.Point(x=self.gx, y=self.gy, z=0.0), orientation=yaw_quaternion(yaw)),
            )
        )
        self.goals_published += 1

    def _prepare_image(self):
        """Serialize the camera frame once (a 2.7 MB uint8[] takes ~0.1 s in Python);
        publish_image() patches the stamp, which sits right after the CDR header."""
        img = synthetic_image()
        h, w, _ = img.shape
        header = m.Header(stamp=self.stamp(), frame_id="camera")
        if self.args.image == "raw":
            msg = m.Image(header=header, height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * 3, data=img.tobytes())
        else:
            import io

            from PIL import Image as PILImage

            buf = io.BytesIO()
            PILImage.fromarray(img, "RGB").save(buf, format="JPEG", quality=80)
            msg = m.CompressedImage(header=header, format="jpeg", data=buf.getvalue())
        ser = msg.serialize(endianness=Endianness.Little, use_version_2=False)
        assert ser[:4] == b"\x00\x01\x00\x00"
        # DataWriter.write pads to a multiple of 4 the same way
        self.image_cdr = bytearray(ser.ljust((len(ser) + 3) & ~3, b"\0"))
        self.image_bytes = len(msg.data)

    def publish_image(self):
        ns = time.time_ns()
        struct.pack_into("<iI", self.image_cdr, 4, ns // 1_000_000_000, ns % 1_000_000_000)
        # what DataWriter.write(sample) does after sample.serialize()
        ret = ddspy_write(self.image_w._ref, bytes(self.image_cdr))
        if ret < 0:
            raise RuntimeError(f"ddspy_write of the image: {ret}")
        self.images_published += 1

    # --- run ----------------------------------------------------------------

    def run(self):
        a = self.args
        stop = {"signal": None}

        def on_signal(signum, _frame):
            stop["signal"] = signum

        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)

        if self.tf_static_w is not None:
            self.tf_static_w.write(
                m.TFMessage(
                    transforms=[
                        m.TransformStamped(
                            header=m.Header(stamp=self.stamp(), frame_id="base_link"),
                            child_frame_id=a.scan_frame,
                            transform=m.Transform(),
                        )
                    ]
                )
            )
        odom_period = 1.0 / ODOM_HZ
        scan_period = 1.0 / a.scan_hz
        next_odom = next_scan = next_image = 0.0
        next_progress = 1.0
        goal_times = deque([0.0, 0.4, 0.8, 1.2, 1.6, 2.0])
        last_odom_t = self.now()
        self.exit_reason = "duration"
        while True:
            t = self.now()
            if t >= a.duration:
                break
            if stop["signal"] is not None:
                self.exit_reason = f"signal {stop['signal']}"
                break
            if self.reached_goal:
                self.exit_reason = "goal"
                break
            due = [next_odom, next_progress, a.duration]
            if not self.scans_stopped:
                due.append(next_scan)
            if self.image_w is not None:
                due.append(next_image)
            if goal_times:
                due.append(goal_times[0])
            wait = min(due) - t
            if wait > 0:
                self.waitset.wait(duration(seconds=min(wait, 0.05)))
            self.poll_inputs()
            t = self.now()
            if goal_times and t >= goal_times[0]:
                self.publish_goal()
                while goal_times and goal_times[0] <= t:
                    goal_times.popleft()
            if t >= next_odom:
                self.step_odom(t, t - last_odom_t)
                last_odom_t = t
                next_odom = max(next_odom + odom_period, t + odom_period / 4)
            if not self.scans_stopped and t >= next_scan:
                if a.stop_scans_after is not None and t >= a.stop_scans_after:
                    self.scans_stopped = True
                    print(f"peer: t={t:.2f}s scans stopped (last at {self.last_scan_t})", file=sys.stderr, flush=True)
                else:
                    self.publish_scan(t)
                    next_scan = max(next_scan + scan_period, t + scan_period / 4)
            if self.image_w is not None and t >= next_image:
                self.publish_image()
                next_image = max(next_image + 1.0 / IMAGE_HZ, t + 0.1)
            if t >= next_progress:
                self.progress(t)
                next_progress += 1.0
        self.duration_s = self.now()
        self.progress(self.duration_s, final=True)

    def progress(self, t, final=False):
        v, w = self.command(t)
        print(
            f"peer: {'end' if final else 't'}={t:.1f}s pose=({self.x:.2f},{self.y:.2f},{math.degrees(self.yaw):.0f}deg) "
            f"goal_dist={math.hypot(self.x - self.gx, self.y - self.gy):.2f} cmd=({v:.2f},{w:.2f}) "
            f"twists={self.twist_count} scans={self.scans_published} odom={self.odom_published} "
            f"images={self.images_published} paths={self.paths_received} marked={self.marked_images_received} "
            f"context={self.contexts_received} status={self.status_received} "
            f"subs(scan/odom/goal)={len(self.scan_w.get_matched_subscriptions())}/"
            f"{len(self.odom_w.get_matched_subscriptions())}/{len(self.goal_w.get_matched_subscriptions())} "
            f"pubs(cmd_vel)={len(self.cmd_r.get_matched_publications())}"
            + (f" exit={self.exit_reason}" if final else ""),
            file=sys.stderr,
            flush=True,
        )

    def scan_stop_report(self):
        if self.args.stop_scans_after is None:
            return None
        last = self.last_scan_t
        rep = {
            "last_scan_t_s": last,
            "first_zero_twist_after_last_scan_s": None,
            "nonzero_twist_more_than_0_2s_after": False,
            "nonzero_twists_more_than_0_2s_after": 0,
            "last_nonzero_twist_after_last_scan_s": None,
        }
        if last is None:
            return rep
        for tr, v, w in self.twists:
            if tr < last:
                continue
            zero = abs(v) <= ZERO_EPS and abs(w) <= ZERO_EPS
            if zero and rep["first_zero_twist_after_last_scan_s"] is None:
                rep["first_zero_twist_after_last_scan_s"] = round(tr - last, 4)
            if not zero:
                rep["last_nonzero_twist_after_last_scan_s"] = round(tr - last, 4)
                if tr - last > 0.2:
                    rep["nonzero_twist_more_than_0_2s_after"] = True
                    rep["nonzero_twists_more_than_0_2s_after"] += 1
        return rep

    def report(self):
        return {
            "reached_goal": self.reached_goal,
            "exit_reason": self.exit_reason,
            "final_pose": {"x": self.x, "y": self.y, "yaw": self.yaw},
            "goal": {"x": self.gx, "y": self.gy},
            "goal_distance": math.hypot(self.x - self.gx, self.y - self.gy),
            "min_clearance": self.min_clearance,
            "twist_count": self.twist_count,
            "twists": list(self.twists),
            "nonzero_twists_after_scan_stop_s": self.scan_stop_report(),
            "paths_received": self.paths_received,
            "last_path": self.last_path,
            "marked_images_received": self.marked_images_received,
            "last_marked_image": self.last_marked_image,
            "contexts_received": self.contexts_received,
            "last_context": self.last_context,
            "status_received": self.status_received,
            "last_status": self.last_status,
            "scans_published": self.scans_published,
            "odom_published": self.odom_published,
            "images_published": self.images_published,
            "goals_published": self.goals_published,
            "start_wall_time_s": self.wall_t0,
            "duration": self.duration_s,
        }


def image_size(data):
    """[width, height] of a JPEG/PNG, or None if Pillow cannot read it."""
    try:
        import io

        from PIL import Image as PILImage

        with PILImage.open(io.BytesIO(bytes(data))) as im:
            return list(im.size)
    except Exception:
        return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")), help="DDS domain id")
    ap.add_argument("--duration", type=float, default=60.0, help="hard wall-clock limit, s")
    ap.add_argument("--report", help="JSON report written at exit")
    ap.add_argument("--half-width", type=float, default=1.5, help="walls at y = +-this, m")
    ap.add_argument(
        "--obstacle", type=lambda s: parse_xy(s, 3, "--obstacle"), action="append", default=[], metavar="X,Y,R"
    )
    ap.add_argument("--start", type=lambda s: parse_xy(s, 3, "--start"), default=(0.0, 0.0, 0.0), metavar="X,Y,YAW")
    ap.add_argument("--goal", type=lambda s: parse_xy(s, 2, "--goal"), default=(5.0, 0.0), metavar="X,Y")
    ap.add_argument("--goal-tolerance", type=float, default=0.3)
    ap.add_argument("--beams", type=int, default=360)
    ap.add_argument("--scan-frame", default="laser")
    ap.add_argument("--scan-hz", type=float, default=10.0)
    ap.add_argument("--scan-reliability", choices=("reliable", "best_effort"), default="best_effort")
    ap.add_argument("--stop-scans-after", type=float, default=None, metavar="S")
    ap.add_argument("--range-min", type=float, default=0.1)
    ap.add_argument("--range-max", type=float, default=30.0)
    ap.add_argument(
        "--no-return", choices=("inf", "nan", "max"), default="inf", help="range of a beam that hits nothing (REP 117: inf)"
    )
    ap.add_argument("--odom-reliability", choices=("reliable", "best_effort"), default="reliable")
    ap.add_argument("--cmd-vel-reliability", choices=("reliable", "best_effort"), default="reliable")
    ap.add_argument("--image", choices=("raw", "compressed", "none"), default="none")
    ap.add_argument("--image-reliability", choices=("reliable", "best_effort"), default="best_effort")
    ap.add_argument("--tf", action="store_true", help="also publish tf (odom->base_link) and tf_static (base_link->scan frame)")
    args = ap.parse_args(argv)
    if not (0 < args.duration <= 3600):
        ap.error("--duration must be in (0, 3600]")
    if not (0 < args.scan_hz <= 100) or not (1 <= args.beams <= 10000):
        ap.error("--scan-hz must be in (0, 100], --beams in [1, 10000]")

    peer = Peer(args)
    peer.exit_reason = "error"
    peer.duration_s = 0.0
    try:
        peer.run()
    finally:
        if args.report:
            tmp = args.report + ".tmp"
            with open(tmp, "w") as f:
                json.dump(finite(peer.report()), f, indent=1)
            os.replace(tmp, args.report)
    return 0 if peer.exit_reason in ("goal", "duration") else 1


if __name__ == "__main__":
    sys.exit(main())
