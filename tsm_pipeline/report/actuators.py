"""A benchmark under real actuators beside the same benchmark without a torque limit (issue 20, item 3).

``TWINS`` declares which study re-runs which under ``hardware.torque_limit``: the same seed and sample block,
so sample k draws the same model error in both, and the same scenarios. Two tables follow the limited study's
own Monte Carlo part:

- the two scorecards side by side: per metric and scenario the best case without the limit and under it;
- every controller of the limited study against itself without the limit (the case of the unlimited study
  with the same label, i.e. the same controller section): failure rates, means, and the paired difference
  "under the limit minus without" sample by sample.

Scenarios of the two studies are matched by what they set (trajectory, robot, every configuration column but
the controller, the hardware and the drawn fields), not by their position.
"""

from __future__ import annotations

import pandas as pd

from .catalog import TOL, case_names
from .doc import Block, Para, Table
from .montecarlo import ERROR, _diff_text, _iv_text, _rate_text, failed, samples, scenarios, scorecard
from .runs import Context
from .stats import paired_difference, t_interval, wilson_interval
from .structure import config_columns, value_text
from .tables import metric_header

# limited study -> the study it re-runs under a torque limit
TWINS = {"benchmark_limited": "benchmark", "benchmark_limited_full": "benchmark_full"}
_NOT_SCENARIO = ("controller.", "hardware.", "simulation.seed")


def _signatures(ctx: Context, name: str, df: pd.DataFrame, columns: list[str]) -> tuple[pd.Series, dict]:
    """Each row's scenario label, and label -> what the scenario sets in ``columns`` (a hashable signature)."""
    scen, _ = scenarios(df, ctx.structure(name))
    first = df.groupby(scen, sort=False).head(1)
    return scen, {scen[i]: tuple(value_text(first.at[i, c]) for c in columns) for i in first.index}


def _matched(ctx: Context, limited: str, lim: pd.DataFrame, free: str, unl: pd.DataFrame):
    """Both studies' rows with a common scenario label (the unlimited study's), and the labels they share."""
    drawn = set((ctx.specs.get(limited) or {}).get("sample", {}).get("fields", {}))
    columns = [c for c in config_columns(lim) if c in unl and not c.startswith(_NOT_SCENARIO)
               and c.split("[")[0] not in drawn]
    scen_l, sig_l = _signatures(ctx, limited, lim, columns)
    scen_u, sig_u = _signatures(ctx, free, unl, columns)
    by_sig = {sig: label for label, sig in sig_u.items()}
    rename = {label: by_sig[sig] for label, sig in sig_l.items() if sig in by_sig}
    common = list(dict.fromkeys(rename.values()))
    return scen_l.map(rename), scen_u, common


def _limit_text(df: pd.DataFrame) -> str:
    cols = [c for c in df.columns if c.startswith("hardware.torque_limit[")]
    values = {tuple(float(df[c].iloc[i]) for c in cols) for i in range(len(df))} if cols else set()
    return f"({', '.join(f'{v:g}' for v in values.pop())}) N m" if len(values) == 1 else "its hardware.torque_limit"


def actuator_blocks(ctx: Context, name: str, df: pd.DataFrame) -> list[Block]:
    """The limited study ``name`` beside its unlimited twin (module docstring); empty for other studies."""
    free = TWINS.get(name)
    if free is None or not len(df):
        return []
    unl = ctx.study(free)
    if not len(unl):
        return [Para(f"**Against the unlimited benchmark**: run `tsm run experiments/{free}.yaml` (or the file that "
                     f"defines `{free}`) to set this study beside it.")]
    scen_l, scen_u, common = _matched(ctx, name, df, free, unl)
    if not common:
        return [Para(f"**Against `{free}`**: no scenario of `{name}` is one of `{free}`'s, so they are not compared.")]
    lim, unl = df[scen_l.isin(common)], unl[scen_u.isin(common)]
    scen_l, scen_u = scen_l[lim.index], scen_u[unl.index]
    limit = _limit_text(lim)
    blocks: list[Block] = [Para(
        f"**Under real actuators, beside `{free}`.** Every run of `{name}` has its applied torque saturated per "
        f"joint at {limit}; `{free}` has no limit. The studies draw the same model errors sample by sample (same "
        f"seed and sample block), so each controller is compared with itself, paired. Scenarios: "
        f"{', '.join(common)}.")]
    blocks.append(_scorecards(lim, scen_l, unl, scen_u, key=f"actuators_scorecard_{name}"))
    blocks.append(_controllers(lim, scen_l, unl, scen_u, free, key=f"actuators_controllers_{name}"))
    return blocks


