"""Run identity: a run's id is a hash of the canonical JSON of its fully resolved configuration.

Like signac's job id, the id sits beside the thing it identifies. Fields added to ``RunConfig``
after schema version 1 are hashed only when they differ from the default they had when added
(``_ADDED_FIELDS``), so adding a defaulted field keeps every existing id; fields renamed since are
hashed under their version-1 name (``_RENAMED_FIELDS``), so a rename keeps every id too.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from pydantic import BaseModel

from ..controllers.registry import added_fields as controller_added_fields
from .schemas import RunConfig

ID_SCHEME = "tsm-run-id/1"

# Every field path of RunConfig at schema version 1 (union branches as ``name[kind]``). These fields
# are always hashed, defaults filled; fields outside this list were added later and are hashed only
# when they differ from their default, so adding a defaulted field leaves every existing id unchanged.
_V1_FIELDS = frozenset(
    """
    schema_version robot robot.X robot.dynamics robot.dynamics[regressor].kind robot.dynamics[regressor].Y
    robot.dynamics[physical].kind robot.dynamics[physical].masses robot.dynamics[physical].com
    robot.dynamics[physical].inertias robot.dynamics[physical].gravity robot.q0 robot.qd0 uncertainty
    uncertainty.X_hat uncertainty.X_lower uncertainty.X_upper uncertainty.Y_hat uncertainty.friction
    uncertainty.friction.d0 uncertainty.friction.d1 uncertainty.friction.d2 uncertainty.friction.d3
    uncertainty.friction.d4 uncertainty.bounds uncertainty.bounds.a uncertainty.bounds.Lambda_max
    uncertainty.bounds.c1 uncertainty.bounds.c2 uncertainty.bounds.c3 uncertainty.bounds.c4 uncertainty.bounds.c5
    uncertainty.bounds.c6 uncertainty.bounds.friction uncertainty.bounds.friction.d0_upper
    uncertainty.bounds.friction.d1_upper uncertainty.bounds.friction.d2_upper
    uncertainty.bounds.friction.d3_upper uncertainty.bounds.friction.d4_lower uncertainty.noise
    uncertainty.noise[none].kind uncertainty.noise[wiener].kind uncertainty.noise[wiener].scale
    uncertainty.noise[literal].kind uncertainty.noise[literal].scale uncertainty.noise[white].kind
    uncertainty.noise[white].std objective objective.c_A objective.K_A objective.q_rest objective.null_space
    controller controller[tsm].kind controller[tsm].objective controller[tsm].switching controller[tsm].epsilon
    controller[tsm].velocities controller[tsm].differentiator controller[tsm].differentiator.lambda0_q
    controller[tsm].differentiator.lambda1_q controller[tsm].differentiator.lambda0_e
    controller[tsm].differentiator.lambda1_e controller[tsm].differentiator.init
    controller[tsm].differentiator.positions controller[tsm].norms controller[tsm].c controller[tsm].c_prime
    controller[tsm].lambda_0 controller[tsm].lambda_1 controller[tsm].alpha_1 controller[zergeroglu].kind
    controller[zergeroglu].K controller[zergeroglu].alpha controller[zergeroglu].k_null
    controller[zergeroglu].Delta controller[zergeroglu].epsilon controller[zergeroglu].r_sign
    controller[zergeroglu].null_space_sign controller[zergeroglu].kinematics controller[zergeroglu].velocities
    controller[zergeroglu].differentiator controller[zergeroglu].differentiator.lambda0_q
    controller[zergeroglu].differentiator.lambda1_q controller[zergeroglu].differentiator.lambda0_e
    controller[zergeroglu].differentiator.lambda1_e controller[zergeroglu].differentiator.init
    controller[zergeroglu].differentiator.positions trajectory trajectory[circle].kind trajectory[circle].center
    trajectory[circle].radius trajectory[circle].omega trajectory[circle].phase trajectory[setpoint].kind
    trajectory[setpoint].point trajectory[lemniscate].kind trajectory[lemniscate].center trajectory[lemniscate].a
    trajectory[lemniscate].omega simulation simulation.t_final simulation.dt simulation.control_period
    simulation.record_period simulation.seed simulation.max_joint_speed
    """.split()
)


# Fields added after schema version 1: dotted path (as in _V1_FIELDS) -> its default when it was added,
# as JSON (``model_dump(mode="json")``). A run is hashed without such a field while the field holds
# this value, whatever the field's default is today, so old ids stay valid and a later change of the
# default still gives new ids. tests/test_study.py fails until every new field is registered here, or, for a
# controller's fields, in its declaration (``controllers.base.Declaration.added_fields``; ``added_fields``).
_ADDED_FIELDS: dict[str, Any] = {
    "hardware": {"encoder_resolution": None, "task_sensor_resolution": None, "torque_limit": None, "delay": 0},
    "hardware.encoder_resolution": None,
    "hardware.task_sensor_resolution": None,
    "hardware.torque_limit": None,
    "hardware.delay": 0,
    # issue 9: where the metrics are read; post-processing, hashed only when set off the paper's windows (renamed
    # from metrics to evaluation in issue 20, hashed under its old name: _RENAMED_FIELDS)
    "evaluation": {"torque_window": [1.0, 9.0], "error_window": [5.0, 9.0], "settling_threshold": 0.001},
    "evaluation.torque_window": [1.0, 9.0],
    "evaluation.error_window": [5.0, 9.0],
    "evaluation.settling_threshold": 0.001,
    # issue 13: what a run stores. Hashed off its defaults because a run that stores fewer series cannot serve
    # a figure that needs them; at the defaults (store everything in float64) every id stays as it was
    "recording": {"series": "all", "diagnostics": True, "dtype": "float64"},
    "recording.series": "all",
    "recording.diagnostics": True,
    "recording.dtype": "float64",
    # issue 21: a planar arm's inertial estimate (exact by default); issue 22: a URDF arm's kinematic estimate (null
    # on every other arm; a URDF arm's runs are new, hashed whole)
    "uncertainty.placement_offsets": None,
    "uncertainty.inertial_error": None,
    "uncertainty.inertial_error.mass": None,
    "uncertainty.inertial_error.com": None,
    "uncertainty.inertial_error.inertia": None,
    # issues 21-22: the task (position by default, the only task before) and a pose task's desired orientation on
    # the planar trajectories (none by default)
    "task": {"kind": "position"},
    "task[position].kind": "position",
    "trajectory[circle].phi": None,
    "trajectory[circle].turning": False,
    "trajectory[setpoint].phi": None,
    "trajectory[lemniscate].phi": None,
}

# Fields renamed after schema version 1: today's dotted path -> its path in _V1_FIELDS. The canonical
# JSON writes such a field under its version-1 name, so a rename changes no id.
_RENAMED_FIELDS: dict[str, str] = {
    "controller[zergeroglu].epsilon_R": "controller[zergeroglu].epsilon",  # two epsilons, two names (issue 8)
    "evaluation": "metrics",  # configured windows apart from the metric results in the index (issue 20)
}


# Sections that became unions on ``kind`` after schema version 1 -> the kind of the branch that is the version-1
# section. That branch is hashed under its version-1 paths and without its kind, so its ids stay as they were; the
# other branches are hashed whole, kind included (issue 21: the paper's arm and planar arms of any n).
LATER_UNIONS: dict[str, str] = {"robot": "paper"}

# Branches added after schema version 1 beside a version-1 section that keeps its form and has no kind (issue 21:
# ``uncertainty.bounds`` given as values, or computed), or to a version-1 union (issue 22: the pose task, the 3-D
# trajectories): hashed whole, kind included, as no run stored before had them.
_ADDED_BRANCHES = ("uncertainty.bounds[computed]", "task[pose]", "trajectory[circle3d]", "trajectory[figure8]")


def keyed_dump(config: RunConfig) -> dict[str, Any]:
    """``config.model_dump(mode="json")`` with the kind of each later union's version-1 branch and a section's fields
    added later at their defaults then left out, as a cache key reads it: the key of a paper-arm run stays what it
    was before the robot became a union or the trajectories gained a pose task's angle."""
    d = config.model_dump(mode="json")
    for path, default in _ADDED_FIELDS.items():  # a field added later to a branch, at its default then: left out
        head, _, name = path.rpartition(".")
        section, bracket, kind = head.partition("[")
        sub = d.get(section)
        if (bracket and "." not in head and name != "kind" and isinstance(sub, dict)
                and sub.get("kind") == kind.rstrip("]") and sub.get(name, not default) == default):
            del sub[name]
    for section, kind in LATER_UNIONS.items():
        if d[section].get("kind") == kind:
            d[section] = {k: v for k, v in d[section].items() if k != "kind"}
    return d


