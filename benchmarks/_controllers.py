"""The paper's five controllers in its Section 4 setting: (label, equations, controller config)."""

CONTROLLERS = [
    ("tsm", "(3.12)-(3.13)", {"kind": "tsm"}),
    ("tsm_bl", "(3.13),(3.23)", {"kind": "tsm", "switching": "boundary_layer"}),
    ("tsm_no_obj", "(3.25)-(3.26)", {"kind": "tsm", "objective": False}),
    ("tsm_bl_diff", "(3.29)-(3.30)", {"kind": "tsm", "switching": "boundary_layer", "velocities": "differentiator"}),
    ("zergeroglu", "(4.5)", {"kind": "zergeroglu"}),
]
