"""The ``tsm`` command: run, validate, list and show studies and runs; build reports; remove and collect.

Exit codes: 0 success; 1 some run of the requested studies failed; 2 bad input (spec, store,
options, unknown names); 128 + N stopped by signal N: 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP (the
finished runs are committed; re-run the same command to resume); 141 the reader of the output went
away (``tsm ls | head``), quietly.
"""

from __future__ import annotations

import argparse
import difflib
import fnmatch
import json
import keyword
import math
import os
import re
import shlex
import signal
import sys
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .defaults import DEFAULT_REPORTS, DEFAULT_STORE

if TYPE_CHECKING:
    from .pipeline.study import PlannedRun
    from .store import ResultStore

# Each command imports what it needs when it runs, so that `tsm --help` and a usage error answer at once.

EXIT_OK, EXIT_FAILED_RUNS, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 128 + signal.SIGINT
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE
HUGE_RUNS = 10_000  # `tsm run` asks (or needs --yes) before computing more runs than this


class CLIError(Exception):
    """A user error with a clear message (printed without a traceback)."""


class Stopped(Exception):
    """SIGTERM or SIGHUP outside the runner's loop (which handles them itself)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop(signum, frame) -> None:
    raise Stopped(signum)


def _confirm(what: str, yes: bool) -> bool:
    """True if the user confirmed ``what`` (or passed --yes); CLIError without a terminal to ask on."""
    if yes:
        return True
    if not sys.stdin.isatty():
        raise CLIError(f"{what}; add --yes to confirm. Nothing was done.")
    if input(f"{what}. Go ahead? [y/N] ").strip().lower() in ("y", "yes"):
        return True
    print("nothing done", file=sys.stderr)
    return False


def did_you_mean(name: str, choices, n: int = 3) -> str:
    """' Did you mean 'a' or 'b'?' for the closest ``choices``, or ''."""
    close = difflib.get_close_matches(name, [str(c) for c in choices], n=n, cutoff=0.6)
    return f" Did you mean {' or '.join(map(repr, close))}?" if close else ""


def _unknown(what: str, names: list[str], known, where: str, plural: str = "") -> None:
    """CLIError naming every unknown name of ``names`` (not in ``known``), with suggestions."""
    known = sorted(set(map(str, known)))
    missing = [n for n in names if n not in known]
    if not missing:
        return
    hints = "".join(did_you_mean(n, known) for n in missing)
    listed = ", ".join(known[:20]) + (" ..." if len(known) > 20 else "") if known else "none"
    raise CLIError(f"no {what} {', '.join(map(repr, missing))} in {where}.{hints} "
                   f"The {plural or what + 's'} there are: {listed}.")


def open_store(path: str, missing_ok: bool = False) -> ResultStore:
    """The store at ``path``; a missing one is an error with the closest existing store paths."""
    from .store import ResultStore

    store = ResultStore(path)
    if store.exists() or store.path.is_symlink() or missing_ok:
        return store
    folder = store.path.parent
    candidates = {str(p) for p in folder.glob("*.h5") if not p.name.startswith(".")} if folder.is_dir() else set()
    if DEFAULT_STORE.exists():
        candidates.add(str(DEFAULT_STORE))
    candidates.discard(str(store.path))
    hint = did_you_mean(str(store.path), candidates) or did_you_mean(store.path.name, candidates)
    if not hint and candidates:
        hint = f" Stores there: {', '.join(sorted(candidates)[:5])}."
    raise CLIError(f"no result store at {store.path}.{hint} `tsm run SPEC --store {store.path}` creates one.")


def _err(text: str) -> None:
    print(textwrap.fill(text, width=100, subsequent_indent="  ", break_long_words=False, break_on_hyphens=False)
          if "\n" not in text else text, file=sys.stderr)


# --- run / validate --------------------------------------------------------------------------


def _expand(specs):
    from .pipeline.study import expand_specs

    return expand_specs(specs, on_skip=lambda path, why: print(f"{path}: {why}", file=sys.stderr))


def _one_sample(study, k: int) -> list[PlannedRun]:
    """Sample ``k`` of a study with a ``sample:`` block, expanded alone (CLIError for a study without one)."""
    if study.sample is None:
        raise CLIError(f"--sample {k}: study {study.name!r} ({study.source}) has no sample: block")
    from .pipeline.study import StudyError

    try:
        return study.expand(samples=[k])
    except StudyError as exc:
        raise CLIError(str(exc)) from None


def _params(run: PlannedRun) -> str:
    return " ".join(f"{k}={v}" for k, v in run.params.items()) or "-"


def cmd_validate(args) -> int:
    from .pipeline.checks import study_warnings

    studies, runs = _expand(args.specs)
    total = 0
    for study in studies:
        n = sum(run.study == study.name for run in runs)
        ids = len({run.run_id for run in runs if run.study == study.name})
        total += n
        shape = (f"{max(len(study.cases), 1)} case(s) x {len(study.points())} point(s) x "
                 + (f"{study.sample.n} {'paired' if study.sample.paired else 'unpaired'} sample(s)" if study.sample
                    else f"{study.replicates} replicate(s)"))
        if study.search is not None:
            sr = study.search
            shape += (f"; and its search: {', '.join(sr.optimizers)} x {len(sr.seeds)} seed(s) x {sr.budget} "
                      f"evaluations per case, {n * len(sr.slots) * sr.budget} runs")
        print(f"{study.name}: {n} runs ({shape}), {ids} distinct ids  [{study.source}]")
        for warning in study_warnings(study, [run for run in runs if run.study == study.name]):
            _err(f"warning: {study.name}: {warning}")
    print(f"valid: {len(studies)} studies, {total} runs, {len({r.run_id for r in runs})} distinct ids")
    return EXIT_OK


def cmd_run(args) -> int:
    from .pipeline.cost import MAX_BYTES, MAX_SECONDS, estimate
    from .pipeline.runner import RunnerError, Summary, describe, plan_statuses, run_planned
    from .store import ResultStore

    if args.executor == "dask" and not args.scheduler:
        raise CLIError("--executor dask needs --scheduler ADDRESS, e.g. --scheduler tcp://127.0.0.1:8786")
    studies, runs = _expand(args.specs)
    searches = [study for study in studies if study.search is not None]
    if args.case == "worst":
        return _replay_worst(searches, studies, args)
    if searches and args.force:
        raise CLIError(f"--force does not apply to a search ({searches[0].name}): its evaluations are decided by the "
                       "stored ones; remove the study's runs (tsm rm --study NAME --with-runs) to search again")
    runs = [run for run in runs if run.study not in {s.name for s in searches}]  # run_search runs their nominals
    members = None
    if args.sample is not None:  # one Monte Carlo sample of each study; the studies keep all their members
        members = runs
        runs = [run for study in studies for run in _one_sample(study, args.sample)]
    store = ResultStore(args.store)
    statuses = store.statuses() if store.exists() else {}
    plan = plan_statuses(runs, statuses, args.force, args.retry_failed)
    first = {}
    for run in runs:
        first.setdefault(run.run_id, run)
    searched = [nominal.config for study in searches for nominal in study.expand()
                for _ in range(study.search.budget * len(study.search.slots))]  # at most, if none is stored
    cost = estimate([*(first[rid].config for rid, what in plan.items() if what in ("new", "retry", "rerun")),
                     *searched], args.jobs)
    if args.dry_run:
        rows = [(run.run_id, run.study, run.case, plan[run.run_id], _params(run)) for run in runs]
        widths = [max(len(r[i]) for r in [("run_id", "study", "case", "status", "varied"), *rows]) for i in range(4)]
        for row in [("run_id", "study", "case", "status", "varied"), *rows]:
            print("  ".join(cell.ljust(w) for cell, w in zip(row[:4], widths, strict=True)) + "  " + row[4])
        counts = {k: sum(v == k for v in plan.values()) for k in ("new", "done", "failed", "retry", "rerun")}
        todo = counts["new"] + counts["retry"] + counts["rerun"]
        for study in searches:
            sr = study.search
            n = len(study.cases) or 1
            print(f"search {study.name}: {', '.join(sr.optimizers)} x {len(sr.seeds)} seed(s) x {n} case(s) x "
                  f"{sr.budget} evaluations = {len(sr.slots) * n * sr.budget} runs at most (those in the store are "
                  "not run again)")
        print(f"\n{len(runs)} runs in {len(studies)} studies, {len(plan)} distinct: {counts['new']} new, "
              f"{counts['done']} complete, {counts['failed'] + counts['retry']} failed before; "
              f"{todo} would run (store {store.path}).")
        print(f"Estimated cost on {args.jobs} worker(s): {cost.describe()}"
              + (" (needs --yes)." if cost.too_big else "."))
        return EXIT_OK
    todo = sum(v in ("new", "retry", "rerun") for v in plan.values())
    if todo > HUGE_RUNS and not _confirm(
            f"{todo} runs would be computed (more than {HUGE_RUNS}) for {len(studies)} "
            f"stud{'y' if len(studies) == 1 else 'ies'} into {store.path} (check the grid with --dry-run)", args.yes):
        return EXIT_OK
    if cost.too_big and not _confirm(
            f"{todo} runs would take {cost.describe()} on {args.jobs} worker(s), more than the "
            f"{MAX_SECONDS / 3600:g} h or {MAX_BYTES / 1e9:g} GB that run without asking "
            "(check simulation.t_final and dt with --dry-run)", args.yes):
        return EXIT_OK
    rerun = sum(v == "rerun" for v in plan.values())
    if rerun and not _confirm(f"--force would replace {rerun} complete runs in {store.path}", args.yes):
        return EXIT_OK
    again = "tsm run " + " ".join(shlex.quote(str(s)) for s in args.specs)
    if str(store.path) != str(DEFAULT_STORE):
        again += f" --store {shlex.quote(str(store.path))}"
    summary = Summary(store=store.path)
    if runs or not searches:
        try:
            summary = run_planned(runs, store, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                                  force=args.force, retry_failed=args.retry_failed, wait=args.wait,
                                  floor=not args.no_floor, commit_every=args.commit_every, members=members)
        except RunnerError as exc:
            raise CLIError(str(exc)) from exc
        print(describe(summary), file=sys.stderr)
    if not summary.interrupted:
        for study in searches:
            summary = _search(study, store, args, summary)
            if summary.interrupted:
                break
    if summary.interrupted:
        name = signal.Signals(summary.signal).name if summary.signal else "interrupted"
        print(f"Stopped by {name}. Every completed run is saved; to resume, run the same command again:\n  {again}",
              file=sys.stderr)
        return 128 + summary.signal if summary.signal else EXIT_INTERRUPTED
    if summary.any_failed:
        shown = ", ".join(summary.failed_ids[:5]) + (" ..." if len(summary.failed_ids) > 5 else "")
        print(f"{len(summary.failed_ids)} run(s) failed: {shown}. See the error with `tsm show RUN_ID`; "
              f"re-run them with:\n  {again} --retry-failed", file=sys.stderr)
        return EXIT_FAILED_RUNS
    return EXIT_OK


def _search(study, store, args, summary):
    """Run the search of ``study`` (pipeline.search_runs) and fold what it did into ``summary``."""
    from .pipeline.runner import RunnerError
    from .pipeline.search import SearchError
    from .pipeline.search_runs import describe_search, run_search

    try:
        result = run_search(study, store, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                            floor=not args.no_floor, retry_failed=args.retry_failed,
                            log=lambda text: print(text, file=sys.stderr, flush=True), quiet=True)
    except (RunnerError, SearchError) as exc:
        raise CLIError(str(exc)) from exc
    print(describe_search(result, study), file=sys.stderr)
    summary.interrupted, summary.signal = result.interrupted, result.signal
    summary.failed_ids += [rid for rid in result.failed_ids if rid not in summary.failed_ids]
    return summary


def _replay_worst(searches, studies, args) -> int:
    """``tsm run SPEC --case worst``: simulate the worst stored evaluation of each search again, in this process,
    and compare its run id and every metric with the store's, bit for bit."""
    import math

    from .pipeline.runner import RunnerError, execute_run
    from .pipeline.search_runs import worst_run

    if not searches:
        raise CLIError(f"--case worst replays the worst case of a search, and no study among "
                       f"{', '.join(s.name for s in studies)} has a search: block")
    store = open_store(args.store)
    same = True
    for study in searches:
        try:
            run = worst_run(study, store)
        except RunnerError as exc:
            raise CLIError(str(exc)) from None
        stored = store.record(run.run_id)
        rec = execute_run(run.run_id, run.config.model_dump(mode="json"), floor=not args.no_floor)
        names = [k for k in stored["metrics"] if k in rec["metrics"]]
        differ = [k for k in names if not (rec["metrics"][k] == stored["metrics"][k]
                                           or math.isnan(rec["metrics"][k]) and math.isnan(stored["metrics"][k]))]
        ok = rec["status"] == stored["status"] and not differ and rec["run_id"] == run.run_id
        same &= ok
        obj = study.search.objective
        print(f"{study.name}: worst case {run.run_id} (case {run.case}, member {run.replicate}); "
              f"{obj.text()}: {obj.value(rec['metrics'], rec['status']):.6g}")
        for k in names:
            print(f"  metrics.{k:<28} stored {stored['metrics'][k]!r:<24} replayed {rec['metrics'][k]!r}")
        verdict = "identical to the store, bit for bit" if ok else "DIFFERS: " + ", ".join(differ or ["status"])
        print(f"  replayed: status {rec['status']}, {verdict}")
    return EXIT_OK if same else EXIT_FAILED_RUNS


