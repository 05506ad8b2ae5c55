"""kill -9 of `tsm run` mid-study (the whole process group, workers included) loses no committed run.

Each kill lands at a seeded random point: at a random time, a random number of finished runs into
the study (workers busy), or inside a commit (``TSM_STORE_FAULT``: while a shard or the catalogue is
being written). After every kill the store must open as it is (no repair), list every run committed
before with its data intact, and the same `tsm run` must resume; once a store is complete its index
must equal that of an uninterrupted run (same ids, statuses and metrics, same time series).
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsm_pipeline import ResultStore

TSM = str(Path(sys.executable).with_name("tsm"))
SEEDS = list(range(1, 25))  # noise-free runs: the seed only makes 24 distinct ids per case
# 48 runs: 24 TSM runs of 3 s (about 0.3 s of compute each) and 24 baselines with the printed sign of r,
# which diverge at t = 1.29 ms, so both complete statuses go through the kills.
SPEC = f"""\
name: killed
base: {{simulation: {{t_final: 3.0}}, evaluation: {{torque_window: [0, 3.0], error_window: [0, 3.0]}}}}
grid: {{simulation.seed: {SEEDS}}}
cases:
  tsm: {{controller: {{kind: tsm, switching: boundary_layer}}}}
  printed: {{controller: {{kind: zergeroglu, r_sign: as_printed}}}}