def added_fields() -> dict[str, Any]:
    """Every field added after schema version 1 with its default then: the sections' and the controllers'."""
    return {**_ADDED_FIELDS, **controller_added_fields()}


def v1_path(path: str) -> str:
    """The version-1 path of a field path of today's RunConfig (itself unless renamed; ``robot[paper].X`` is
    ``robot.X``, the version-1 branch of a later union)."""
    head, dot, rest = path.partition(".")
    for section, kind in LATER_UNIONS.items():
        if head == f"{section}[{kind}]":
            path = section + dot + rest
    return _RENAMED_FIELDS.get(path, path)


def hashed_whole(path: str) -> bool:
    """Whether the field at ``path`` is always hashed: a version-1 field, or one of a branch added to a later union
    (no run stored before had it); the version-1 branch's kind is never hashed."""
    return v1_path(path) in _V1_FIELDS or _new_branch(path) or v1_path(path) in {f"{s}.kind" for s in LATER_UNIONS}


def _new_branch(path: str) -> bool:
    """Whether ``path`` lies in a branch added to a later union (``robot[planar].links``): hashed whole, as a
    version-1 field is, since no run stored before had it."""
    head = path.split(".", 1)[0]
    return (head.endswith("]") and head.split("[", 1)[0] in LATER_UNIONS) or any(
        path == b or path.startswith(b + ".") for b in _ADDED_BRANCHES)


