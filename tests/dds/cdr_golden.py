#!/usr/bin/env python3
"""Golden CDR encodings of the ROS 2 messages convoi uses, made by Cyclone DDS Python.

    cdr_golden.py                   -> stdout: one JSON object,
        {"sensor_msgs/msg/LaserScan": {"value": {...}, "cdr": "0001 0000 ..."}, ...}
    cdr_golden.py --decode TYPE HEX -> stdout: the value of HEX decoded as TYPE, as JSON
    cdr_golden.py --decode-batch    -> stdin {"<ros type>": "<hex>", ...}, stdout
        {"<ros type>": {"value": {...}} or {"error": "..."}, ...} (exit 2 if any failed)

"value" uses the IDL field names: nested structs are objects, arrays and
sequences are lists, uint8[] (Image.data, CompressedImage.data) lists of ints.
"typename" is the DDS type name (ros_msgs.py's, "sensor_msgs::msg::dds_::LaserScan_").
"cdr" is the hex of the serialized sample with its 4-byte encapsulation header:
XCDR1 (plain CDR), little-endian, header 00 01 00 00, 8-byte values aligned to 8
counted from the byte after the header: what rmw_cyclonedds writes. (rmw_cyclonedds
then pads the payload with 0-3 zero bytes to a multiple of 4 on the wire; "cdr"
has no such trailing padding, and --decode accepts it.)

All floats are dyadic rationals, exact in binary, so any JSON parser reads
them exactly; float32 fields hold values exact in float32.

--decode: TYPE is the ROS name ("sensor_msgs/msg/LaserScan") or the DDS name
("sensor_msgs::msg::dds_::LaserScan_"); HEX may contain spaces. It rejects an
encapsulation other than XCDR1 (CDR_LE / CDR_BE) and trailing bytes beyond
3 zero padding bytes; exit code 2 then, with the reason on stderr.
"""

import argparse
import dataclasses
import json
import os
import sys

sys.dont_write_bytecode = True  # no __pycache__ in tests/dds
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl._support import Buffer, Endianness  # noqa: E402

import ros_msgs as m  # noqa: E402


def to_json(v):
    """An IDL value as plain JSON data (dicts, lists, numbers, strings, bools)."""
    if isinstance(v, IdlStruct):
        return {f.name: to_json(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)):
        return [to_json(x) for x in v]
    return v


def serialize(msg) -> bytes:
    """XCDR1 little-endian with the 00 01 00 00 header (rmw_cyclonedds's encoding)."""
    return msg.serialize(endianness=Endianness.Little, use_version_2=False)


def decode(cls, data: bytes):
    """Decode XCDR1 bytes (with header) as cls; raises ValueError on anything else."""
    if len(data) < 4:
        raise ValueError(f"{len(data)} bytes: no encapsulation header")
    if data[0] != 0 or data[1] not in (0, 1):
        raise ValueError(f"encapsulation {data[:2].hex()} is not XCDR1 (CDR_BE 0000 / CDR_LE 0001)")
    buf = Buffer(data, align_offset=4)
    value = cls.__idl__.deserialize(buf)
    rest = data[buf.tell():]
    if len(rest) > 3 or any(rest):
        raise ValueError(f"{len(rest)} bytes after the sample ({rest[:16].hex()}...), not 0-3 zero padding bytes")
    return value


def t(sec, nanosec):
    return m.Time(sec=sec, nanosec=nanosec)


def hdr(frame_id, sec=1734567890, nanosec=123456789):
    return m.Header(stamp=t(sec, nanosec), frame_id=frame_id)


def pose(x, y, z=0.0):
    return m.Pose(position=m.Point(x=x, y=y, z=z), orientation=m.Quaternion(x=0.0, y=0.0, z=0.5, w=0.75))


def twist(vx, wz):
    return m.Twist(linear=m.Vector3(x=vx, y=-0.0625, z=0.0), angular=m.Vector3(x=0.0, y=0.0, z=wz))


def cov(scale):
    return [i * scale for i in range(36)]


