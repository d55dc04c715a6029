"""Read an .rrd written by vibrobox-view with rerun-sdk 0.36.3 (rerun.experimental.RrdReader)
and print, as JSON, what the Rust test checks: the stores, the entity paths, every frame of
/world/box/disks (time, number of points, positions as float32, colours), and the rows of the
other temporal entities. Usage: check_rrd.py FILE.rrd"""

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
    rows = {}  # entity -> list of (time_ns, cycle, {component: value})
    for chunk in chunks:
        entity = chunk.entity_path
        entities.add(entity)
        if chunk.is_static:
            static.add(entity)
            continue
        batch = chunk.to_record_batch()
        cols = {f.name: batch.column(i) for i, f in enumerate(batch.schema)}
        if "sim_time" not in cols:
            raise SystemExit(f"{entity}: temporal chunk without sim_time: {list(cols)}")
        times = cols["sim_time"].cast("int64").to_pylist()  # nanoseconds
        cycles = cols["cycle"].to_pylist() if "cycle" in cols else [None] * len(times)
        data = {name: col.to_pylist() for name, col in cols.items()
                if ":" in name}
        for k, t in enumerate(times):
            rows.setdefault(entity, []).append((t, cycles[k], {n: v[k] for n, v in data.items()}))
    out = {
        "rerun_version": rerun.__version__,
        "recordings": [str(r.application_id) for r in recordings],
        "blueprints": len(blueprints),
        "entities": sorted(entities),
        "static": sorted(static),
        "temporal": {},
    }
    for entity, rs in rows.items():
        rs.sort(key=lambda r: r[0])
        e = {"times_ns": [r[0] for r in rs], "cycles": [r[1] for r in rs]}
        comps = sorted({n for r in rs for n in r[2]})
        for n in comps:
            vals = [r[2].get(n) for r in rs]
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
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
