#!/usr/bin/env python3
"""A ROS 2 tool's view of `convoi sim serve` (Eclipse Cyclone DDS): what RViz,
tf2 and a use_sim_time node read of it, with their QoS, into a JSON report.

    /tf          reliable, volatile, keep last 100 (tf2_ros's DynamicListenerQoS)
    /tf_static   reliable, transient local, keep last 100 (StaticListenerQoS)
    /clock       best effort, keep last 1 (rclcpp's ClockQoS), and a reliable
                 reader beside it
    the goal     best effort, volatile (as convoi run reads it), from the start;
                 and reliable, transient local, keep last 1 (a late joiner, made
                 --goal-after seconds after the start)

Report: every map -> odom transform of /tf (stamp, x, y, yaw, wall time), how
many odom -> base transforms came, the child frames of /tf_static, every /clock
sample of both readers (sim seconds, wall seconds since the start), and every
goal each goal reader took (frame, x, y, yaw, wall time). Wall times are seconds
since the listener started. Runs --duration seconds (wall clock), or until
SIGTERM/SIGINT; the report is written in every case.

DDS: ROS topic "/x" is DDS topic "rt/x". Without CYCLONEDDS_URI it uses
cyclone-lo.xml beside this file (loopback only).
"""

import argparse
import json
import math
import os
import signal
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in tests/dds
sys.path.insert(0, HERE)
os.environ.setdefault("CYCLONEDDS_URI", "file://" + os.path.join(HERE, "cyclone-lo.xml"))

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

import ros_msgs as m  # noqa: E402
from peer_common import finite, qos  # noqa: E402

POLL_S = 0.01
MAX_KEPT = 20000  # samples kept of each list (a 60 s run at 50 Hz is 3000)


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def take(reader, n=256):
    return [s for s in reader.take(N=n) if not isinstance(s, InvalidSample)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ap.add_argument("--duration", type=float, default=20.0, help="wall-clock seconds")
    ap.add_argument("--report", required=True)
    ap.add_argument("--goal-topic", default="/goal_pose", help="absolute ROS topic of the goal")
    ap.add_argument("--goal-after", type=float, default=3.0, help="seconds before the goal reader is made")
    ap.add_argument("--odom-frame", default="odom")
    args = ap.parse_args(argv)
    if not (0 < args.duration <= 600):
        ap.error("--duration must be in (0, 600]")

    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    dp = DomainParticipant(args.domain)

    def reader(topic, cls, q):
        return DataReader(dp, Topic(dp, m.dds_topic(topic), cls), qos=q)

    tf_r = reader("/tf", m.TFMessage, qos("reliable", depth=100))
    tf_static_r = reader("/tf_static", m.TFMessage, qos("reliable", "transient_local", depth=100))
    clock_be = reader("/clock", m.Clock, qos("best_effort", depth=1))
    clock_rel = reader("/clock", m.Clock, qos("reliable", depth=1))
    goal_r = None
    goal_volatile = reader(args.goal_topic, m.PoseStamped, qos("best_effort", depth=5))

    t0 = time.monotonic()
    rep = {
        "map_to_odom": [],
        "odom_to_base": 0,
        "tf_messages": 0,
        "tf_static_children": [],
        "clock_best_effort": [],
        "clock_reliable": [],
        "goals": [],
        "goals_volatile": [],
        "goal_reader_made_s": None,
        "exit": "duration",
    }

    def keep(key, item):
        if len(rep[key]) < MAX_KEPT:
            rep[key].append(item)

    try:
        while True:
            now = time.monotonic() - t0
            if now >= args.duration:
                break
            if stop["signal"] is not None:
                rep["exit"] = f"signal {stop['signal']}"
                break
            if goal_r is None and now >= args.goal_after:
                goal_r = reader(args.goal_topic, m.PoseStamped, qos("reliable", "transient_local", depth=1))
                rep["goal_reader_made_s"] = now
            for msg in take(tf_r):
                rep["tf_messages"] += 1
                for tr in msg.transforms:
                    if tr.header.frame_id == "map" and tr.child_frame_id == args.odom_frame:
                        v, q = tr.transform.translation, tr.transform.rotation
                        keep("map_to_odom", [m.stamp_to_s(tr.header.stamp), v.x, v.y, yaw_of(q), now])
                    elif tr.header.frame_id == args.odom_frame:
                        rep["odom_to_base"] += 1
            for msg in take(tf_static_r):
                for tr in msg.transforms:
                    pair = [tr.header.frame_id, tr.child_frame_id]
                    if pair not in rep["tf_static_children"]:
                        rep["tf_static_children"].append(pair)
            for key, r in (("clock_best_effort", clock_be), ("clock_reliable", clock_rel)):
                for msg in take(r):
                    keep(key, [m.stamp_to_s(msg.clock), now])
            for key, r in (("goals", goal_r), ("goals_volatile", goal_volatile)):
                for g in take(r) if r is not None else []:
                    p = g.pose.position
                    keep(key, [g.header.frame_id, p.x, p.y, yaw_of(g.pose.orientation), now])
            time.sleep(POLL_S)
    finally:
        rep["duration_s"] = time.monotonic() - t0
        tmp = args.report + ".tmp"
        with open(tmp, "w") as f:
            json.dump(finite(rep), f)
        os.replace(tmp, args.report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
