"""Units are data in the schemas (issue 20, item 4): every quantity declares one, per union branch and option,
and every index row carries the unit of its own branch."""

from __future__ import annotations

import re
import typing

import pandas as pd
import pytest

import tsm_pipeline as tp
from tsm_pipeline.config import fields
from tsm_pipeline.config.fields import column_unit, row_units, unit_of
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.report.structure import column_header
from tsm_pipeline.report.tuning import GRIDS
from tsm_pipeline.store import flatten

# Integers that count or name things, not quantities.
_NOT_QUANTITIES = {"schema_version", "simulation.seed", "uncertainty.bounds.seed"}


def _leaves(model=RunConfig, prefix=""):
    """(index path, FieldInfo) of every leaf field in every branch."""
    for name, info in model.model_fields.items():
        subs = fields.models_of(info.annotation)
        if subs:
            for sub in subs:
                yield from _leaves(sub, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", info


def _numeric(annotation) -> bool:
    args = typing.get_args(annotation)
    return annotation in (int, float) or any(_numeric(a) for a in args if a is not type(None))


def test_every_quantity_declares_its_unit_as_data_not_in_its_description():
    missing, in_text = [], []
    for path, info in _leaves():
        if path in _NOT_QUANTITIES or path.endswith(".kind"):
            continue
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        if _numeric(info.annotation) and not extra.get("unit"):
            missing.append(path)
        # a bracket without a comma is how units were written into descriptions: "[m/s]", not "[a, b]"
        if re.search(r"\[[^\[\],]+\]", info.description or ""):
            in_text.append(path)
    assert not missing, f"numeric fields without a unit: {missing}"
    assert not in_text, f"units still written into descriptions: {in_text}"


def test_a_vector_of_mixed_units_has_one_per_element():
    assert unit_of("robot.dynamics.Y[0]") == "kg m^2" and unit_of("robot.dynamics.Y[8]") == "N m"
    assert unit_of("uncertainty.Y_hat[9]") == "N m/rad" and unit_of("uncertainty.Y_hat[10]") == "N m s/rad"
    assert unit_of("uncertainty.X_hat[2]") == unit_of("uncertainty.X_hat") == "m"


def test_one_column_two_units_each_row_carries_its_own():
    idx = pd.DataFrame([flatten(RunConfig.model_validate(c).model_dump(mode="json")) for c in (
        {"controller": {"kind": "osc"}}, {"controller": {"kind": "jt_pd"}}, {"controller": {"kind": "tsm"}},
        {"controller": {"kind": "osc", "null_space": "torque"}},
        {"uncertainty": {"noise": {"kind": "wiener"}}}, {"uncertainty": {"noise": {"kind": "literal"}}})])
    assert row_units(idx, "controller.K_p").tolist()[:4] == ["1/s^2", "N/m", "", "1/s^2"]
    assert row_units(idx, "controller.K_dn").tolist()[:4] == ["1/s", "", "", "N m s/rad"]
    assert row_units(idx, "uncertainty.noise.scale").tolist()[4:] == ["rad/s (q), m/s (e^e)",
                                                                       "rad/s^1.5 (q), m/s^1.5 (e^e)"]
    assert tp.row_units is row_units  # the package exports it for a notebook's index


def test_a_header_shows_the_unit_of_the_rows_it_heads():
    osc, jt = ({"controller.kind": k, "controller.K_p": v} for k, v in (("osc", 3e4), ("jt_pd", 1e5)))
    both = pd.DataFrame([osc, jt, {"controller.kind": "tsm", "controller.K_p": float("nan")}])
    assert column_header("controller.K_p", both) == "controller.K_p [1/s^2 (osc), N/m (jt_pd)]"
    assert column_header("controller.K_p", both.iloc[[1, 2]]) == "controller.K_p [N/m]"  # the TSM row has no K_p
    assert column_unit(None, "controller.K_p") == "1/s^2 (osc), N/m (jt_pd)"


@pytest.mark.parametrize("grid", GRIDS, ids=lambda g: g.study)
def test_the_tuning_grids_read_their_units_from_the_schema(grid):
    expected = {"osc": ("1/s^2", "1/s"), "jt_pd": ("N/m", "N s/m"), "zergeroglu": ("N m s/rad", "1/s")}[
        grid.controller.model_fields["kind"].default]
    assert grid.units == expected


def test_the_json_schema_carries_the_units():
    props = RunConfig.model_json_schema()["$defs"]["OSCController"]["properties"]
    assert props["K_p"]["unit"] == "1/s^2"
    assert props["K_dn"]["unit_when"] == {"null_space": {"torque": "N m s/rad"}}
