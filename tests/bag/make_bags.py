#!/usr/bin/env python3
"""Writes ROS 2 bags (MCAP) with known content, with two independent writers.

    make_bags.py OUT_DIR [--no-odom] [--no-camera] [...]

OUT_DIR/rosbags/        a rosbag2 directory bag (metadata.yaml + rosbags.mcap) from
                        the `rosbags` library's rosbag2 Writer, storage MCAP, like
                        `ros2 bag record -s mcap`.
OUT_DIR/mcap_ros2.mcap  a single MCAP file from mcap-ros2-support's Writer, the
                        schemas registered from the .msg text below (rosbag2's
                        concatenated `ros2msg` layout).

Both hold the same 10 s of a robot in a corridor (walls at y = +-1.5 m, the robot
at y = 0 driving along +x at 0.3 m/s from x = 0, yaw 0). Log time = publish time
= header stamp, from EPOCH_NS (fixed, so every run writes the same bytes):

  /scan                         sensor_msgs/msg/LaserScan        10 Hz, 360 beams, frame "laser"
  /odom                         nav_msgs/msg/Odometry            50 Hz, odom -> base_link
  /goal_pose                    geometry_msgs/msg/PoseStamped    once at t = 0.1 s, odom, (8, 0)
  /camera/image_raw/compressed  sensor_msgs/msg/CompressedImage  2 Hz, JPEG 640x360, frame "camera"
  /camera/image_raw             sensor_msgs/msg/Image            2 Hz, rgb8 640x360 (rosbags bag only)

Prints a JSON summary on stdout: per bag, per topic: type, count, first and last
log time (ns). --help lists the options.
"""

import argparse
import io
import json
import math
import os
import shutil
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in tests/bag

import numpy as np  # noqa: E402
from PIL import Image as PILImage  # noqa: E402

EPOCH_NS = 1_760_000_000 * 1_000_000_000
DURATION_NS = 10 * 1_000_000_000
SCAN_PERIOD_NS = 100_000_000  # 10 Hz
ODOM_PERIOD_NS = 20_000_000  # 50 Hz
IMAGE_PERIOD_NS = 500_000_000  # 2 Hz
GOAL_AT_NS = 100_000_000
SPEED = 0.3  # m/s along +x
HALF_WIDTH = 1.5  # walls at y = +-1.5
BEAMS = 360
RANGE_MIN = 0.1
RANGE_MAX = 30.0
GOAL = (8.0, 0.0)
IMAGE_W, IMAGE_H = 640, 360
JPEG_QUALITY = 80
# Diagonal variances (x, y, z, rot x, rot y, rot z), as tests/dds/peer.py.
COV_DIAG = (1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2)

