"""Store housekeeping: remove runs or study memberships (``tsm rm``), drop unreferenced shards (``tsm gc``).

Both publish their change the way a commit does (a catalogue log entry, or a compacted catalogue:
written, fsynced, renamed), and gc deletes a shard file only after the catalogue that no longer lists
it is on disk. A kill at any instant leaves the old catalogue or the new one, each with every run's
shard intact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .reader import StoreReader
from .writer import StoreWriter


@dataclass
class Removal:
    """What ``remove`` took out of the catalogue."""

    runs: list[str] = field(default_factory=list)  # run ids dropped
    memberships: int = 0  # (study, case, replicate) rows dropped
    orphans: int = 0  # runs left in no study (kept: a later run of the study reuses them)


def _members(store: StoreReader) -> list[tuple[str, str]]:
    _, members = store._tables()
    return list(zip(members.column("run_id"), members.column("study"), strict=True))


def plan_removal(store: StoreReader, run_ids: list[str], studies: list[str], with_runs: bool = False) -> Removal:
    """What ``remove`` would do, read from the published catalogue (changes nothing)."""
    members = _members(store)
    stored = set(store.statuses())
    drop = set(run_ids)
    if with_runs:
        kept_elsewhere = {rid for rid, st in members if st not in studies}
        drop |= {rid for rid, st in members if st in studies and rid not in kept_elsewhere and rid in stored}
    left = [(rid, st) for rid, st in members if st not in studies and rid not in drop]
    in_a_study = {rid for rid, _ in left}
    return Removal(runs=sorted(drop & stored), memberships=len(members) - len(left),
                   orphans=len(stored - drop - in_a_study))


def remove(writer: StoreWriter, run_ids: list[str], studies: list[str], with_runs: bool = False) -> Removal:
    """Drop ``run_ids`` and the memberships of ``studies`` (and, ``with_runs``, the runs only they hold); commit."""
    plan = plan_removal(writer.store, run_ids, studies, with_runs)
    for study in studies:
        writer.set_study_members(study, [])
    writer.remove_runs(plan.runs)
    writer.commit()
    return plan


def plan_gc(store: StoreReader) -> list[tuple[Path, int]]:
    """The shard files ``gc`` would delete, with their sizes (changes nothing)."""
    folder = store.shard_dir
    if not folder.is_dir() or not store.exists():
        return []
    referenced = {store.path.parent / rel for rel in set(store._locations().values())}
    return [(p, p.stat().st_size) for p in sorted(folder.glob("*.h5")) if p not in referenced]

