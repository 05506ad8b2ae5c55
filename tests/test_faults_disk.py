"""A full disk during a commit: the command fails with a clear message and earlier runs are intact.

Two ways: a patched write that raises ENOSPC (runs everywhere), and a real 3 MB tmpfs that fills up
(needs mount permission; skipped with the reason otherwise).
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import tsm_pipeline.store.publish as publish_mod
import tsm_pipeline.store.writer as writer_mod
from tsm_pipeline import ResultStore
from tsm_pipeline.cli import main
from tsm_pipeline.store import StoreWriteError

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_store import check_store, fake_record  # noqa: E402

TSM = str(Path(sys.executable).with_name("tsm"))


def files(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_ino for p in folder.rglob("*") if p.is_file() and not p.name.endswith(".lock")}


@pytest.mark.parametrize("where", ["shard dataset", "shard fsync", "log fsync", "log replace", "catalogue fsync",
                                   "catalogue replace"])
def test_enospc_in_a_commit_fails_clearly_and_keeps_earlier_runs(tmp_path, monkeypatch, where):
    store = ResultStore(tmp_path / "r.h5")
    first = [fake_record(i) for i in range(3)]
    with store.writer() as w:
        for rec in first:
            w.add(rec)
        w.set_study_members("st", [(r["run_id"], "c", 0) for r in first])
    before = files(tmp_path)

    full = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    if where == "shard dataset":
        calls = {"n": 0}
        real = writer_mod._write_run

        def run(*args):
            calls["n"] += 1
            if calls["n"] > 1:  # mid-shard, after some data went out
                raise full
            return real(*args)

        monkeypatch.setattr(writer_mod, "_write_run", run)
    elif where.endswith("fsync"):
        real_fsync = publish_mod._fsync
        suffix = {"shard fsync": ".partial", "log fsync": ".tmp", "catalogue fsync": ".tmp.h5"}[where]

        def fsync(path, directory=False):
            if str(path).endswith(suffix):
                raise full
            real_fsync(path, directory)

        monkeypatch.setattr(publish_mod, "_fsync", fsync)
    else:
        real_replace = os.replace

        def replace(src, dst):  # the log file's or catalogue's replace; shards are renamed into place the same way
            if str(src).endswith(".tmp" if where == "log replace" else ".tmp.h5"):
                raise full
            real_replace(src, dst)

        monkeypatch.setattr(os, "replace", replace)

    with pytest.raises(StoreWriteError, match=r"No space left on device.*the 3 runs committed before are intact"):
        with store.writer(max_log=0 if where.startswith("catalogue") else 64) as w:  # 0: the commit compacts
            for i in range(3, 6):
                w.add(fake_record(i))
    monkeypatch.undo()
    check_store(store, [r["run_id"] for r in first])
    assert files(tmp_path) == before  # no partial shard, temp catalogue or orphan shard left behind
    with store.writer() as w:  # once there is space again, the next writer carries on
        w.add(fake_record(3))
        w.set_study_members("st", [*w.members_of("st"), (fake_record(3)["run_id"], "c", 0)])
    check_store(store, [r["run_id"] for r in first] + [fake_record(3)["run_id"]])


def test_tsm_run_on_a_full_disk_exits_2_with_the_reason(tmp_path, monkeypatch, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text("name: s\nbase: {simulation: {t_final: 0.05}, "
                    "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}"
                    "\ngrid: {controller.epsilon: [0.1, 0.2]}\n")
    path = tmp_path / "r.h5"
    with ResultStore(path).writer() as w:
        w.add(fake_record(0))
        w.set_study_members("st", [(fake_record(0)["run_id"], "c", 0)])

    def run(*args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(writer_mod, "_write_run", run)
    rc = main(["run", str(spec), "--store", str(path), "--no-floor", "--jobs", "1"])
    err = capsys.readouterr().err
    print(f"\n[ENOSPC, patched] {err.strip().splitlines()[-3:]}")
    err = " ".join(err.split())  # the paragraph is wrapped at 100 columns wherever the temp path puts the breaks
    assert rc == 2 and "tsm run: error: writing the result store" in err and "No space left on device" in err
    assert "Traceback" not in err
    check_store(ResultStore(path), [fake_record(0)["run_id"]])


@pytest.fixture
def small_fs(tmp_path):
    """A 3 MB tmpfs at tmp_path/fs, or a skip saying why it could not be mounted."""
    mnt = tmp_path / "fs"
    mnt.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command: the patched-write tests cover ENOSPC")
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mnt)], capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs ({res.stderr.strip() or res.returncode}); "
                    "the patched-write tests cover ENOSPC")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.mark.slow
def test_a_real_full_filesystem_fails_the_run_clearly_and_keeps_earlier_runs(tmp_path, small_fs):
    spec = tmp_path / "s.yaml"
    spec.write_text("name: s\nbase: {simulation: {t_final: 0.3}, "
                    "evaluation: {torque_window: [0, 0.3], error_window: [0, 0.3]}}\n"
                    "grid: {controller.epsilon: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08]}\n")
    first = tmp_path / "first.yaml"
    first.write_text("name: first\nbase: {simulation: {t_final: 0.3}, "
                     "evaluation: {torque_window: [0, 0.3], error_window: [0, 0.3]}}"
                     "\ngrid: {controller.epsilon: [0.5, 0.6]}\n")
    path = small_fs / "results.h5"
    cmd = [TSM, "run", "--store", str(path), "--jobs", "2", "--no-floor"]
    ok = subprocess.run([*cmd[:2], str(first), *cmd[2:]], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    store = ResultStore(path)
    before = store.index()
    free = shutil.disk_usage(small_fs).free
    (small_fs / "filler").write_bytes(b"\0" * max(free - 40_000, 0))  # leave ~40 kB: less than one shard
    full = subprocess.run([*cmd[:2], str(spec), *cmd[2:]], capture_output=True, text=True, timeout=120)
    print(f"\n[ENOSPC, real tmpfs] rc={full.returncode} {full.stderr.strip().split(chr(10) + 'tsm run:')[-1]}")
    assert full.returncode == 2, full.stderr[-3000:]
    err = " ".join(full.stderr.split())
    assert "No space left on device" in err and "runs committed before are intact" in err and "Traceback" not in err
    after = store.index()
    assert after.equals(before)  # earlier runs intact, nothing half-written is visible
    for rid in after.run_id:
        assert len(store.timeseries(rid)) == 301
    (small_fs / "filler").unlink()
    again = subprocess.run([*cmd[:2], str(spec), *cmd[2:]], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert len(store.runs()) == 10
