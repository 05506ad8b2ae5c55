"""What the report expects: the studies, the controllers by the paper's equation numbers, their colours, and the
look of each case of a study (``case_styles``) and its name in tables (``case_names``).

The paper's numbers, windows and controllers come from ``tsm_pipeline.paper``; prose formats them
from there (``span``, ``TOL``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.colors import to_hex, to_rgb

from .. import paper
from ..controllers.base import OKABE_ITO
from ..controllers.registry import DEFAULT_KIND, declaration, declarations

# The paper's controllers by their labels, in the order of Section 4.
C312, C325, C323, C329, C45 = (c.label for c in paper.CONTROLLERS)
CONTROLLERS = (C312, C325, C323, C329, C45)


def registered_colors() -> dict[str, str]:
    """Every registered controller's labels and colours (``controllers``: each declares its own), in the
    registry's order: the paper's controllers, then the baselines outside the paper, each named by its kind."""
    return {label: color for d in declarations() for label, color in d.colors.items()}


CONTROLLER_COLORS = registered_colors()  # the package's (a controller registered later: ``registered_colors``)
OTHER_COLORS = (OKABE_ITO["black"], OKABE_ITO["yellow"])  # a label no controller declares
FLOOR_COLOR = OKABE_ITO["black"]
JOINT_COLORS = (OKABE_ITO["blue"], OKABE_ITO["vermillion"], OKABE_ITO["bluish_green"])

# The fields ``controller_name`` reads (index columns), with the value of a row that lacks one.
NAMING_FIELDS = {"controller.kind": DEFAULT_KIND,
                 **{col: value for d in declarations() for col, value in d.naming.items()}}


def controller_name(values: Mapping[str, Any]) -> tuple[str, dict]:
    """A controller's label (the paper's equation numbers, or its kind) and the ``controller:`` section that label
    states, from the index columns of ``NAMING_FIELDS`` (its declaration's ``name``).

    ``runs.case_labels`` adds to the name every other setting in which a controller differs from that section.
    Variants outside the paper say what they add, e.g. "(4.5) with (3.27)". A kind this package does not know is
    named by itself.
    """
    kind = str(values["controller.kind"])
    try:
        decl = declaration(kind)
    except KeyError:
        return kind, {"kind": kind}
    return decl.name({col: values.get(col, default) for col, default in NAMING_FIELDS.items()})


def family(label: str) -> str | None:
    """The declared label (``registered_colors``) that ``label`` is or extends, the longest, e.g. "(3.13),(3.23)" of
    "(3.13),(3.23) switching=implicit" and "(3.25)-(3.26) with (3.23)" of itself; None for a label no controller
    declares."""
    known = [k for k in registered_colors() if label.startswith(k)]
    return max(known, key=len) if known else None


def controller_color(label: str) -> str:
    """A fixed colour per controller label, so a controller looks the same in every figure: its declared colour,
    which a variant of it keeps (``family``); a label no controller declares takes one of ``OTHER_COLORS``."""
    known = family(label)
    if known is not None:
        return registered_colors()[known]
    return OTHER_COLORS[sum(map(ord, label)) % len(OTHER_COLORS)]


# Colours a study's cases take when their controller's own colour is taken: the controllers' declared colours (black
# is the floor's, yellow too light), each only where no controller of the study has it (``case_styles``).
CASE_COLORS = tuple(dict.fromkeys(CONTROLLER_COLORS.values()))
CASE_DASHES = ("-", "--", ":", "-.")  # once every colour is taken, the next cases repeat them with the next dash
CASE_MARKERS = "osD^v<>ph*Xd"


@dataclass(frozen=True)
class CaseStyle:
    """How one case of a study looks in every figure of the study: colour, line style, marker."""

    color: str
    dash: str
    marker: str

    @property
    def hatch(self) -> str | None:
        """The box fill of a case whose dash is not solid (a box has no line style): None, '//', '..', 'x'."""
        return {"-": None, "--": "//", ":": "..", "-.": "x"}[self.dash]


def case_styles(df: pd.DataFrame) -> dict[str, CaseStyle]:
    """The one declaration of a study's case -> style: every figure of the study draws a case so.

    ``df``: every row of the study (``Context.study``, in its order), not a selection, so that each figure gets the
    same mapping. The first case of each controller takes that controller's colour (``controller_color`` of its
    label, e.g. (4.5)'s purple), solid; the other cases (variants) take a colour no controller of the study has
    (of any of its rows: a case may run several controllers), then their controller's colour with the next dash,
    then any colour and dash left. No two cases share both colour and dash.
    """
    cases = list(dict.fromkeys(df["case"])) if len(df) else []
    first = df.drop_duplicates("case").set_index("case")["label"] if len(df) else pd.Series(dtype=object)
    wanted = {case: controller_color(str(first[case])) for case in cases}
    taken: dict[tuple[str, str], str] = {}
    for case in cases:  # each controller's colour to its first case
        taken.setdefault((wanted[case], CASE_DASHES[0]), case)
    looks = {case: look for look, case in taken.items()}
    present = {controller_color(str(label)) for label in df["label"].unique()} if len(df) else set()
    free = [c for c in CASE_COLORS if c not in present]
    for case in cases:
        if case in looks:
            continue
        choices = [*((c, CASE_DASHES[0]) for c in free), *((wanted[case], d) for d in CASE_DASHES[1:]),
                   *((c, d) for d in CASE_DASHES for c in CASE_COLORS)]
        look = next((cd for cd in choices if cd not in taken), (CASE_COLORS[0], CASE_DASHES[0]))
        taken[look] = case
        looks[case] = look
    return {case: CaseStyle(*looks[case], CASE_MARKERS[i % len(CASE_MARKERS)]) for i, case in enumerate(cases)}


def shade(color: str, j: int, m: int) -> str:
    """The j-th of m shades of ``color``: the colour itself first, then darker, the last mixed with 55 % black; for
    the lines of one case that differ in another axis (the case keeps its hue; light shades read as other hues)."""
    if m <= 1:
        return color
    return to_hex(np.array(to_rgb(color)) * (1 - 0.55 * j / (m - 1)))


def case_names(df: pd.DataFrame) -> dict[str, str]:
    """case -> how tables and legends name it: its controller's label, with the case name where two cases of
    the study share a label (the same controller section, other settings differ), e.g. "(4.5) [eq4.5-servo]"."""
    labels = {case: ", ".join(dict.fromkeys(g["label"])) for case, g in df.groupby("case", sort=False)}
    counts = pd.Series(list(labels.values())).value_counts()
    return {case: lab if counts[lab] == 1 else f"{lab} [{case}]" for case, lab in labels.items()}


def label_order(label: str) -> float:
    """Sort key: the registry's order (the paper's order of Section 4, then the baselines), others last."""
    order = tuple(registered_colors())
    known = family(label)
    if known is None:
        return len(order)
    return order.index(known) + (0 if label == known else 0.5)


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
    StudyInfo("planar_arms", "Arms of any size: the TSM law and the baselines on planar arms of 3 to 7 joints",
              "whether the law tracks with 1 to 5 degrees of redundancy on the generic serial core, what it costs "
              "per step, and whether the generic 3R is the closed-form 3R"),
    StudyInfo("panda", "A real redundant arm: the 7-DOF Franka Panda from its URDF",
              "whether the TSM law and the baselines track the paper's circle, a figure-8, a path from a near-singular "
              "posture and one towards joint 4's limit on a 7-DOF arm under its torque limits at 1 kHz, over a "
              "paired Monte Carlo of its inertial parameters and joint placements (issue 22)"),
    StudyInfo("tuning_osc_panda", "Tuning osc on the Panda",
              "its gains K_p, K_d on the Panda's circle under the URDF's torque limits at 1 kHz with differentiated "
              "velocities: the gains of the osc case of experiments/panda.yaml"),
    StudyInfo("tuning_jt_pd_panda", "Tuning jt_pd on the Panda",
              "its gains K_p, K_v on the Panda's circle under the URDF's torque limits at 1 kHz with differentiated "
              "velocities: the gains of the jt_pd case of experiments/panda.yaml"),
    StudyInfo("tuning_zergeroglu_panda", "Tuning (4.5) on the Panda",
              "its gains K, alpha on the Panda's circle under the URDF's torque limits at 1 kHz with differentiated "
              "velocities and the implicit robust term: the gains of the eq4.5+implicit case of "
              "experiments/panda.yaml"),
    StudyInfo("worst_case", "The worst case: a falsification search over the uncertainty set",
              "differential evolution and random search look for the model error within Theorem 1's admissible set "
              f"that breaks the {paper.TRACKING_TOLERANCE:g} m tracking of each controller (issue 23)"),
    StudyInfo("worst_case_seeds", "The worst case on 10 seeds: differential evolution against random search",
              "whether DE finds a lower rho_track than random search at the same budget on at least 8 of 10 seeds "
              "(issue 23's acceptance), for (4.5), osc and jt_pd over a 1 s horizon"),
    StudyInfo("worst_case_seeds_cmaes", "The worst case on 10 seeds: CMA-ES against random search",
              "whether CMA-ES finds a lower rho_track than random search at the same budget on at least 8 of 10 "
              "seeds (issue 23's acceptance), for (4.5), osc and jt_pd over a 1 s horizon; the random-search runs "
              "are worst_case_seeds' own"),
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
