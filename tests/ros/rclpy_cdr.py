"""rclpy's CDR of ROS messages, for crates/convoi-msgs/tests/rclpy_cdr.rs.

Reads on stdin a JSON list of cases, each
    {"type": "nav2_msgs/action/NavigateToPose_Goal", "value": {...}, "rust": "<hex>"}
where `type` is `pkg/msg/Name`, `pkg/action/<Action>_{Goal,Result,Feedback}`
or one of the action protocol's wrappers `pkg/action/<Action>_SendGoal_Request`,
`_SendGoal_Response`, `_GetResult_Request`, `_GetResult_Response`,
`_FeedbackMessage`; `value` is the message as JSON (field names of the IDL,
arrays as lists); `rust` is convoi's CDR of it (encapsulation header first).
Writes on stdout a JSON list, one object per case, in order:
    {"rclpy": hex of rclpy.serialization.serialize_message(value),
     "mask": "1101…", one character per byte of "rclpy": 1 where the byte
             holds data (the header and every field), 0 where it is alignment
             padding (Fast CDR leaves padding uninitialised: its bytes are
             whatever the buffer held),
     "decoded": rclpy's deserialize_message of the "rust" bytes, as JSON,
     "same": whether that decoding equals `value` as rclpy built it (the
             exact check: Python's floats go through JSON unchanged, serde_json's
             parsing of them may be off by an ulp)}
or {"error": "..."}. The mask is computed here by walking the type (CDR,
XCDR1 alignment from the body's start), and checked: at every 1 the bytes
this walk writes equal rclpy's, and the lengths agree up to the 0-3 bytes
that pad a payload to a multiple of 4.

Needs the environment of scripts/ros-test-env.sh (run it with
$CONVOI_ROS_PYTHON). Starts no node: nothing goes on the network.
"""

import importlib
import json
import struct
import sys

from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser import definition as d

# Size (= alignment) and struct format of each basic IDL type.
BASIC = {
    "boolean": (1, "?"), "octet": (1, "B"), "uint8": (1, "B"), "int8": (1, "b"),
    "char": (1, "B"), "uint16": (2, "H"), "int16": (2, "h"), "uint32": (4, "I"),
    "int32": (4, "i"), "float": (4, "f"), "uint64": (8, "Q"), "int64": (8, "q"),
    "double": (8, "d"),
}


def resolve(type_name):
    """The rclpy class of `pkg/msg/Name` or of an action's message or wrapper."""
    pkg, kind, name = type_name.split("/")
    mod = importlib.import_module(f"{pkg}.{kind}")
    if kind == "msg":
        return getattr(mod, name)
    for suffix, path in (
        ("_SendGoal_Request", ("Impl", "SendGoalService", "Request")),
        ("_SendGoal_Response", ("Impl", "SendGoalService", "Response")),
        ("_GetResult_Request", ("Impl", "GetResultService", "Request")),
        ("_GetResult_Response", ("Impl", "GetResultService", "Response")),
        ("_FeedbackMessage", ("Impl", "FeedbackMessage")),
        ("_Goal", ("Goal",)),
        ("_Result", ("Result",)),
        ("_Feedback", ("Feedback",)),
    ):
        if name.endswith(suffix):
            obj = getattr(mod, name[: -len(suffix)])
            for part in path:
                obj = getattr(obj, part)
            return obj
    raise ValueError(f"unknown type {type_name}")


def fields(msg_cls):
    """(name, rosidl type) of every field of a message class, in IDL order."""
    return list(zip(msg_cls.get_fields_and_field_types().keys(), msg_cls.SLOT_TYPES))


def build(cls, value):
    """An instance of `cls` from its JSON `value`."""
    msg = cls()
    for name, t in fields(cls):
        if name in value:
            setattr(msg, name, build_value(t, value[name]))
    return msg


def nested_class(t):
    return resolve("/".join(list(t.namespaces) + [t.name]))


