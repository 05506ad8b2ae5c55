"""The paper's five controllers in its Section 4 setting: (label, equations, controller config)."""

CONTROLLERS = [
    ("tsm", "(3.12)-(3.13)", {"kind": "tsm"}),
    ("tsm_bl", "(3.13),(3.23)", {"kind": "tsm", "switching": "boundary_layer"}),
    ("tsm_no_obj", "(3.25)-(3.26)", {"kind": "tsm", "objective": False}),
    ("tsm_bl_diff", "(3.29)-(3.30)", {"kind": "tsm", "switching": "boundary_layer", "velocities": "differentiator"}),
    ("zergeroglu", "(4.5)", {"kind": "zergeroglu"}),
]


def whole_run(t_final: float) -> dict:
    """The ``metrics:`` section of a run shorter than the paper's windows: both windows over the whole run
    (a window outside [0, t_final] is a validation error); empty for the paper's 9 s."""
    if t_final >= 9.0:
        return {}
    return {"evaluation": {"torque_window": [0.0, t_final], "error_window": [0.0, t_final]}}
