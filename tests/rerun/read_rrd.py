"""Read a craneplan .rrd with the official Python rerun-sdk (the same 0.36 family that
wrote it) and print, per entity path, what the file holds: rows per timeline, component
names, and the values of a few components (scalars, translations, text), as JSON.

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


def main(path):
    out = {"sdk_version": rr.__version__, "entities": {}}
    for chunk in RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch() if hasattr(chunk, "to_record_batch") else chunk.to_arrow()
        table = pa.Table.from_batches([batch]) if isinstance(batch, pa.RecordBatch) else batch
        entity = str(chunk.entity_path)
        e = out["entities"].setdefault(entity, {"static_rows": 0, "time": [], "components": {}})
        columns = table.column_names
        if "time" in columns:
            e["time"] += [t.value if hasattr(t, "value") else t for t in table.column("time").cast(pa.int64()).to_pylist()]
        else:
            e["static_rows"] += table.num_rows
        for name in columns:
            if ":" not in name:
                continue  # row ids and timelines
            values = table.column(name).to_pylist()
            e["components"].setdefault(name, []).extend(plain(values))
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
