"""Warnings about valid studies that probably do not do what their author meant (``tsm validate``)."""

from __future__ import annotations

from ..config.series import SERIES
from .reportspec import TIMESERIES_NORMS
from .study import PlannedRun, Study

_SERIES_OF_COLUMN = {c: s.name for s in SERIES[1:] for c in s.columns}  # e1 -> e, v_peak -> v_peak


def study_warnings(study: Study, runs: list[PlannedRun]) -> list[str]:
    """Plain sentences, one per suspicious setting of ``study`` (expanded into ``runs``); empty if none."""
    out = []
    if study.replicates > 1 and runs and all(run.config.uncertainty.noise.kind == "none" for run in runs):
        # the seed drives the measurement noise only, so noise-free replicates are the same run
        out.append(f"replicates: {study.replicates}, but nothing in its runs is random (uncertainty.noise.kind is "
                   f"'none' in every run), so the {study.replicates} replicates of each point give identical "
                   "results; add measurement noise (uncertainty.noise) or set replicates: 1")
    for name in ("torque_window", "error_window"):
        short = [run for run in runs if getattr(run.config.evaluation, name)[1] < run.config.simulation.t_final - 1e-12]
        if short:
            run = short[0]
            a, b = getattr(run.config.evaluation, name)
            t_final = run.config.simulation.t_final
            out.append(f"evaluation.{name} = [{a:g}, {b:g}] s ends before simulation.t_final = {t_final:g} s in "
                       f"{len(short)} of {len(runs)} runs, so those metrics leave out the last {t_final - b:g} s; "
                       f"set evaluation.{name}: [{a:g}, {t_final:g}] if the end of the run matters")
    out += _late_first_command(runs)
    out += _unstored_series(study, runs)
    return out


def _late_first_command(runs: list[PlannedRun]) -> list[str]:
    """Metric windows that start before the first applied command (hardware.delay: zero torque before t_delay)."""
    out = []
    for name in ("torque_window", "error_window"):
        late = [run for run in runs if run.config.hardware.delay * run.config.simulation.control_period
                > getattr(run.config.evaluation, name)[0] + 1e-12]
        if late:
            cfg = max(late, key=lambda run: run.config.hardware.delay * run.config.simulation.control_period).config
            t_delay = cfg.hardware.delay * cfg.simulation.control_period
            a, b = getattr(cfg.evaluation, name)
            measured = ("the torque norms include zero torque" if name == "torque_window" else
                        "the error metrics include the arm's motion without control")
            out.append(f"hardware.delay = {cfg.hardware.delay} control periods applies no torque before t = "
                       f"{t_delay:g} s, later than the start of evaluation.{name} = [{a:g}, {b:g}] s in {len(late)} of "
                       f"{len(runs)} runs, so {measured} from {a:g} s to {t_delay:g} s; start evaluation.{name} at "
                       f"{t_delay:g} s or later if that is not meant, or shorten the delay")
    return out


def _unstored_series(study: Study, runs: list[PlannedRun]) -> list[str]:
    """A ``report:`` timeseries figure whose series some runs' ``recording.series`` leaves out (the report skips it)."""
    out = []
    for i, fig in enumerate(study.report):
        if fig.kind != "timeseries":
            continue
        columns = TIMESERIES_NORMS[fig.y][0] if fig.y in TIMESERIES_NORMS else (fig.y,)
        needed = list(dict.fromkeys(_SERIES_OF_COLUMN[c] for c in columns if c in _SERIES_OF_COLUMN))
        series = [run.config.recording.series for run in runs]
        short = [kept for kept in series if kept != "all" and (kept == "none" or not set(needed) <= set(kept))]
        if needed and short:
            out.append(f"report[{i}] draws {fig.y} against t from the series {needed}, but recording.series leaves "
                       f"{'it' if len(needed) == 1 else 'them'} out in {len(short)} of {len(runs)} runs, so the "
                       f"report skips that figure; add {needed} to recording.series (or drop the figure)")
    return out
