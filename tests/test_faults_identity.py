"""Every field counts: two configs that differ in any single schema field have different run ids, and
changing any option of a controller, a differentiator or a noise model changes the simulated result.

A run id that ignores a field lets a cached result answer for another run (issue 10 planted one that
ignored the noise level, and it survived the suite); an option that changes nothing is plumbing that
got lost on its way to the loop.
"""

from __future__ import annotations

import copy
import re
import types
import typing

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError

from tsm_pipeline import simulate
from tsm_pipeline.config.identity import canonical_json, run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.pipeline.study import _kind_of, _models_of, schema_paths

# What a branch needs that has no default.
REQUIRED = {
    "robot[paper].dynamics[physical]": {"masses": [1.0, 1.0, 1.0], "com": [0.2, 0.18, 0.15],
                                        "inertias": [0.01, 0.01, 0.01]},
    "robot[planar]": {"links": [{"length": 0.4, "mass": 2.0, "com": 0.2, "inertia": 0.03},
                                {"length": 0.36, "mass": 2.0, "com": 0.18, "inertia": 0.02},
                                {"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01}]},
    "robot[urdf]": {"model": "panda"},  # the [robots] extra: make test installs it
    "trajectory[setpoint]": {"point": [0.5, 0.3]},
    "uncertainty.noise[white]": {"std": 1e-3},
}
# Branches that need a section elsewhere: computed bounds need the links (the paper arm's regressor has none), an
# inertial error a planar (or URDF) arm, the placement offsets a URDF arm.
CONTEXT = {"uncertainty.bounds[computed]": {"robot": {"dynamics": {"kind": "physical",
                                                                   **REQUIRED["robot[paper].dynamics[physical]"]}}},
           "uncertainty.inertial_error": {"robot": {"kind": "planar", **REQUIRED["robot[planar]"]}},
           "uncertainty.placement_offsets": {"robot": {"kind": "urdf", **REQUIRED["robot[urdf]"]}},
           # a pose task needs m + 1 = 4 joints on a planar arm, and a planar trajectory's desired angle is a pose
           # task's; the 3-D trajectories need a spatial arm (their orientation fields, a pose task)
           "task[pose]": {"robot": {"kind": "planar", "links": REQUIRED["robot[planar]"]["links"] * 2}},
           **{f"trajectory[{kind}].{name}": {"robot": {"kind": "planar",
                                                       "links": REQUIRED["robot[planar]"]["links"] * 2},
                                             "task": {"kind": "pose"}}
              for kind, name in (("circle", "phi"), ("circle", "turning"), ("setpoint", "phi"), ("lemniscate", "phi"))},
           **{f"trajectory[{kind}]": {"robot": {"kind": "urdf", **REQUIRED["robot[urdf]"]}, "task": {"kind": "pose"}}
              for kind in ("circle3d", "figure8")}}
SEGMENT = re.compile(r"^(\w+)(?:\[(\w+)\])?$")


def field_info(path: str):
    """(pydantic FieldInfo, owning model) of a ``schema_paths`` path such as controller[tsm].differentiator.init."""
    models: list[type[BaseModel]] = [RunConfig]
    info = None
    for part in path.split("."):
        name, kind = SEGMENT.match(part).groups()
        model = next(m for m in models if name in m.model_fields)
        info = model.model_fields[name]
        models = [m for m in _models_of(info.annotation) if kind is None or _kind_of(m) == kind]
    return info


def base_for(path: str, overrides: dict | None = None) -> dict:
    """A config dict that selects every branch on ``path`` (filling the branch's required fields)."""
    data: dict = copy.deepcopy(overrides or {})
    for branch, context in CONTEXT.items():
        if path.startswith(branch):
            data = {**copy.deepcopy(context), **data}
    node, prefix = data, ""
    for part in path.split(".")[:-1]:
        name, kind = SEGMENT.match(part).groups()
        prefix += part
        node = node.setdefault(name, {})
        if kind is not None:
            node["kind"] = kind
            for key, value in REQUIRED.get(prefix, {}).items():
                node.setdefault(key, value)
        prefix += "."
    return data


def get(cfg: BaseModel, path: str):
    value = cfg
    for part in path.split("."):
        value = getattr(value, SEGMENT.match(part).group(1))
    return value


def put(data: dict, path: str, value) -> dict:
    out = copy.deepcopy(data)
    node = out
    *heads, last = [SEGMENT.match(p).group(1) for p in path.split(".")]
    for name in heads:
        node = node.setdefault(name, {})
    node[last] = value
    return out


def _float_variants(x: float) -> list[float]:
    return [x * 2, x / 2, x * 1.01, x + 0.1, x - 0.1, x + 1.0] if x else [0.1, 1.0, 0.01]


def variants(value, annotation) -> list:
    """Other values a field of this type can take (not all valid for every field: the caller validates)."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Literal:
        return [a for a in args if a != value]
    if origin in (typing.Union, types.UnionType) and type(None) in args:  # optional tuple
        inner = next(a for a in args if a is not type(None))
        return [None] if value is not None else [(7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0, 2.0, 2.0),
                                                 (0.1, 0.2, 0.3), 1e-4, 0.5] + variants(None, inner)
    if origin in (typing.Union, types.UnionType):  # a number or a named choice (controller.b_nominal)
        return [v for a in args for v in (variants(value, a) if typing.get_origin(a) is typing.Literal
                                          else [(), ("e",), ("q", "v")] if a == tuple[str, ...]  # recording.series
                                          else _float_variants(1.0))]
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1, value + 12345]
    if isinstance(value, float):
        return _float_variants(value)
    if isinstance(value, str):  # alpha_1 = a/b
        return ["5/7", "7/9", "7/11"]
    if isinstance(value, tuple):
        unit = len(value) == 3 and abs(sum(x * x for x in value) - 1.0) < 1e-9  # a plane's normal: unit vectors
        turned = [value[1:] + value[:1], tuple(-x for x in value)] if unit else []
        return turned + [value[:i] + (v,) + value[i + 1:] for i in range(len(value)) for v in _float_variants(value[i])]
    return []


# kind: see the branch test; version: one value; a planar arm's links (a list of sections): tests/test_robots.py;
# the fields of a URDF arm (a valid other value names another file, joint or frame, or has its n entries): test_urdf.py
URDF_NAMES = tuple(f"robot[urdf].{name}" for name in ("model", "path", "srdf", "lock", "ee_frame", "posture", "q0",
                                                      "qd0"))
LEAVES = [p for p in schema_paths() if not _models_of(field_info(p).annotation)
          and not p.endswith(".kind") and p != "schema_version" and ".links." not in p
          and not p.startswith(URDF_NAMES) and not p.startswith("robot[urdf].friction.")]


def test_the_property_sees_every_field():
    assert len(LEAVES) > 80 and "uncertainty.noise[white].std" in LEAVES and "controller[zergeroglu].K" in LEAVES


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
@pytest.mark.parametrize("path", LEAVES)
def test_configs_that_differ_in_one_field_have_different_run_ids(path, data):
    base = RunConfig.model_validate(base_for(path))
    dumped = base.model_dump(mode="json")
    value = get(base, path)
    order = data.draw(st.permutations(variants(value, field_info(path).annotation)), label="variants")
    for other in order:
        try:
            changed = RunConfig.model_validate(put(dumped, path, other))
        except ValidationError:
            continue
        break
    else:
        pytest.fail(f"no valid other value for {path} among {order}")
    assert get(changed, path) != value
    assert run_id(changed) != run_id(base), (path, value, other, canonical_json(changed))
    assert run_id(RunConfig.model_validate_json(changed.model_dump_json())) == run_id(changed)  # stable


def test_every_branch_of_a_union_has_its_own_id():
    """Selecting a branch (its defaults filled) is a different run from every other branch; the default
    branches (regressor, no noise, tsm, circle) are the default run."""
    ids = {path.rsplit(".", 1)[0]: run_id(RunConfig.model_validate(base_for(path)))
           for path in schema_paths() if path.endswith(".kind")}
    assert len(ids) == 21  # with the baselines osc and jt_pd (issue 11), the robots' kinds and computed bounds (21),
    # the URDF arm (22), the tasks and the 3-D trajectories (21-22)
    default = [branch for branch, rid in ids.items() if rid == run_id(RunConfig())]
    assert sorted(default) == ["controller[tsm]", "robot[paper]", "robot[paper].dynamics[regressor]",
                               "task[position]", "trajectory[circle]", "uncertainty.noise[none]"]
    assert len(set(ids.values())) == 21 - 6 + 1


# --- every option changes the result ------------------------------------------------------------

SHORT = {"simulation": {"t_final": 0.01}, "evaluation": {"torque_window": [0, 0.01], "error_window": [0, 0.01]},
         "robot": {"qd0": [0.3, -0.2, 0.1]},
         "uncertainty": {"noise": {"kind": "white", "std": 1e-4}}}
ACTIVE = {  # every option of the controller at work: boundary layer, differentiators, measured positions
    "controller[tsm]": {"kind": "tsm", "switching": "boundary_layer", "velocities": "differentiator",
                        "differentiator": {"positions": "measured"}},
    "controller[zergeroglu]": {"kind": "zergeroglu", "velocities": "differentiator",
                               "differentiator": {"positions": "measured"}},
    "controller[osc]": {"kind": "osc", "velocities": "differentiator", "pseudo_inverse": "damped",
                        "differentiator": {"positions": "measured"}},
    "controller[jt_pd]": {"kind": "jt_pd", "velocities": "differentiator", "pseudo_inverse": "damped",
                          "differentiator": {"positions": "measured"}},
}
# The baseline differentiates q only, (3.27): its e-differentiator gains exist (one Differentiator schema for
# both controllers) but change nothing. They are listed so that wiring them in shows here.
INERT = {"controller[zergeroglu].differentiator.lambda0_e", "controller[zergeroglu].differentiator.lambda1_e"}
# Options that act only under other settings: the nominal b belongs to the implicit switching, and sets its
# layer h b g_k, which holds s only at a coarse control period in this short run (issue 12).
REQUIRES = {"controller[tsm].b_nominal": {"controller": {"switching": "implicit"},
                                          "simulation": {"control_period": 1e-3, "dt": 1e-4}}}
OPTIONS = [p for p in LEAVES if p.startswith(("controller[", "uncertainty.noise["))]
ARRAYS = ("q", "qd", "v", "e", "e_hat", "s")


def option_base(path: str) -> dict:
    data = copy.deepcopy(SHORT)
    for branch, settings_ in ACTIVE.items():
        if path.startswith(branch):
            data["controller"] = copy.deepcopy(settings_)
    for section, settings_ in REQUIRES.get(path, {}).items():
        data[section] = {**data[section], **settings_}
    if path.startswith("uncertainty.noise["):
        data["uncertainty"]["noise"] = {}
    return base_for(path, data)


def changes(path: str) -> list:
    """The other values of a literal or bool option; twice the value of a number; another ratio for alpha_1."""
    value = get(RunConfig.model_validate(option_base(path)), path)
    if isinstance(value, float):
        return [value * 2]
    return variants(value, field_info(path).annotation)[:3]


def outputs(cfg: dict) -> dict[str, np.ndarray]:
    r = simulate(cfg)  # a change may also make the run diverge (the printed sign of r does): that is a change
    return {k: getattr(r, k) for k in ARRAYS}


@pytest.mark.parametrize("path", OPTIONS)
def test_changing_any_option_of_a_controller_differentiator_or_noise_changes_the_result(path):
    base = option_base(path)
    ref = outputs(base)
    for other in changes(path):
        got = outputs(put(base, path, other))
        moved = any(got[k].shape != ref[k].shape or not np.array_equal(got[k], ref[k]) for k in ARRAYS)
        assert moved == (path not in INERT), (path, other)