# ---------------------------------------------------------------------------
# Message definitions (.msg text, one type each). The field lines are those of
# the ROS 2 (Jazzy) interface files, including their quirks: bare same-package
# type names (`Pose pose`), default values (`float64 w 1`), two spaces in
# `Vector3  linear`. The comments are ours, kept on purpose: rosbag2 stores the
# .msg files verbatim, comments included, so a reader must skip them.
MSG = {
    "builtin_interfaces/msg/Time": """\
# Time: seconds and nanoseconds since the epoch of a clock
int32 sec
uint32 nanosec
""",
    "std_msgs/msg/Header": """\
# Standard metadata for higher-level stamped data types.

# Two-integer timestamp: when the data was acquired
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
""",
    "geometry_msgs/msg/Point": """\
# A position in free space
float64 x
float64 y
float64 z
""",
    "geometry_msgs/msg/Quaternion": """\
# An orientation in free space, in quaternion form (identity by default)

float64 x 0
float64 y 0
float64 z 0
float64 w 1
""",
    "geometry_msgs/msg/Vector3": """\
# A vector in free space
float64 x
float64 y
float64 z
""",
    "geometry_msgs/msg/Pose": """\
# A pose: position and orientation
Point position
Quaternion orientation
""",
    "geometry_msgs/msg/Twist": """\
# Velocity: linear and angular parts
Vector3  linear
Vector3  angular
""",
    "geometry_msgs/msg/PoseWithCovariance": """\
# A pose with uncertainty
Pose pose

# Row-major 6x6 covariance; parameters (x, y, z, rot x, rot y, rot z)
float64[36] covariance
""",
    "geometry_msgs/msg/TwistWithCovariance": """\
# A velocity with uncertainty
Twist twist

# Row-major 6x6 covariance; parameters (x, y, z, rot x, rot y, rot z)
float64[36] covariance
""",
    "geometry_msgs/msg/PoseStamped": """\
# A pose with a reference frame and a timestamp
std_msgs/Header header
Pose pose
""",
    "nav_msgs/msg/Odometry": """\
# An estimate of a position and velocity in free space.
# The pose is in header.frame_id, the twist in child_frame_id.
std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
""",
    "sensor_msgs/msg/LaserScan": """\
# A single scan from a planar laser range-finder (REP 117: +inf is no return)

std_msgs/Header header # stamp: acquisition time of the first ray

float32 angle_min        # start angle of the scan [rad]
float32 angle_max        # end angle of the scan [rad]
float32 angle_increment  # angle between measurements [rad]

float32 time_increment   # time between measurements [s]
float32 scan_time        # time between scans [s]

float32 range_min        # minimum range value [m]
float32 range_max        # maximum range value [m]

float32[] ranges         # range data [m]
float32[] intensities    # intensity data [device-specific units]
""",
    "sensor_msgs/msg/CompressedImage": """\
# A compressed image

std_msgs/Header header # stamp: acquisition time; frame_id: optical frame
string format          # "jpeg", "png", or "<pixfmt>; <codec> compressed <pixfmt>"
uint8[] data           # the compressed image buffer
""",
    "sensor_msgs/msg/Image": """\
# An uncompressed image; (0, 0) is the top-left corner

std_msgs/Header header # stamp: acquisition time; frame_id: optical frame
uint32 height          # number of rows
uint32 width           # number of columns
string encoding        # pixel encoding, e.g. rgb8
uint8 is_bigendian     # is this data big-endian?
uint32 step            # full row length in bytes
uint8[] data           # size is step * rows
""",
}

PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}


def _deps(text, package):
    """The non-primitive field types of a .msg text, as written (`pkg/Type`), or
    `package/Type` for a bare name: what rosbag2's parse_msg_dependencies gives."""
    deps = set()
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split(None, 1)
        if len(parts) < 2:
            continue
        typ, rest = parts
        if "=" in rest and typ in PRIMITIVES:
            continue  # a constant
        typ = typ.split("[", 1)[0].split("<=", 1)[0]
        if typ in PRIMITIVES:
            continue
        deps.add(typ if "/" in typ else f"{package}/{typ}")
    return deps


def _long(name):
    pkg, _, typ = name.rpartition("/")
    pkg = pkg.split("/")[0]
    return f"{pkg}/msg/{typ}"


def full_text(root):
    """The concatenated ros2msg definition of `root` exactly as rosbag2's
    LocalMessageDefinitionSource::get_full_text lays it out: the root .msg text,
    then each dependency not yet written, depth-first, in sorted order of its
    name as written in the field, as "\\n" + 80 '=' + "\\nMSG: pkg/Type\\n" + text."""
    seen = set()

    def rec(name):
        text = MSG[_long(name)]
        out = text
        for dep in sorted(_deps(text, name.split("/")[0])):
            if dep in seen:
                continue
            seen.add(dep)
            out += "\n" + "=" * 80 + "\n" + f"MSG: {dep}\n" + rec(dep)
        return out

    return rec(root)