# --- ls / show -------------------------------------------------------------------------------

_DEFAULT_METRICS = ("metrics.torque_norm_integral", "metrics.torque_norm_l2", "metrics.max_abs_ee")
_HIDDEN = {"shard", "started", "finished", "host", "package_version", "git_commit", "error", "reason",
           "sim_wall_time", "run_time", "steps", "t_stop", "diagnostics_error", "floor_error", "replicate"}


def quote_columns(expr: str, columns) -> str:
    """Wrap column names that are not identifiers (``controller.epsilon``) in backticks for DataFrame.query."""
    names = sorted((c for c in columns if not str(c).isidentifier()), key=len, reverse=True)
    if not names:
        return expr
    pattern = re.compile(r"(?<![\w.`])(?:" + "|".join(map(re.escape, names)) + r")(?![\w`\[])")
    parts = re.split(r"(`[^`]*`|'[^']*'|\"[^\"]*\")", expr)
    for i in range(0, len(parts), 2):
        parts[i] = pattern.sub(lambda m: f"`{m.group(0)}`", parts[i])
    return "".join(parts)


def _select_columns(df, patterns: list[str] | None):
    if patterns:
        cols = []
        for pat in patterns:
            for item in pat.split(","):
                matched = [c for c in df.columns if fnmatch.fnmatchcase(c, item.strip())]
                if not matched:
                    raise CLIError(f"--columns: no column matches {item.strip()!r} (see `tsm ls --list-columns`)")
                cols += [c for c in matched if c not in cols]
        return cols
    varied = [c for c in df.columns if c not in _HIDDEN and c not in ("run_id", "study", "case", "status")
              and not c.startswith("metrics.") and df[c].nunique(dropna=False) > 1]
    head = [c for c in ("run_id", "study", "case", "status") if c in df.columns]  # no status: no run stored yet
    return [*head, *varied[:8], *(c for c in _DEFAULT_METRICS if c in df.columns)]