def golden_values():
    """ROS type name -> sample. Odd-length strings, a float64 right after a string,
    empty and non-empty sequences, an odd-length uint8[]."""
    transform = m.Transform(
        translation=m.Vector3(x=0.25, y=-1.5, z=0.125),
        rotation=m.Quaternion(x=0.5, y=-0.5, z=0.5, w=0.5),
    )
    return {
        "builtin_interfaces/msg/Time": t(1734567890, 987654321),
        # "base_scan": length 10 (with NUL), then 2 padding bytes if anything followed.
        "std_msgs/msg/Header": hdr("base_scan"),
        # UTF-8: 'é' is 2 bytes, so the CDR length is the byte length + 1 = 12.
        "std_msgs/msg/String": m.String(data="convoi é go"),
        "geometry_msgs/msg/Vector3": m.Vector3(x=1.5, y=-2.25, z=3.125),
        "geometry_msgs/msg/Point": m.Point(x=-10.5, y=0.0078125, z=1024.0),
        "geometry_msgs/msg/Quaternion": m.Quaternion(x=0.5, y=0.5, z=-0.5, w=0.5),
        "geometry_msgs/msg/Pose": pose(3.5, -0.75, 0.0625),
        # "odom": string ends at offset 17, the pose's float64 starts at 24 (7 padding bytes).
        "geometry_msgs/msg/PoseStamped": m.PoseStamped(header=hdr("odom"), pose=pose(6.0, 0.5)),
        "geometry_msgs/msg/PoseWithCovariance": m.PoseWithCovariance(pose=pose(1.25, 2.5), covariance=cov(0.015625)),
        "geometry_msgs/msg/Twist": twist(0.375, -0.25),
        "geometry_msgs/msg/TwistStamped": m.TwistStamped(header=hdr("base_link"), twist=twist(0.5, 0.125)),
        "geometry_msgs/msg/TwistWithCovariance": m.TwistWithCovariance(twist=twist(-0.125, 1.0), covariance=cov(-0.0078125)),
        "geometry_msgs/msg/Transform": transform,
        "geometry_msgs/msg/TransformStamped": m.TransformStamped(
            header=hdr("odom"), child_frame_id="base_link", transform=transform
        ),
        "sensor_msgs/msg/LaserScan": m.LaserScan(
            header=hdr("laser"),
            angle_min=-3.140625,
            angle_max=3.140625,
            angle_increment=0.0174560546875,
            time_increment=0.0001220703125,
            scan_time=0.1000061035156250,
            range_min=0.125,
            range_max=30.0,
            ranges=[0.5, 1.25, 2.0, 29.75, 0.125, 3.375, 10.0],
            intensities=[],
        ),
        # 3x1 rgb8: 9 bytes of data (odd).
        "sensor_msgs/msg/Image": m.Image(
            header=hdr("camera"),
            height=1,
            width=3,
            encoding="rgb8",
            is_bigendian=0,
            step=9,
            data=[255, 0, 0, 0, 255, 0, 0, 0, 255],
        ),
        "sensor_msgs/msg/CompressedImage": m.CompressedImage(
            header=hdr("camera"), format="jpeg", data=[0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, 0x4A]
        ),
        "sensor_msgs/msg/RegionOfInterest": m.RegionOfInterest(x_offset=16, y_offset=8, height=480, width=640, do_rectify=True),
        # "plumb_bob": d's length at 44, its float64s aligned to 48.
        "sensor_msgs/msg/CameraInfo": m.CameraInfo(
            header=hdr("camera"),
            height=720,
            width=1280,
            distortion_model="plumb_bob",
            d=[-0.25, 0.0625, 0.0009765625, -0.00048828125, 0.0],
            k=[1000.0, 0.0, 640.5, 0.0, 1000.0, 360.5, 0.0, 0.0, 1.0],
            r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p=[1000.0, 0.0, 640.5, 0.0, 0.0, 1000.0, 360.5, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x=1,
            binning_y=2,
            roi=m.RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
        ),
        "nav_msgs/msg/Odometry": m.Odometry(
            header=hdr("odom"),
            child_frame_id="base_link",
            pose=m.PoseWithCovariance(pose=pose(2.5, -0.125), covariance=cov(0.001953125)),
            twist=m.TwistWithCovariance(twist=twist(0.25, 0.0625), covariance=cov(0.00390625)),
        ),
        "nav_msgs/msg/Path": m.Path(
            header=hdr("odom"),
            poses=[
                m.PoseStamped(header=hdr("odom", 1734567890, 5), pose=pose(0.0, 0.0)),
                m.PoseStamped(header=hdr("map", 1734567891, 0), pose=pose(0.5, 0.03125)),
                m.PoseStamped(header=hdr("odom", 1734567892, 999999999), pose=pose(1.0, 0.0625)),
            ],
        ),
        "tf2_msgs/msg/TFMessage": m.TFMessage(
            transforms=[
                m.TransformStamped(header=hdr("odom"), child_frame_id="base_link", transform=transform),
                m.TransformStamped(
                    header=hdr("base_link", 1734567890, 1), child_frame_id="laser", transform=m.Transform()
                ),
            ]
        ),
        "rosgraph_msgs/msg/Clock": m.Clock(clock=t(12, 500000000)),
        "builtin_interfaces/msg/Duration": m.Duration(sec=-2, nanosec=750000000),
        "std_msgs/msg/Empty": m.Empty(),
        "nav2_msgs/msg/SpeedLimit": m.SpeedLimit(header=hdr("map"), percentage=True, speed_limit=42.5),
        "diagnostic_msgs/msg/KeyValue": m.KeyValue(key="age_s", value="0.05"),
        "diagnostic_msgs/msg/DiagnosticStatus": m.DiagnosticStatus(
            level=1, name="convoi: scan", message="stale", hardware_id="scan",
            values=[m.KeyValue(key="a", value="1"), m.KeyValue(key="bc", value="")]),
        "diagnostic_msgs/msg/DiagnosticArray": m.DiagnosticArray(
            header=hdr("", 1734567890, 5),
            status=[m.DiagnosticStatus(level=0, name="convoi: control", message="ok"),
                    m.DiagnosticStatus(level=2, name="convoi: VLM", message="x",
                                       values=[m.KeyValue(key="k", value="v")])]),
        "rcl_interfaces/msg/Log": m.Log(stamp=t(3, 4), level=20, name="convoi", msg="goal reached",
                                        file="goals.rs", function="convoi::goals", line=77),
    }


def check_by_hand():
    """A few encodings checked byte by byte against the CDR rules."""
    # Header{stamp {1, 2}, "ab"}: sec, nanosec, string length 3 (with NUL), 'a' 'b' NUL.
    got = serialize(m.Header(stamp=t(1, 2), frame_id="ab"))
    want = bytes.fromhex("00010000" "01000000" "02000000" "03000000" "616200")
    assert got == want, got.hex()
    # PoseStamped with frame "odom": the string's 5 bytes end at 17 (after the header),
    # 7 zero bytes pad to 24, where position.x (float64) starts.
    got = serialize(m.PoseStamped(header=hdr("odom", 1, 2), pose=pose(1.5, 0.0)))
    body = got[4:]
    assert body[8:12] == (5).to_bytes(4, "little") and body[12:17] == b"odom\0", body.hex()
    assert body[17:24] == bytes(7), body.hex()
    assert body[24:32] == bytes.fromhex("000000000000f83f"), body.hex()  # 1.5
    assert len(body) == 24 + 7 * 8
    # Image 3x1: is_bigendian (uint8) right after "rgb8", step aligned to 4, data unpadded.
    body = serialize(golden_values()["sensor_msgs/msg/Image"])[4:]
    assert body[28:37] == (5).to_bytes(4, "little") + b"rgb8\0" and body[37] == 0 and body[38:40] == bytes(2)
    assert body[40:44] == (9).to_bytes(4, "little") and body[44:48] == (9).to_bytes(4, "little")
    assert len(body) == 48 + 9
    # CameraInfo: d's length at 44, 4 padding bytes, its first float64 at 48.
    body = serialize(golden_values()["sensor_msgs/msg/CameraInfo"])[4:]
    assert body[44:48] == (5).to_bytes(4, "little") and body[48:56] == bytes.fromhex("000000000000d0bf")  # -0.25


def resolve_type(name):
    if name in m.TYPES:
        return m.TYPES[name]
    for cls in m.TYPES.values():
        if cls.__idl_typename__ == name:
            return cls
    raise KeyError(f"unknown type {name!r}; known: {', '.join(m.TYPES)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--decode", nargs=2, metavar=("TYPE", "HEX"), help="decode HEX as TYPE and print it as JSON")
    ap.add_argument(
        "--decode-batch",
        action="store_true",
        help='read {"TYPE": "HEX", ...} from stdin, print {"TYPE": {"value": ...} or {"error": ...}, ...}',
    )
    args = ap.parse_args()

    if args.decode_batch:
        requests = json.load(sys.stdin)
        results, failed = {}, False
        for type_name, hex_text in requests.items():
            try:
                cls = resolve_type(type_name)
                data = bytes.fromhex("".join(hex_text.split()))
                results[type_name] = {"value": to_json(decode(cls, data))}
            except Exception as e:  # reported per type
                results[type_name] = {"error": f"{type(e).__name__}: {e}"}
                failed = True
        json.dump(results, sys.stdout)
        sys.stdout.write("\n")
        sys.exit(2 if failed else 0)

    if args.decode:
        type_name, hex_text = args.decode
        try:
            cls = resolve_type(type_name)
            data = bytes.fromhex("".join(hex_text.split()))
            value = decode(cls, data)
        except Exception as e:  # any failure to resolve or decode: exit 2
            print(f"cdr_golden.py --decode {type_name}: {type(e).__name__}: {e}", file=sys.stderr)
            sys.exit(2)
        json.dump(to_json(value), sys.stdout)
        sys.stdout.write("\n")
        return

    check_by_hand()
    values = golden_values()
    assert set(values) == set(m.TYPES), set(m.TYPES) ^ set(values)
    out = {}
    for name, msg in values.items():
        data = serialize(msg)
        assert data[:4] == b"\x00\x01\x00\x00"
        back = decode(m.TYPES[name], data)
        assert back == msg, (name, back, msg)
        # the JSON form is exact too (floats are dyadic; float32 ones exact in float32)
        assert json.loads(json.dumps(to_json(msg))) == to_json(back), name
        out[name] = {"value": to_json(msg), "typename": m.TYPES[name].__idl_typename__, "cdr": data.hex()}
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
