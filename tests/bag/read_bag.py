#!/usr/bin/env python3
"""Reads an MCAP file with the Python `mcap` reader and decodes every message with
mcap-ros2-support's decoder; prints what it found as JSON.

    read_bag.py FILE.mcap                 the report (below)
    read_bag.py FILE.mcap --dump TOPIC N  the first N messages of TOPIC, decoded

A complete file (footer, summary) is read through its index with
mcap.reader.make_reader(...).iter_messages() in log-time order ("mode": "indexed").
A file without a summary, or cut short (a writer killed with SIGKILL: no summary,
no footer, maybe half a record at the end), is read linearly, record by record,
with mcap's StreamReader until the footer or the first error ("mode": "linear");
"truncated": true when that first error came before the footer. A short read
counts as an error, so a half-written last record is never taken for a message.

Report: profile and library (MCAP header); per channel: id, topic, schema name and
encoding, message encoding, the channel metadata (offered_qos_profiles text as
stored), message count, first and last log time (ns), messages that failed to
decode (and the first error text), messages whose publish_time differs from the
log time, messages with a non-zero sequence, messages whose header.stamp differs
from the log time; totals; the metadata records; the summary statistics if any.

JSON has no inf/nan: non-finite floats are written as the strings "inf", "-inf",
"nan". Byte arrays (uint8[]/byte[]) are written as {"bytes": LENGTH}.

Exit code: 0 read (even if truncated) and every message decoded; 1 some message
did not decode; 2 not an MCAP file / usage.
"""

import argparse
import json
import math
import os
import sys

sys.dont_write_bytecode = True

from mcap.exceptions import EndOfFile, McapError  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap.records import Channel, Footer, Header, Message, Metadata, Schema, Statistics  # noqa: E402
from mcap.stream_reader import StreamReader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

MAGIC = b"\x89MCAP0\r\n"


class StrictStream:
    """A read-only file wrapper whose short reads raise (mcap's ReadDataStream only
    raises on an empty read), keeping count of the bytes consumed."""

    def __init__(self, f):
        self.f = f
        self.pos = 0

    def read(self, n=-1):
        data = self.f.read(n)
        if n is not None and n >= 0 and len(data) < n:
            raise EndOfFile(
                f"file ends inside a record: wanted {n} bytes at offset {self.pos}, {len(data)} left"
            )
        self.pos += len(data)
        return data


def jsonable(v):
    """A decoded message (mcap_ros2 classes are SimpleNamespace subclasses with
    __slots__ in IDL field order) -> JSON-able values."""
    if isinstance(v, (bytes, bytearray, memoryview)):
        return {"bytes": len(v)}
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    slots = getattr(type(v), "__slots__", None)
    if slots is not None and not isinstance(v, (str, int, bool)):
        return {k: jsonable(getattr(v, k, None)) for k in slots}
    if hasattr(v, "__dict__"):
        return {k: jsonable(x) for k, x in vars(v).items()}
    return v


def header_stamp_ns(decoded):
    h = getattr(decoded, "header", None)
    st = getattr(h, "stamp", None)
    if st is None or not hasattr(st, "sec") or not hasattr(st, "nanosec"):
        return None
    return st.sec * 1_000_000_000 + st.nanosec