def build_value(t, v):
    if isinstance(t, d.NamespacedType):
        return build(nested_class(t), v)
    if isinstance(t, d.AbstractNestedType):
        return [build_value(t.value_type, x) for x in v]
    if isinstance(t, d.BasicType) and t.typename in ("float", "double"):
        return float(v)
    if isinstance(t, d.BasicType) and t.typename == "octet" and isinstance(v, int):
        # A `byte` field (diagnostic_msgs' level) takes bytes of length 1.
        return bytes([v])
    return v


def to_json(msg):
    """A message as JSON values (field names of the IDL, arrays as lists)."""
    out = {}
    for name, t in fields(type(msg)):
        out[name] = value_json(t, getattr(msg, name))
    return out


def value_json(t, v):
    if isinstance(t, d.NamespacedType):
        return to_json(v)
    if isinstance(t, d.AbstractNestedType):
        return [value_json(t.value_type, x) for x in v]
    if isinstance(t, d.BasicType):
        if t.typename in ("float", "double"):
            return float(v)
        if t.typename == "boolean":
            return bool(v)
        if t.typename in ("octet", "char") and isinstance(v, bytes):
            return v[0]
        return int(v)
    return v


class Walk:
    """CDR of a message with zero padding, and which bytes are data."""

    def __init__(self):
        self.out = bytearray()
        self.mask = []

    def align(self, n):
        while len(self.out) % n:
            self.out.append(0)
            self.mask.append("0")

    def put(self, fmt, size, v):
        self.align(size)
        self.out += struct.pack("<" + fmt, v)
        self.mask += ["1"] * size

    def message(self, msg):
        fs = fields(type(msg))
        if not fs:
            # An empty struct: the IDL's `uint8 structure_needs_at_least_one_member`.
            self.put("B", 1, 0)
        for name, t in fs:
            self.value(t, getattr(msg, name))

    def string(self, s):
        data = s.encode("utf-8") + b"\0"
        self.put("I", 4, len(data))
        self.out += data
        self.mask += ["1"] * len(data)

    def value(self, t, v):
        if isinstance(t, d.NamespacedType):
            self.message(v)
        elif isinstance(t, (d.UnboundedString, d.BoundedString)):
            self.string(v)
        elif isinstance(t, d.Array):
            for x in v:
                self.value(t.value_type, x)
        elif isinstance(t, d.AbstractSequence):
            self.put("I", 4, len(v))
            for x in v:
                self.value(t.value_type, x)
        elif isinstance(t, d.BasicType):
            size, fmt = BASIC[t.typename]
            if isinstance(v, bytes):
                v = v[0]
            self.put(fmt, size, v)
        else:
            raise ValueError(f"unsupported IDL type {t}")


def one(case):
    cls = resolve(case["type"])
    msg = build(cls, case["value"])
    ours = bytes(serialize_message(msg))
    walk = Walk()
    walk.message(msg)
    body, mask = bytes(walk.out), walk.mask
    if ours[:4] != b"\x00\x01\x00\x00":
        raise ValueError(f"rclpy's encapsulation is {ours[:4].hex()}, not 00010000")
    got = ours[4:]
    if not (0 <= len(got) - len(body) <= 3 or 0 <= len(body) - len(got) <= 3):
        raise ValueError(f"rclpy wrote {len(got)} body bytes, the walk {len(body)}")
    mask += ["0"] * (len(got) - len(mask))
    for i, (a, m) in enumerate(zip(body, mask)):
        if m == "1" and got[i] != a:
            raise ValueError(
                f"the walk and rclpy differ at body byte {i}: {a:02x} != {got[i]:02x}\n"
                f"  walk:  {body.hex()}\n  rclpy: {got.hex()}")
    mask = ["1"] * 4 + mask[: len(got)]
    decoded = deserialize_message(bytes.fromhex(case["rust"]), cls)
    return {
        "rclpy": ours.hex(),
        "mask": "".join(mask),
        "decoded": to_json(decoded),
        "same": to_json(decoded) == to_json(msg),
    }


def main():
    out = []
    for case in json.load(sys.stdin):
        try:
            out.append(one(case))
        except Exception as e:  # reported per case, the Rust test fails on it
            out.append({"error": f"{type(e).__name__}: {e}"})
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
