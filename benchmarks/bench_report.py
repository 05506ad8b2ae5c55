"""The report's build time: a first build (nothing cached) and a rebuild of the same store (issue 13 item 3).

    python benchmarks/bench_report.py [--store store/results.h5] [--studies exp1 exp2 ...] [--jobs N] [--pdf]
                                      [--repeats 1] [--baseline DIR] [--profile N]

Each build runs in a fresh interpreter, as ``tsm report`` does: its wall time and CPU time (its own and its
drawing processes') are measured from outside, with the load average before and after (the machine is shared).
The first build goes into an empty output folder (no figure of an earlier build, no cached perfect-tracker
torque); the rebuild goes into the same folder with nothing changed. Inside each build the time of each phase
(imports, reading and the sections, drawing what is left to draw once the sections are built, the pages) and the
CPU time of each figure drawn are printed, the slowest first.

``--baseline DIR`` also times another source tree of the package (e.g. ``git archive <commit> tsm_pipeline docs |
tar -x -C DIR``), alternated with this one in the same run, so old and new see the same machine load.
``--profile N`` profiles a first build in this process with cProfile (figures drawn in this process) and prints
the N costliest functions by cumulative and by own time.

The default studies are the paper's (the experiments, the ablations, the step-size sweep, the "as printed"
variants) that are in the store.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ("exp1", "exp2", "exp3", "ablation_objective", "ablation_epsilon", "ablation_noise", "step_size",
         "as_printed")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


# --- the child: one build, timed from inside ---------------------------------------------------------------


def child(store: str, out: str, studies: list[str], jobs: int | None, pdf: bool) -> None:
    """Build the report and print one JSON line: the phases and every drawn figure's time."""
    t0 = time.perf_counter()
    src = os.environ.get("BENCH_REPORT_SRC")
    if src:  # import the package from that tree, not from the editable install of this checkout
        sys.meta_path[:] = [f for f in sys.meta_path if "__editable__" not in getattr(f, "__module__", "")]
        sys.path.insert(0, src)
    build_mod = importlib.import_module("tsm_pipeline.report.build")  # the module (the package exports a function)
    render_mod = importlib.import_module("tsm_pipeline.report.render")

    phases: dict[str, float] = {"imports": time.perf_counter() - t0}
    cpu: dict[str, float] = {"imports": time.process_time()}
    marks = {"start": time.perf_counter(), "start_cpu": time.process_time()}
    figures: dict[str, float] = {}
    def timed(fn):
        def wrapper(*args, **kwargs):
            marks["render"], marks["render_cpu"] = time.perf_counter(), time.process_time()
            stats = fn(*args, **kwargs)
            marks["rendered"], marks["rendered_cpu"] = time.perf_counter(), time.process_time()
            figures.update(getattr(stats, "seconds", {}) or {})  # per-figure CPU, where the tree records them
            marks["drawn"], marks["skipped"] = len(stats.drawn), len(stats.skipped)
            return stats
        return wrapper

    if hasattr(build_mod, "Drawing"):  # figures drawn while the sections are built: time the wait at the end
        build_mod.Drawing.finish = timed(build_mod.Drawing.finish)
    else:  # figures drawn after the sections
        build_mod.render = timed(build_mod.render)
    report = build_mod.build(store, out, studies, pdf=pdf, processes=jobs)
    end, end_cpu = time.perf_counter(), time.process_time()
    phases["store reads and sections"] = marks["render"] - marks["start"]
    phases["figures (what is left)"] = marks["rendered"] - marks["render"]
    phases["pages and publish"] = end - marks["rendered"]
    cpu["store reads and sections"] = marks["render_cpu"] - marks["start_cpu"]
    cpu["figures (what is left)"] = marks["rendered_cpu"] - marks["render_cpu"]
    cpu["pages and publish"] = end_cpu - marks["rendered_cpu"]
    print(json.dumps({"phases": phases, "phases_cpu": cpu, "figures": figures, "drawn": marks["drawn"],
                      "skipped": marks["skipped"],
                      "processes": report.rendered.processes if report.rendered else 1,
                      "package": str(Path(render_mod.__file__).parents[2])}))


# --- the parent: fresh interpreters, timed from outside ----------------------------------------------------


