"""Windows exported as Parquet shards, and a dataset's splits audited.

``bearing-sim dataset export DIR --windows 1024 --format parquet --out OUT`` writes
``OUT/<split>/part-NNNNN.parquet``: one row per window with its labels
(:data:`.windows.LABELS` and ``fault.present``) and ``samples``, the window's
values (``float32``, the channels one after the other: reshape to
``(len(channels), length)``; the schema's metadata names the channels, the length
and the normalisation). Row groups hold about ``ROW_GROUP_BYTES`` of samples, so
pandas, polars and Hugging Face ``datasets`` read a shard a group at a time. The
shards are written under ``OUT/.partial`` and moved into place only when every
one is done: an interrupted or failed export leaves no shard behind.

``bearing-sim dataset check DIR`` prints, per split, the runs, installations,
windows and classes, then what could leak: runs or installations in two
splits, and windows of one run on both sides.
"""

from __future__ import annotations

import json
import shutil
from collections import Counter
from pathlib import Path

import numpy as np

from .splits import SPLITS, SplitRule, assign
from .windows import LABELS, WindowDataset, WindowError, read_manifest

__all__ = ["export_parquet", "audit", "format_audit", "ROW_GROUP_BYTES", "SHARD_ROWS"]

ROW_GROUP_BYTES = 4 << 20
SHARD_ROWS = 50_000
COLUMNS = LABELS + ("fault.present",)


def _schema(channels, length, extra):
    import pyarrow as pa

    types = {"run_id": pa.string(), "split": pa.string(), "start_sample": pa.int64(),
             "installation.seed": pa.int64(), "fault.type": pa.string(),
             "fault.location": pa.string(), "faults": pa.string(), "domain": pa.string(),
             "fault.present": pa.bool_()}
    fields = [pa.field(c, types.get(c, pa.float64())) for c in COLUMNS]
    fields.append(pa.field("samples", pa.list_(pa.float32())))
    meta = {"bearing_sim_ros": json.dumps({"channels": list(channels), "length": length,
                                           **extra})}
    return pa.schema(fields, metadata=meta)