# ---------------------------------------------------------------------------
# QoS as recorded by rosbag2: one publisher per topic, as in tests/dds/peer.py.
TOPIC_QOS = {
    "/scan": ("best_effort", "volatile", 5),
    "/odom": ("reliable", "volatile", 10),
    "/goal_pose": ("reliable", "transient_local", 1),
    "/camera/image_raw/compressed": ("best_effort", "volatile", 5),
    "/camera/image_raw": ("best_effort", "volatile", 5),
}
INFINITE = (9223372036, 854775807)  # RMW_DURATION_INFINITE, what the rmw reports for DDS defaults
ENUM_INT = {
    "keep_last": 1, "reliable": 1, "best_effort": 2, "transient_local": 1, "volatile": 2, "automatic": 1,
}


def rosbag2_qos_yaml(topic, style):
    """offered_qos_profiles text as rosbag2 writes it into MCAP channel metadata:
    YAML::Dump of a one-element sequence (yaml-cpp layout, no trailing newline).
    style "jazzy": enum names (metadata version 9); "humble": enum ints (Humble, Iron)."""
    rel, dur, depth = TOPIC_QOS[topic]
    hist, live = "keep_last", "automatic"
    if style == "humble":
        hist, rel, dur, live = (ENUM_INT[x] for x in (hist, rel, dur, live))
    s, ns = INFINITE
    return (
        f"- history: {hist}\n"
        f"  depth: {depth}\n"
        f"  reliability: {rel}\n"
        f"  durability: {dur}\n"
        f"  deadline:\n    sec: {s}\n    nsec: {ns}\n"
        f"  lifespan:\n    sec: {s}\n    nsec: {ns}\n"
        f"  liveliness: {live}\n"
        f"  liveliness_lease_duration:\n    sec: {s}\n    nsec: {ns}\n"
        f"  avoid_ros_namespace_conventions: false"
    )


# ---------------------------------------------------------------------------
# The scene. Messages are plain dicts (numpy arrays for array fields), turned
# into each library's own form by the writers below.