_QUOTED = re.compile(r"`[^`]*`|'[^']*'|\"[^\"]*\"")
_NAME = re.compile(r"(?<![\w.])[A-Za-z_][\w.]*(?:\[\d+\])*")
_QUERY_WORDS = {"and", "or", "not", "in", "is", "True", "False", "None", "true", "false", "nan", "inf"}


def unknown_columns(expr: str, columns) -> str:
    """For a failed --where: each name in ``expr`` that is no column, with the closest column names."""
    columns = [str(c) for c in columns]
    known = set(columns)
    out = []
    for name in dict.fromkeys(_NAME.findall(_QUOTED.sub(" ", expr))):
        if name in known or name in _QUERY_WORDS or keyword.iskeyword(name):
            continue
        below = [c for c in columns if c.startswith(name + ".")][:5]
        section, _, last = name.rpartition(".")
        siblings = {c.rpartition(".")[2]: c for c in columns if c.rpartition(".")[0] == section} if section else {}
        close = [siblings[c] for c in difflib.get_close_matches(last, list(siblings), n=3, cutoff=0.6)] or \
            difflib.get_close_matches(name, columns, n=3, cutoff=0.6)
        hint = (f"it is a section; its columns include {', '.join(map(repr, below))}" if below else
                f"did you mean {' or '.join(map(repr, close))}?" if close else "no column is close")
        out.append(f"no column {name!r} in the index ({hint})")
    return "; ".join(out)