def export_parquet(directory, out, *, length: int, hop: int | None = None,
                   channels=("right/accel.y",), rule: SplitRule | None = None,
                   normalise: str = "none", transform: str = "none", progress=None) -> dict:
    """Write the windows of ``directory`` as Parquet shards under ``out``; {split: windows}."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    if out.exists() and any(p for p in out.iterdir() if p.name != ".partial"):
        raise WindowError(f"--out {out}: exists and is not empty; give a new directory")
    if not out.resolve().parent.is_dir():
        raise WindowError(f"--out {out}: its parent directory does not exist")
    part = out / ".partial"
    shutil.rmtree(part, ignore_errors=True)
    made = not out.exists()
    counts = {}
    try:
        part.mkdir(parents=True)
        for split in SPLITS:
            ds = WindowDataset(directory, length=length, hop=hop, channels=channels,
                               split=split, rule=rule, normalise=normalise,
                               transform=transform)
            if not len(ds):
                continue
            width = int(np.prod(ds[0][0].shape))
            schema = _schema(channels, length, {"hop": ds.hop, "normalise": normalise,
                                                "transform": transform,
                                                "shape": list(ds[0][0].shape)})
            group = max(1, ROW_GROUP_BYTES // (4 * width))
            (part / split).mkdir()
            writer, shard, rows_in_shard = None, 0, 0
            batch = {c: [] for c in COLUMNS + ("samples",)}

            def flush():
                nonlocal writer, shard, rows_in_shard
                if not batch["samples"]:
                    return
                if writer is None:
                    writer = pq.ParquetWriter(part / split / f"part-{shard:05d}.parquet", schema)
                flat = np.concatenate(batch["samples"])
                arrays = [pa.array(batch[c], type=schema.field(c).type) for c in COLUMNS]
                arrays.append(pa.ListArray.from_arrays(
                    np.arange(0, flat.size + 1, width, dtype=np.int32), pa.array(flat)))
                writer.write_table(pa.Table.from_arrays(arrays, schema=schema),
                                   row_group_size=len(batch["samples"]))
                rows_in_shard += len(batch["samples"])
                for v in batch.values():
                    v.clear()
                if rows_in_shard >= SHARD_ROWS:
                    writer.close()
                    writer, shard, rows_in_shard = None, shard + 1, 0

            for i in range(len(ds)):
                x, labels = ds[i]
                for c in COLUMNS:
                    batch[c].append(labels[c])
                batch["samples"].append(x.reshape(-1))
                if len(batch["samples"]) >= group:
                    flush()
                if progress is not None:
                    progress(split, i + 1, len(ds))
            flush()
            if writer is not None:
                writer.close()
            counts[split] = len(ds)
        for split in counts:
            (part / split).rename(out / split)
        part.rmdir()
    except BaseException:
        shutil.rmtree(part, ignore_errors=True)
        if made:
            shutil.rmtree(out, ignore_errors=True)
        raise
    return counts


def audit(directory, rule: SplitRule | None = None, length: int | None = None,
          hop: int | None = None) -> dict:
    """Per split: runs, installations, classes (and windows); and the leaks found."""
    rows = [r for r in read_manifest(directory) if r.get("status") == "ok"]
    splits = [r["split"] for r in rows] if rule is None or rule.leaky else assign(rows, rule)
    per = {}
    for row, s in zip(rows, splits):
        d = per.setdefault(s, {"runs": 0, "installations": set(), "classes": Counter(),
                               "windows": 0})
        d["runs"] += 1
        seed = row.get("installation.seed")
        if seed is not None and int(seed) >= 0:
            d["installations"].add(int(seed))
        d["classes"][row.get("label") or "none"] += 1
    leaks = []
    if rule is not None and rule.leaky and length:
        ds = WindowDataset(directory, length=length, hop=hop, rule=rule)
        per, by_run = {}, {}
        for i in range(len(ds)):
            run, _ = ds.window(i)
            s = str(ds._window_split[i])
            row = ds.runs[int(ds._index[i, 0])].row
            d = per.setdefault(s, {"runs": set(), "installations": set(), "classes": Counter(),
                                   "windows": 0})
            d["windows"] += 1
            if run not in d["runs"]:
                d["runs"].add(run)
                d["classes"][row.get("label") or "none"] += 1
            seed = row.get("installation.seed")
            if seed is not None and int(seed) >= 0:
                d["installations"].add(int(seed))
            by_run.setdefault(run, set()).add(s)
        for d in per.values():
            d["runs"] = len(d["runs"])
        shared = sum(len(v) > 1 for v in by_run.values())
        leaks.append(f"{shared} of {len(by_run)} runs have windows in two splits "
                     "(leaky_random_windows)")
    elif length:
        for s in per:
            per[s]["windows"] = len(WindowDataset(directory, length=length, hop=hop,
                                                  rule=rule, split=s))
    names = sorted(per, key=lambda s: SPLITS.index(s) if s in SPLITS else 9)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            both = per[a]["installations"] & per[b]["installations"]
            if both:
                leaks.append(f"{len(both)} installations in {a} and {b} "
                             f"(installation.seed {sorted(both)[:3]})")
    return {"splits": {s: per[s] for s in names}, "leaks": leaks}


def format_audit(result: dict, directory, rule_text: str) -> str:
    splits = result["splits"]
    classes = sorted({c for d in splits.values() for c in d["classes"]},
                     key=lambda c: (c != "none", c))
    head = f"{'split':6} {'runs':>6} {'installations':>13} {'windows':>8}   " + "  ".join(
        f"{c:>6}" for c in classes)
    lines = [f"{directory}: split rule {rule_text}", "", head]
    for s, d in splits.items():
        lines.append(f"{s:6} {d['runs']:>6} {len(d['installations']):>13} "
                     f"{d['windows'] or '-':>8}   "
                     + "  ".join(f"{d['classes'].get(c, 0):>6}" for c in classes))
    lines.append("")
    lines += [f"LEAK: {leak}" for leak in result["leaks"]] or [
        "no run and no installation is in two splits"]
    return "\n".join(lines)