"""
N_RUNS = 48
FAULT_POINTS = ["commit", "shard", "shard-written", "shard-renamed", "log", "log-written", "log-renamed",
                "catalogue", "catalogue-written", "catalogue-replaced", "log-pruned"]
MAX_LOG = "2"  # the writer compacts the catalogue log every third commit, so every point is hit in a study
# columns that differ between two computations of the same run (time, host, process, file)
VOLATILE = {"started", "finished", "sim_wall_time", "run_time", "host", "shard", "git_commit", "package_version"}


class Run:
    """`tsm run` in its own process group, its stderr lines collected by a thread."""

    def __init__(self, spec: Path, store: Path, fault: str | None = None):
        env = {k: v for k, v in os.environ.items() if k != "TSM_STORE_FAULT"}
        env["TSM_STORE_MAX_LOG"] = MAX_LOG
        if fault:
            env["TSM_STORE_FAULT"] = fault
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen([TSM, "run", str(spec), "--store", str(store), "--jobs", "2",
                                      "--commit-every", "0.3"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True, env=env, start_new_session=True)
        self.lines: list[str] = []
        self.finished = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)
        self.finished.set()

    @property
    def done(self) -> int:
        """Runs the parent has received from the workers (not necessarily committed)."""
        return sum(1 for line in self.lines if line.startswith("[") and ("  ok " in line or "diverged" in line))

    def kill_group(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # parent and workers
        except ProcessLookupError:
            pass

    def wait(self, timeout: float = 120) -> int:
        rc = self.proc.wait(timeout=timeout)
        self.finished.wait(timeout=10)
        return rc


def stable_runs(store: ResultStore) -> pd.DataFrame:
    runs = store.runs()
    return runs[[c for c in runs.columns if c not in VOLATILE]].sort_values("run_id").reset_index(drop=True)


def assert_same_runs(got: pd.DataFrame, ref: pd.DataFrame, partial: bool = False) -> None:
    """Same ids, statuses, configs and metrics (NaN == NaN), bit for bit.

    ``partial``: ``got`` is a store with only some of the runs, so it may lack the columns that only
    the other runs have (those must then be empty in ``ref``'s rows).
    """
    assert list(got.run_id) == list(ref.run_id)
    assert set(got.columns) <= set(ref.columns)
    if not partial:
        assert set(got.columns) == set(ref.columns)
    for col in ref.columns:
        if col not in got.columns:
            assert ref[col].isna().all(), col
            continue
        a, b = got[col], ref[col]
        if pd.api.types.is_float_dtype(b):
            assert np.array_equal(a.to_numpy(float), b.to_numpy(float), equal_nan=True), col
        else:
            assert plain(a) == plain(b), col


def plain(col: pd.Series) -> list:
    return col.astype(object).where(col.notna(), None).tolist()


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if p.name.endswith((".partial", ".tmp.h5", ".tmp")))


@dataclass
class Reference:
    """The study's spec and an uninterrupted run of it."""

    spec: Path
    runs: pd.DataFrame
    index: pd.DataFrame
    ts: dict

    def assert_resumed(self, store: ResultStore, committed: int) -> None:
        """`tsm run` again completes the store to exactly the uninterrupted result."""
        run = Run(self.spec, store.path)
        assert run.wait() == 0, "".join(run.lines)
        assert f"{committed} already complete" in "".join(run.lines)
        assert_same_runs(stable_runs(store), self.runs)
        assert store.index()[["run_id", "study", "case", "replicate"]].equals(self.index)  # order, memberships
        for rid in self.runs.run_id:
            assert store.timeseries(rid).equals(self.ts[rid]), rid
        assert not leftovers(store.path.parent)  # the resumed writer cleaned up after the killed ones


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Reference:
    folder = tmp_path_factory.mktemp("kill")
    spec = folder / "killed.yaml"
    spec.write_text(SPEC)
    store = ResultStore(folder / "ref" / "results.h5")
    ref = Run(spec, store.path)
    assert ref.wait() == 0, "".join(ref.lines)
    runs = stable_runs(store)
    assert len(runs) == N_RUNS and set(runs.status) == {"ok", "diverged"}
    return Reference(spec, runs, store.index()[["run_id", "study", "case", "replicate"]],
                     {rid: store.timeseries(rid) for rid in runs.run_id})


@pytest.mark.slow
def test_kill_9_of_tsm_run_at_20_random_points_loses_no_committed_run(tmp_path, reference):
    spec, ref_runs, ref_ts = reference.spec, reference.runs, reference.ts

    rng = random.Random(20261213)
    kills: list[dict] = []
    lost_total = 0
    chains = 0
    store: ResultStore | None = None
    committed: set[str] = set()

    def finish_chain() -> None:
        """Resume to completion and compare with the uninterrupted run."""
        nonlocal store
        reference.assert_resumed(store, len(committed))
        store = None

    attempts = 0
    while len(kills) < 20:
        attempts += 1
        assert attempts < 60, kills
        if store is None:
            chains += 1
            store = ResultStore(tmp_path / f"chain{chains}" / "results.h5")
            committed = set()
        remaining = N_RUNS - len(committed)
        mode = ("time", "runs", "fault")[len(kills) % 3]
        fault = None
        if mode == "fault":
            point = rng.choice(FAULT_POINTS)
            fault = f"{point}:{rng.randint(1, 3)}"
            param = fault
        elif mode == "runs":
            param = rng.randint(1, max(1, remaining - 6))
        else:
            param = round(rng.uniform(0.5, 3.0), 2)
        run = Run(spec, store.path, fault=fault)
        if mode == "time":
            time.sleep(param)
        elif mode == "runs":
            deadline = time.monotonic() + 60
            while run.done < param and run.proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.005)
            time.sleep(rng.uniform(0.0, 0.15))
        else:
            try:
                run.proc.wait(timeout=60)  # the parent SIGKILLs itself at the fault point
            except subprocess.TimeoutExpired:
                pass
        at = time.monotonic() - run.t0
        completed = run.proc.poll() == 0
        run.kill_group()
        run.wait()
        if completed:  # the study finished before the kill point: not a kill; finish this chain
            committed = set(store.runs().run_id)
            finish_chain()
            continue
        # the store opens as it is, with every run committed before the kill, intact
        present: set[str] = set()
        if store.exists():
            now = stable_runs(store)
            present = set(now.run_id)
            assert_same_runs(now, ref_runs[ref_runs.run_id.isin(present)].reset_index(drop=True), partial=True)
            for rid in present - committed:
                assert store.timeseries(rid).equals(ref_ts[rid]), rid
        lost = committed - present
        lost_total += len(lost)
        kills.append({"chain": chains, "mode": mode, "param": param, "at_s": round(at, 2),
                      "received": run.done, "stored_before": len(committed), "stored_after": len(present),
                      "lost": len(lost), "left_behind": leftovers(store.path.parent)})
        assert not lost, kills[-1]
        committed = present
        if N_RUNS - len(committed) < 8 or len(kills) == 20:
            finish_chain()
    if store is not None:
        finish_chain()

    print(f"\n{len(kills)} kills in {chains} chains ({attempts} attempts), {lost_total} committed runs lost")
    for k in kills:
        print("  ", k)
    assert lost_total == 0
    modes = {k["mode"] for k in kills}
    assert modes == {"time", "runs", "fault"}
    assert any(k["stored_before"] for k in kills)  # kills landed after commits, with runs to lose


