"""Robustness statistics of a study with a ``sample:`` block (a Monte Carlo over the uncertainty set).

For every point of the study (a scenario) and every case (a controller, named by its label, ``runs.case_labels``;
two cases that differ in one option are two controllers, never one of twice the samples):

- the distribution of each headline metric over the samples, as boxes (``draw_mc_boxes``);
- the mean with its 95 % Student-t interval over the completed runs;
- the failure rate, a run that did not complete or whose max |e^e| exceeds the paper's 1e-3 m, with its
  95 % Wilson interval;
- CVaR at 10 % of max |e^e|, the mean of the worst tenth of the samples;
- paired differences against a reference case (the first whose controller is (4.5), else the first case),
  sample by sample, with their 95 % Student-t interval: the draws are common to both, so their variance
  cancels.

With several cases there is a scorecard (per metric and scenario: the best case and whether its paired
difference to the runner-up excludes 0), and the paper's claims are re-stated over the draws, for each
pair of cases that run the claim's two controllers and differ in nothing else the study varies between its
cases: held when the paired interval lies on the claimed side of 0, not held when it lies on the other,
inconclusive when it covers 0. Pairs are the runs of one point and two cases with the same sample number
(the index column ``replicate``), not rows in the same place; statistics come from ``report.stats``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from .catalog import C45, TOL, case_names, family
from .claims import bound_claim, paired_claims
from .doc import Block, Figure, Para, Table
from .runs import Context
from .stats import Interval, cvar, paired_difference, t_interval, wilson_interval
from .structure import Structure, value_text
from .studyfigs import draw_mc_boxes
from .tables import HEADLINE, metric_header

CVAR_ALPHA = 0.1
ERROR = "metrics.max_abs_ee"
NAMED_BY = "trajectory.kind"


def failed(df: pd.DataFrame) -> pd.Series:
    """A run fails when it did not complete or its max |e^e| exceeds the tracking tolerance (1e-3 m)."""
    track = bound_claim("rho_track").bound  # the claims table's tracking bound: max |e^e| <= 1e-3 m
    return (df["status"] != "ok") | ~(df[track.metric].astype(float) <= track.limit)


def scenarios(df: pd.DataFrame, st: Structure) -> tuple[pd.Series, Table | None]:
    """Each row's scenario label ('P1 circle', ...) and a table of what each scenario sets (None for one point)."""
    cols = [c for p in st.axes for c in p.columns]
    if not cols:
        return pd.Series("all", index=df.index, dtype=object), None
    keys = pd.Series(list(zip(*(df[c].map(value_text) for c in cols), strict=True)), index=df.index)
    order = list(dict.fromkeys(keys))
    named = NAMED_BY if NAMED_BY in cols else cols[0]  # the trajectory's kind says most about a scenario
    names = {k: f"P{i + 1} {k[cols.index(named)]}" for i, k in enumerate(order)}
    rows = []
    for k in order:
        row = df[keys == k].iloc[0]
        rows.append({"scenario": names[k], **{p.header: value_text(p.values(df.loc[[row.name]]).iloc[0])
                                              for p in st.axes},
                     **{c: value_text(row[c]) for p in st.axes for c in p.companions if c in row}})
    columns = ["scenario", *(p.header for p in st.axes), *(c for p in st.axes for c in p.companions)]
    caption = f"The scenarios (the points of the study), numbered and named after their `{named}`"
    return keys.map(names), Table(list(dict.fromkeys(columns)), rows, caption, key="scenarios")


def samples(df: pd.DataFrame, metrics: list[str]) -> dict[str, pd.DataFrame]:
    """Per case: ``metrics`` sample by sample (indexed by the sample number ``replicate``), NaN where a run did not
    complete."""
    values = df[metrics].astype(float)  # a copy
    values.loc[(df["status"] != "ok").to_numpy()] = np.nan
    return {case: values.loc[rows.index].groupby(rows["replicate"]).first()
            for case, rows in df.groupby("case", sort=False)}


