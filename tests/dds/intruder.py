#!/usr/bin/env python3
"""A second publisher on the robot's topics (Eclipse Cyclone DDS): the conflict convoi must notice.

Beside peer.py (the robot), for --duration seconds of wall clock it publishes,
as a participant of its own:

  --odom X,Y       nav_msgs/Odometry on "odom" at 50 Hz, the pose fixed at (X, Y)
                   (peer.py's odometry is elsewhere: convoi gets the two interleaved)
  --cmd-vel V      geometry_msgs/Twist on "cmd_vel" at 10 Hz, V m/s forward (a
                   second controller driving the robot convoi drives)

It reads "convoi/status" (std_msgs/String, JSON) throughout and writes a JSON
report at exit: every status with its arrival time (seconds since start) and
how many messages it wrote. Its writers are deleted with the participant at
exit, so discovery sees them go. Without CYCLONEDDS_URI it uses cyclone-lo.xml
beside this file (loopback only).
"""

import argparse
import json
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
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

import ros_msgs as m  # noqa: E402
from peer_common import qos, yaw_quaternion  # noqa: E402

ODOM_HZ = 50.0
CMD_VEL_HZ = 10.0


def parse_xy(text):
    parts = [float(p) for p in text.split(",")]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected X,Y, got {text!r}")
    return tuple(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ap.add_argument("--duration", type=float, default=10.0, help="wall clock, s")
    ap.add_argument("--odom", type=parse_xy, default=None, metavar="X,Y")
    ap.add_argument("--cmd-vel", type=float, default=None, metavar="V")
    ap.add_argument("--report", help="JSON report written at exit")
    args = ap.parse_args(argv)
    if not (0 < args.duration <= 600):
        ap.error("--duration must be in (0, 600]")

    stop = {"now": False}

    def on_signal(_signum, _frame):
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    dp = DomainParticipant(args.domain)
    odom_w = cmd_w = None
    if args.odom is not None:
        odom_w = DataWriter(dp, Topic(dp, m.dds_topic("odom"), m.Odometry), qos=qos("reliable", depth=10))
    if args.cmd_vel is not None:
        cmd_w = DataWriter(dp, Topic(dp, m.dds_topic("cmd_vel"), m.Twist), qos=qos("reliable", depth=10))
    status_r = DataReader(dp, Topic(dp, m.dds_topic("convoi/status"), m.String), qos=qos("best_effort", depth=10))

    t0 = time.monotonic()
    statuses = []
    written = {"odom": 0, "cmd_vel": 0}
    next_odom = next_cmd = 0.0
    while not stop["now"]:
        t = time.monotonic() - t0
        if t >= args.duration:
            break
        if odom_w is not None and t >= next_odom:
            next_odom += 1.0 / ODOM_HZ
            ns = time.time_ns()
            msg = m.Odometry(
                header=m.Header(stamp=m.stamp_from_ns(ns), frame_id="odom"),
                child_frame_id="base_link",
                pose=m.PoseWithCovariance(
                    pose=m.Pose(position=m.Point(x=args.odom[0], y=args.odom[1], z=0.0), orientation=yaw_quaternion(0.0)),
                    covariance=[0.0] * 36,
                ),
                twist=m.TwistWithCovariance(twist=m.Twist(linear=m.Vector3(x=0.0, y=0.0, z=0.0), angular=m.Vector3(x=0.0, y=0.0, z=0.0)), covariance=[0.0] * 36),
            )
            odom_w.write(msg)
            written["odom"] += 1
        if cmd_w is not None and t >= next_cmd:
            next_cmd += 1.0 / CMD_VEL_HZ
            cmd_w.write(m.Twist(linear=m.Vector3(x=args.cmd_vel, y=0.0, z=0.0), angular=m.Vector3(x=0.0, y=0.0, z=0.0)))
            written["cmd_vel"] += 1
        for s in status_r.take(N=16):
            if not isinstance(s, InvalidSample):
                statuses.append({"t": round(time.monotonic() - t0, 3), "status": s.data})
        time.sleep(0.005)

    report = {"statuses": statuses, "written": written, "duration": time.monotonic() - t0}
    if args.report:
        tmp = args.report + ".tmp"
        with open(tmp, "w") as f:
            json.dump(report, f)
        os.replace(tmp, args.report)
    print(f"intruder: wrote {written}, {len(statuses)} statuses", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
