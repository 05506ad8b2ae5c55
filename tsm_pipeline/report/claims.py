"""The paper's claims as data: one table of rows that every part of the report reads.

A row says what the paper claims and where, and in which forms the store can test it:

- ``experiment``: on the paper's own experiments (exp1-exp3, the step-size sweep, the ablations), by the
  measure, test and evidence functions of ``report.claim_checks`` (the summary's claims table);
- ``paired``: as "``better`` has a smaller metric than ``worse``" over shared draws, by a paired interval
  (the Monte Carlo sections, ``report.montecarlo``);
- ``bound``: as "metric <= limit in every run", run by run (the servo-rate study's per-rate table,
  ``report.servo``; the Monte Carlo's count of runs that keep it; the search ledger, whose robustness value
  ``rho = limit - metric`` names the claim it tries to falsify, ``report.search``).

A claim with no form of a given kind is not shown there. Adding a claim is adding a row.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from . import claim_checks as ck
from .catalog import C45, C312, C323, C325, C329, TOL, TRACK_TOL
from .doc import Table
from .runs import Context


@dataclass(frozen=True)
class Experiment:
    """The claim tested on the paper's experiments: ``measure(ctx)`` the numbers (None: not in the store),
    ``test(ctx, m)`` the verdict, ``evidence(ctx, m)`` the sentence; ``no_data`` the (source, evidence) shown
    when there are no numbers (None: the row is left out)."""

    measure: Callable[[Context], dict[str, Any] | None]
    test: Callable[[Context, dict[str, Any]], str]
    evidence: Callable[[Context, dict[str, Any]], str]
    no_data: tuple[str, str] | None = None


@dataclass(frozen=True)
class Paired:
    """The claim as a paired comparison over shared draws: ``better`` has a smaller ``metric`` than ``worse``;
    ``reading`` says which comparison when a claim has several."""

    better: str
    worse: str
    metric: str
    reading: str


@dataclass(frozen=True)
class Bound:
    """The claim as ``metric <= limit`` in a run. ``limit`` None: relative to a reference run the consumer
    names (the servo study's smooth run); ``robustness``: the ``pipeline.robustness`` value rho = limit - metric
    that measures its margin; ``mark``: its letter in the servo table."""

    metric: str
    limit: float | None
    robustness: str
    mark: str
    statement: str  # the claim of one controller, for a ledger row: "keeps max |e^e| <= 1e-3 m"


@dataclass(frozen=True)
class Claim:
    text: str
    source: str
    experiment: Experiment | None = None
    paired: tuple[Paired, ...] = ()
    bound: Bound | None = None


L2, INTEGRAL, ERROR = "metrics.torque_norm_l2", "metrics.torque_norm_integral", "metrics.max_abs_ee"

CLAIMS: tuple[Claim, ...] = (
    Claim("The objective A lowers the torque norm", "Sec. 4, exp. 1, Figs 3, 6",
          Experiment(ck.a_torque_measure, ck.a_torque_test, ck.a_torque_evidence,
                     no_data=("Sec. 4, exp. 1", "exp1 not in the store")),
          paired=(Paired(C312, C325, L2, f"{C312} below {C325}, L2 reading"),)),
    Claim("e^a is about 0 with A and not without it", "Sec. 4, exp. 1, Fig. 5",
          Experiment(ck.ea_measure, ck.ea_test, ck.ea_evidence)),
    Claim("(3.29)-(3.30) beats (4.5) on torque", "Sec. 4, exp. 2, Fig. 9",
          Experiment(ck.beats_measure, ck.beats_test, ck.beats_evidence),
          paired=(Paired(C329, C45, L2, "L2 reading"), Paired(C329, C45, INTEGRAL, "integral reading"))),
    Claim(f"Both (3.29)-(3.30) and (4.5) track with |e^e| below {TOL}", "Sec. 4, exp. 2, Fig. 7",
          Experiment(ck.ee_measure, ck.track_test, ck.track_evidence),
          bound=Bound(ERROR, TRACK_TOL, "rho_track", "T", f"max |e^e| <= {TOL} m over the error window")),
    Claim(f"Tracking stays good under noise (|e^e| below {TOL})", "Sec. 4, exp. 3, Figs 10-11",
          Experiment(ck.noise_measure, ck.noise_test, ck.noise_evidence)),
    Claim("(3.29)-(3.30) eliminates chattering", "Sec. 4, exp. 2 (its stated aim), Remark 5",
          Experiment(ck.chatter_measure, ck.chatter_test, ck.chatter_evidence),
          bound=Bound("metrics.chattering_index", None, "rho_chattering", "C",
                      "chattering index <= the limit over the error window")),
    Claim("(3.29)-(3.30) is practically optimal (e^a ~ 0), (4.5) is not", "Sec. 4, exp. 2, Fig. 8",
          Experiment(ck.ea2_measure, ck.ea2_test, ck.ea2_evidence)),
    Claim("(3.29)-(3.30) is more accurate than (4.5)", "Sec. 5 (conclusions)",
          Experiment(ck.ee_measure, ck.accurate_test, ck.accurate_evidence),
          paired=(Paired(C329, C45, ERROR, "max |e^e|"),)),
    Claim("The boundary layer (3.23) removes chattering", "Sec. 3, Remark 5",
          paired=(Paired(C323, C312, "metrics.chattering_index", f"{C323} below {C312}"),)),
)


def paired_claims() -> list[tuple[Claim, Paired]]:
    """Every paired reading of every claim, in the table's order (the Monte Carlo's)."""
    return [(c, p) for c in CLAIMS for p in c.paired]


def bound_claim(robustness: str | None = None, mark: str | None = None) -> Claim | None:
    """The claim whose bound is measured by ``robustness`` (or has the servo ``mark``), None if there is none."""
    return next((c for c in CLAIMS if c.bound is not None and robustness in (None, c.bound.robustness)
                 and mark in (None, c.bound.mark)), None)


def bound_claims() -> list[Claim]:
    """The claims with a per-run bound, in the table's order (the servo table's letters)."""
    return [c for c in CLAIMS if c.bound is not None]


@dataclass
class Verdict:
    claim: str
    source: str
    verdict: str  # "held" / "not held" / "no data"
    evidence: str


def experiment_verdicts(ctx: Context) -> list[Verdict]:
    """The claims with an ``experiment`` form, checked against the store."""
    out = []
    for c in CLAIMS:
        x = c.experiment
        if x is None:
            continue
        m = x.measure(ctx)
        if m is not None:
            out.append(Verdict(c.text, c.source, x.test(ctx, m), x.evidence(ctx, m)))
        elif x.no_data is not None:
            out.append(Verdict(c.text, x.no_data[0], "no data", x.no_data[1]))
    return out


def claims_table(items: list[Verdict]) -> Table:
    """The summary's table of the claims on the paper's experiments."""
    rows = [{"claim": v.claim, "where": v.source, "verdict": v.verdict, "evidence (from the store)": v.evidence}
            for v in items]
    return Table(["claim", "where", "verdict", "evidence (from the store)"], rows,
                 "The paper's qualitative claims against our data", formats={}, key="claims")
