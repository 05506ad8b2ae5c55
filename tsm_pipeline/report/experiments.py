"""Sections of the paper's experiments 1-3: Figs 2-11 (window [5, 9] and full-horizon companions)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .catalog import C45, C312, C325, C329, EW, HW, in_window
from .data import group
from .doc import Block, Figure, Para, Table
from .runs import Context
from .tables import run_rows
from .timeplots import time_figure

# (figure number, kind, controllers, caption as in the paper)
EXP1_FIGS = [
    (2, "ee", [C325], "Position errors e^e for controller (3.25)-(3.26)"),
    (3, "vnorm", [C325], "Euclidean norm of v for controller (3.25)-(3.26)"),
    (4, "ee", [C312], "Position errors e^e for controller (3.12)-(3.13)"),
    (5, "ea", [C312, C325], "Task errors e^a for controllers (3.12)-(3.13) and (3.25)-(3.26)"),
    (6, "vnorm", [C312], "Euclidean norm of v for controller (3.12)-(3.13)"),
]
EXP2_FIGS = [
    (7, "ee", [C329, C45], "Position errors e^e for controllers (3.29)-(3.30) and (4.5)"),
    (8, "ea", [C329, C45], "Task errors e^a for controllers (3.29)-(3.30) and (4.5)"),
    (9, "vnorm", [C329, C45], "Euclidean norm of v for controllers (3.29)-(3.30) and (4.5)"),
]
EXP3_FIGS = [
    (10, "ehat", [C329], "Euclidean norm of the estimated task error e_hat for controller (3.29)-(3.30) with "
                         "measurement noise"),
    (11, "qd", [C329], "Joint velocities qd for controller (3.29)-(3.30) with measurement noise"),
]

KIND_TITLES = {"ee": "$e^e$", "ea": "$e^a$", "vnorm": "$\\|v\\|$", "ehat": "$\\|\\hat e\\|$ and $\\|e\\|$",
               "qd": "$\\dot q$"}
COMPANION = (f"Left: the paper's window t in {EW} s; right: its full-horizon companion {HW} s "
             "(the reaching phase).")
VNORM_NOTE = (" The line is the mean of ||v|| over each 1 ms recording interval (exact, from the running integral "
              "of ||v||); the shaded band reaches the largest ||v|| in that interval at the control rate, so "
              "chattering shows as a band. Dashed black: ||tau*|| of the A-optimal perfect tracker "
              "(e = 0, e^a = 0: the torque of the motion the optimal controllers converge to, not a lower bound).")


def _paper_figures(ctx: Context, study: str, specs) -> list[Block]:
    blocks: list[Block] = []
    for num, kind, labels, caption in specs:
        runs = [(lab, row["run_id"]) for lab in labels if (row := ctx.representative(study, lab)) is not None
                and row["status"] in ("ok", "diverged")]
        missing = [lab for lab in labels if lab not in {r[0] for r in runs}]
        if not runs:
            blocks.append(Para(f"**Fig. {num}** cannot be drawn: no stored run of {', '.join(labels)} in `{study}`."))
            continue
        extra = None
        if kind == "ehat":
            ref = ctx.representative("exp2", C329)
            extra = ref["run_id"] if ref is not None and ref["status"] in ("ok", "diverged") else None
        names = time_figure(ctx, f"fig{num:02d}_{kind}_{study}", kind, runs, f"Fig. {num}: {KIND_TITLES[kind]}",
                            floor=kind == "vnorm", extra_run=extra)
        text = f"**Fig. {num}.** {caption}. {COMPANION}"
        if kind == "vnorm":
            text += VNORM_NOTE
        if kind == "ehat":
            text += (" Solid: ||e_hat|| = ||z_0||, what the controller sees; dashed: the true ||e|| (e^e and e^a from "
                     "the true kinematics). Under the Wiener-type noise the true error follows the sensor's random "
                     "walk, which the controller cannot see: it regulates its estimate, not the true error.")
        if missing:
            text += f" (No stored run of {', '.join(missing)}.)"
        blocks.append(Figure(names, text, key=f"fig{num}"))
    return blocks


def experiment_section(ctx: Context, study: str) -> list[Block]:
    """Figs 2-11 of experiment 1, 2 or 3 (and experiment 3's noise table); the metrics table is the section's own."""
    specs = {"exp1": EXP1_FIGS, "exp2": EXP2_FIGS, "exp3": EXP3_FIGS}[study]
    df = ctx.study(study)
    blocks: list[Block] = []
    if study == "exp3":
        blocks.append(_noise_table(ctx, df))
    blocks += _paper_figures(ctx, study, specs)
    return blocks


def _noise_table(ctx: Context, df: pd.DataFrame) -> Table:
    """Experiment 3: the controller's estimate against the true error over [5, 9]."""
    rows = []
    for _, row in df.iterrows():
        if row["status"] not in ("ok", "diverged"):
            continue
        ts = ctx.ts(row["run_id"])
        t = ts.index.to_numpy(float)
        sel = in_window(t)
        e, eh = group(ts, "e")[sel], group(ts, "e_hat")[sel]
        rows.append({
            **run_rows(pd.DataFrame([row]))[0],
            f"max ||e_hat|| {EW}": float(np.linalg.norm(eh, axis=1).max()) if eh.size else float("nan"),
            f"max |e^e| true {EW}": float(abs(e[:, :2]).max()) if e.size else float("nan"),
            f"max |e^a| true {EW}": float(abs(e[:, 2]).max()) if e.size else float("nan"),
            "noise": f"{row['uncertainty.noise.kind']} {row['noise_level']:g}",
        })
    cols = ["controller", "case", "noise", f"max ||e_hat|| {EW}", f"max |e^e| true {EW}", f"max |e^a| true {EW}"]
    return Table(cols, rows, "Experiment 3: what the controller sees (z_0) against the true error", key="exp3_noise")