def stamp(t_ns):
    t = EPOCH_NS + t_ns
    return {"sec": t // 1_000_000_000, "nanosec": t % 1_000_000_000}


def header(t_ns, frame):
    return {"stamp": stamp(t_ns), "frame_id": frame}


def robot_x(t_ns):
    return SPEED * t_ns / 1e9


def scan_ranges():
    """The corridor seen from y = 0, yaw 0: 1.5/|sin a| where that is within
    range_max, +inf elsewhere (beams along the corridor). Float32."""
    inc = 2.0 * math.pi / BEAMS
    angles = -math.pi + inc * np.arange(BEAMS)
    s = np.abs(np.sin(angles))
    with np.errstate(divide="ignore"):
        dist = np.where(s > 1e-12, HALF_WIDTH / s, np.inf)
    hit = dist <= RANGE_MAX
    ranges = np.where(hit, np.maximum(dist, RANGE_MIN), np.inf).astype(np.float32)
    intensities = np.where(hit, 100.0, 0.0).astype(np.float32)
    return ranges, intensities


RANGES, INTENSITIES = scan_ranges()


def scan_msg(t_ns):
    inc = 2.0 * math.pi / BEAMS
    scan_time = SCAN_PERIOD_NS / 1e9
    return {
        "header": header(t_ns, "laser"),
        "angle_min": -math.pi,
        "angle_max": -math.pi + inc * (BEAMS - 1),
        "angle_increment": inc,
        "time_increment": scan_time / BEAMS,
        "scan_time": scan_time,
        "range_min": RANGE_MIN,
        "range_max": RANGE_MAX,
        "ranges": RANGES,
        "intensities": INTENSITIES,
    }


def covariance():
    c = np.zeros(36, dtype=np.float64)
    for i, var in enumerate(COV_DIAG):
        c[i * 7] = var
    return c


def pose(x, y):
    return {"position": {"x": x, "y": y, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def odom_msg(t_ns):
    return {
        "header": header(t_ns, "odom"),
        "child_frame_id": "base_link",
        "pose": {"pose": pose(robot_x(t_ns), 0.0), "covariance": covariance()},
        "twist": {
            "twist": {"linear": {"x": SPEED, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
            "covariance": covariance(),
        },
    }


def goal_msg(t_ns):
    return {"header": header(t_ns, "odom"), "pose": pose(*GOAL)}


def corridor_image(x):
    """A corridor seen from the robot (sky, two walls, a striped floor whose
    stripes move with the robot's x), uint8 HxWx3 RGB."""
    w, h = IMAGE_W, IMAGE_H
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:, :] = (180, 200, 230)
    yy, xx = np.mgrid[0:h, 0:w]
    horizon = h // 2
    cx = w / 2
    spread = np.abs(xx - cx) / cx
    rows = np.abs(yy - horizon) / horizon
    wall = spread > (1.0 - rows) * 0.35 + 0.15
    img[wall & (xx < cx)] = (150, 90, 60)
    img[wall & (xx >= cx)] = (120, 70, 50)
    floor = (yy >= horizon) & ~wall
    img[floor] = (128, 128, 128)
    phase = int(round(x * 40.0))  # 40 px of stripe per metre
    img[floor & (((yy + phase) // 16) % 2 == 0)] = (110, 110, 110)
    return img


def jpeg_bytes(img):
    buf = io.BytesIO()
    PILImage.fromarray(img, "RGB").save(buf, format="JPEG", quality=JPEG_QUALITY)
    return buf.getvalue()


def compressed_msg(t_ns):
    data = np.frombuffer(jpeg_bytes(corridor_image(robot_x(t_ns))), dtype=np.uint8)
    return {"header": header(t_ns, "camera"), "format": "jpeg", "data": data}


def image_msg(t_ns):
    img = corridor_image(robot_x(t_ns))
    return {
        "header": header(t_ns, "camera"),
        "height": IMAGE_H,
        "width": IMAGE_W,
        "encoding": "rgb8",
        "is_bigendian": 0,
        "step": IMAGE_W * 3,
        "data": img.reshape(-1),
    }


TOPICS = [  # (topic, type, period_ns or None for once, first_ns, maker); the order breaks log-time ties
    ("/odom", "nav_msgs/msg/Odometry", ODOM_PERIOD_NS, 0, odom_msg),
    ("/scan", "sensor_msgs/msg/LaserScan", SCAN_PERIOD_NS, 0, scan_msg),
    ("/goal_pose", "geometry_msgs/msg/PoseStamped", None, GOAL_AT_NS, goal_msg),
    ("/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage", IMAGE_PERIOD_NS, 0, compressed_msg),
    ("/camera/image_raw", "sensor_msgs/msg/Image", IMAGE_PERIOD_NS, 0, image_msg),
]


def topics_for(bag, args):
    out = []
    for topic, typ, period, first, maker in TOPICS:
        if args.no_odom and topic == "/odom":
            continue
        if args.no_camera and topic.startswith("/camera/"):
            continue
        if bag == "mcap_ros2" and topic == "/camera/image_raw":
            continue
        out.append((topic, typ, period, first, maker))
    return out


def schedule(topics):
    """(t_ns, rank, topic, type, maker) in log-time order."""
    events = []
    for rank, (topic, typ, period, first, maker) in enumerate(topics):
        times = [first] if period is None else range(first, DURATION_NS, period)
        events.extend((t, rank, topic, typ, maker) for t in times)
    events.sort(key=lambda e: (e[0], e[1]))
    return events


class Tally:
    def __init__(self):
        self.topics = {}

    def add(self, topic, typ, log_time):
        d = self.topics.setdefault(topic, {"type": typ, "count": 0, "first_log_time": log_time, "last_log_time": log_time})
        d["count"] += 1
        d["first_log_time"] = min(d["first_log_time"], log_time)
        d["last_log_time"] = max(d["last_log_time"], log_time)


class Pacer:
    """--pace: flush the file and sleep after every message, report progress on stderr
    (a test can SIGKILL the writer midway and get a file cut short)."""

    def __init__(self, fileobj, pace):
        self.f, self.pace, self.n = fileobj, pace, 0

    def __call__(self, log_time):
        self.n += 1
        if self.pace is None:
            return
        self.f.flush()
        print(f"progress {self.n} {log_time}", file=sys.stderr, flush=True)
        time.sleep(self.pace)


# ---------------------------------------------------------------------------
# Writer a: rosbags.


def rosbags_store(name):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY if name == "empty" else Stores.ROS2_JAZZY)
    for typ in [t for _, t, *_ in TOPICS]:
        if typ not in store.fielddefs:
            # Unknown to the store (all of ours are in ROS2_JAZZY; "empty" exercises this path):
            # register the type and its dependencies from the concatenated .msg text.
            store.register(get_types_from_msg(full_text(typ), typ))
    return store


def to_rosbags(store, typ, value):
    """A dict -> the typestore's message class, recursively (arrays as numpy arrays)."""
    from rosbags.interfaces import Nodetype

    cls = store.types[typ]
    _, fields = store.fielddefs[typ]
    kwargs = {}
    for name, (node, desc) in fields:
        v = value[name]
        if node == Nodetype.NAME:
            kwargs[name] = to_rosbags(store, desc, v)
        elif node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (inode, idesc), _size = desc
            if inode == Nodetype.BASE and idesc[0] != "string":
                kwargs[name] = np.asarray(v, dtype=np.dtype({"byte": "uint8", "char": "uint8"}.get(idesc[0], idesc[0])))
            elif inode == Nodetype.NAME:
                kwargs[name] = [to_rosbags(store, idesc, x) for x in v]
            else:
                kwargs[name] = list(v)
        else:
            kwargs[name] = v
    return cls(**kwargs)


def write_rosbags(path, args, tally):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = rosbags_store(args.rosbags_store)
    topics = topics_for("rosbags", args)
    inf = QosTime(*INFINITE)
    with Writer(path, version=args.rosbags_version, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for topic, typ, *_ in topics:
            rel, dur, depth = TOPIC_QOS[topic]
            qos = Qos(
                QosHistory.KEEP_LAST, depth, QosReliability[rel.upper()], QosDurability[dur.upper()],
                inf, inf, QosLiveliness.AUTOMATIC, inf, False,
            )
            conns[topic] = writer.add_connection(topic, typ, typestore=store, offered_qos_profiles=[qos])
        pacer = Pacer(writer.storage.bio, args.pace)
        for t, _, topic, typ, maker in schedule(topics):
            data = store.serialize_cdr(to_rosbags(store, typ, maker(t)), typ)
            writer.write(conns[topic], EPOCH_NS + t, data)
            tally.add(topic, typ, EPOCH_NS + t)
            pacer(EPOCH_NS + t)


# ---------------------------------------------------------------------------
# Writer b: mcap-ros2-support.


def to_plain(value):
    """numpy arrays -> what mcap_ros2's encoder takes: bytes for uint8[], lists otherwise."""
    if isinstance(value, dict):
        return {k: to_plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tobytes() if value.dtype == np.uint8 else value.tolist()
    return value


def write_mcap_ros2(path, args, tally):
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    topics = topics_for("mcap_ros2", args)
    with open(path, "xb") as f:
        writer = Writer(f, chunk_size=args.chunk_size, compression=CompressionType[args.compression.upper()])
        schemas = {}
        for topic, typ, *_ in topics:
            if typ not in schemas:
                schemas[typ] = writer.register_msgdef(typ, full_text(typ))
            if args.mcap_ros2_qos != "none":
                # mcap_ros2's Writer registers channels without metadata on first use; register
                # them up front with rosbag2's metadata (as rosbag2 does on topic creation).
                cid = writer._writer.register_channel(
                    topic=topic,
                    message_encoding="cdr",
                    schema_id=schemas[typ].id,
                    metadata={"offered_qos_profiles": rosbag2_qos_yaml(topic, args.mcap_ros2_qos)},
                )
                writer._channel_ids[topic] = cid
        pacer = Pacer(f, args.pace)
        for t, _, topic, typ, maker in schedule(topics):
            lt = EPOCH_NS + t
            # rosbag2: sequence 0; publish_time = log time (Humble/Iron; Jazzy: the source timestamp).
            writer.write_message(topic, schemas[typ], to_plain(maker(t)), log_time=lt, publish_time=lt, sequence=0)
            tally.add(topic, typ, lt)
            pacer(lt)
        writer.finish()


def lib_version(name):
    from importlib.metadata import version

    return version(name)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("--no-odom", action="store_true", help="leave /odom out")
    ap.add_argument("--no-camera", action="store_true", help="leave both camera topics out")
    ap.add_argument("--only", choices=("rosbags", "mcap_ros2"), help="write just this bag")
    ap.add_argument("--force", action="store_true", help="replace OUT_DIR/rosbags and OUT_DIR/mcap_ros2.mcap if present")
    ap.add_argument("--rosbags-version", type=int, choices=(8, 9), default=9,
                    help="rosbag2 metadata version of the rosbags bag (9: QoS enums as names, 8: as ints)")
    ap.add_argument("--rosbags-store", choices=("ros2_jazzy", "empty"), default="ros2_jazzy",
                    help="rosbags typestore; empty: every type registered from this script's .msg text")
    ap.add_argument("--mcap-ros2-qos", choices=("jazzy", "humble", "none"), default="jazzy",
                    help="offered_qos_profiles channel metadata of the mcap_ros2 bag, in rosbag2's layout "
                         "(jazzy: enum names, humble: enum ints, none: no channel metadata, as mcap_ros2 alone writes)")
    ap.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                    help="chunk compression of the mcap_ros2 bag (mcap_ros2 default: zstd)")
    ap.add_argument("--chunk-size", type=int, default=1024 * 1024, help="chunk size of the mcap_ros2 bag, bytes")
    ap.add_argument("--pace", type=float, default=None, metavar="S",
                    help="after each message: flush, print 'progress N LOG_TIME' on stderr, sleep S seconds")
    args = ap.parse_args(argv)

    os.makedirs(args.out_dir, exist_ok=True)
    out = {
        "epoch_ns": EPOCH_NS,
        "duration_ns": DURATION_NS,
        "no_odom": args.no_odom,
        "no_camera": args.no_camera,
        "bags": {},
    }
    todo = [args.only] if args.only else ["rosbags", "mcap_ros2"]
    for bag in todo:
        target = os.path.join(args.out_dir, "rosbags" if bag == "rosbags" else "mcap_ros2.mcap")
        if os.path.lexists(target):
            if not args.force:
                print(f"make_bags.py: {target} exists (use --force)", file=sys.stderr)
                return 2
            shutil.rmtree(target) if os.path.isdir(target) else os.remove(target)
        tally = Tally()
        if bag == "rosbags":
            write_rosbags(target, args, tally)
            entry = {
                "path": os.path.abspath(target),
                "mcap": os.path.abspath(os.path.join(target, "rosbags.mcap")),
                "metadata_yaml": os.path.abspath(os.path.join(target, "metadata.yaml")),
                "writer": f"rosbags {lib_version('rosbags')}",
                "metadata_version": args.rosbags_version,
            }
        else:
            write_mcap_ros2(target, args, tally)
            entry = {
                "path": os.path.abspath(target),
                "mcap": os.path.abspath(target),
                "writer": f"mcap-ros2-support {lib_version('mcap-ros2-support')}",
                "qos_metadata": args.mcap_ros2_qos,
                "compression": args.compression,
            }
        entry["message_count"] = sum(d["count"] for d in tally.topics.values())
        entry["topics"] = tally.topics
        out["bags"][bag] = entry
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
