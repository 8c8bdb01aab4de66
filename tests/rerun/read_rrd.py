"""Read a craneplan .rrd with the official Python rerun-sdk (the same 0.36 family that
wrote it) and print what the file holds as JSON: per recording (a file may hold several,
e.g. one per test problem of `craneplan eval --rerun`) its id, name and, per entity path,
the rows per timeline, the component names and their values; and the blueprint stores
with their entity paths.

Used by tests/record.rs: an independent reader of our recordings.
"""

import json
import sys

import pyarrow as pa
import rerun as rr
from rerun.experimental import RrdReader


def plain(value):
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def entities(reader, store):
    out = {}
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch() if hasattr(chunk, "to_record_batch") else chunk.to_arrow()
        table = pa.Table.from_batches([batch]) if isinstance(batch, pa.RecordBatch) else batch
        entity = str(chunk.entity_path)
        e = out.setdefault(entity, {"static_rows": 0, "time": [], "components": {}})
        columns = table.column_names
        if "time" in columns:
            e["time"] += table.column("time").cast(pa.int64()).to_pylist()
        else:
            e["static_rows"] += table.num_rows
        for name in columns:
            if ":" not in name:
                continue  # row ids and timelines
            e["components"].setdefault(name, []).extend(plain(table.column(name).to_pylist()))
    return out


def main(path):
    reader = RrdReader(path)
    recordings = []
    for store in reader.recordings():
        ents = entities(reader, store)
        name = None
        props = ents.get("/__properties", {}).get("components", {})
        for key, values in props.items():
            if key.endswith(":name") and values:
                name = values[0][0] if isinstance(values[0], list) else values[0]
        recordings.append({
            "application_id": store.application_id,
            "recording_id": store.recording_id,
            "name": name,
            "entities": ents,
        })
    blueprints = [entities(reader, b) for b in reader.blueprints()]
    out = {
        "sdk_version": rr.__version__,
        "recordings": recordings,
        # The first recording's entities (most files hold one).
        "entities": recordings[0]["entities"] if recordings else {},
        "blueprints": blueprints,
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