def cmd_ls(args) -> int:
    import pandas as pd

    store = open_store(args.store)
    df = store.index()
    if args.list_columns:
        for col in df.columns:
            print(f"{col}  [{df[col].dtype}]")
        return EXIT_OK
    if args.study:
        _unknown("study", args.study, df["study"].unique(), store.path, "studies")
        df = df[df["study"].isin(args.study)]
    if args.case:
        _unknown("case", args.case, df["case"].unique(), f"{store.path}" + (" for these studies" if args.study else ""))
        df = df[df["case"].isin(args.case)]
    if args.status:
        df = df[df["status"].isin(args.status)]
    if args.where:
        if "__" in _QUOTED.sub("", args.where) or "@" in args.where:
            # DataFrame.query follows attributes: dunders and @locals would reach Python objects
            raise CLIError(f"--where {args.where!r}: names with '__' and '@' variables are not allowed; "
                           "compare columns with values, e.g. \"controller.epsilon > 0.1 and status == 'ok'\"")
        try:
            df = df.query(quote_columns(args.where, df.columns))
        except Exception as exc:
            hint = unknown_columns(args.where, df.columns)
            raise CLIError(f"--where {args.where!r}: " + (f"{hint}. `tsm ls --list-columns` lists the columns."
                           if hint else f"not a valid pandas query on the index: {exc}")) from None
    if args.unique:
        df = df.drop_duplicates("run_id")
    cols = _select_columns(df, args.columns)
    out = df[cols] if args.limit is None else df[cols].head(args.limit)
    if args.format == "csv":
        out.to_csv(sys.stdout, index=False)
    elif args.format == "json":
        print(out.to_json(orient="records", indent=1))
    else:
        with pd.option_context("display.max_rows", None, "display.max_columns", None, "display.width", 250,
                               "display.float_format", "{:.6g}".format):
            print(out.to_string(index=False) if len(out) else "(no runs match)")
        print(f"\n{len(out)} of {len(df)} rows" if len(out) < len(df) else f"\n{len(df)} rows",
              file=sys.stderr)
    return EXIT_OK


def resolve_run(store: ResultStore, prefix: str) -> str:
    """The run id that starts with ``prefix``; CLIError with the closest ids if there is none or several."""
    ids = store.run_ids()
    matches = [rid for rid in ids if rid.startswith(prefix)]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise CLIError(f"{prefix!r} matches {len(matches)} runs ({', '.join(matches[:5])}"
                       f"{' ...' if len(matches) > 5 else ''}); give more characters")
    heads = {rid[: len(prefix)]: rid for rid in ids}
    close = [heads[h] for h in difflib.get_close_matches(prefix, list(heads), n=3, cutoff=0.6)]
    hint = f" Did you mean {' or '.join(map(repr, close))}?" if close else ""
    raise CLIError(f"no run id starts with {prefix!r} in {store.path} ({len(ids)} runs).{hint} "
                   "`tsm ls --columns run_id study case` lists them.")


