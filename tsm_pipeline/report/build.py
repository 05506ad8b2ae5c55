"""``build_report``: read the result store, write reports/index.html, index.md and figures/ (PNG, optional PDF)."""

from __future__ import annotations

import datetime as _dt
import logging
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..defaults import DEFAULT_REPORTS
from ..pipeline.provenance import git_commit, package_version
from .ablations import epsilon_section, noise_section, objective_section
from .actuators import actuator_blocks
from .asprinted import asprinted_section
from .assumptions import assumptions_section
from .catalog import EW, INTERPRETATION, INTERPRETATION_FILE, STUDIES, STUDY_NAMES, TW, study_info
from .data import RunSource, open_source, unless_unstored
from .doc import Block, Bullets, Heading, Para, Table, render_html, render_markdown, slug
from .experiments import experiment_section
from .findings import summary_section
from .floors import arm_floors_blocks, floors_section
from .floors import heading as floors_heading
from .montecarlo import montecarlo_blocks
from .output import publish, staging
from .planar import planar_section
from .render import Drawing, RenderStats
from .runs import Context
from .search import search_blocks
from .servo import servo_section
from .stepsize import stepsize_section
from .studies import PARTS, generated_blocks
from .tables import metrics_table, options_table
from .tuning import GRIDS, tuning_section

log = logging.getLogger(__name__)

TITLE = "tsm-pipeline report: Galicki, Kinematically optimal robust control of redundant manipulators"
INTERPRETATION_SOURCE = Path(__file__).resolve().parents[2] / "docs" / "interpretation.md"  # in a source checkout

SECTIONS: dict[str, Callable[[Context], list[Block]]] = {
    "exp1": lambda ctx: experiment_section(ctx, "exp1"),
    "exp2": lambda ctx: experiment_section(ctx, "exp2"),
    "exp3": lambda ctx: experiment_section(ctx, "exp3"),
    "ablation_objective": objective_section,
    "ablation_epsilon": epsilon_section,
    "ablation_noise": noise_section,
    "step_size": stepsize_section,
    "as_printed": asprinted_section,
    **{g.study: (lambda ctx, s=g.study: tuning_section(ctx, s)) for g in GRIDS},  # issue 11: the baselines' gains
    "servo_rate": servo_section,
    "planar_arms": planar_section,
    "panda": lambda ctx: arm_floors_blocks(ctx, "panda"),  # the Panda's least-torque floors (--compute-floors)
}
# The parts of each paper study's section generated from its structure (``studies.PARTS``; every other study
# gets them all): Figs 2-11 are the experiments' time series, and the objective ablation's figure has the
# X_hat error as its numeric axis. The benchmarks' Monte Carlo part has a box figure and a table per scenario;
# their scenarios are a zip whose fields do not determine each other column by column (a set point has no
# radius), so the structure would draw the same five points once against each trajectory field.
GENERATED = {"exp1": {"points", "extra"}, "exp2": {"points", "extra"}, "exp3": {"points", "extra"},
             "as_printed": {"points", "extra"}, "ablation_objective": {"points", "heatmap", "extra"},
             "benchmark": {"extra"}, "benchmark_full": {"extra"}, "benchmark_limited": {"extra"},
             "benchmark_limited_full": {"extra"}, "panda": {"extra"}}  # the Monte Carlo's scenarios, not axes


@dataclass
class Report:
    """The built report: its blocks (tables keep raw values), where it was written, what it holds."""

    blocks: list[Block]
    out_dir: Path
    present: list[str]
    missing: list[str]
    figures: list[str]
    rendered: RenderStats | None = None  # which figures were drawn and which were unchanged

    def table(self, key: str) -> Table:
        """The table of that key (e.g. "table1", "claims")."""
        for b in self.blocks:
            if isinstance(b, Table) and b.key == key:
                return b
        raise KeyError(key)

    @property
    def html_path(self) -> Path:
        return self.out_dir / "index.html"


