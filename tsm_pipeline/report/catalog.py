"""What the report expects: the studies, the controllers by the paper's equation numbers, their colours.

The paper's numbers, windows and controllers come from ``tsm_pipeline.paper``; prose formats them
from there (``span``, ``TOL``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import paper

# Okabe & Ito (2008), "Color Universal Design": distinguishable under the common colour-vision deficiencies.
OKABE_ITO = {
    "black": "#000000", "orange": "#E69F00", "sky_blue": "#56B4E9", "bluish_green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "reddish_purple": "#CC79A7",
}

# The paper's controllers by their labels, in the order of Section 4.
C312, C325, C323, C329, C45 = (c.label for c in paper.CONTROLLERS)
CONTROLLERS = (C312, C325, C323, C329, C45)

# The task-space baselines of issue 11 (not the paper's): labelled by their controller kind.
TASK_SPACE_BASELINES = ("osc", "jt_pd")

CONTROLLER_COLORS = {
    C312: OKABE_ITO["blue"],
    C325: OKABE_ITO["vermillion"],
    C323: OKABE_ITO["bluish_green"],
    C329: OKABE_ITO["orange"],
    C45: OKABE_ITO["reddish_purple"],
    "osc": OKABE_ITO["sky_blue"],
    "jt_pd": "#666666",  # grey: Okabe & Ito's yellow is too light on white for a line
}
OTHER_COLORS = (OKABE_ITO["sky_blue"], OKABE_ITO["black"], OKABE_ITO["yellow"])
FLOOR_COLOR = OKABE_ITO["black"]
JOINT_COLORS = (OKABE_ITO["blue"], OKABE_ITO["vermillion"], OKABE_ITO["bluish_green"])


def controller_labels(runs: pd.DataFrame) -> pd.Series:
    """The paper's equation numbers of the controller each index row runs (README's table, inverted).

    Reads the index columns ``controller.kind``, ``.objective``, ``.switching`` and ``.velocities``;
    variants outside the paper say what they add, e.g. "(4.5) with (3.27)".
    """
    def col(name: str, default) -> pd.Series:
        return runs[name].astype(object).where(runs[name].notna(), default) if name in runs else \
            pd.Series(default, index=runs.index, dtype=object)

    baseline = col("controller.kind", "tsm") == "zergeroglu"
    objective = col("controller.objective", True).astype(bool)
    unit_vector = col("controller.switching", "unit_vector") == "unit_vector"
    exact = col("controller.velocities", "exact") == "exact"
    labels = np.select(
        [baseline & exact, baseline, ~objective & unit_vector, ~objective, unit_vector & exact, unit_vector, exact],
        [C45, f"{C45} with (3.27)", C325, f"{C325} with (3.23)", C312, f"{C312} with (3.27)-(3.28)", C323],
        C329)
    kind = col("controller.kind", "tsm")
    task_space = kind.isin(TASK_SPACE_BASELINES)  # osc, jt_pd: named by their kind (issue 11)
    labels = np.where(task_space, kind.astype(str) + np.where(exact, "", " with (3.27)-(3.28)"), labels)
    return pd.Series(labels, index=runs.index, dtype=object)


def controller_color(label: str) -> str:
    """A fixed colour per controller label, so a controller looks the same in every figure."""
    if label in CONTROLLER_COLORS:
        return CONTROLLER_COLORS[label]
    if label.startswith(f"{C325} with"):  # no objective, boundary layer: its own colour
        return OTHER_COLORS[0]
    for known, color in CONTROLLER_COLORS.items():
        if label.startswith(known):  # a variant of a paper controller keeps its colour
            return color
    return OTHER_COLORS[1 + sum(map(ord, label)) % (len(OTHER_COLORS) - 1)]


def label_order(label: str) -> float:
    """Sort key: the paper's order of Section 4, then osc and jt_pd, others last."""
    for i, known in enumerate((*CONTROLLERS, *TASK_SPACE_BASELINES)):
        if label == known:
            return i
    for i, known in enumerate((*CONTROLLERS, *TASK_SPACE_BASELINES)):
        if label.startswith(known):
            return i + 0.5
    return len(CONTROLLERS) + len(TASK_SPACE_BASELINES)


@dataclass(frozen=True)
class StudyInfo:
    """A study the report knows: its name (file stem in experiments/), title and what it shows."""

    name: str
    title: str
    purpose: str

    @property
    def command(self) -> str:
        return f"tsm run experiments/{self.name}.yaml"