# --- SIGTERM, SIGHUP and kill -9: no process of the group survives ---------------------------------

RECEIVED = re.compile(r"\s(?:ok|diverged)\s+([0-9a-f]{16})\s")
GRACE = 10.0  # seconds within which every process of the group must be gone


def alive_in_group(pgid: int) -> list[str]:
    """'pid name' of every live (not zombie) process whose process group is ``pgid``, read from /proc."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:  # ended meanwhile
            continue
        name, rest = stat[stat.index("(") + 1: stat.rindex(")")], stat[stat.rindex(")") + 2:].split()
        if int(rest[2]) == pgid and rest[0] != "Z":
            out.append(f"{entry} {name}")
    return out


def survivors_after(pgid: int, grace: float = GRACE) -> list[str]:
    """The processes of the group still alive ``grace`` seconds from now (returns as soon as none is)."""
    deadline = time.monotonic() + grace
    while (alive := alive_in_group(pgid)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive


@pytest.mark.slow
def test_sigterm_sighup_and_kill_9_at_5_random_points_each_leave_no_process_and_lose_no_finished_run(
        tmp_path, reference):
    """Each signal goes to the whole process group (as a terminal or a scheduler sends it) or to the parent
    alone (as `kill PID` and `timeout` do), at a random time or after a random number of finished runs.
    SIGTERM and SIGHUP must commit every run the parent had received and exit 128 + N; after kill -9 of the
    parent its workers and the resource tracker must notice and end. Each signal's chain of interrupted
    runs is then resumed to the uninterrupted result."""
    rng = random.Random(20270101)
    events: list[dict] = []
    for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGKILL):
        tries = 0
        store = ResultStore(tmp_path / f"{sig.name}-{tries}" / "results.h5")
        committed: set[str] = set()
        while sum(e["signal"] == sig.name for e in events) < 5:
            tries += 1
            assert tries < 20, events
            n = sum(e["signal"] == sig.name for e in events)
            target = ("group", "parent")[n % 2]
            mode = "runs" if n % 3 else "time"
            run = Run(reference.spec, store.path)
            if mode == "time":
                param = round(rng.uniform(0.2, 4.0), 2)
                time.sleep(param)
            else:
                param = rng.randint(1, max(1, (N_RUNS - len(committed)) // 3))
                deadline = time.monotonic() + 120
                while run.done < param and run.proc.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.005)
                time.sleep(rng.uniform(0.0, 0.2))
            if run.proc.poll() is not None:  # finished before the signal: not an interruption
                assert run.wait() == 0, "".join(run.lines)
                store = ResultStore(tmp_path / f"{sig.name}-{tries}" / "results.h5")  # a new chain, with work left
                committed = set()
                continue
            (os.killpg if target == "group" else os.kill)(run.proc.pid, sig)
            rc = run.wait()
            left = survivors_after(run.proc.pid)
            received = {m.group(1) for line in run.lines for m in RECEIVED.finditer(line)}
            present = set(stable_runs(store).run_id) if store.exists() else set()
            events.append({"signal": sig.name, "target": target, "mode": mode, "param": param, "rc": rc,
                           "received": len(received), "stored_before": len(committed), "stored": len(present),
                           "left": left, "leftovers": leftovers(store.path.parent)})
            assert not left, events[-1]
            assert committed <= present, events[-1]  # nothing committed before is lost
            if present:
                assert_same_runs(stable_runs(store), reference.runs[reference.runs.run_id.isin(present)]
                                 .reset_index(drop=True), partial=True)
            if sig != signal.SIGKILL:
                # the signal was caught (exit 128 + N), or came before the handlers were set (killed by it)
                assert rc in (128 + sig, -sig), events[-1]
                assert received <= present, events[-1]  # every finished run was committed
                assert not events[-1]["leftovers"], events[-1]
                if rc == 128 + sig and received:
                    assert "to resume, run the same command again" in "".join(run.lines)
            committed = present
        reference.assert_resumed(store, len(committed))
    print(f"\n{len(events)} signals, {sum(len(e['left']) for e in events)} processes left after {GRACE:g} s")
    for e in events:
        print("  ", e)
    assert {e["target"] for e in events} == {"group", "parent"}
    assert any(e["rc"] == 128 + signal.SIGTERM and e["received"] for e in events)
    assert any(e["rc"] == 128 + signal.SIGHUP and e["received"] for e in events)


# --- kill -9 inside tsm rm and tsm gc ---------------------------------------------------------------

# (write point, TSM_STORE_MAX_LOG): 64 appends the change to the catalogue log, 0 compacts the catalogue
_LOGGED = [("commit", 64), ("log", 64), ("log-written", 64), ("log-renamed", 64)]
_COMPACTED = [("catalogue", 0), ("catalogue-written", 0), ("catalogue-replaced", 0), ("log-pruned", 0)]
HOUSEKEEPING_POINTS = {"rm": [*_LOGGED, *_COMPACTED], "gc": [*_LOGGED, *_COMPACTED, ("gc-unlinked", 64)]}


@pytest.mark.slow
def test_kill_9_inside_tsm_rm_and_tsm_gc_leaves_the_old_or_the_new_catalogue(tmp_path):
    """At every write point of rm and gc the store opens as it is, holds the runs of the catalogue before or
    after, each with its data; running the command again finishes the job and leaves nothing behind."""
    from test_housekeeping import linked_shards, shard_files, superseded_store
    from test_store import fake_record

    removed = fake_record(3)["run_id"]  # held by two studies and the newest shard
    hits = []
    for command, points in HOUSEKEEPING_POINTS.items():
        for point, max_log in points:
            store = superseded_store(tmp_path / f"{command}-{point}-{max_log}" / "r.h5")
            before = stable_runs(store)
            series = {rid: store.timeseries(rid) for rid in before.run_id}
            after = before[before.run_id != removed].reset_index(drop=True) if command == "rm" else before
            argv = [TSM, command, "--store", str(store.path), *([removed, "--yes"] if command == "rm" else [])]
            env = {**os.environ, "TSM_STORE_FAULT": point, "TSM_STORE_MAX_LOG": str(max_log)}
            killed = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)
            assert killed.returncode == -signal.SIGKILL, (command, point, killed.stderr)
            now = stable_runs(store)
            assert_same_runs(now, before if len(now) == len(before) else after)
            for rid in now.run_id:
                assert store.timeseries(rid).equals(series[rid]), (command, point, rid)
            published = command == "rm" and len(now) < len(before)
            hits.append(f"{command}@{point} (max_log {max_log}): {'new' if published else 'old'} catalogue")
            again = subprocess.run(argv, capture_output=True, text=True, timeout=120)
            # a removal already published: the run is gone, and asking again says so
            assert again.returncode == (2 if published else 0), again.stderr
            assert_same_runs(stable_runs(store), after)
            assert not leftovers(store.path.parent)
            if command == "gc":
                assert shard_files(store) == linked_shards(store)
    print("\n" + "\n".join(hits))