def _header(ctx: Context, store_path: str, present: list[str], missing: list[str]) -> list[Block]:
    runs = ctx.runs
    counts = runs.drop_duplicates("run_id")["status"].value_counts().to_dict() if len(runs) else {}
    rows = [
        {"": "store", "value": f"`{store_path}`"},
        {"": "runs", "value": f"{runs['run_id'].nunique() if len(runs) else 0} distinct runs "
                              f"({', '.join(f'{v} {k}' for k, v in sorted(counts.items())) or 'none'}), "
                              f"{len(runs)} study memberships"},
        {"": "studies in this report", "value": ", ".join(present) or "none"},
        {"": "studies not run", "value": ", ".join(missing) or "none"},
        {"": "git commit", "value": f"`{git_commit() or 'unknown'}`"},
        {"": "package version", "value": f"tsm_pipeline {package_version()}"},
        {"": "built", "value": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")},
    ]
    return [
        Heading(1, TITLE),
        Table(["", "value"], rows, key="header"),
        Para("Every number below is read from the result store; nothing is re-simulated. Runs use the defaults of "
             f"{INTERPRETATION} unless the options table of a study says otherwise. Each metric is read over its "
             "run's window (the `evaluation` section of the run's configuration; table headers and figure titles show "
             f"it), by default the paper's: torque norms over {TW} s in both readings of the paper's torque norm, "
             "the integral reading (1/2) int ||v|| dt printed in Section 4 and the L2 reading "
             f"(1/2) sqrt(int ||v||^2 dt) of its name, and errors over {EW} s. The A-optimal perfect "
             "tracker is the torque of the motion with e = 0 and e^a = 0 (inverse dynamics); the least-torque floors "
             "are the least torque of any motion that tracks p_d exactly, under the constraint sets of their section."),
    ]


def _section(name: str, ctx: Context) -> list[Block]:
    """A study's section: what it is, its options, its own part (a paper study), the part generated from its
    structure, and every run."""
    info = study_info(name)
    df = ctx.study(name)
    described = (ctx.specs.get(name) or {}).get("description", "").strip().rstrip(".")
    purpose = info.purpose if name in STUDY_NAMES or not described else described
    blocks: list[Block] = [Heading(2, info.title, anchor=slug(name)),
                           Para(f"Study `{name}` ({ctx.runs_text(name)}): {purpose}.")]
    blocks.append(options_table(df, key=f"options_{name}"))
    maker = SECTIONS.get(name)
    if maker:
        blocks += _guarded(f"section {name}", "This section", lambda: maker(ctx))
    if (ctx.specs.get(name) or {}).get("search"):  # thousands of searched points: its own part says what they show
        blocks += _guarded(f"search part of {name}", "The search", lambda: search_blocks(ctx, name, df))
    else:
        blocks += _guarded(f"generated part of {name}", "The part generated from the study",
                           lambda: generated_blocks(ctx, name, df, GENERATED.get(name, PARTS)))
    blocks += _guarded(f"Monte Carlo part of {name}", "The robustness statistics",
                       lambda: montecarlo_blocks(ctx, name, df))
    blocks += _guarded(f"actuator part of {name}", "The comparison with the unlimited benchmark",
                       lambda: actuator_blocks(ctx, name, df))
    return blocks + _guarded(f"runs of {name}", "The table of runs", lambda: runs_table(ctx, name, df))


RUN_ROWS = 1000  # a study's table of runs lists at most this many (a 10^4-run Monte Carlo took 30 s more)


def runs_table(ctx: Context, name: str, df: pd.DataFrame) -> list[Block]:
    """The table of a study's runs: every run, or the first ``RUN_ROWS`` with a note on where the rest are."""
    if len(df) <= RUN_ROWS:
        return [metrics_table(df, f"Every run of `{name}`", key=f"runs_{name}", structure=ctx.structure(name))]
    return [metrics_table(df.iloc[:RUN_ROWS], f"The first {RUN_ROWS} of the {len(df)} runs of `{name}`",
                          key=f"runs_{name}", structure=ctx.structure(name)),
            Para(f"The other {len(df) - RUN_ROWS} runs are in the store: `tsm ls --study {name}` lists them all, "
                 f"with their metrics (`ResultStore.index(study=\"{name}\")` in Python).")]


def _guarded(label: str, what: str, build: Callable[[], list[Block]]) -> list[Block]:
    """``build()``, or a paragraph saying it failed (or was skipped, for lack of stored series): one broken
    section must not hide the others."""
    try:
        made = unless_unstored(what, build)
        return [Para(made)] if isinstance(made, str) else made
    except Exception as exc:
        log.exception("report %s failed", label)
        return [Para(f"**{what} failed to build:** `{type(exc).__name__}: {exc}`"),
                Para("`" + traceback.format_exc().strip().splitlines()[-1] + "`")]


def assemble(source: RunSource, out_dir: str | Path, studies: Sequence[str] | None = None, pdf: bool = False,
             processes: int | None = None, previous: Path | None = None, compute_floors: bool = False) -> Report:
    """Build the report's blocks and figures from ``source`` (figures are written under out_dir/figures, PDF
    copies if ``pdf``; ``processes`` draw them and unchanged figures are taken from ``previous``, see
    ``render.Drawing``; ``compute_floors``: see ``build_report``)."""
    out = Path(out_dir)
    with Drawing(out / "figures", pdf, processes, previous) as drawing:
        ctx = Context.from_source(source, out / "figures", list(studies) if studies else None, drawing,
                                  compute_floors)
        blocks, present, missing = _blocks(ctx, source.path, studies)
        stats = drawing.finish()
    return Report(blocks, out, present, missing, list(ctx.figures), stats)


def _blocks(ctx: Context, store_path: str, studies: Sequence[str] | None) -> tuple[list[Block], list[str], list[str]]:
    """Every block of the report, its studies present in the store and those missing."""
    in_store = ctx.studies()
    wanted = list(studies) if studies else [*STUDY_NAMES, *(s for s in in_store if s not in STUDY_NAMES)]
    present = [s for s in wanted if s in in_store]
    missing = [s for s in wanted if s not in in_store]
    blocks = _header(ctx, store_path, present, missing)
    toc = [f"[{study_info(s).title}](#{slug(s)})" for s in present]
    if any(s in present for s in ("exp1", "exp2")):
        toc.insert(0, "[Summary: Table 1 and the paper's claims](#summary)")
        toc.insert(1, f"[{floors_heading().text}](#floors)")
    if any(s in present for s in ("exp1", "exp2", "exp3")):
        toc.append("[Theorem 1's hypotheses, tested](#assumptions)")
    if missing:
        toc.append("[Studies not in the store](#missing)")
    blocks += [Heading(2, "Contents", anchor="contents"), Bullets(toc)]
    parts: dict[str, Callable[[], list[Block]]] = {}  # in page order
    if any(s in present for s in ("exp1", "exp2")):
        parts["summary"] = lambda: [Heading(2, "Summary: Table 1 and the paper's claims", anchor="summary"),
                                    *_guarded("summary", "The summary", lambda: summary_section(ctx))]
        parts["floors"] = lambda: [floors_heading(), *_guarded("floors", "This section", lambda: floors_section(ctx))]
    for name in present:
        parts[name] = lambda name=name: _section(name, ctx)
    if any(s in present for s in ("exp1", "exp2", "exp3")):
        parts["assumptions"] = lambda: [Heading(2, "Theorem 1's hypotheses, tested", anchor="assumptions"),
                                        *_guarded("assumptions", "This section", lambda: assumptions_section(ctx))]
    # Built from the last part to the first: the costliest figures (Theorem 1's, the benchmark's Monte Carlo grid,
    # the as-printed variants) are asked for first, so the drawing processes do not end on them (same pages).
    built = {key: parts[key]() for key in reversed(parts)}
    for key in parts:
        blocks += built[key]
    if missing:
        known = {s.name for s in STUDIES}
        blocks += [Heading(2, "Studies not in the store", anchor="missing"),
                   Para("These studies have no run in the store. Run them, then rebuild the report with `tsm report`:"),
                   Bullets([f"`{s}`: {study_info(s).purpose} — `{study_info(s).command}`" if s in known
                            else f"`{s}`: not a known study and not in the store" for s in missing])]
    return blocks, present, missing


def build(store_path: str | Path, out_dir: str | Path = DEFAULT_REPORTS, studies: Sequence[str] | None = None,
          source: RunSource | None = None, pdf: bool = False, processes: int | None = None,
          compute_floors: bool = False) -> Report:
    """Assemble the report and write index.html and index.md; return the Report (see ``build_report``)."""
    out = Path(out_dir)
    src = source if source is not None else open_source(store_path, out / "figures" / ".cache")
    with staging(out) as stage:  # readers and concurrent reports see whole files only
        report = assemble(src, stage, studies, pdf, processes, previous=out / "figures", compute_floors=compute_floors)
        (stage / "index.html").write_text(render_html(TITLE, report.blocks), encoding="utf-8")
        (stage / "index.md").write_text(render_markdown(report.blocks), encoding="utf-8")
        copy_interpretation(stage)
        publish(stage, out)
    report.out_dir = out
    return report


def copy_interpretation(out: Path) -> None:
    """Put docs/interpretation.md beside the report, where its links point (it has no relative links itself)."""
    text = INTERPRETATION_SOURCE.read_text(encoding="utf-8") if INTERPRETATION_SOURCE.exists() else (
        "# How we read the paper\n\nThis report was built without the tsm-pipeline source tree; "
        "see docs/interpretation.md in the tsm-pipeline repository.\n")
    (out / INTERPRETATION_FILE).write_text(text, encoding="utf-8")


def build_report(store_path: str | Path, out_dir: str | Path = DEFAULT_REPORTS, studies: Sequence[str] | None = None,
                 source: RunSource | None = None, pdf: bool = False, processes: int | None = None,
                 compute_floors: bool = False) -> Path:
    """Build the report of a result store.

    Parameters
    ----------
    store_path : path of the HDF5 result store (``store/results.h5`` by default in the CLI).
    out_dir : output folder; gets ``index.html``, ``index.md``, ``figures/*.png`` (and ``*.pdf`` with ``pdf``) and
        ``interpretation.md``, the copy of docs/interpretation.md its links point to.
    studies : study names to report (None: every expected study, and any other study in the store).
        A requested study that is not in the store is listed with the command that runs it.
    source : read runs from this source instead of opening ``store_path`` (tests, development).
    pdf : write a PDF copy beside every PNG.
    processes : worker processes that draw the figures (default: the CPUs, at most 4; 1 draws in this process).
        A figure whose inputs did not change since the last build into ``out_dir`` is not drawn again.
    compute_floors : optimise the least-torque floors (section "Torque floors", Table 1) of a setting of the paper's
        experiments other than the one shipped with the package (another robot, friction, q(0), path or torque
        window): about 80 s of CPU per setting, cached beside the figures. Without it such a setting gets no
        least-torque floor, and the report says how to compute it.

    Returns
    -------
    Path of ``index.html``.
    """
    return build(store_path, out_dir, studies, source, pdf, processes, compute_floors).html_path