def cmd_show(args) -> int:
    import yaml

    store = open_store(args.store)
    rid = resolve_run(store, args.run_id)
    rec = store.record(rid)
    idx = store.index()
    members = idx[idx["run_id"] == rid][["study", "case", "replicate"]].to_dict("records")
    config = json.loads(rec["config"])
    if args.json:
        print(json.dumps({**rec, "config": config, "members": members}, indent=1, default=str))
        return EXIT_OK
    print(f"run {rid}: {rec.get('status')}" + (f" ({rec['reason']})" if rec.get("reason") else ""))
    for m in members:
        print(f"  in study {m['study']}, case {m['case']}, replicate {m['replicate']}")
    if rec.get("t_stop") is not None:
        print(f"  simulated to t = {rec['t_stop']:g} s in {rec.get('sim_wall_time', float('nan')):.3g} s "
              f"({rec.get('steps')} control steps); whole run {rec.get('run_time', float('nan')):.3g} s")
    print(f"  host {rec.get('host')}, pid {rec.get('pid')}, {rec.get('started')} .. {rec.get('finished')}; "
          f"tsm-pipeline {rec.get('package_version')}, git {rec.get('git_commit') or 'unknown'}")
    for key in ("diagnostics_error", "floor_error"):
        if rec.get(key):
            print(f"  {key.replace('_', ' ')}: {rec[key]}")
    if rec.get("error"):
        print(f"\nerror: {rec['error']}")
        if rec.get("traceback"):
            print(textwrap.indent(rec["traceback"].rstrip(), "  "))
    if rec["metrics"]:
        print("\nmetrics:")
        width = max(map(len, rec["metrics"]))
        for k, v in sorted(rec["metrics"].items()):
            print(f"  {k.ljust(width)}  {v:.6g}" if isinstance(v, float) else f"  {k.ljust(width)}  {v}")
    if not args.no_config:
        print("\nconfig (resolved):")
        print(textwrap.indent(yaml.safe_dump(config, sort_keys=False, default_flow_style=None).rstrip(), "  "))
    return EXIT_OK


def cmd_report(args) -> int:
    from .report import build_report
    from .report.catalog import STUDY_NAMES

    # The default store may not exist yet: the report then lists every study with the command that runs it.
    # Any other missing path is a typo.
    store = open_store(args.store, missing_ok=Path(args.store) == DEFAULT_STORE)
    if args.studies:
        stored = store.index()["study"].unique() if store.exists() else []
        _unknown("study", args.studies, [*STUDY_NAMES, *stored], f"{store.path} or the report's known studies",
                 "studies")
    out = report_folder(Path(args.out))
    if not store.exists():
        print(f"no store at {store.path} yet: the report lists the command that runs each study", file=sys.stderr)
    try:
        print(build_report(store.path, out, args.studies or None, pdf=args.pdf, processes=args.jobs,
                           compute_floors=args.compute_floors))
    except OSError as exc:  # the folder filled up or became read-only while the report was written
        if exc.filename is None or not Path(exc.filename).resolve().is_relative_to(out.resolve()):
            raise
        raise CLIError(f"--out {out}: cannot write {exc.filename}: {exc.strerror or exc}. Free some space (or give "
                       "the permission), or give another --out, and run tsm report again") from None
    return EXIT_OK


def report_folder(out: Path) -> Path:
    """The report folder ``out``, created with its parents (as mkdir -p); CLIError if it cannot hold a report."""
    what = "the report writes index.html, index.md and figures/ into a folder"
    if out.is_symlink() and not out.exists():
        raise CLIError(f"--out {out} is a symbolic link to a missing folder: create its target, or give another "
                       "--out")
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out {out} is a file, not a folder: {what}; give a folder, e.g. --out {out}_report")
    ancestor = next(p for p in out.absolute().parents if p.exists())
    if not ancestor.is_dir():
        raise CLIError(f"--out {out}: {ancestor} is a file, so no folder can be made inside it; {what}: give a "
                       "path outside it")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CLIError(f"--out {out}: cannot create the report folder: {exc.strerror or exc}. Give a folder you "
                       "can write to") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise CLIError(f"--out {out}: the folder is not writable (permission denied): give a folder you can write "
                       f"to, e.g. --out {DEFAULT_REPORTS}, or make it writable (chmod u+w {out})")
    return out


# --- rm / gc ---------------------------------------------------------------------------------


def _size(n: float) -> str:
    return f"{n / 1e6:.3g} MB" if n >= 1e5 else f"{n / 1e3:.3g} kB"


