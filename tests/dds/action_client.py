#!/usr/bin/env python3
"""An action client of the convoi action server tests (crates/convoi-ros/tests/
action_server.rs), on Eclipse Cyclone DDS in rmw_cyclonedds's wire format: an
independent check of the server's topic names, type names, QoS and bytes.

The toy action convoi_test/action/Count: goal `int32 target`, result
`int32 reached, string message`, feedback `int32 current`. Services carry
rmw_cyclonedds's request header (8 bytes of the client's GUID, the 64-bit
sequence number) before the body; the server echoes it in its reply.

It sends one goal (--target), asks for the result at once, collects feedback
and status arrays until the result arrives, then asks for the result again
(after the end) and writes a JSON report. Every wait is bounded (--timeout).
Without CYCLONEDDS_URI it uses cyclone-lo.xml beside this file (loopback only).
"""

import argparse
import json
import os
import random
import sys
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True
os.environ.setdefault("CYCLONEDDS_URI", "file://" + os.path.join(HERE, "cyclone-lo.xml"))

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl import types as t  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

PKG = "convoi_test::action::dds_::Count_"


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: t.array[t.uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
class GoalInfo(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: UUID = field(default_factory=UUID)
    stamp: Time = field(default_factory=Time)


@dataclass
class GoalStatus(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo = field(default_factory=GoalInfo)
    status: t.int8 = 0


@dataclass
class GoalStatusArray(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: t.sequence[GoalStatus] = field(default_factory=list)


@dataclass
class SendGoalRequest(IdlStruct, typename=PKG + "SendGoal_Request_"):
    client: t.uint64 = 0
    seq: t.int64 = 0
    goal_id: UUID = field(default_factory=UUID)
    target: t.int32 = 0


@dataclass
class SendGoalResponse(IdlStruct, typename=PKG + "SendGoal_Response_"):
    client: t.uint64 = 0
    seq: t.int64 = 0
    accepted: bool = False
    stamp: Time = field(default_factory=Time)


@dataclass
class GetResultRequest(IdlStruct, typename=PKG + "GetResult_Request_"):
    client: t.uint64 = 0
    seq: t.int64 = 0
    goal_id: UUID = field(default_factory=UUID)


@dataclass
class GetResultResponse(IdlStruct, typename=PKG + "GetResult_Response_"):
    client: t.uint64 = 0
    seq: t.int64 = 0
    status: t.int8 = 0
    reached: t.int32 = 0
    message: str = ""


@dataclass
class FeedbackMessage(IdlStruct, typename=PKG + "FeedbackMessage_"):
    goal_id: UUID = field(default_factory=UUID)
    current: t.int32 = 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--action", required=True, help="absolute action name, e.g. /count_cyclone")
    ap.add_argument("--target", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=30.0, help="bound of every wait, s")
    ap.add_argument("--report", required=True)
    a = ap.parse_args(argv)

    dp = DomainParticipant(a.domain)
    base = a.action.strip("/") + "/_action/"
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    latched = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
    )
    goal_w = DataWriter(dp, Topic(dp, "rq/" + base + "send_goalRequest", SendGoalRequest), reliable)
    goal_r = DataReader(dp, Topic(dp, "rr/" + base + "send_goalReply", SendGoalResponse), reliable)
    result_w = DataWriter(dp, Topic(dp, "rq/" + base + "get_resultRequest", GetResultRequest), reliable)
    result_r = DataReader(dp, Topic(dp, "rr/" + base + "get_resultReply", GetResultResponse), reliable)
    feedback_r = DataReader(dp, Topic(dp, "rt/" + base + "feedback", FeedbackMessage), reliable)
    status_r = DataReader(dp, Topic(dp, "rt/" + base + "status", GoalStatusArray), latched)

    report = {"matched": False, "accepted": None, "feedback": [], "statuses": [], "results": []}
    deadline = time.monotonic() + a.timeout

    def write_report():
        with open(a.report, "w") as f:
            json.dump(report, f)

    # Every endpoint matched (the type names and QoS agree with the server's).
    while time.monotonic() < deadline:
        counts = [goal_w.get_publication_matched_status().current_count,
                  result_w.get_publication_matched_status().current_count]
        counts += [r.get_subscription_matched_status().current_count
                   for r in (goal_r, result_r, feedback_r, status_r)]
        if all(c > 0 for c in counts):
            report["matched"] = True
            break
        time.sleep(0.05)
    if not report["matched"]:
        write_report()
        return 1
    time.sleep(0.5)  # the server's writers match our readers about then too

    client = random.getrandbits(63)
    goal_id = UUID([random.getrandbits(8) for _ in range(16)])
    report["goal_id"] = bytes(goal_id.uuid).hex()

    def status_seen():
        for s in status_r.take(N=10):
            for g in s.status_list:
                if bytes(g.goal_info.goal_id.uuid) == bytes(goal_id.uuid):
                    if not report["statuses"] or report["statuses"][-1] != g.status:
                        report["statuses"].append(g.status)

    def call(writer, reader, request, seq, on_wait=None):
        writer.write(request)
        while time.monotonic() < deadline:
            for r in reader.take(N=10):
                if r.client == client and r.seq == seq:
                    return r
            if on_wait:
                on_wait()
            time.sleep(0.02)
        return None

    reply = call(goal_w, goal_r, SendGoalRequest(client, 1, goal_id, a.target), 1)
    report["accepted"] = None if reply is None else bool(reply.accepted)
    if reply is None or not reply.accepted:
        write_report()
        return 1

    def collect():
        for f in feedback_r.take(N=10):
            if bytes(f.goal_id.uuid) == bytes(goal_id.uuid):
                report["feedback"].append(f.current)
        status_seen()

    for seq in (2, 3):  # while the goal runs, and after its end
        res = call(result_w, result_r, GetResultRequest(client, seq, goal_id), seq, collect)
        if res is None:
            break
        report["results"].append({"status": res.status, "reached": res.reached, "message": res.message})
    collect()
    write_report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
