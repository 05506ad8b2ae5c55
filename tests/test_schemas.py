"""Schemas are the user interface: strict, with errors that name the field and the rule."""

import pytest
from pydantic import ValidationError

from tsm_pipeline import RunConfig


def error_of(data) -> str:
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate(data)
    return str(info.value)


def test_unknown_key_is_rejected():
    assert "lamda_0" in error_of({"controller": {"kind": "tsm", "lamda_0": 3}})


def test_wrong_kind_lists_the_valid_kinds():
    msg = error_of({"controller": {"kind": "pid"}})
    assert "tsm" in msg and "zergeroglu" in msg


def test_branch_is_named_in_errors():
    assert "controller.tsm.epsilon" in error_of({"controller": {"kind": "tsm", "epsilon": 0}})


@pytest.mark.parametrize("alpha", ["2/3", "3/7", "5/5", "-3/5", "0.6", "7/5"])
def test_alpha_1_must_be_odd_over_odd_in_the_open_interval(alpha):
    assert "alpha_1" in error_of({"controller": {"kind": "tsm", "alpha_1": alpha}})


def test_alpha_1_accepts_valid_ratios():
    cfg = RunConfig.model_validate({"controller": {"kind": "tsm", "alpha_1": "5/7"}})
    assert cfg.controller.alpha1 == pytest.approx(5 / 7)


def test_integration_step_must_divide_the_control_period():
    assert "simulation.dt" in error_of({"simulation": {"dt": 3e-5, "control_period": 1e-4}})


def test_x_hat_must_lie_in_its_bounds():
    assert "X_hat[0]" in error_of({"uncertainty": {"X_hat": [0.9, 0.28, 0.35]}})


def test_vector_lengths_must_match_the_arm():
    assert "robot.X" in error_of({"robot": {"X": [0.4, 0.36]}})
    assert "K_A" in error_of({"objective": {"K_A": [0.05, 0.05]}})


def test_configs_are_frozen():
    cfg = RunConfig()
    with pytest.raises(ValidationError):
        cfg.simulation.dt = 1.0