def cmd_rm(args) -> int:
    from .store.housekeeping import plan_removal, remove

    if not args.run_ids and not args.study:
        raise CLIError("give the run ids to remove, or --study NAME")
    if args.with_runs and not args.study:
        raise CLIError("--with-runs goes with --study: it removes the runs that only those studies hold")
    store = open_store(args.store)
    ids = [resolve_run(store, prefix) for prefix in args.run_ids]
    if args.study:
        _unknown("study", args.study, store.index()["study"].unique(), store.path, "studies")
    plan = plan_removal(store, ids, args.study or [], args.with_runs)
    what = (f"remove {len(plan.runs)} run(s) and {plan.memberships} study membership(s) from {store.path}"
            + (f" (studies {', '.join(args.study)})" if args.study else ""))
    if args.dry_run:
        print(f"would {what}:" + "".join(f"\n  {rid}" for rid in plan.runs))
        return EXIT_OK
    if not _confirm(what[0].upper() + what[1:], args.yes):
        return EXIT_OK
    with store.writer(wait=args.wait) as writer:
        done = remove(writer, ids, args.study or [], args.with_runs)
    print(f"removed {len(done.runs)} run(s) and {done.memberships} membership(s) from {store.path}; "
          f"{done.orphans} stored run(s) belong to no study (a later `tsm run` of their study reuses them). "
          "Their data stays on disk until `tsm gc`.", file=sys.stderr)
    return EXIT_OK


def cmd_gc(args) -> int:
    from .store.housekeeping import plan_gc

    if args.compiled_cache:
        return _gc_compiled_cache(args.dry_run)
    store = open_store(args.store)
    if args.dry_run:
        victims = plan_gc(store)
        print(f"would delete {len(victims)} shard file(s) that no run links to "
              f"({_size(sum(n for _, n in victims))}):" + "".join(f"\n  {p}" for p, _ in victims))
        return EXIT_OK
    with store.writer(wait=args.wait) as writer:
        victims = writer.drop_unreferenced_shards()
    print(f"deleted {len(victims)} shard file(s) that no run links to, {_size(sum(n for _, n in victims))} "
          f"freed ({store.path})", file=sys.stderr)
    return EXIT_OK


def _gc_compiled_cache(dry_run: bool) -> int:
    import shutil

    from ._jit_cache import CACHE_DIR, stale_cache_dirs

    stale = stale_cache_dirs()
    size = _size(sum(n for _, n in stale))
    if dry_run:
        print(f"would delete {len(stale)} compiled-code cache director(y/ies) of other core versions ({size}); "
              f"kept: {CACHE_DIR}" + "".join(f"\n  {d}" for d, _ in stale))
        return EXIT_OK
    for d, _ in stale:
        shutil.rmtree(d, ignore_errors=True)
    print(f"deleted {len(stale)} compiled-code cache director(y/ies) of other core versions, {size} freed; "
          f"kept: {CACHE_DIR}", file=sys.stderr)
    return EXIT_OK


# --- parser ----------------------------------------------------------------------------------


def _number(what: str, least: float, whole: bool = True, above: bool = False, unit: str = "", fix: str = ""):
    """An argparse ``type``: a finite number >= ``least`` (> with ``above``), else a message with the rule and fix."""
    rule = f"{'>' if above else '>='} {least:g}"

    def parse(text: str) -> float:
        try:
            value = int(text) if whole else float(text)
        except ValueError:
            value = None
        if value is None or not math.isfinite(value) or value < least or (above and value == least):
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {what}: give a {'whole ' if whole else ''}number"
                                             f"{unit} {rule}{fix}")
        return value

    return parse


def _given(what: str, example: str):
    """An argparse ``type``: a non-empty text (an empty path would mean the current folder, an empty id every run)."""

    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"an empty {what}: give {example}")
        return text

    return parse


_SPEC = _given("study file path", "a YAML file, e.g. experiments/exp1.yaml")
_RUN_ID = _given("run id", "a run id or a unique prefix of one (`tsm ls --columns run_id` lists them)")
_WAIT = _number("time to wait", 0, whole=False, unit=" of seconds", fix=", or --wait alone to wait without limit")
_JOBS = _number("number of processes", 1)

_RUN_EXAMPLES = """examples:
  tsm run experiments/exp1.yaml                   run what is missing, 2 workers, into store/results.h5
  tsm run experiments/*.yaml --jobs 1             all studies, one worker
  tsm run experiments/exp2.yaml --dry-run         show the run table and how many runs are new
  tsm run experiments/exp3.yaml --retry-failed    re-run the runs that failed before
  tsm run experiments/exp1.yaml --force --yes     recompute and replace complete runs
  tsm run experiments/*.yaml --executor dask --scheduler tcp://127.0.0.1:8786
  tsm run experiments/exp1.yaml --store /tmp/x.h5 --wait   queue behind another writer of that store
  tsm run experiments/worst_case.yaml             a search: block: its searches, resumed from the store
  tsm run experiments/worst_case.yaml --case worst   replay the worst case found, checked bit for bit
"""
_VALIDATE_EXAMPLES = """examples:
  tsm validate experiments/*.yaml                 expand and validate every run; no simulation
"""
_LS_EXAMPLES = """examples:
  tsm ls                                          every run of store/results.h5
  tsm ls --study exp2 --status ok
  tsm ls --where "controller.kind == 'tsm' and metrics.torque_norm_l2 < 300"
  tsm ls --study ablation_epsilon --columns run_id 'controller.epsilon' 'metrics.*'
  tsm ls --list-columns                           the column names and dtypes
  tsm ls --format csv > runs.csv
"""
_SHOW_EXAMPLES = """examples:
  tsm show 686b71bd63e5ae94                       config, status, metrics (and traceback if failed)
  tsm show 686b                                   a unique prefix is enough
  tsm show 686b --json
"""
_REPORT_EXAMPLES = """examples:
  tsm report                                      all studies of store/results.h5 into reports/
  tsm report exp1 exp2 --out reports/paper
  tsm report --pdf                                PDF copies of the figures too
"""
_RM_EXAMPLES = """examples:
  tsm rm 686b71bd63e5ae94 1f0c --yes              remove two runs (ids or unique prefixes)
  tsm rm --study ablation_epsilon --dry-run       what removing the study's membership would do
  tsm rm --study ablation_epsilon --with-runs -y  and the runs no other study holds
"""
_GC_EXAMPLES = """examples:
  tsm gc --dry-run                                the shard files no run links to, and their size
  tsm gc                                          delete them (e.g. after --force or tsm rm)
  tsm gc --compiled-cache                         delete numba's compiled code of older core versions
"""