def timed_build(src: Path, store: str, out: Path, studies: list[str], jobs: int | None, pdf: bool) -> dict:
    """One build in a fresh interpreter with ``src`` first on the path: wall, CPU (with its workers), its JSON."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--store", store, "--out", str(out),
           "--studies", *studies, *(["--jobs", str(jobs)] if jobs else []), *(["--pdf"] if pdf else [])]
    env = {**os.environ, "BENCH_REPORT_SRC": str(src)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = _load()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        sys.exit(f"the build failed ({src}):\n{proc.stderr}")
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    warnings = [line for line in proc.stderr.splitlines() if "Warning" in line]
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {**info, "src": str(src), "wall": wall, "cpu": cpu,
            "load_before": load, "load_after": _load(), "warnings": warnings}


def show(name: str, what: str, r: dict, top: int) -> None:
    assert Path(r["package"]) == Path(r["src"]), f"{name} imported the package from {r['package']}"
    print(f"{name:9s} {what:12s} wall {r['wall']:6.1f} s  CPU {r['cpu']:6.1f} s  drawn {r['drawn']:3d}  "
          f"unchanged {r['skipped']:3d}  processes {r['processes']}  (load average before {r['load_before']}, "
          f"after {r['load_after']})")
    cpu = r.get("phases_cpu", {})
    print("          phases (wall/CPU of the main process): "
          + ", ".join(f"{k} {v:.2f}/{cpu.get(k, float('nan')):.2f} s" for k, v in r["phases"].items()))
    if r["figures"]:
        slowest = sorted(r["figures"].items(), key=lambda kv: -kv[1])
        print(f"          figures: {len(slowest)} drawn in {sum(r['figures'].values()):.1f} s of CPU; slowest [s]: "
              + ", ".join(f"{k} {v:.2f}" for k, v in slowest[:top]))
    for w in r["warnings"][:3]:
        print(f"          stderr: {w.strip()}")


def profile(store: str, studies: list[str], top: int, pdf: bool) -> None:
    """cProfile of a first build drawn in this process."""
    import cProfile
    import pstats

    from tsm_pipeline.report.build import build

    with tempfile.TemporaryDirectory() as tmp:
        prof = cProfile.Profile()
        prof.enable()
        build(store, Path(tmp) / "out", studies, pdf=pdf, processes=1)
        prof.disable()
    stats = pstats.Stats(prof)
    for key in ("cumulative", "tottime"):
        print(f"--- first build in one process, by {key} time (load average {_load()})")
        stats.sort_stats(key).print_stats(top)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", default=str(ROOT / "store" / "results.h5"))
    ap.add_argument("--studies", nargs="*", default=None, help="default: the paper's studies in the store")
    ap.add_argument("--jobs", type=int, default=None, help="drawing processes (default: the report's default)")
    ap.add_argument("--pdf", action="store_true", help="PDF copies too")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--baseline", type=Path, default=None, help="another source tree, timed alternately")
    ap.add_argument("--profile", type=int, default=0, metavar="N", help="cProfile a first build; print N rows")
    ap.add_argument("--top", type=int, default=8, help="slowest figures shown per build")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.store, args.out, args.studies, args.jobs, args.pdf)
        return
    if args.studies is None:
        from tsm_pipeline.store import ResultStore

        stored = set(ResultStore(args.store).index()["study"])
        args.studies = [s for s in PAPER if s in stored]
    if args.profile:
        profile(args.store, args.studies, args.profile, args.pdf)
        return
    trees = [("this", ROOT)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    print(f"store {args.store}; studies {' '.join(args.studies)}; jobs {args.jobs or 'default'}; "
          f"pdf {args.pdf}; {os.cpu_count()} CPUs")
    results: dict[str, list[tuple[dict, dict]]] = {name: [] for name, _ in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for name, src in trees if rep % 2 == 0 else trees[::-1]:  # alternate who goes first
                out = Path(tmp) / f"{name}-{rep}"
                shutil.rmtree(out, ignore_errors=True)
                first = timed_build(src, args.store, out, args.studies, args.jobs, args.pdf)
                show(name, "first build", first, args.top)
                again = timed_build(src, args.store, out, args.studies, args.jobs, args.pdf)
                show(name, "rebuild", again, args.top)
                results[name].append((first, again))
    print("summary (best of the repeats):")
    for name, runs in results.items():
        fw, fc = min(f["wall"] for f, _ in runs), min(f["cpu"] for f, _ in runs)
        rw, rc = min(r["wall"] for _, r in runs), min(r["cpu"] for _, r in runs)
        print(f"  {name:9s} first build {fw:6.1f} s wall {fc:6.1f} s CPU; rebuild {rw:6.1f} s wall {rc:6.1f} s CPU")
    print(f"load average at the end: {_load()}")


if __name__ == "__main__":
    main()
