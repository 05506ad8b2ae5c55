"""`tsm rm` and `tsm gc`: what they take out of the catalogue, what they delete, and what they keep."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from test_store import fake_record

from tsm_pipeline import ResultStore
from tsm_pipeline.cli import main


def shard_files(store: ResultStore) -> set[str]:
    return {p.name for p in store.shard_dir.glob("*.h5")}


def listed_shards(store: ResultStore) -> list[str]:
    """The shard list of the current catalogue (base plus log)."""
    return store._snapshot().shards


def linked_shards(store: ResultStore) -> set[str]:
    """The shard files the catalogue's runs are stored in."""
    return {rel.rsplit("/", 1)[1] for rel in store.runs().shard}


def redone(i: int) -> dict:
    """fake_record(i) computed again (same id, different data), as --force does."""
    rec = fake_record(i)
    rec["arrays"] = {**rec["arrays"], "q": rec["arrays"]["q"] + 100.0}
    return rec


def superseded_store(path) -> ResultStore:
    """Three commits: runs 0-2 (shard A), runs 0-2 again (shard B supersedes A), runs 3-4 (shard C);
    study "a" holds runs 0-3, study "b" runs 3-4."""
    store = ResultStore(path)
    for batch in ([fake_record(i) for i in range(3)], [redone(i) for i in range(3)],
                  [fake_record(i) for i in (3, 4)]):
        with store.writer() as w:
            for rec in batch:
                w.add(rec)
    with store.writer() as w:
        w.set_study_members("a", [(fake_record(i)["run_id"], "c", 0) for i in range(4)])
        w.set_study_members("b", [(fake_record(i)["run_id"], "c", 0) for i in (3, 4)])
    return store


@pytest.fixture
def store(tmp_path) -> ResultStore:
    return superseded_store(tmp_path / "r.h5")


def test_gc_deletes_exactly_the_superseded_shard_and_keeps_every_run(store, capsys):
    before = store.index()
    series = {rid: store.timeseries(rid) for rid in before.run_id}
    assert len(shard_files(store)) == 3 and len(linked_shards(store)) == 2
    assert main(["gc", "--store", str(store.path), "--dry-run"]) == 0
    assert "would delete 1 shard file(s)" in capsys.readouterr().out and len(shard_files(store)) == 3
    assert main(["gc", "--store", str(store.path)]) == 0
    assert "deleted 1 shard file(s)" in capsys.readouterr().err
    assert shard_files(store) == linked_shards(store)  # the superseded shard A is gone, B and C stay
    assert {s.rsplit("/", 1)[1] for s in listed_shards(store)} == shard_files(store)
    assert store.index().equals(before)
    for rid, ts in series.items():
        assert store.timeseries(rid).equals(ts)
    assert store.timeseries(fake_record(0)["run_id"])["q1"].iloc[0] == 100.0  # the new copy answers
    assert main(["gc", "--store", str(store.path)]) == 0  # nothing left to do
    assert "deleted 0 shard file(s)" in capsys.readouterr().err


def test_rm_of_runs_drops_their_rows_links_and_memberships(store, capsys):
    gone = [fake_record(i)["run_id"] for i in (3, 4)]
    assert main(["rm", gone[0][:8], gone[1], "--store", str(store.path), "--yes"]) == 0
    assert "removed 2 run(s) and 3 membership(s)" in capsys.readouterr().err
    assert not set(gone) & set(store.statuses()) and not set(gone) & set(store.run_ids())
    idx = store.index()
    assert set(idx.study) == {"a"} and len(idx) == 3
    assert main(["gc", "--store", str(store.path)]) == 0  # shard C held only runs 3 and 4, A was superseded
    assert "deleted 2 shard file(s)" in capsys.readouterr().err and len(shard_files(store)) == 1


def test_rm_of_a_study_keeps_its_runs_unless_asked(store, capsys):
    shared, own = fake_record(3)["run_id"], fake_record(4)["run_id"]
    assert main(["rm", "--study", "b", "--store", str(store.path), "--yes"]) == 0
    err = capsys.readouterr().err
    assert "removed 0 run(s) and 2 membership(s)" in err and "1 stored run(s) belong to no study" in err
    assert set(store.index().study) == {"a"} and own in store.statuses()  # kept: a rerun of b reuses it
    with store.writer() as w:
        w.set_study_members("b", [(shared, "c", 0), (own, "c", 0)])
    assert main(["rm", "--study", "b", "--with-runs", "--store", str(store.path), "--yes"]) == 0
    assert "removed 1 run(s) and 2 membership(s)" in capsys.readouterr().err
    assert own not in store.statuses() and shared in store.statuses()  # study a still holds run 3


def test_rm_dry_run_and_a_refused_confirmation_change_nothing(store, capsys, monkeypatch):
    stamp = store.path.stat().st_mtime_ns
    rid = fake_record(0)["run_id"]
    assert main(["rm", rid, "--store", str(store.path), "--dry-run"]) == 0
    assert "would remove 1 run(s) and 1 study membership(s)" in capsys.readouterr().out
    monkeypatch.setattr(sys.stdin, "isatty", lambda: True)
    monkeypatch.setattr("builtins.input", lambda prompt: "n")
    assert main(["rm", rid, "--store", str(store.path)]) == 0
    assert "nothing done" in capsys.readouterr().err
    assert store.path.stat().st_mtime_ns == stamp and rid in store.statuses()


def test_rm_keeps_a_later_resume_correct(store):
    """A removed run is recomputed by the next `tsm run` of its study: it is simply not in the store."""
    rid = fake_record(1)["run_id"]
    with store.writer() as w:
        w.remove_runs([rid])
        assert w.status(rid) is None
    with store.writer() as w:
        w.add(fake_record(1))
    np.testing.assert_array_equal(store.timeseries(rid)["q1"].to_numpy(), np.full(200, 1.0))