def build_parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    parser = argparse.ArgumentParser(
        prog="tsm", parents=[common], formatter_class=fmt,
        description="Declarative studies of Galicki's TSM controllers: expand, run in parallel, store in HDF5.",
        epilog="examples:\n  tsm validate experiments/*.yaml\n  tsm run experiments/exp1.yaml\n  tsm ls --study exp1\n"
               "  tsm show RUN_ID\n  tsm gc\n\nRun `tsm COMMAND --help` for the options and examples of a command.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def store_opt(p):
        p.add_argument("--store", default=str(DEFAULT_STORE), metavar="PATH",
                       type=_given("store path", f"the store file, e.g. --store {DEFAULT_STORE} (the default)"),
                       help=f"result store (default {DEFAULT_STORE})")

    p = sub.add_parser("run", parents=[common], formatter_class=fmt, epilog=_RUN_EXAMPLES,
                       help="run the missing runs of study specs", description="Expand the studies, skip runs "
                       "complete in the store, run the rest on worker processes and store them.")
    p.add_argument("specs", nargs="+", metavar="SPEC", type=_SPEC, help="study YAML files")
    store_opt(p)
    p.add_argument("--jobs", "-j", type=_JOBS, default=2, metavar="N", help="worker processes (default 2)")
    p.add_argument("--force", action="store_true", help="re-run runs that are complete in the store")
    p.add_argument("--retry-failed", action="store_true", help="re-run runs that failed before")
    p.add_argument("--dry-run", action="store_true", help="print the run table and how many runs are new; run nothing")
    p.add_argument("--executor", choices=("local", "dask"), default="local", help="local process pool (default) "
                   "or an existing Dask cluster")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address for --executor dask")
    p.add_argument("--wait", nargs="?", const=True, default=False, type=_WAIT, metavar="SECONDS",
                   help="if another tsm run writes to the store, wait for it (for SECONDS, or without limit)")
    p.add_argument("--no-floor", action="store_true",
                   help="store runs without the A-optimal perfect tracker's metrics (metrics.floor_*)")
    p.add_argument("--case", choices=("worst",), help="worst: replay the worst case the search of each study with a "
                   "search: block has stored, and check it against the store bit for bit (nothing is stored)")
    p.add_argument("--sample", type=_number("sample number", 0, fix=" (samples are numbered from 0)"), metavar="K",
                   help="run only Monte Carlo sample K (0-based) of studies with a sample: block (drawn from the "
                   "study seed and K alone: the same ids as in the whole study)")
    p.add_argument("--commit-every", type=_number("commit interval", 0, whole=False, above=True, unit=" of seconds"),
                   default=5.0, metavar="SECONDS",
                   help="publish finished runs to the store at least this often (default 5); a kill loses at most "
                        "the runs finished since the last commit")
    p.add_argument("--yes", "-y", action="store_true",
                   help=f"do not ask before --force replaces complete runs or before more than {HUGE_RUNS} runs")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("validate", parents=[common], formatter_class=fmt, epilog=_VALIDATE_EXAMPLES,
                       help="expand and validate study specs", description="Expand every study and validate each "
                       "run's configuration; print the number of runs per study.")
    p.add_argument("specs", nargs="+", metavar="SPEC", type=_SPEC)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("ls", parents=[common], formatter_class=fmt, epilog=_LS_EXAMPLES,
                       help="list the runs in the store", description="Print the run index as a table. Column "
                       "names are dotted config paths (controller.epsilon), metrics.* and run columns.")
    store_opt(p)
    p.add_argument("--study", action="append", help="only this study (repeatable)")
    p.add_argument("--case", action="append", help="only this case (repeatable)")
    p.add_argument("--status", action="append", choices=("ok", "diverged", "failed"), help="only this status")
    p.add_argument("--where", metavar="QUERY", help="a pandas query; dotted names need no backticks")
    p.add_argument("--columns", nargs="+", metavar="COL", help="columns to show (glob patterns allowed)")
    p.add_argument("--list-columns", action="store_true", help="print the column names and dtypes")
    p.add_argument("--unique", action="store_true", help="one row per run (a run can belong to several studies)")
    p.add_argument("--limit", type=_number("number of rows", 1, fix="; leave --limit out for every row"),
                   metavar="N", help="show the first N rows")
    p.add_argument("--format", choices=("table", "csv", "json"), default="table")
    p.set_defaults(func=cmd_ls)

    p = sub.add_parser("show", parents=[common], formatter_class=fmt, epilog=_SHOW_EXAMPLES,
                       help="show one run", description="Print a run's status, provenance, metrics, error and "
                       "resolved configuration.")
    p.add_argument("run_id", metavar="RUN_ID", type=_RUN_ID, help="a run id or a unique prefix of one")
    store_opt(p)
    p.add_argument("--json", action="store_true", help="print everything as JSON")
    p.add_argument("--no-config", action="store_true", help="leave out the configuration")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("report", parents=[common], formatter_class=fmt, epilog=_REPORT_EXAMPLES,
                       help="build the report (figures, tables) from the store",
                       description="Build the report from stored runs (tsm_pipeline.report.build_report).")
    p.add_argument("studies", nargs="*", metavar="STUDY", help="studies to report (default: all)")
    store_opt(p)
    p.add_argument("--out", default=str(DEFAULT_REPORTS), metavar="DIR",
                   type=_given("report folder", f"a folder, e.g. --out {DEFAULT_REPORTS} (the default)"),
                   help=f"output folder, created with its parents if missing (default {DEFAULT_REPORTS}/)")
    p.add_argument("--pdf", action="store_true", help="also write a PDF copy of every figure")
    p.add_argument("--compute-floors", action="store_true",
                   help="optimise the least-torque floors of a setting of the paper's experiments other than the "
                   "shipped one (about 80 s of CPU per setting, then cached); without it such a setting has none")
    p.add_argument("--jobs", "-j", type=_JOBS, default=None, metavar="N",
                   help="processes that draw the figures (default: the CPUs, at most 4); unchanged figures are "
                        "not drawn again")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("rm", parents=[common], formatter_class=fmt, epilog=_RM_EXAMPLES,
                       help="remove runs, or a study's membership, from the store",
                       description="Remove runs (and their memberships) or the memberships of a study from the "
                       "store's catalogue, published atomically like a commit. The data stays on disk until "
                       "`tsm gc`.")
    p.add_argument("run_ids", nargs="*", metavar="RUN_ID", type=_RUN_ID, help="run ids or unique prefixes")
    store_opt(p)
    p.add_argument("--study", action="append", metavar="NAME", help="remove this study's membership (repeatable)")
    p.add_argument("--with-runs", action="store_true", help="with --study: also remove the runs no other study holds")
    p.add_argument("--dry-run", action="store_true", help="print what would be removed; change nothing")
    p.add_argument("--yes", "-y", action="store_true", help="do not ask for confirmation")
    p.add_argument("--wait", nargs="?", const=True, default=False, type=_WAIT, metavar="SECONDS",
                   help="if another tsm process writes to the store, wait for it")
    p.set_defaults(func=cmd_rm)

    p = sub.add_parser("gc", parents=[common], formatter_class=fmt, epilog=_GC_EXAMPLES,
                       help="delete shard files that no run links to",
                       description="Publish a catalogue that lists only the shards its runs link to, then delete "
                       "the other shard files (superseded by --force, or left by tsm rm).")
    store_opt(p)
    p.add_argument("--dry-run", action="store_true", help="print the files that would go; change nothing")
    p.add_argument("--compiled-cache", action="store_true",
                   help="instead of shards: delete the compiled-code cache of every other core version "
                   "(README, Compiled-code cache); the store is not opened")
    p.add_argument("--wait", nargs="?", const=True, default=False, type=_WAIT, metavar="SECONDS",
                   help="if another tsm process writes to the store, wait for it")
    p.set_defaults(func=cmd_gc)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tsm`` console script; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    debug = "--debug" in argv
    from .pipeline.study import StudyError
    from .store import StoreError

    for sig in (signal.SIGTERM, signal.SIGHUP):  # unwind like Ctrl-C: `finally` blocks stop what was started
        signal.signal(sig, _stop)
    try:
        code = args.func(args)
        sys.stdout.flush()  # here, so that a closed pipe is seen below and not at exit
        return code
    except BrokenPipeError:  # `tsm ls | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Stopped as exc:
        print(f"stopped by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except (CLIError, StudyError, StoreError) as exc:
        if debug:
            raise
        _err(f"tsm {args.command}: error: {exc}")
        return EXIT_USAGE
    except Exception as exc:
        if debug:
            raise
        _err(f"tsm {args.command}: unexpected error: {type(exc).__name__}: {exc} (run again with --debug for the "
             "traceback)")
        return EXIT_USAGE


def _run_as_module() -> Any:  # python -m tsm_pipeline.cli
    sys.exit(main())


if __name__ == "__main__":
    _run_as_module()
