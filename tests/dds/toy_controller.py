#!/usr/bin/env python3
"""A toy navigation controller: a TEST AID for peer.py, not a model of convoi.

It stands where convoi stands, so that peer.py can be exercised without the
Rust side: subscribes "scan" (best effort), "odom" (best effort: matches a
reliable writer too) and "goal_pose" (reliable, transient-local: gets a goal
published before it joined), publishes geometry_msgs/Twist on "cmd_vel"
(reliable) at 20 Hz: turn toward the goal, drive forward, slow down and steer
away when the scan shows something close ahead, zero at the goal. It also
publishes a little on convoi's people-facing topics (reference path, marked
image, context, status) with mixed QoS, so the peer's counters can be checked.

Exits by itself after --duration, or 1 s after it has stopped at the goal.
Prints a JSON summary on stdout (what it received), progress on stderr.
Without CYCLONEDDS_URI it uses cyclone-lo.xml beside this file.
"""

import argparse
import io
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in tests/dds
sys.path.insert(0, HERE)
os.environ.setdefault("CYCLONEDDS_URI", "file://" + os.path.join(HERE, "cyclone-lo.xml"))

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

import ros_msgs as m  # noqa: E402
from peer import qos, quaternion_yaw, yaw_quaternion  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--speed", type=float, default=0.5, help="cruise speed, m/s")
    ap.add_argument("--stop-without-scan", type=float, default=None, metavar="S",
                    help="send zero twists when the newest scan is older than S seconds")
    ap.add_argument("--image", choices=("raw", "compressed", "none"), default="none", help="also count camera images")
    ap.add_argument("--image-reliability", choices=("reliable", "best_effort"), default="best_effort")
    args = ap.parse_args()

    dp = DomainParticipant(args.domain)

    def topic(name, cls):
        return Topic(dp, m.dds_topic(name), cls)

    scan_r = DataReader(dp, topic("scan", m.LaserScan), qos=qos("best_effort", depth=5))
    odom_r = DataReader(dp, topic("odom", m.Odometry), qos=qos("best_effort", depth=10))
    goal_r = DataReader(dp, topic("goal_pose", m.PoseStamped), qos=qos("reliable", "transient_local", depth=1))
    image_r = None
    if args.image == "raw":
        image_r = DataReader(dp, topic("camera/image_raw", m.Image), qos=qos(args.image_reliability, depth=2))
    elif args.image == "compressed":
        image_r = DataReader(dp, topic("camera/image_raw/compressed", m.CompressedImage),
                             qos=qos(args.image_reliability, depth=2))
    cmd_w = DataWriter(dp, topic("cmd_vel", m.Twist), qos=qos("reliable", depth=10))
    path_w = DataWriter(dp, topic("convoi/reference_path", m.Path), qos=qos("reliable", "transient_local", depth=1))
    marked_w = DataWriter(dp, topic("convoi/marked_image/compressed", m.CompressedImage), qos=qos("best_effort", depth=1))
    context_w = DataWriter(dp, topic("convoi/context", m.String), qos=qos("reliable", depth=10))
    status_w = DataWriter(dp, topic("convoi/status", m.String), qos=qos("best_effort", depth=10))

    from PIL import Image as PILImage

    buf = io.BytesIO()
    PILImage.new("RGB", (64, 48), (255, 0, 0)).save(buf, format="JPEG")
    marked_jpeg = buf.getvalue()

    t0 = time.monotonic()
    got = {"scans": 0, "odoms": 0, "goals": 0, "images": 0, "first_scan_s": None, "first_odom_s": None,
           "first_goal_s": None, "scan": None, "odom_frames": None, "image": None, "twists_sent": 0}
    goal = pose = None
    scan = None
    last_scan_rx = None
    stopped_at = None
    next_cmd = next_slow = 0.0
    next_progress = 1.0
    while True:
        t = time.monotonic() - t0
        if t >= args.duration or (stopped_at is not None and t - stopped_at > 1.0):
            break
        for s in scan_r.take(N=10):
            if isinstance(s, InvalidSample):
                continue
            got["scans"] += 1
            got["first_scan_s"] = got["first_scan_s"] or round(t, 3)
            scan, last_scan_rx = s, t
            got["scan"] = {"frame_id": s.header.frame_id, "beams": len(s.ranges), "range_min": s.range_min,
                           "range_max": s.range_max, "angle_min": s.angle_min, "angle_increment": s.angle_increment}
        for o in odom_r.take(N=20):
            if isinstance(o, InvalidSample):
                continue
            got["odoms"] += 1
            got["first_odom_s"] = got["first_odom_s"] or round(t, 3)
            got["odom_frames"] = [o.header.frame_id, o.child_frame_id]
            pose = (o.pose.pose.position.x, o.pose.pose.position.y, quaternion_yaw(o.pose.pose.orientation))
        for g in goal_r.take(N=5):
            if isinstance(g, InvalidSample):
                continue
            got["goals"] += 1
            got["first_goal_s"] = got["first_goal_s"] or round(t, 3)
            goal = (g.pose.position.x, g.pose.position.y)
        if image_r is not None:
            for im in image_r.take(N=2):
                if isinstance(im, InvalidSample):
                    continue
                got["images"] += 1
                got["image"] = {"frame_id": im.header.frame_id, "bytes": len(im.data),
                                "format": getattr(im, "format", None) or getattr(im, "encoding", None),
                                "size": [getattr(im, "width", 0), getattr(im, "height", 0)]}

        if t >= next_cmd:
            next_cmd += 0.05
            v = w = 0.0
            stale = args.stop_without_scan is not None and (last_scan_rx is None or t - last_scan_rx > args.stop_without_scan)
            if goal is not None and pose is not None and not stale:
                dx, dy = goal[0] - pose[0], goal[1] - pose[1]
                dist = math.hypot(dx, dy)
                err = math.atan2(math.sin(math.atan2(dy, dx) - pose[2]), math.cos(math.atan2(dy, dx) - pose[2]))
                if dist > 0.15:
                    stopped_at = None
                    v = min(args.speed, dist) * max(0.0, math.cos(err))
                    w = max(-1.0, min(1.0, 1.5 * err))
                    if scan is not None and scan.ranges:
                        # beams within +-40 deg ahead (angle_min = -pi: ahead is the middle)
                        ahead = []
                        for i, r in enumerate(scan.ranges):
                            a = scan.angle_min + i * scan.angle_increment
                            if abs(a) < math.radians(40) and math.isfinite(r):
                                ahead.append((r, a))
                        if ahead:
                            r, a = min(ahead)
                            if r < 1.2:
                                v *= max(0.2, (r - 0.4) / 0.8)
                                w += (-1.0 if a >= 0 else 1.0) * (1.2 - r) * 1.5
                elif stopped_at is None:
                    stopped_at = t
            cmd_w.write(m.Twist(linear=m.Vector3(x=v), angular=m.Vector3(z=w)))
            got["twists_sent"] += 1
        if t >= next_slow:
            next_slow += 0.5
            stamp = m.stamp_from_ns(time.time_ns())
            if pose is not None and goal is not None:
                poses = [m.PoseStamped(header=m.Header(stamp=stamp, frame_id="odom"),
                                       pose=m.Pose(position=m.Point(x=pose[0] + (goal[0] - pose[0]) * k / 4,
                                                                    y=pose[1] + (goal[1] - pose[1]) * k / 4),
                                                   orientation=yaw_quaternion(0.0))) for k in range(5)]
                path_w.write(m.Path(header=m.Header(stamp=stamp, frame_id="odom"), poses=poses))
            marked_w.write(m.CompressedImage(header=m.Header(stamp=stamp, frame_id="camera"), format="jpeg",
                                             data=marked_jpeg))
            context_w.write(m.String(data=f"toy context t={t:.1f}"))
            status_w.write(m.String(data="stopped" if stopped_at is not None else "driving"))
        if t >= next_progress:
            next_progress += 1.0
            print(f"toy: t={t:.1f}s pose={pose and tuple(round(p, 2) for p in pose)} goal={goal} "
                  f"scans={got['scans']} odoms={got['odoms']} images={got['images']}", file=sys.stderr, flush=True)
        time.sleep(0.005)
    # a last zero twist, as a polite controller would
    cmd_w.write(m.Twist())
    time.sleep(0.2)
    got["duration"] = round(time.monotonic() - t0, 3)
    got["final_pose"] = pose
    print(json.dumps(got))


if __name__ == "__main__":
    main()