class Report:
    def __init__(self, path):
        self.path = path
        self.factory = DecoderFactory()
        self.decoders = {}  # channel id -> decoder or Exception
        self.channels = {}  # id -> dict
        self.schemas = {}
        self.messages_read = 0
        self.first_log_time = None
        self.last_log_time = None
        self.decode_failures = 0
        self.metadata = []

    def add_channel(self, channel, schema):
        if channel.id in self.channels:
            return
        self.channels[channel.id] = {
            "id": channel.id,
            "topic": channel.topic,
            "schema_name": schema.name if schema else None,
            "schema_encoding": schema.encoding if schema else None,
            "message_encoding": channel.message_encoding,
            "metadata": dict(channel.metadata),
            "count": 0,
            "first_log_time": None,
            "last_log_time": None,
            "decode_failures": 0,
            "first_decode_error": None,
            "publish_time_ne_log_time": 0,
            "nonzero_sequence": 0,
            "header_stamp_ne_log_time": 0,
        }

    def decoder(self, channel, schema):
        d = self.decoders.get(channel.id)
        if d is None:
            try:
                d = self.factory.decoder_for(channel.message_encoding, schema)
                if d is None:
                    d = McapError(
                        f"no decoder for message encoding {channel.message_encoding!r}, "
                        f"schema encoding {schema.encoding if schema else None!r}"
                    )
            except Exception as e:  # schema text that does not parse
                d = e
            self.decoders[channel.id] = d
        return d

    def decode(self, channel, schema, message):
        """(decoded, None) or (None, error text)."""
        if channel.message_encoding == "json":
            # convoi's decisions: JSON, not a ROS message.
            try:
                return json.loads(message.data), None
            except Exception as e:
                return None, f"{type(e).__name__}: {e}"
        d = self.decoder(channel, schema)
        if isinstance(d, Exception):
            return None, f"{type(d).__name__}: {d}"
        try:
            return d(message.data), None
        except Exception as e:
            return None, f"{type(e).__name__}: {e}"

    def add_message(self, channel, schema, message):
        self.add_channel(channel, schema)
        c = self.channels[channel.id]
        lt = message.log_time
        c["count"] += 1
        c["first_log_time"] = lt if c["first_log_time"] is None else min(c["first_log_time"], lt)
        c["last_log_time"] = lt if c["last_log_time"] is None else max(c["last_log_time"], lt)
        if message.publish_time != lt:
            c["publish_time_ne_log_time"] += 1
        if message.sequence != 0:
            c["nonzero_sequence"] += 1
        self.messages_read += 1
        self.first_log_time = lt if self.first_log_time is None else min(self.first_log_time, lt)
        self.last_log_time = lt if self.last_log_time is None else max(self.last_log_time, lt)
        decoded, err = self.decode(channel, schema, message)
        if err is not None:
            c["decode_failures"] += 1
            self.decode_failures += 1
            if c["first_decode_error"] is None:
                c["first_decode_error"] = err
        else:
            st = header_stamp_ns(decoded)
            if st is not None and st != lt:
                c["header_stamp_ne_log_time"] += 1
        return decoded, err


def open_checked(path):
    size = os.path.getsize(path)
    f = open(path, "rb")
    head = f.read(len(MAGIC))
    if head != MAGIC:
        f.close()
        raise McapError(f"not an MCAP file (magic {head!r})")
    f.seek(max(0, size - len(MAGIC)))
    complete_tail = size >= 2 * len(MAGIC) and f.read() == MAGIC
    f.seek(0)
    return f, size, complete_tail


