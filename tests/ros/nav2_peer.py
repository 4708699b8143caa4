"""A Nav2 client as ROS 2 (rclpy on Fast DDS) runs it, for convoi's end-to-end tests.

One process, one node (`nav2_peer`), stdlib and rclpy only (with the nav2_msgs
and tf2_msgs that scripts/ros-test-env.sh builds). Run it with
$CONVOI_ROS_PYTHON, inside a network namespace that has only `lo` (Fast DDS is
not pinned to loopback otherwise):

    ip netns exec X $CONVOI_ROS_PYTHON tests/ros/nav2_peer.py [options]

It does what the options ask, prints one JSON object per line on stdout for
every event, and exits after --duration seconds at most (earlier with
--exit-after-results once every goal sent has its result). Exit status 0, or
1 when --self-test's checks fail, 2 on bad arguments.

Options (times in seconds from start; poses are `x,y,yaw`, yaw in radians):
  --duration S              bound on the run (default 30)
  --exit-after-results      exit 0.5 s after the last goal's result
  --tf-static P,C,x,y,yaw   a static transform P -> C on /tf_static (reliable,
                            transient local, keep last 1, as tf2's static
                            broadcaster); repeatable, all in one TFMessage
  --tf P,C,x,y,yaw          a transform P -> C on /tf (reliable, volatile,
                            depth 100, as tf2's broadcaster), stamped now,
                            at --tf-rate Hz (default 20); repeatable
  --navigate FRAME x,y,yaw  send a NavigateToPose goal
  --follow-path FRAME x,y,yaw [x,y,yaw ...]
                            send a FollowPath goal (nav_msgs/Path in FRAME)
  --action NAME             the action's name (default navigate_to_pose or
                            follow_path)
  --behavior-tree S, --controller-id S, --goal-checker-id S,
  --progress-checker-id S   the goal's string fields (default empty)
  --server-timeout S        wait that long for the action server (default 10)
  --goal-at S               send the goal no earlier than S (default 0)
  --cancel-after S          cancel the (first) goal S after it is accepted
  --second-goal x,y,yaw [x,y,yaw ...]
  --second-goal-after S     send a second goal (same action and frame) S after
                            the first is accepted: preemption
  --speed-limit V[,pct]     publish nav2_msgs/SpeedLimit on --speed-limit-topic
                            (default speed_limit; QoS as Nav2's speed filter:
                            reliable, volatile, depth 10), `pct` for percentage
  --speed-limit-at S        ... at S (default 0), and again every 1 s after
                            (a volatile topic: late subscribers miss one)
  --teleop VX,WZ            publish geometry_msgs/Twist on --teleop-topic
                            (default cmd_vel) at --teleop-rate Hz (default 10)
  --teleop-from S, --teleop-until S
                            ... from S (default 0) until S (default forever)
  --record-cmd-vel TOPIC    subscribe Twist on TOPIC, print every one
  --cmd-vel-reliability best_effort|reliable
                            the subscription's (default best_effort: matches
                            both kinds of writer)
  --self-test               also serve both actions here (a fake server: accepts,
                            sends feedback every 0.2 s, publishes a twist on
                            cmd_vel, succeeds after 1.5 s or ends canceled, or
                            aborted when preempted; subscribes /tf and
                            /tf_static) and check the events (exit 1 if wrong);
                            with no goal option it runs a fixed scenario
                            (FollowPath preempted by a second goal, a speed
                            limit, cmd_vel recorded, /tf and /tf_static).
                            The peer's own check, before convoi serves:
      ip netns exec X $CONVOI_ROS_PYTHON tests/ros/nav2_peer.py --self-test
      ip netns exec X $CONVOI_ROS_PYTHON tests/ros/nav2_peer.py --self-test \
          --navigate map 1,2,0.5 --cancel-after 0.5 --exit-after-results \
          --tf-static map,odom,0,0,0 --tf odom,base_link,0,0,0

Events (every line has "t", seconds since start, and "event"):
  {"event": "ready"}                                      the node is up
  {"event": "server_ready", "action": NAME}
  {"event": "server_timeout", "action": NAME}
  {"event": "goal_sent", "n": 1, "goal_id": HEX, "goal": {...}}
  {"event": "goal_accepted" | "goal_rejected", "n": 1, "goal_id": HEX, "stamp": {...}}
  {"event": "feedback", "n": 1, "goal_id": HEX, "feedback": {all fields}}
  {"event": "cancel_sent", "n": 1}                        the cancel request goes out
  {"event": "cancel_response", "n": 1, "return_code": INT, "goals_canceling": [HEX]}
  {"event": "result", "n": 1, "goal_id": HEX, "status": INT, "status_name": "SUCCEEDED",
   "error_code": INT, "error_msg": STR}
  {"event": "speed_limit_sent", "speed_limit": V, "percentage": BOOL}
  {"event": "teleop_sent", "count": N}                    once, at the end
  {"event": "cmd_vel", "topic": T, "receive_time": UNIX_S, "linear": {x,y,z}, "angular": {x,y,z}}
  {"event": "self_test", "ok": BOOL, "failures": [...]}
  {"event": "exit"}
"""

