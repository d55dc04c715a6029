"""Read an .rrd written by vibrobox-view with rerun-sdk 0.36.3 (rerun.experimental.RrdReader)
and print, as JSON, what the Rust test checks: the stores, the entity paths, every frame of
/world/box/disks (time, number of points, positions as float32, colours), and the rows of the
other temporal entities (with their `time_ms` time column), and the blueprint's views (name,
origin, visible time ranges per timeline, fixed y range). A temporal chunk must be on
`sim_time`, and on no `cycle` timeline (the viewer has none). Usage: check_rrd.py FILE.rrd"""

import json
import sys

import rerun
from rerun.experimental import RrdReader


def main(path):
    reader = RrdReader(path)
    recordings = reader.recordings()
    blueprints = reader.blueprints()
    chunks = reader.stream().to_chunks()
    entities = set()
    static = set()
    static_data = {}  # entity -> {component: value}
    rows = {}  # entity -> list of (time_ns, {component: value}, time_ms)
    for chunk in chunks:
        entity = chunk.entity_path
        entities.add(entity)
        if chunk.is_static:
            static.add(entity)
            batch = chunk.to_record_batch()
            for i, f in enumerate(batch.schema):
                if ":" in f.name:
                    vals = batch.column(i).to_pylist()
                    if vals:
                        static_data.setdefault(entity, {})[f.name] = vals[-1]
            continue
        batch = chunk.to_record_batch()
        cols = {f.name: batch.column(i) for i, f in enumerate(batch.schema)}
        if "sim_time" not in cols or "cycle" in cols:
            raise SystemExit(f"{entity}: a temporal chunk not on sim_time, or on cycle: {list(cols)}")
        times = cols["sim_time"].cast("int64").to_pylist()  # nanoseconds
        millis = cols["time_ms"].to_pylist() if "time_ms" in cols else [None] * len(times)
        data = {name: col.to_pylist() for name, col in cols.items()
                if ":" in name}
        for k, t in enumerate(times):
            rows.setdefault(entity, []).append(
                (t, {n: v[k] for n, v in data.items()}, millis[k]))
    out = {
        "rerun_version": rerun.__version__,
        "recordings": [str(r.application_id) for r in recordings],
        "blueprints": len(blueprints),
        "entities": sorted(entities),
        "static": sorted(static),
        "static_data": static_data,
        "recording_ids": [str(r.recording_id) for r in recordings],
        "temporal": {},
    }
    for entity, rs in rows.items():
        rs.sort(key=lambda r: r[0])
        e = {"times_ns": [r[0] for r in rs], "time_ms": [r[2] for r in rs]}
        comps = sorted({n for r in rs for n in r[1]})
        for n in comps:
            vals = [r[1].get(n) for r in rs]
            if n.endswith(":positions"):
                e["counts"] = [len(v) if v is not None else None for v in vals]
                e["x"] = [[p[0] for p in v] for v in vals]
                e["y"] = [[p[1] for p in v] for v in vals]
            elif n.endswith(":colors"):
                e["colors"] = vals
            elif n.endswith(":scalars"):
                e["scalars"] = [v[0] if v else None for v in vals]
            elif n.endswith(":strips"):
                e["strips"] = vals
            else:
                e[n] = vals
        out["temporal"][entity] = e
    out["views"] = blueprint_views(reader, blueprints)
    json.dump(out, sys.stdout)


def blueprint_views(reader, blueprints):
    """The blueprint's views by display name: origin, class, and their properties."""
    if not blueprints:
        return {}
    props = {}  # view entity path -> {field: value}
    for chunk in reader.stream(store=blueprints[0]).to_chunks():
        batch = chunk.to_record_batch()
        for i, f in enumerate(batch.schema):
            if ":" not in f.name:
                continue
            vals = batch.column(i).to_pylist()
            if vals:
                props.setdefault(chunk.entity_path, {})[f.name] = vals[-1]
    views = {}
    for path, p in props.items():
        name = p.get("ViewBlueprint:display_name")
        if name is None:
            continue
        ranges = props.get(path + "/VisibleTimeRanges", {}).get("VisibleTimeRanges:ranges")
        y = props.get(path + "/ScalarAxis", {}).get("ScalarAxis:range")
        legend = props.get(path + "/PlotLegend", {}).get("PlotLegend:corner")
        views[name[0] if isinstance(name, list) else name] = {
            "class": p.get("ViewBlueprint:class_identifier"),
            "origin": p.get("ViewBlueprint:space_origin"),
            "ranges": {r["timeline"]: r["range"] for r in (ranges or [])},
            "y_range": y,
            "legend": legend,
        }
    return views


if __name__ == "__main__":
    main(sys.argv[1])
