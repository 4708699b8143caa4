"""Helpers both Cyclone DDS robots of the tests use (peer.py and flood.py):
the QoS of the ROS 2 profiles, a yaw as a quaternion, and NaN/inf made JSON-safe.
"""

import math

from cyclonedds.qos import Policy, Qos
from cyclonedds.util import duration

import ros_msgs as m


def qos(reliability, durability="volatile", depth=10):
    rel = Policy.Reliability.Reliable(duration(seconds=1)) if reliability == "reliable" else Policy.Reliability.BestEffort
    dur = Policy.Durability.TransientLocal if durability == "transient_local" else Policy.Durability.Volatile
    return Qos(rel, dur, Policy.History.KeepLast(depth))


def yaw_quaternion(yaw):
    return m.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def finite(x):
    """JSON has no NaN/inf: map them to None."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return x