def _scorecards(lim, scen_l, unl, scen_u, key: str) -> Table:
    """The scorecard of each study, row by row: the best controller without the limit and under it."""
    card_u = {(r["metric"], r["scenario"]): r for r in scorecard(unl, scen_u, key="_").rows}
    rows = []
    for r in scorecard(lim, scen_l, key="_").rows:
        u = card_u.get((r["metric"], r["scenario"]), {})
        rows.append({"metric": r["metric"], "scenario": r["scenario"],
                     "best without a limit": _best(u), "best under the limit": _best(r)})
    return Table(["metric", "scenario", "best without a limit", "best under the limit"], rows,
                 "The two scorecards side by side: per metric and scenario, the controller with the least mean among "
                 f"those that never failed (every sample completed within {TOL} m), its mean, and whether it is "
                 "significantly ahead of the runner-up (paired 95 % Student-t interval excludes 0)", key=key)


def _best(row: dict) -> str:
    if "best mean" not in row:
        return str(row.get("best", "-"))
    lead = {"yes": ", ahead of the runner-up", "no": ", not significantly ahead"}.get(row.get("significant"), "")
    return f"{row['best']} ({row['best mean']:.4g}{lead})"


def _controllers(lim, scen_l, unl, scen_u, free: str, key: str) -> Table:
    """Each controller of the limited study against the case of ``free`` with the same label, scenario by scenario."""
    names = case_names(lim)
    label_u = unl.drop_duplicates("case").set_index("case")["label"]
    case_of_label = {lab: case for case, lab in label_u.items()}
    metrics = [ERROR, "metrics.torque_norm_l2", "metrics.peak_torque"]
    rows = []
    for scenario in dict.fromkeys(scen_l):
        gl, gu = lim[scen_l == scenario], unl[scen_u == scenario]
        by_l, by_u = samples(gl, metrics), samples(gu, metrics)
        for case, g in gl.groupby("case", sort=False):
            twin = case_of_label.get(g["label"].iloc[0])
            h = gu[gu["case"] == twin] if twin is not None else gu.iloc[:0]
            row = {"scenario": scenario, "controller": names[case],
                   "failure rate, limited": wilson_interval(int(failed(g).sum()), len(g)),
                   "failure rate, unlimited": wilson_interval(int(failed(h).sum()), len(h)) if len(h) else None}
            for m in metrics:
                head = metric_header(m, lim)
                row[f"{head}, limited"] = t_interval(g.loc[g["status"] == "ok", m])
                if twin is not None and twin in by_u:
                    a, b = by_l[case][m], by_u[twin][m]
                    both = a.index.intersection(b.index)
                    row[f"{head}: limited minus unlimited"] = paired_difference(a[both], b[both])
            rows.append(row)
    heads = [metric_header(m, lim) for m in metrics]
    columns = ["scenario", "controller", "failure rate, limited", "failure rate, unlimited",
               *(c for h in heads for c in (f"{h}, limited", f"{h}: limited minus unlimited"))]
    formats = {"failure rate, limited": _rate_text, "failure rate, unlimited": _or_dash(_rate_text),
               **{f"{h}, limited": _iv_text for h in heads},
               **{f"{h}: limited minus unlimited": _or_dash(_diff_text) for h in heads}}
    return Table(columns, rows, f"Each controller under the limit against itself without it (the case of `{free}` "
                 "with the same controller section): failure rates (95 % Wilson), the mean under the limit (95 % "
                 "Student-t) and the paired difference under the limit minus without, sample by sample (95 % "
                 "Student-t). A controller tuned under the limit has no unlimited twin.", key=key, formats=formats)



def _or_dash(formatter):
    return lambda value: "-" if value is None else formatter(value)
