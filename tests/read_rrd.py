#!/usr/bin/env python3
"""Read a Rerun recording (.rrd) back with Rerun's own reader and summarise it as JSON.

Usage: python3 tests/read_rrd.py FILE.rrd

Prints one JSON object: {"rerun_version": ..., "recordings": N, "timelines": [...],
"entities": {path: {"rows": temporal rows, "static_rows": static rows,
"components": [component column names], "t_min": s, "t_max": s}}}, where rows are summed
over every chunk of the entity. Used by tests/recording.rs (needs rerun-sdk 0.36.3,
see .ci/requirements.txt).
"""

import json
import sys

import pyarrow as pa
import rerun as rr
from rerun.experimental import RrdReader


def summarise(path: str) -> dict:
    reader = RrdReader(path)
    entities: dict = {}
    timelines: set = set()
    for chunk in reader.stream():
        e = entities.setdefault(
            chunk.entity_path,
            {"rows": 0, "static_rows": 0, "components": set(), "t_min": None, "t_max": None},
        )
        n = chunk.num_rows
        if chunk.is_static:
            e["static_rows"] += n
        else:
            e["rows"] += n
        batch = chunk.to_record_batch()
        for field in batch.schema:
            md = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
            kind = md.get("rerun:kind") or md.get("rerun.kind") or ""
            if kind == "index" or field.name == "sim_time":
                timelines.add(field.name)
                if field.name == "sim_time" and n > 0:
                    col = batch.column(field.name).cast(pa.int64())
                    lo = pa.compute.min(col).as_py() / 1e9
                    hi = pa.compute.max(col).as_py() / 1e9
                    e["t_min"] = lo if e["t_min"] is None else min(e["t_min"], lo)
                    e["t_max"] = hi if e["t_max"] is None else max(e["t_max"], hi)
            elif kind == "component" or ":" in field.name:
                e["components"].add(field.name)
    for e in entities.values():
        e["components"] = sorted(e["components"])
    return {
        "rerun_version": rr.__version__,
        "recordings": len(reader.recordings()),
        "timelines": sorted(timelines),
        "entities": entities,
    }


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    json.dump(summarise(sys.argv[1]), sys.stdout, indent=1, sort_keys=True)
    print()
