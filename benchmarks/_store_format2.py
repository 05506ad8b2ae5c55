"""The commit of store format 2, kept as the reference that bench_run_overhead.py times the new one against.

Format 2 wrote every series, diagnostic and metric of a run as its own HDF5 dataset with
``columns``/``units``/``description`` attributes (gzip level 4), then rewrote the whole catalogue
(index tables, members, shard list, one ExternalLink per run). This is that code, cut to one commit of
one record into an empty folder; nothing in tsm_pipeline uses it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tsm_pipeline.config.series import SERIES
from tsm_pipeline.sim.contract import DIAGNOSTICS, FLOOR_METRICS, Series, by_name, width
from tsm_pipeline.sim.metrics import METRICS
from tsm_pipeline.store.base import _fsync
from tsm_pipeline.store.publish import _publish
from tsm_pipeline.store.table import Table, index_row

_SERIES, _DIAGNOSTICS = by_name(SERIES), by_name(DIAGNOSTICS)
_SCALARS = by_name((*METRICS, *FLOOR_METRICS))
_MAX_ATTR = 60_000


def commit_format2(folder: Path, rec: dict[str, Any]) -> None:
    """Shard (one dataset per array and metric) + a full catalogue with links, each fsynced and renamed."""
    shard = folder / "results.h5.shards" / "000001-00000000.h5"
    shard.parent.mkdir(parents=True, exist_ok=True)
    _publish(shard.with_name(shard.name + ".partial"), shard,
             lambda f: _write_run(f.create_group("runs").create_group(rec["run_id"]), rec), "shard")
    _fsync(shard.parent, directory=True)
    rel = f"{shard.parent.name}/{shard.name}"
    runs = Table().append([index_row(rec, rel)])
    members = Table().append([{"run_id": rec["run_id"], "study": "s", "case": "c", "replicate": 0}])
    attrs = {f"metrics.{q.name}": {"units": q.unit, "description": q.description} for q in _SCALARS.values()}

    def fill(f: h5py.File) -> None:
        f.attrs["generation"] = 1
        runs.to_h5(f.create_group("index/runs"), attrs)
        members.to_h5(f.create_group("index/members"))
        f.create_dataset("meta/shards", data=np.asarray([rel], dtype=object), dtype=h5py.string_dtype())
        f.create_group("runs")[rec["run_id"]] = h5py.ExternalLink(rel, f"/runs/{rec['run_id']}")

    path = folder / "results.h5"
    _publish(folder / ".results.h5.bench.tmp.h5", path, fill, "catalogue")
    _fsync(folder, directory=True)


def _write_run(group: h5py.Group, rec: dict[str, Any]) -> None:
    attrs = group.attrs
    attrs["run_id"] = rec["run_id"]
    attrs["config"] = json.dumps(rec["config"], sort_keys=True)
    for key in ("canonical", "status", "reason", "error", "traceback", "started", "finished", "host",
                "package_version", "git_commit", "diagnostics_error", "floor_error", "python"):
        value = rec.get(key)
        if value is not None:
            text = str(value)
            attrs[key] = text if len(text) <= _MAX_ATTR else text[: _MAX_ATTR // 2] + "\n...\n" + text[-_MAX_ATTR // 2:]
    for key in ("t_stop", "sim_wall_time", "run_time"):
        if rec.get(key) is not None:
            attrs[key] = float(rec[key])
    for key in ("steps", "pid"):
        if rec.get(key) is not None:
            attrs[key] = int(rec[key])
    controller = rec["config"]["controller"]["kind"]
    for name, arr in (rec.get("arrays") or {}).items():
        _series_dataset(group, _SERIES[name], arr, controller)
    metrics = group.create_group("metrics")
    for name, value in (rec.get("metrics") or {}).items():
        ds = metrics.create_dataset(name, data=float(value))
        ds.attrs["units"], ds.attrs["description"] = _SCALARS[name].unit, _SCALARS[name].description
    if rec.get("diagnostics"):
        diag = group.create_group("diagnostics")
        for name, arr in rec["diagnostics"].items():
            _series_dataset(diag, _DIAGNOSTICS[name], arr, controller)


def _series_dataset(group: h5py.Group, series: Series, arr: Any, controller: str) -> None:
    arr = np.asarray(arr)
    if arr.size >= 512 and arr.dtype.kind in "fiub":
        ds = group.create_dataset(series.name, data=arr, compression="gzip", compression_opts=4, shuffle=True)
    else:
        ds = group.create_dataset(series.name, data=arr)
    columns, units = series.layout(width(arr), controller)
    ds.attrs["columns"], ds.attrs["units"], ds.attrs["description"] = list(columns), list(units), series.description
