"""Reads a fleet recording with the official `mcap` package and checks it (issue 11).

    python tests/python/check_mcap.py FILE.mcap [--truncated]

Checks: the file is indexed (a summary with chunk indexes, statistics), chunks are
compressed; every channel has a schema or is a fleet-raw channel; every JSON message
validates against its channel's JSON Schema; the Foxglove channels use Foxglove's schema
names. Prints one JSON object: channels with their schema, encoding and message count, and
the fleet's messages in order (topic and payload as hex) for the replay comparison.
With --truncated the file is a killed recorder's: it is read without its summary, as far as
its complete chunks go, and must hold messages.
"""

import argparse
import json
import sys

import jsonschema
from mcap.reader import NonSeekingReader, make_reader

FOXGLOVE = {
    "/foxglove/world": "foxglove.SceneUpdate",
    "/foxglove/robots": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransform",
    "/foxglove/log": "foxglove.Log",
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--truncated", action="store_true")
    args = ap.parse_args()
    problems = []
    channels = {}
    fleet = []
    validators = {}

    def take(schema, channel, message):
        entry = channels.setdefault(
            channel.topic,
            {
                "schema": schema.name if schema else None,
                "schema_encoding": schema.encoding if schema else None,
                "encoding": channel.message_encoding,
                "messages": 0,
            },
        )
        entry["messages"] += 1
        if channel.message_encoding == "json":
            if schema is None or schema.encoding != "jsonschema":
                problems.append(f"{channel.topic}: JSON without a JSON Schema")
                return
            validator = validators.get(schema.id)
            if validator is None:
                validator = jsonschema.Draft202012Validator(json.loads(schema.data))
                validators[schema.id] = validator
            try:
                validator.validate(json.loads(message.data))
            except jsonschema.ValidationError as e:
                if len(problems) < 20:
                    problems.append(f"{channel.topic} ({schema.name}): {e.message} at {list(e.absolute_path)}")
        elif channel.message_encoding == "fleet-postcard":
            if schema is None or not schema.name.startswith("fleet."):
                problems.append(f"{channel.topic}: postcard without a fleet schema")
        if channel.topic.startswith("fleet/") and channel.metadata.get("zenoh") == "put":
            fleet.append([channel.topic, message.data.hex()])

    with open(args.file, "rb") as f:
        if args.truncated:
            try:
                for schema, channel, message in NonSeekingReader(f, validate_crcs=True).iter_messages(
                    log_time_order=False
                ):
                    take(schema, channel, message)
            except Exception as e:  # noqa: BLE001 - a killed recorder's file ends mid-record
                print(f"stopped at the file's cut end: {type(e).__name__}: {e}", file=sys.stderr)
            summary = None
        else:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                problems.append("no summary section: the file is not indexed")
            else:
                if not summary.chunk_indexes:
                    problems.append("no chunk indexes")
                compressions = {c.compression for c in summary.chunk_indexes}
                if compressions - {"lz4", "zstd"}:
                    problems.append(f"uncompressed chunks: {compressions}")
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                take(schema, channel, message)
            if summary is not None and summary.statistics is not None:
                counted = sum(c["messages"] for c in channels.values())
                if summary.statistics.message_count != counted:
                    problems.append(f"statistics say {summary.statistics.message_count} messages, read {counted}")

    for topic, name in FOXGLOVE.items():
        if topic in channels and channels[topic]["schema"] != name:
            problems.append(f"{topic} has schema {channels[topic]['schema']}, not {name}")
    for topic, c in channels.items():
        if topic.startswith("/foxglove/path/") and c["schema"] != "foxglove.PosesInFrame":
            problems.append(f"{topic} has schema {c['schema']}")
    if not channels:
        problems.append("no messages")
    print(json.dumps({
        "channels": channels,
        "fleet": fleet,
        "chunks": len(summary.chunk_indexes) if summary else None,
        "problems": problems,
    }))
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
