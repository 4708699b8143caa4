"""What rqt_robot_monitor and rqt_console read, as ROS 2 (rclpy on Fast DDS) reads it.

One process, one node (`monitor_peer`), stdlib and rclpy only (diagnostic_msgs
and rcl_interfaces from the PyPI wheels of scripts/ros-test-env.sh), for
convoi-daemon/tests/ros_monitor.rs. Run it with $CONVOI_ROS_PYTHON inside a
network namespace that has only `lo` (Fast DDS is not pinned to loopback
otherwise):

    ip netns exec X $CONVOI_ROS_PYTHON tests/ros/monitor_peer.py [options]

It subscribes
  /diagnostics   diagnostic_msgs/msg/DiagnosticArray (reliable, volatile,
                 depth 10: rqt_robot_monitor's),
  /rosout        rcl_interfaces/msg/Log (reliable, transient local, depth
                 1000: rcl's rosout QoS, so it gets the lines of the last
                 10 s before it joined),
  --status TOPIC std_msgs/msg/String (reliable, volatile, depth 10), when
                 given: a reader of convoi's status that matches late,
and prints one JSON object per line on stdout for every message. It exits
after --duration seconds at most, or --linger seconds after a /rosout line
whose text contains --until (from a node named --logger).

Options:
  --duration S     bound on the run (default 60)
  --until TEXT     exit --linger s after a /rosout line containing TEXT
  --linger S       (default 3)
  --logger NAME    only that logger's lines count for --until (default convoi)
  --status TOPIC   also subscribe convoi's status

Events (every line has "t", seconds since start, and "event"):
  {"event": "ready"}
  {"event": "diagnostics", "stamp": S, "status": [{"name", "level" (int),
   "message", "hardware_id", "values": {key: value}}]}
  {"event": "rosout", "stamp": S, "level": INT, "name", "msg", "file",
   "function", "line"}
  {"event": "status", "data": STR}
  {"event": "exit"}
"""

import argparse
import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

START = time.monotonic()


def emit(event, **fields):
    fields = {"t": round(time.monotonic() - START, 3), "event": event, **fields}
    sys.stdout.write(json.dumps(fields) + "\n")
    sys.stdout.flush()


def stamp_s(t):
    return t.sec + t.nanosec * 1e-9


def level(v):
    # diagnostic_msgs' `byte level` is bytes of length 1 in rclpy.
    return v[0] if isinstance(v, (bytes, bytearray)) else int(v)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--until")
    p.add_argument("--linger", type=float, default=3.0)
    p.add_argument("--logger", default="convoi")
    p.add_argument("--status")
    args = p.parse_args()

    rclpy.init()
    node = rclpy.create_node("monitor_peer")
    state = {"until_at": None}

    def on_diagnostics(msg):
        emit(
            "diagnostics",
            stamp=stamp_s(msg.header.stamp),
            status=[
                {
                    "name": s.name,
                    "level": level(s.level),
                    "message": s.message,
                    "hardware_id": s.hardware_id,
                    "values": {kv.key: kv.value for kv in s.values},
                }
                for s in msg.status
            ],
        )

    def on_rosout(msg):
        emit(
            "rosout",
            stamp=stamp_s(msg.stamp),
            level=int(msg.level),
            name=msg.name,
            msg=msg.msg,
            file=msg.file,
            function=msg.function,
            line=int(msg.line),
        )
        if (
            args.until is not None
            and state["until_at"] is None
            and msg.name == args.logger
            and args.until in msg.msg
        ):
            state["until_at"] = time.monotonic()

    diagnostics_qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )
    rosout_qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
    )
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, diagnostics_qos)
    node.create_subscription(Log, "/rosout", on_rosout, rosout_qos)
    if args.status:
        node.create_subscription(
            String, args.status, lambda m: emit("status", data=m.data), diagnostics_qos
        )
    emit("ready")
    deadline = START + args.duration
    while time.monotonic() < deadline:
        if state["until_at"] is not None and time.monotonic() > state["until_at"] + args.linger:
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    emit("exit")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