def _pairs(by: dict[str, pd.DataFrame], a: str, b: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """``metric`` of cases ``a`` and ``b`` on the samples both have (``by``: ``samples`` of one scenario)."""
    sa, sb = by[a][metric], by[b][metric]
    common = sa.index.intersection(sb.index)
    return sa[common].to_numpy(float), sb[common].to_numpy(float)


def stats_table(df: pd.DataFrame, scen: pd.Series, key: str) -> Table:
    """Per scenario and case: runs, failures (Wilson), CVaR_10 of max |e^e|, each headline mean (t)."""
    heads = {m: metric_header(m, df) + ": mean [95 % t]" for m in HEADLINE}
    names = case_names(df)
    rows = []
    for (scenario, case), g in df.groupby([scen, "case"], sort=False):
        ok = g[g["status"] == "ok"]
        k = int(failed(g).sum())
        rate = wilson_interval(k, len(g))
        rows.append({"scenario": scenario, "case": case, "controller": names[case], "samples": len(g),
                     "completed": len(ok),
                     "failure rate [95 % Wilson]": rate,
                     f"CVaR {CVAR_ALPHA:.0%} of max |e^e| [m]": cvar(ok[ERROR], CVAR_ALPHA),
                     **{heads[m]: t_interval(ok[m]) for m in HEADLINE}})
    columns = ["scenario", "case", "controller", "samples", "completed", "failure rate [95 % Wilson]",
               f"CVaR {CVAR_ALPHA:.0%} of max |e^e| [m]", *heads.values()]
    return Table(columns, rows, "Over the samples of each scenario and case: the failure rate (did not complete, "
                 f"or max |e^e| > {TOL} m) with its 95 % Wilson interval, CVaR at {CVAR_ALPHA:.0%} of max |e^e| (the "
                 "mean of the worst tenth of the completed samples), and the mean of each headline metric with its "
                 "95 % Student-t interval over the completed samples", key=key,
                 formats={"failure rate [95 % Wilson]": _rate_text, **dict.fromkeys(heads.values(), _iv_text)},
                 sources={h: m for m, h in heads.items()})


def _iv_text(iv: Interval) -> str:
    return iv.text(".4g") if isinstance(iv, Interval) and iv.n else "-"


def _rate_text(iv: Interval) -> str:
    return f"{iv.estimate:.0%} [{iv.low:.0%}, {iv.high:.0%}]" if isinstance(iv, Interval) and iv.n else "-"


def _diff_text(iv: Interval) -> str:
    return f"mean {iv.text('.4g')} (n = {iv.n})" if isinstance(iv, Interval) and iv.n else "no pair completed"


def differences_table(df: pd.DataFrame, scen: pd.Series, reference: str, key: str) -> Table:
    """Per scenario and case: the paired difference (case minus the case ``reference``) of each headline metric."""
    heads = {m: metric_header(m, df) for m in HEADLINE}
    names = case_names(df)
    rows = []
    for scenario in dict.fromkeys(scen):
        by = samples(df[scen == scenario], list(HEADLINE))
        for case in by:
            if case == reference or reference not in by:
                continue
            row = {"scenario": scenario, "difference": f"{names[case]} minus {names[reference]}"}
            row.update({heads[m]: paired_difference(*_pairs(by, case, reference, m)) for m in HEADLINE})
            rows.append(row)
    return Table(["scenario", "difference", *heads.values()], rows,
                 f"Paired differences against {names[reference]}, sample by sample on the same draws: the mean "
                 "difference with its 95 % Student-t interval over the samples both completed (negative: smaller than "
                 f"{names[reference]})", key=key, formats=dict.fromkeys(heads.values(), _diff_text))


def scorecard(df: pd.DataFrame, scen: pd.Series, key: str) -> Table:
    """Per metric and scenario: the case with the least mean among those that never failed (every sample
    completed within the tolerance), the runner-up, and whether their paired difference is significant (its
    95 % interval excludes 0)."""
    rows = []
    bad = failed(df)
    names = case_names(df)
    per_scenario = {scenario: df[scen == scenario] for scenario in dict.fromkeys(scen)}
    by = {scenario: samples(g, list(HEADLINE)) for scenario, g in per_scenario.items()}
    for m in HEADLINE:
        for scenario, g in per_scenario.items():
            never = ~bad[g.index].groupby(g["case"], sort=False).any()
            means = g[g["case"].isin(never[never].index)].groupby("case", sort=False)[m].mean().sort_values()
            row = {"metric": metric_header(m, df), "scenario": scenario}
            if means.empty:
                rows.append({**row, "best": "every controller failed in some sample"})
                continue
            best = means.index[0]
            row.update({"best": names[best], "best mean": float(means.iloc[0])})
            if len(means) > 1:
                second = means.index[1]
                iv = paired_difference(*_pairs(by[scenario], best, second, m))
                row.update({"runner-up": names[second], "best minus runner-up": iv,
                            "significant": "yes" if iv.n >= 2 and iv.excludes(0.0) else "no"})
            rows.append(row)
    return Table(["metric", "scenario", "best", "best mean", "runner-up", "best minus runner-up", "significant"],
                 rows, "The scorecard: per metric and scenario, the controller with the least mean among those that "
                 f"never failed (every sample completed with max |e^e| within {TOL} m), the runner-up, and their "
                 "paired difference (95 % Student-t); significant when the interval excludes 0", key=key,
                 formats={"best minus runner-up": _diff_text})


def verdict(iv: Interval) -> str:
    """'held' when the paired interval lies below 0, 'not held' when above, else 'inconclusive'."""
    if iv.n < 2 or np.isnan(iv.low):
        return "inconclusive"
    return "held" if iv.high < 0 else "not held" if iv.low > 0 else "inconclusive"


def claims_table(df: pd.DataFrame, scen: pd.Series, key: str,
                 comparable: Callable[[str, str], bool] = lambda a, b: True) -> Table | None:
    """The paper's claims re-stated per scenario over the samples, for each pair of cases (``better``, ``worse``)
    whose labels are the claim's two controllers and that are ``comparable`` (differ in nothing else).

    A study without both of a claim's controllers as such (the Panda's: every case with the servo loop's options)
    restates it on their variants (``catalog.family``), named by their whole labels in the row."""
    label = df.drop_duplicates("case").set_index("case")["label"]
    fam = label.map(family)
    names = case_names(df)

    def cases_of(p) -> tuple:
        exact = (label.index[label == p.better], label.index[label == p.worse])
        return exact if all(len(x) for x in exact) else (fam.index[fam == p.better], fam.index[fam == p.worse])

    pairs = [(f"{c.text} ({p.reading})", c.source, p, b, w) for c, p in paired_claims()
             for better, worse in [cases_of(p)] for b in better for w in worse if comparable(b, w)]
    metrics = list(dict.fromkeys(p.metric for *_, p, _, _ in pairs))
    by = {scenario: samples(df[scen == scenario], metrics) for scenario in dict.fromkeys(scen)} if pairs else {}
    rows = []
    for claim, source, p, better, worse in pairs:
        for scenario in by:
            iv = paired_difference(*_pairs(by[scenario], better, worse, p.metric))
            rows.append({"claim": claim, "where": source, "scenario": scenario,
                         "paired difference": f"{names[better]} minus {names[worse]}, {metric_header(p.metric, df)}: "
                                              + _diff_text(iv), "verdict": verdict(iv), "_interval": iv})
    if not rows:
        return None
    return Table(["claim", "where", "scenario", "paired difference", "verdict"], rows,
                 "The paper's claims re-stated over the Monte Carlo: held when the 95 % interval of the paired "
                 "difference lies below 0, not held when it lies above, inconclusive when it covers 0", key=key)


def comparable_cases(df: pd.DataFrame, st: Structure) -> Callable[[str, str], bool]:
    """Whether two cases of a study differ in nothing but their controller section (the parameters between its
    cases, ``Structure.case_params``, outside ``controller.``): a claim compares controllers, not conditions."""
    others = [p for p in st.case_params if not p.name.startswith("controller.")]
    first = df.drop_duplicates("case").set_index("case")
    values = {case: tuple(value_text(p.values(first.loc[[case]]).iloc[0]) for p in others) for case in first.index}
    return lambda a, b: values[a] == values[b]


def figure(ctx: Context, name: str, df: pd.DataFrame, scen: pd.Series) -> Figure:
    """Boxes of every headline metric (rows) per scenario (columns), a box per case in the study's case styles."""
    cases = list(dict.fromkeys(df["case"]))
    names = case_names(df)
    scen_names = list(dict.fromkeys(scen))
    panels = []
    for m in HEADLINE:
        row = []
        for s in scen_names:
            g = df[(scen == s) & (df["status"] == "ok")]
            row.append([g.loc[g["case"] == case, m].to_numpy(float) for case in cases])
        panels.append((metric_header(m, df), row))
    styles = ctx.styles(name)
    png = ctx.figure(f"study_{name}_montecarlo", draw_mc_boxes, panels, scen_names, [names[c] for c in cases],
                     [styles[c].color for c in cases], f"{name}: the headline metrics over the Monte Carlo samples",
                     hatches=[styles[c].hatch for c in cases])
    return Figure([png], f"**{name}**: each headline metric (rows) per scenario (columns), a box per case "
                         "over its completed samples (median, quartiles, whiskers at 1.5 IQR; every sample a dot). "
                         f"The dotted line of max |e^e| is the tolerance {TOL} m.", key=f"study_{name}_montecarlo")


def montecarlo_blocks(ctx: Context, name: str, df: pd.DataFrame) -> list[Block]:
    """The robustness part of the section of a study with a ``sample:`` block (empty without one)."""
    spec = ctx.specs.get(name) or {}
    if not spec.get("sample") or not len(df):
        return []
    st = ctx.structure(name)
    scen, scen_table = scenarios(df, st)
    comparable = comparable_cases(df, st)
    # what the statistics read (row selections then copy these columns only, not the whole configuration)
    df = df[[c for c in df.columns if c in ("case", "label", "status", "replicate")
             or c.startswith(("metrics.", "evaluation."))]]  # the results and the windows their headers name
    cases = list(dict.fromkeys(df["case"]))
    label = df.drop_duplicates("case").set_index("case")["label"]
    reference = next((c for c in cases if label[c] == C45), cases[0])
    sample = spec["sample"]
    fields = ", ".join(f"`{p}`" for p in sample["fields"])
    drawn = df["replicate"].nunique()
    blocks: list[Block] = [Para(
        f"**Robustness over the uncertainty set** ({sample['n']} samples of {fields}"
        f"{', paired' if sample['paired'] else ''}"
        f"{f'; {drawn} of them in the store so far' if drawn < sample['n'] else ''}). A run fails when it does not "
        f"complete or its max |e^e| exceeds {TOL} m. Each case is one controller, named by its label (what it adds "
        "to the paper's controller); its statistics are its own.")]
    if scen_table is not None:
        blocks.append(scen_table)
    blocks += [figure(ctx, name, df, scen), stats_table(df, scen, key=f"mc_stats_{name}")]
    if len(cases) > 1:
        blocks.append(differences_table(df, scen, reference, key=f"mc_differences_{name}"))
        blocks.append(scorecard(df, scen, key=f"scorecard_{name}"))
        claims = claims_table(df, scen, key=f"mc_claims_{name}", comparable=comparable)
        if claims is not None:
            blocks.append(claims)
    return blocks