import argparse
import json
import math
import sys
import time
import uuid as uuidlib

import rclpy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
from nav2_msgs.action import FollowPath, NavigateToPose
from nav2_msgs.msg import SpeedLimit
from rclpy.action import ActionClient, ActionServer, CancelResponse, GoalResponse
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage
from unique_identifier_msgs.msg import UUID

T0 = time.monotonic()
STATUS_NAMES = {
    GoalStatus.STATUS_UNKNOWN: "UNKNOWN", GoalStatus.STATUS_ACCEPTED: "ACCEPTED",
    GoalStatus.STATUS_EXECUTING: "EXECUTING", GoalStatus.STATUS_CANCELING: "CANCELING",
    GoalStatus.STATUS_SUCCEEDED: "SUCCEEDED", GoalStatus.STATUS_CANCELED: "CANCELED",
    GoalStatus.STATUS_ABORTED: "ABORTED",
}
EVENTS = []


def now():
    return time.monotonic() - T0


def emit(event, **fields):
    line = {"t": round(now(), 4), "event": event, **fields}
    EVENTS.append(line)
    print(json.dumps(line), flush=True)


def to_json(msg):
    """A ROS message as JSON (IDL field names; arrays as lists)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_json(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("ndarray", "array"):
        return [to_json(x) for x in msg]
    if isinstance(msg, bytes):
        return list(msg)
    if hasattr(msg, "item"):  # numpy scalars
        return msg.item()
    return msg


def uuid_hex(goal_id):
    return bytes(goal_id.uuid).hex()


def xyyaw(text):
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,yaw")
    return x, y, yaw


def transform_arg(text):
    parts = text.split(",")
    if len(parts) != 5:
        raise argparse.ArgumentTypeError(f"{text!r} is not PARENT,CHILD,x,y,yaw")
    return parts[0], parts[1], *xyyaw(",".join(parts[2:]))


def pose_stamped(node, frame, x, y, yaw):
    p = PoseStamped()
    p.header.frame_id = frame
    p.header.stamp = node.get_clock().now().to_msg()
    p.pose.position.x, p.pose.position.y = x, y
    p.pose.orientation.z, p.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return p


def transform(node, parent, child, x, y, yaw):
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    t.header.stamp = node.get_clock().now().to_msg()
    t.transform.translation.x, t.transform.translation.y = x, y
    t.transform.rotation.z, t.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return t


class FakeServer:
    """Both actions served here (--self-test): accepts, feedback, success after 1.5 s."""

    def __init__(self, node, nav_name, follow_name):
        self.node = node
        self.cmd_vel = node.create_publisher(Twist, "cmd_vel", 10)
        for cls, name in ((NavigateToPose, nav_name), (FollowPath, follow_name)):
            ActionServer(node, cls, name, execute_callback=self.execute,
                         goal_callback=lambda g: GoalResponse.ACCEPT,
                         handle_accepted_callback=self.accepted,
                         cancel_callback=lambda g: CancelResponse.ACCEPT)
        self.active = []
        # What the transform publishers sent, as a tf2 listener subscribes.
        self.tf_seen = {"/tf": 0, "/tf_static": 0}
        static = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
        dynamic = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
        for topic, qos in (("/tf", dynamic), ("/tf_static", static)):
            node.create_subscription(TFMessage, topic,
                                     lambda m, topic=topic: self.on_tf(topic, m), qos)

    def on_tf(self, topic, msg):
        self.tf_seen[topic] += len(msg.transforms)

    def accepted(self, handle):
        # Preemption as Nav2's simple action server: a new goal ends the running one.
        for other in self.active:
            if other.is_active:
                other.preempted = True
        handle.preempted = False
        handle.started = now()
        self.active.append(handle)
        handle.execute()

    def execute(self, handle):
        # On a thread of the multi-threaded executor: blocking here is fine.
        cls = NavigateToPose if isinstance(handle.request, NavigateToPose.Goal) else FollowPath
        res = cls.Result()
        while True:
            if handle.is_cancel_requested:
                handle.canceled()
                res.error_msg = "canceled"
                return res
            if handle.preempted:
                handle.abort()
                res.error_code = 0
                res.error_msg = "preempted"
                return res
            if now() - handle.started >= 1.5:
                handle.succeed()
                res.error_msg = "done"
                return res
            fb = cls.Feedback()
            if cls is NavigateToPose:
                fb.current_pose = handle.request.pose
                fb.distance_remaining = 1.5 - (now() - handle.started)
                fb.navigation_time.sec = int(now() - handle.started)
                fb.number_of_recoveries = 0
            else:
                fb.distance_to_goal = 1.5 - (now() - handle.started)
                fb.speed = 0.25
            handle.publish_feedback(fb)
            tw = Twist()
            tw.linear.x = 0.25
            self.cmd_vel.publish(tw)
            time.sleep(0.2)


def parse():
    ap = argparse.ArgumentParser(description="A Nav2 client on rclpy (see the file's docstring).")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--exit-after-results", action="store_true")
    ap.add_argument("--tf-static", type=transform_arg, action="append", default=[])
    ap.add_argument("--tf", type=transform_arg, action="append", default=[])
    ap.add_argument("--tf-rate", type=float, default=20.0)
    ap.add_argument("--navigate", nargs=2, metavar=("FRAME", "X,Y,YAW"))
    ap.add_argument("--follow-path", nargs="+", metavar="FRAME X,Y,YAW")
    ap.add_argument("--action")
    ap.add_argument("--behavior-tree", default="")
    ap.add_argument("--controller-id", default="")
    ap.add_argument("--goal-checker-id", default="")
    ap.add_argument("--progress-checker-id", default="")
    ap.add_argument("--server-timeout", type=float, default=10.0)
    ap.add_argument("--goal-at", type=float, default=0.0)
    ap.add_argument("--cancel-after", type=float)
    ap.add_argument("--second-goal", nargs="+", type=xyyaw)
    ap.add_argument("--second-goal-after", type=float)
    ap.add_argument("--speed-limit")
    ap.add_argument("--speed-limit-at", type=float, default=0.0)
    ap.add_argument("--speed-limit-topic", default="speed_limit")
    ap.add_argument("--teleop", type=lambda s: tuple(float(v) for v in s.split(",")))
    ap.add_argument("--teleop-topic", default="cmd_vel")
    ap.add_argument("--teleop-rate", type=float, default=10.0)
    ap.add_argument("--teleop-from", type=float, default=0.0)
    ap.add_argument("--teleop-until", type=float, default=math.inf)
    ap.add_argument("--record-cmd-vel", action="append", default=[])
    ap.add_argument("--cmd-vel-reliability", choices=["best_effort", "reliable"], default="best_effort")
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    if a.navigate and a.follow_path:
        ap.error("--navigate or --follow-path, not both")
    if a.follow_path:
        if len(a.follow_path) < 2:
            ap.error("--follow-path FRAME x,y,yaw [x,y,yaw ...]")
        a.follow_path = (a.follow_path[0], [xyyaw(p) for p in a.follow_path[1:]])
    if a.navigate:
        a.navigate = (a.navigate[0], [xyyaw(a.navigate[1])])
    if a.self_test and not (a.navigate or a.follow_path):
        # The fixed scenario: a FollowPath goal preempted by a second one,
        # cmd_vel recorded, a speed limit, both kinds of transform.
        a.follow_path = ("map", [(0.0, 0.0, 0.0), (1.0, 0.5, 0.3), (2.0, 1.0, 0.6)])
        a.second_goal = [(3.0, 1.0, 0.0), (4.0, 1.0, 0.0)]
        a.second_goal_after = 0.5
        a.record_cmd_vel = a.record_cmd_vel or ["cmd_vel"]
        a.speed_limit = a.speed_limit or "50,pct"
        a.tf_static = a.tf_static or [("base_link", "laser", 0.1, 0.0, 0.0)]
        a.tf = a.tf or [("odom", "base_link", 0.0, 0.0, 0.0)]
        a.exit_after_results = True
        a.duration = min(a.duration, 20.0)
    if (a.second_goal is None) != (a.second_goal_after is None):
        ap.error("--second-goal and --second-goal-after go together")
    return a


class Peer:
    def __init__(self, node, a):
        self.node, self.a = node, a
        self.goals = []  # per goal n: {"handle", "accepted_at", "done"}
        self.teleop_count = 0
        self.last_result_at = None
        self.cancel_sent = False
        self.second_sent = False
        self.kind = NavigateToPose if a.navigate else FollowPath if a.follow_path else None
        self.client = None
        if self.kind is not None:
            name = a.action or ("navigate_to_pose" if self.kind is NavigateToPose else "follow_path")
            self.action_name = name
            self.client = ActionClient(node, self.kind, name)
            self.server_seen = False
        if a.tf_static:
            qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
            pub = node.create_publisher(TFMessage, "/tf_static", qos)
            pub.publish(TFMessage(transforms=[transform(node, *t) for t in a.tf_static]))
            self.tf_static_pub = pub
        if a.tf:
            qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
            self.tf_pub = node.create_publisher(TFMessage, "/tf", qos)
            node.create_timer(1.0 / a.tf_rate, self.publish_tf)
        if a.speed_limit is not None:
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
            self.speed_pub = node.create_publisher(SpeedLimit, a.speed_limit_topic, qos)
            self.speed_next = a.speed_limit_at
        if a.teleop is not None:
            self.teleop_pub = node.create_publisher(Twist, a.teleop_topic, 10)
            node.create_timer(1.0 / a.teleop_rate, self.publish_teleop)
        rel = (ReliabilityPolicy.RELIABLE if a.cmd_vel_reliability == "reliable"
               else ReliabilityPolicy.BEST_EFFORT)
        for topic in a.record_cmd_vel:
            qos = QoSProfile(depth=100, reliability=rel, durability=DurabilityPolicy.VOLATILE)
            node.create_subscription(Twist, topic, lambda m, topic=topic: self.on_cmd_vel(topic, m), qos)

    # ---- publishers
    def publish_tf(self):
        self.tf_pub.publish(TFMessage(transforms=[transform(self.node, *t) for t in self.a.tf]))

    def publish_teleop(self):
        if self.a.teleop_from <= now() < self.a.teleop_until:
            tw = Twist()
            tw.linear.x, tw.angular.z = self.a.teleop[0], self.a.teleop[1]
            self.teleop_pub.publish(tw)
            self.teleop_count += 1

    def on_cmd_vel(self, topic, m):
        emit("cmd_vel", topic=topic, receive_time=time.time(),
             linear=to_json(m.linear), angular=to_json(m.angular))

    def poll(self):
        """Everything due now (called between spins)."""
        a = self.a
        if a.speed_limit is not None and now() >= self.speed_next:
            value, _, pct = a.speed_limit.partition(",")
            msg = SpeedLimit(percentage=pct == "pct", speed_limit=float(value))
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self.speed_pub.publish(msg)
            emit("speed_limit_sent", speed_limit=msg.speed_limit, percentage=msg.percentage)
            self.speed_next = now() + 1.0
        if self.client is None:
            return
        if not self.server_seen:
            if self.client.server_is_ready():
                self.server_seen = True
                emit("server_ready", action=self.action_name)
            elif now() > a.goal_at + a.server_timeout:
                emit("server_timeout", action=self.action_name)
                self.client = None
                return
            else:
                return
        if not self.goals and now() >= a.goal_at:
            frame, poses = a.navigate or a.follow_path
            self.send(frame, poses)
        first = self.goals[0] if self.goals else None
        if first and first["accepted_at"] is not None:
            since = now() - first["accepted_at"]
            if a.cancel_after is not None and not self.cancel_sent and since >= a.cancel_after:
                self.cancel_sent = True
                emit("cancel_sent", n=1)
                fut = first["handle"].cancel_goal_async()
                fut.add_done_callback(lambda f: emit(
                    "cancel_response", n=1, return_code=f.result().return_code,
                    goals_canceling=[uuid_hex(g.goal_id) for g in f.result().goals_canceling]))
            if a.second_goal and not self.second_sent and since >= a.second_goal_after:
                self.second_sent = True
                self.send((a.navigate or a.follow_path)[0], a.second_goal)

    def goal_msg(self, frame, poses):
        a = self.a
        if self.kind is NavigateToPose:
            return NavigateToPose.Goal(pose=pose_stamped(self.node, frame, *poses[-1]),
                                       behavior_tree=a.behavior_tree)
        g = FollowPath.Goal(controller_id=a.controller_id, goal_checker_id=a.goal_checker_id,
                            progress_checker_id=a.progress_checker_id)
        g.path.header.frame_id = frame
        g.path.header.stamp = self.node.get_clock().now().to_msg()
        g.path.poses = [pose_stamped(self.node, frame, *p) for p in poses]
        return g

    def send(self, frame, poses):
        n = len(self.goals) + 1
        goal_id = UUID(uuid=list(uuidlib.uuid4().bytes))
        entry = {"n": n, "handle": None, "accepted_at": None, "done": False, "id": uuid_hex(goal_id)}
        self.goals.append(entry)
        goal = self.goal_msg(frame, poses)
        emit("goal_sent", n=n, goal_id=entry["id"], goal=to_json(goal))
        fut = self.client.send_goal_async(
            goal, feedback_callback=lambda fb: emit(
                "feedback", n=n, goal_id=uuid_hex(fb.goal_id), feedback=to_json(fb.feedback)),
            goal_uuid=goal_id)
        fut.add_done_callback(lambda f: self.on_response(entry, f))

    def on_response(self, entry, fut):
        handle = fut.result()
        entry["handle"] = handle
        if not handle.accepted:
            emit("goal_rejected", n=entry["n"], goal_id=entry["id"], stamp=to_json(handle.stamp))
            entry["done"] = True
            self.last_result_at = now()
            return
        entry["accepted_at"] = now()
        emit("goal_accepted", n=entry["n"], goal_id=entry["id"], stamp=to_json(handle.stamp))
        handle.get_result_async().add_done_callback(lambda f: self.on_result(entry, f))

    def on_result(self, entry, fut):
        r = fut.result()
        emit("result", n=entry["n"], goal_id=entry["id"], status=r.status,
             status_name=STATUS_NAMES.get(r.status, str(r.status)),
             error_code=r.result.error_code, error_msg=r.result.error_msg)
        entry["done"] = True
        self.last_result_at = now()

    def finished(self):
        """--exit-after-results and every goal has its result (or no server came)."""
        if not self.a.exit_after_results or self.kind is None:
            return False
        if self.client is None and not self.goals:
            return True
        want = 1 + (1 if self.a.second_goal else 0)
        return (len(self.goals) == want and all(g["done"] for g in self.goals)
                and now() - self.last_result_at > 0.5)


def self_test_checks(a, server):
    """What the fake server and this client must have seen, for --self-test."""
    failures = []
    ev = lambda name: [e for e in EVENTS if e["event"] == name]  # noqa: E731
    want = 2 if a.second_goal else 1
    if len(ev("goal_accepted")) != want:
        failures.append(f"{len(ev('goal_accepted'))} goals accepted, not {want}")
    results = {e["n"]: e for e in ev("result")}
    last = results.get(want, {})
    if a.second_goal and results.get(1, {}).get("status_name") != "ABORTED":
        failures.append(f"the preempted goal ended {results.get(1)}")
    if a.cancel_after is not None and not a.second_goal:
        if last.get("status_name") != "CANCELED":
            failures.append(f"the canceled goal ended {last}")
        if [e["return_code"] for e in ev("cancel_response")] != [0]:
            failures.append(f"cancel responses {ev('cancel_response')}")
    elif last.get("status_name") != "SUCCEEDED" or last.get("error_msg") != "done":
        failures.append(f"the last goal ended {last}")
    fields = ("current_pose", "navigation_time", "estimated_time_remaining",
              "number_of_recoveries", "distance_remaining") if a.navigate else ("distance_to_goal", "speed")
    fbs = ev("feedback")
    if not fbs or not all(set(e["feedback"]) == set(fields) for e in fbs):
        failures.append(f"feedback: {fbs[:2]}")
    if a.record_cmd_vel and not any(e["linear"]["x"] == 0.25 for e in ev("cmd_vel")):
        failures.append("no cmd_vel of the fake server received")
    if a.speed_limit is not None and not ev("speed_limit_sent"):
        failures.append("no speed limit sent")
    if a.tf and not server.tf_seen["/tf"]:
        failures.append("no /tf received")
    if a.tf_static and server.tf_seen["/tf_static"] != len(a.tf_static):
        failures.append(f"{server.tf_seen['/tf_static']} static transforms received, not {len(a.tf_static)}")
    return failures


def main():
    a = parse()
    rclpy.init()
    node = rclpy.create_node("nav2_peer")
    executor = MultiThreadedExecutor(num_threads=4) if a.self_test else SingleThreadedExecutor()
    executor.add_node(node)
    if a.self_test:
        server_node = rclpy.create_node("nav2_peer_fake_server")
        server = FakeServer(server_node, a.action or "navigate_to_pose", a.action or "follow_path")
        executor.add_node(server_node)
    peer = Peer(node, a)
    emit("ready")
    deadline = a.duration
    while now() < deadline:
        executor.spin_once(timeout_sec=0.02)
        peer.poll()
        if peer.finished():
            break
    if a.teleop is not None:
        emit("teleop_sent", count=peer.teleop_count)
    status = 0
    if a.self_test:
        failures = self_test_checks(a, server)
        emit("self_test", ok=not failures, failures=failures)
        status = 0 if not failures else 1
    emit("exit")
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
