"""Theorem 1's hypotheses along the motion: each bound against the true quantity (core diagnostics)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..sim.hypotheses import HYPOTHESES, hypothesis_table
from .catalog import C312, C325, C329, EW, FLOOR_COLOR, HW, OKABE_ITO, TOL, TRACK_TOL, controller_color
from .doc import Block, Figure, Para, Table, fmt_pct
from .runs import Context
from .style import GRID

# (quantity, bound, y label, log scale)
PANELS = [
    ("norm_J", "norm_J_bound", "$\\|J\\|_F$ vs $c_3 + c_4\\|q - q_{rest}\\|$", True),
    ("norm_dJ", "norm_dJ_bound", "$\\|\\partial J/\\partial q\\|_F$ vs $c_5 + c_6\\|q - q_{rest}\\|$", True),
    ("norm_Minv", "Lambda_max", "$\\|M^{-1}\\|_F$ vs $\\Lambda_{max}$ [1/(kg m$^2$)]", False),
    ("lambda_min", "a", "$\\lambda_{min}(\\hat J M^{-1} \\hat J^T)$ vs $a$", True),
    ("norm_J_err", "norm_J_err_bound", "$\\|\\hat J - J\\|_F$ vs $a\\delta/(\\Lambda_{max}\\|J\\|_F)$ (3.4)", True),
    ("norm_D", "alpha0", "$\\|D\\|$ vs $\\alpha_0$ [N m]", False),
]
RUNS = [("exp1", C312), ("exp1", C325), ("exp2", C329), ("exp3", C329)]
SENSE = {qty: sense for qty, _, sense, _ in HYPOTHESES}


def _diag_dict(df) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    return df.index.to_numpy(float), {c: df[c].to_numpy(float) for c in df.columns}


def assumption_figure(ctx: Context, study: str, label: str, run_id: str) -> str:
    """The hypotheses figure of one run (``draw_assumptions``); returns the PNG's name."""
    return ctx.figure(f"assumptions_{study}_{_stem(label)}", draw_assumptions, study, label, ctx.diag(run_id))


def draw_assumptions(study: str, label: str, diag):
    """2 x 4 panels: six hypotheses (quantity vs bound, violations shaded), det J, fraction violated."""
    t, d = _diag_dict(diag)
    color = controller_color(label)
    fig, axes = plt.subplots(2, 4, figsize=GRID, sharex=False)
    axes = axes.ravel()
    for ax, (qty, bnd, title, log) in zip(axes, PANELS, strict=False):
        ax.plot(t, d[qty], color=color, label="true quantity")
        ax.plot(t, d[bnd], color=FLOOR_COLOR, ls="--", lw=1.0, label="bound given to the controller")
        viol = d[qty] > d[bnd] if SENSE[qty] == "le" else d[qty] < d[bnd]
        if log:
            ax.set_yscale("log")
        ylim = ax.get_ylim()
        ax.fill_between(t, 0, 1, where=viol, transform=ax.get_xaxis_transform(), color=OKABE_ITO["vermillion"],
                        alpha=0.12, lw=0, label="hypothesis violated")
        ax.set_ylim(ylim)
        ax.set_title(title, fontsize=8.5)
        ax.set_xlabel("t [s]")
        ax.set_xlim(t[0], t[-1])
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8.5)
    ax = axes[6]
    ax.plot(t, d["det_J"], color=color)
    ax.axhline(0, color=FLOOR_COLOR, lw=0.8)
    ax.set_title("det $J$ (extended Jacobian; 0 = singular)", fontsize=8.5)
    ax.set_xlabel("t [s]")
    ax.set_xlim(t[0], t[-1])
    ax = axes[7]
    rows = hypothesis_table(t, d)
    names = ["(2.15) ||J||", "(2.15) ||dJ/dq||", "(2.13) ||M^-1||", "(3.3) lambda_min", "(3.4) J_hat",
             "(2.2) alpha_0"]
    frac = [r["fraction_violated"] for r in rows]
    ax.barh(range(len(frac)), frac, color=OKABE_ITO["vermillion"])
    ax.set_yticks(range(len(frac)), names, fontsize=7.5)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("fraction of samples violated")
    ax.set_title("how often each hypothesis fails", fontsize=8.5)
    fig.suptitle(f"Theorem 1's hypotheses along the motion of {label} ({study}), t in {HW} s", fontsize=10)
    return fig


def _stem(label: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in label).strip("_")


def assumptions_section(ctx: Context) -> list[Block]:
    """Figures and the hypothesis table for the paper's TSM runs present in the store."""
    blocks: list[Block] = []
    rows, tracked = [], []
    for study, label in RUNS:
        r = ctx.representative(study, label)
        if r is None or r["status"] not in ("ok", "diverged"):
            continue
        try:
            df = ctx.diag(r["run_id"])
        except Exception as exc:  # a run without diagnostics is reported, not fatal
            blocks.append(Para(f"No diagnostics for {label} ({study}): {exc}"))
            continue
        t, d = _diag_dict(df)
        for h in hypothesis_table(t, d):
            rows.append({"controller (study)": f"{label} ({study})", "hypothesis": h["hypothesis"], "holds": h["holds"],
                         "worst margin (bound - quantity)": h["worst_margin"],
                         "worst margin / bound": h["worst_relative"], "at t [s]": h["at_t"],
                         "time violated": h["fraction_violated"]})
        ee = float(r["metrics.max_abs_ee"])
        tracked.append((f"{label} ({study}) max |e^e| over {EW} = {ee:.3g} m "
                        f"({'within' if ee < TRACK_TOL else 'above'} {TOL})", ee))
        if study != "exp3":
            png = assumption_figure(ctx, study, label, r["run_id"])
            blocks.append(Figure([png], f"Theorem 1's hypotheses along the motion of {label} in `{study}`: the true "
                                 "quantity (colour) against the bound the controller is given (dashed); shaded where "
                                 "the hypothesis fails. A negative margin in the table is a violation.",
                                 key=f"assumptions_{study}_{label}"))
    if not rows:
        return [Para("No TSM run of experiments 1-3 is in the store: nothing to test.")]
    per_run = {}
    for r in rows:
        per_run[r["controller (study)"]] = per_run.get(r["controller (study)"], 0) + (not r["holds"])
    lo, hi = min(per_run.values()), max(per_run.values())
    n_fail = f"{lo}" if lo == hi else f"{lo} to {hi}"
    table = Table(list(rows[0]), rows, "Theorem 1's hypotheses: does each hold all along the motion?",
                  formats={"time violated": fmt_pct}, key="hypotheses")
    n_track = sum(v < TRACK_TOL for _, v in tracked)
    lead = Para(
        f"On each of these runs, {n_fail} of the {len(HYPOTHESES)} hypotheses fail somewhere along the motion "
        "(table), yet "
        f"{n_track} of {len(tracked)} runs track within {TOL}: " + "; ".join(x for x, _ in tracked) + ". "
        "Theorem 1 is sufficient, not necessary: tracking despite violated hypotheses says the paper's constants "
        "do not describe this arm, not that the controllers fail; where tracking is worse, the step-size sweep shows "
        "the cause. Diagnostics of (3.4) use delta = 1 - 1/c and the true ||J||_F (docs/interpretation.md, "
        "choice 8), which is lenient, so its violation is not an artefact of a strict reading."
    )
    return [lead, table, *blocks]