STUDIES = (
    StudyInfo("exp1", "Experiment 1: (3.12)-(3.13) against (3.25)-(3.26), Figs 2-6",
              "the role of the objective A: optimal (e^a = 0) against non-optimal tracking, and the torque norm"),
    StudyInfo("exp2", "Experiment 2: (3.29)-(3.30) against the baseline (4.5), Figs 7-9",
              "the chattering-free controller with differentiators against Zergeroglu et al.'s robust law"),
    StudyInfo("exp3", "Experiment 3: (3.29)-(3.30) under measurement noise, Figs 10-11",
              "tracking with the Wiener-type sensor noise of Section 4 (docs/interpretation.md reading)"),
    StudyInfo("ablation_objective", "Ablation: with and without the objective A",
              "torque norm, e^a, e^e and the mean of A across errors of the estimated link lengths X_hat"),
    StudyInfo("ablation_epsilon", "Ablation: boundary-layer width epsilon",
              "Remark 5: the error bound shrinks with epsilon; the price in chattering and torque"),
    StudyInfo("ablation_noise", "Ablation: white measurement-noise level",
              "the error against the noise level for (3.29)-(3.30) and (4.5), against O(rho^(1/2)) and O(rho)"),
    StudyInfo("step_size", "Ablation: integration step and control period",
              "which numbers have converged in dt, where each controller starts to chatter or diverge"),
    StudyInfo("as_printed", "The 'as printed' variants (docs/interpretation.md)",
              "the baseline's printed signs, the unnormalised N, and W from true norms, each against the default"),
    StudyInfo("tuning_osc", "Tuning the baseline osc (operational-space control)",
              "its gains K_p, K_d on a grid at the nominal X_hat: least L2 torque with max |e^e| within tolerance"),
    StudyInfo("tuning_jt_pd", "Tuning the baseline jt_pd (approximate-Jacobian transpose control)",
              "its gains K_p, K_v on a grid at the nominal X_hat: least L2 torque with max |e^e| within tolerance"),
    StudyInfo("tuning_osc_limited", "Tuning osc under a torque limit",
              "its gains K_p, K_d on the grid of tuning_osc with the applied torque saturated per joint: the gains "
              "of osc in the limited benchmark"),
    StudyInfo("tuning_jt_pd_limited", "Tuning jt_pd under a torque limit",
              "its gains K_p, K_v on the grid of tuning_jt_pd with the applied torque saturated per joint: the gains "
              "of jt_pd in the limited benchmark"),
    StudyInfo("servo_rate", "A real servo loop: control rate, discretisations and hardware effects",
              f"whether 'chattering-free' and 'tracks to {paper.TRACKING_TOLERANCE:g} m' survive a 1-10 kHz torque "
              "loop, and which "
              "discretisation of the switching and the differentiators makes them hold"),
)
STUDY_NAMES = tuple(s.name for s in STUDIES)


def study_info(name: str) -> StudyInfo:
    """The known study of that name, or a generic entry for a study the report does not know."""
    for s in STUDIES:
        if s.name == name:
            return s
    return StudyInfo(name, f"Study {name}", "(not one of the report's expected studies; its index is listed)")

PAPER_TORQUE = paper.PRINTED_TORQUE_NORMS
WINDOW, HORIZON, TORQUE_WINDOW = paper.ERROR_WINDOW, paper.HORIZON, paper.TORQUE_WINDOW
TRACK_TOL = paper.TRACKING_TOLERANCE


def span(window: tuple[float, float]) -> str:
    """A window as the report writes it: "[5, 9]"."""
    return f"[{window[0]:g}, {window[1]:g}]"


EW, TW, HW = span(WINDOW), span(TORQUE_WINDOW), span(HORIZON)  # "[5, 9]", "[1, 9]", "[0, 9]"
TOL = f"{TRACK_TOL:.0e}".replace("e-0", "e-")  # "1e-3"

# How we read the paper: docs/interpretation.md, copied beside index.html by ``build`` so that the link stays inside
# the report folder wherever it is written (``--out``).
INTERPRETATION_FILE = "interpretation.md"
INTERPRETATION = f"[docs/interpretation.md]({INTERPRETATION_FILE})"


def in_window(t: np.ndarray, window: tuple[float, float] = WINDOW) -> np.ndarray:
    """Mask of the samples t in ``window`` (closed, with the metrics' rounding slack)."""
    return (t >= window[0] - 1e-12) & (t <= window[1] + 1e-9)
