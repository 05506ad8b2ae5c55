"""The servo-rate report section: rates, hardware labels and the per-rate claims from a study's index."""

import pandas as pd

from tsm_pipeline.report.servo import CHATTER_FACTOR, claim_rows, reference_chattering, servo_frame


def _index():
    rows = []
    at_1k = (("eq3.13-3.23", 1e6, 2e-5, "ok"), ("eq3.29-3.30+implicit", 80.0, 5e-5, "ok"),
             ("eq3.29-3.30", 1e7, 2e-3, "diverged"))
    for case, chat_1k, ee_1k, status_1k in at_1k:
        for period, chat, ee, status in ((1e-3, chat_1k, ee_1k, status_1k), (1e-5, 300.0, 1e-5, "ok")):
            for delay in (0, 1):
                rows.append({"case": case, "simulation.control_period": period, "hardware.delay": delay,
                             "status": status, "metrics.chattering_index": chat, "metrics.max_abs_ee": ee})
    return servo_frame(pd.DataFrame(rows))


def test_rates_and_hardware_labels():
    df = _index()
    assert sorted(df["rate_kHz"].unique()) == [1.0, 100.0]
    assert set(df["hardware"]) == {"ideal", "servo"}


def test_claims_per_rate_against_the_100_khz_boundary_layer_run():
    df = _index()
    ref = reference_chattering(df)
    assert ref == 300.0
    rows = {(r["case"], r["hardware"]): r for r in claim_rows(df, ref)}
    assert rows[("eq3.13-3.23", "ideal")]["1 kHz"] == "T-"  # tracks; 1e6 > 10 x 300: chatters
    assert rows[("eq3.29-3.30+implicit", "ideal")]["1 kHz"] == "TC"
    assert rows[("eq3.29-3.30", "servo")]["1 kHz"] == "x"
    assert rows[("eq3.29-3.30", "ideal")]["100 kHz"] == "TC"
    assert CHATTER_FACTOR == 10.0