def _identity_tree(model: BaseModel, dump: dict[str, Any], prefix: str) -> dict[str, Any]:
    """The dumped fields that make up the id: every v1 field, later fields only off their default."""
    out = {}
    added = added_fields()
    v1_branch = LATER_UNIONS.get(prefix[:-1]) == getattr(model, "kind", None)
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        path = prefix + name
        key = v1_path(path).rpartition(".")[2]  # a renamed field is hashed under its version-1 name
        if name == "kind" and v1_branch:
            continue
        if name != "kind" and v1_path(path) not in _V1_FIELDS and not _new_branch(path):
            if path in added:
                at_default = dump[name] == added[path]
            else:  # not registered yet (a test says so): compare with today's default
                default = info.get_default(call_default_factory=True)
                at_default = type(value) is type(default) and value == default
            if at_default:
                continue
        if isinstance(value, BaseModel):
            kind = getattr(value, "kind", None) if "kind" in type(value).model_fields else None
            sub = f"{path}[{kind}]." if kind is not None and LATER_UNIONS.get(path) != kind else f"{path}."
            tree = _identity_tree(value, dump[name], sub)
            if not tree and path in added:
                # an added section (the differentiator of a kind added later) whose fields, also those added to it
                # later at their registered defaults (its discretization), are all at their defaults: the default
                continue
            out[key] = tree
        else:
            out[key] = dump[name]
    return out


def canonical_json(config: RunConfig) -> str:
    """Canonical JSON of a resolved configuration: the identity of a run.

    Defaults are filled (``model_dump(mode="json")``), keys sorted, no whitespace, floats written
    with ``repr`` (shortest exact round trip), and ``schema_version`` is part of the dump. Fields that
    are not in the version-1 field list (added later) appear only when they differ from their
    default when it was added (``_ADDED_FIELDS``), so an added defaulted field does not change old
    ids, while a changed default (of any field) does. A renamed field is written under its
    version-1 name (``_RENAMED_FIELDS``).
    """
    tree = _identity_tree(config, config.model_dump(mode="json"), "")
    return json.dumps(tree, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=True)


def run_id(config: RunConfig | dict[str, Any]) -> str:
    """16 hex digits of sha256(ID_SCHEME + canonical JSON)."""
    cfg = config if isinstance(config, RunConfig) else RunConfig.model_validate(config)
    return hashlib.sha256(f"{ID_SCHEME}\n{canonical_json(cfg)}".encode()).hexdigest()[:16]