def iterate(path, want_topic=None):
    """Yields ("info", dict) first, then (channel, schema, message) in order, and
    finally ("end", dict). Chooses indexed or linear reading."""
    f, size, complete_tail = open_checked(path)
    with f:
        info = {"file": os.path.abspath(path), "size": size}
        summary = None
        summary_error = None
        if complete_tail:
            reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
            hdr = reader.get_header()
            try:
                summary = reader.get_summary()
            except Exception as e:
                summary_error = f"{type(e).__name__}: {e}"
        if summary is not None and summary.chunk_indexes:
            info.update(mode="indexed", profile=hdr.profile, library=hdr.library, summary=True)
            stats = summary.statistics
            if stats is not None:
                info["statistics"] = {
                    "message_count": stats.message_count,
                    "schema_count": stats.schema_count,
                    "channel_count": stats.channel_count,
                    "chunk_count": stats.chunk_count,
                    "metadata_count": stats.metadata_count,
                    "message_start_time": stats.message_start_time,
                    "message_end_time": stats.message_end_time,
                    "channel_message_counts": {str(k): v for k, v in sorted(stats.channel_message_counts.items())},
                }
            yield "info", info
            for cid, ch in sorted(summary.channels.items()):
                yield "channel", (ch, summary.schemas.get(ch.schema_id))
            error = None
            try:
                for schema, channel, message in reader.iter_messages(topics=want_topic, log_time_order=True):
                    yield channel, schema, message
            except Exception as e:
                error = f"{type(e).__name__}: {e}"
            metadata = []
            try:
                metadata = [{"name": m.name, "metadata": dict(m.metadata)} for m in reader.iter_metadata()]
            except Exception as e:
                error = error or f"{type(e).__name__}: {e}"
            yield "end", {"truncated": False, "footer": True, "error": error, "metadata": metadata}
            return

        # Linear: record by record until the footer or the first error.
        f.seek(0)
        strict = StrictStream(f)
        info.update(mode="linear", summary=False)
        if summary_error:
            info["summary_error"] = summary_error
        schemas = {}
        channels = {}
        metadata = []
        footer = False
        error = None
        header_seen = False
        try:
            for rec in StreamReader(strict, validate_crcs=True).records:
                if isinstance(rec, Header):
                    info.update(profile=rec.profile, library=rec.library)
                    header_seen = True
                    yield "info", info
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                    yield "channel", (rec, schemas.get(rec.schema_id))
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        raise McapError(f"message on unknown channel {rec.channel_id}")
                    if want_topic is None or ch.topic in want_topic:
                        yield ch, schemas.get(ch.schema_id), rec
                elif isinstance(rec, Metadata):
                    metadata.append({"name": rec.name, "metadata": dict(rec.metadata)})
                elif isinstance(rec, Statistics):
                    pass
                elif isinstance(rec, Footer):
                    footer = True
        except Exception as e:
            error = f"{type(e).__name__}: {e}"
        if not header_seen:
            info.update(profile=None, library=None)
            yield "info", info
        yield "end", {
            "truncated": not footer,
            "footer": footer,
            "error": error,
            "error_offset": strict.pos if error else None,
            "metadata": metadata,
        }


def report(path):
    r = Report(path)
    out = {}
    for item in iterate(path):
        if item[0] == "info":
            out.update(item[1])
        elif item[0] == "channel":
            r.add_channel(*item[1])
        elif item[0] == "end":
            end = item[1]
        else:
            channel, schema, message = item
            r.add_message(channel, schema, message)
    out["truncated"] = end["truncated"]
    out["footer"] = end["footer"]
    out["error"] = end["error"]
    if "error_offset" in end:
        out["error_offset"] = end["error_offset"]
    out["messages_read"] = r.messages_read
    out["first_log_time"] = r.first_log_time
    out["last_log_time"] = r.last_log_time
    out["decode_failures"] = r.decode_failures
    out["metadata_records"] = end["metadata"]
    out["channels"] = [r.channels[k] for k in sorted(r.channels)]
    return out, (1 if r.decode_failures else 0)


def dump(path, topic, n):
    r = Report(path)
    msgs = []
    for item in iterate(path, want_topic=[topic]):
        if item[0] in ("info", "channel", "end"):
            continue
        if len(msgs) >= n:
            break
        channel, schema, message = item
        decoded, err = r.add_message(channel, schema, message)
        entry = {"log_time": message.log_time, "publish_time": message.publish_time, "sequence": message.sequence}
        if err is None:
            entry["message"] = jsonable(decoded)
        else:
            entry["error"] = err
        msgs.append(entry)
    ch = next(iter(r.channels.values()), None)
    out = {"topic": topic, "schema_name": ch["schema_name"] if ch else None, "count": len(msgs), "messages": msgs}
    return out, (1 if r.decode_failures else 0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file")
    ap.add_argument("--dump", nargs=2, metavar=("TOPIC", "N"), help="print the first N decoded messages of TOPIC")
    args = ap.parse_args(argv)
    try:
        if args.dump:
            out, rc = dump(args.file, args.dump[0], int(args.dump[1]))
        else:
            out, rc = report(args.file)
    except (OSError, McapError, ValueError) as e:
        print(f"read_bag.py: {args.file}: {e}", file=sys.stderr)
        return 2
    json.dump(out, sys.stdout, indent=2, allow_nan=False)
    print()
    return rc


if __name__ == "__main__":
    sys.exit(main())
