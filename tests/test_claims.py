"""The claims as data (report.claims): one table of rows, read by the summary, the Monte Carlo, the servo
study and the search ledger; each reader shows exactly the rows that have its form."""

import pandas as pd
import pytest

from tsm_pipeline.pipeline.robustness import BY_NAME, Objective
from tsm_pipeline.report import claims as cl
from tsm_pipeline.report import montecarlo as mc
from tsm_pipeline.report import servo
from tsm_pipeline.report.catalog import C45, C312, C323, C325, C329, TRACK_TOL
from tsm_pipeline.report.search import _claim_text


def test_every_row_has_a_form_a_source_and_a_unique_text():
    assert len({c.text for c in cl.CLAIMS}) == len(cl.CLAIMS)
    for c in cl.CLAIMS:
        assert c.source.startswith("Sec.")
        assert c.experiment or c.paired or c.bound, f"{c.text!r} is tested nowhere"


def test_each_bound_names_a_robustness_value_of_its_own_metric_and_a_unique_mark():
    bounds = [c.bound for c in cl.bound_claims()]
    assert len({b.mark for b in bounds}) == len(bounds)
    for b in bounds:
        assert f"metrics.{BY_NAME[b.robustness].metric}" == b.metric
    track = cl.bound_claim("rho_track").bound
    assert (track.limit, BY_NAME["rho_track"].default) == (TRACK_TOL, TRACK_TOL)
    assert cl.bound_claim("rho_torque") is None  # a torque limit is the reader's, no claim of the paper


def test_the_monte_carlo_failure_rate_is_the_tracking_claims_bound():
    df = pd.DataFrame({"status": ["ok", "ok", "diverged", "ok"],
                       "metrics.max_abs_ee": [TRACK_TOL / 2, TRACK_TOL, 1e-6, 2 * TRACK_TOL]})
    assert mc.failed(df).tolist() == [False, False, True, True]


def test_the_monte_carlo_states_every_paired_reading_and_nothing_else():
    labels = {"a": C312, "no_a": C325, "layer": C323, "tsm": C329, "zerg": C45}
    rows = []
    for case, label in labels.items():
        for k in range(3):
            rows.append({"case": case, "label": label, "replicate": k, "status": "ok",
                         "evaluation.torque_window[0]": 1.0, "evaluation.torque_window[1]": 9.0,
                         "evaluation.error_window[0]": 5.0, "evaluation.error_window[1]": 9.0,
                         **{p.metric: 10.0 + k * k + (case == "zerg") for _, p in cl.paired_claims()}})
    table = mc.claims_table(pd.DataFrame(rows), pd.Series("P1", index=range(len(rows))), "c")
    expected = [f"{c.text} ({p.reading})" for c, p in cl.paired_claims()]
    assert [r["claim"] for r in table.rows] == expected
    # tsm is 1 below zerg in every draw: the three tsm-vs-zerg readings hold; the others tie (inconclusive)
    verdicts = {r["claim"]: r["verdict"] for r in table.rows}
    for (_, p), text in zip(cl.paired_claims(), expected, strict=True):
        assert verdicts[text] == ("held" if (p.better, p.worse) == (C329, C45) else "inconclusive"), text


def test_the_servo_table_has_one_letter_per_bound_in_the_tables_order():
    df = servo.servo_frame(pd.DataFrame([
        {"case": "x", "simulation.control_period": 1e-3, "status": "ok", "metrics.chattering_index": 5.0,
         "metrics.max_abs_ee": 2 * TRACK_TOL},
        {"case": "x", "simulation.control_period": 1e-5, "status": "ok", "metrics.chattering_index": 50.0,
         "metrics.max_abs_ee": TRACK_TOL / 2}]))
    (row,) = servo.claim_rows(df, ref_chatter=1.0)  # chattering-free: <= 10 x 1.0
    marks = "".join(c.bound.mark for c in cl.bound_claims())
    assert marks == "TC"
    assert (row["1 kHz"], row["100 kHz"]) == ("-C", "T-")


@pytest.mark.parametrize(("objective", "starts"), [
    ({"robustness": "rho_track"}, "Both (3.29)-(3.30) and (4.5) track"),
    ({"robustness": "rho_chattering", "bound": 100.0}, "(3.29)-(3.30) eliminates chattering"),
    ({"robustness": "rho_torque", "bound": 150.0}, "rho_torque >= 0 over the admissible set"),
    ({"metric": "metrics.max_abs_ee", "sense": "max"}, "the max of metrics.max_abs_ee"),
])
def test_the_search_ledger_names_the_claim_its_robustness_value_tests(objective, starts):
    assert _claim_text(Objective.model_validate(objective)).startswith(starts)
