"""The recorded series, declared once: name, components, units, what each is, and how wide it is.

Everything that names a series derives from ``SERIES``: the schema's ``recording.series`` names, the layout of
the loop's recording buffer and of ``SimulationResult`` (``layout``, ``row_width``), the DataFrame columns, the
store's datasets and their HDF5 attributes, and the report's labels. The loop writes one row of floats per
sample, the series' components side by side in this order (``sim.loop``, step 4).

A row holds one component per joint for the per-joint series (q, qd, v, v_cmd, and the task vectors e, e_hat, s
of the extended task, m + r = n components) and every declared column of the others; a run's
result keeps, of a series with ``kept``, the first components that the controller uses: ``seen_task`` (the task
dimension of the e it sees, ``Needs.nt``) or ``shown_s`` (the components of the s it shows, ``Needs.ns``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Series:
    """A recorded time series: its name, the DataFrame columns of its components, their units, what it is.

    ``columns`` and ``units`` list every component; an (N, k) array has the first k (the task
    dimension depends on the controller). ``units_by_controller`` gives other units where a controller
    kind records another quantity under the same name (the baseline's filtered error r in ``s``).
    ``per_joint`` series have one component per joint, ``kept`` names the run's dimension that says how many
    components its result keeps (module docstring); ``scalar`` series are 1-D arrays.
    """

    name: str
    columns: tuple[str, ...]
    units: tuple[str, ...]
    description: str
    units_by_controller: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    per_joint: bool = False
    kept: str | None = None
    scalar: bool = False

    def layout(self, width: int, controller: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(columns, units) of an array with ``width`` components (1 for a 1-D array) recorded by ``controller``:
        the declared ones, and for a per-joint series of an arm with more joints q4, q5, ... in the unit of the last
        declared one (e4, e5, ...: more components of e^a)."""
        units = self.units_by_controller.get(controller, self.units)
        if width <= len(self.columns):
            return self.columns[:width], units[:width]
        if not self.per_joint:
            raise ValueError(f"series {self.name!r} has at most {len(self.columns)} components, got {width}")
        stem = self.columns[0][:-1]
        return tuple(f"{stem}{i + 1}" for i in range(width)), units + (units[-1],) * (width - len(units))

    def in_row(self, n: int) -> int:
        """The components of the series in a recorded row of an arm with n joints."""
        return n if self.per_joint else len(self.columns)


_N = 3  # the paper's arm: the joint columns of a 3R arm

SERIES = (
    Series("t", ("t",), ("s",), "time of the sample; the index of to_frame()", scalar=True),
    Series("q", ("q1", "q2", "q3"), ("rad",) * _N, "true joint positions q", per_joint=True),
    Series("qd", ("qd1", "qd2", "qd3"), ("rad/s",) * _N, "true joint velocities qd", per_joint=True),
    Series("v", ("v1", "v2", "v3"), ("N m",) * _N,
           "control torque v applied from t on (zero-order hold), after the hardware's delay and saturation",
           per_joint=True),
    Series("e", ("e1", "e2", "e3"), ("m", "m", "1/rad"),
           "true task error (e^e_1, e^e_2, e^a), e^a = N dA/dq with the chosen N (1/rad for the unit-vector N); "
           "n - 2 components of e^a on an arm of n joints", per_joint=True),
    Series("e_hat", ("e_hat1", "e_hat2", "e_hat3"), ("m", "m", "1/rad"),
           "the task error the controller used (measured, or the differentiator's z_0); "
           "for the baseline (4.5) the e^e it computes from q", per_joint=True, kept="seen_task"),
    Series("s", ("s1", "s2", "s3"), ("m/s", "m/s", "1/(rad s)"),
           "the sliding variable s of (3.10); for the baseline (4.5) its filtered error r = qd_r - qd [rad/s]; "
           "for the task-space baselines the e^e-dot they used (exact, or the differentiator's z_1)",
           units_by_controller={"zergeroglu": ("rad/s",) * _N}, per_joint=True, kept="shown_s"),
    Series("A", ("A",), ("1",), "the objective A(q) of (2.9)", scalar=True),
    Series("v_peak", ("v_peak",), ("N m",), "max ||v|| at the control rate since the previous sample", scalar=True),
    Series("cum", ("cum_v", "cum_v2", "cum_tv"), ("N m s", "N^2 m^2 s", "N m"),
           "running int_0^t ||v|| dt, int_0^t ||v||^2 dt and total variation sum ||v_k - v_(k-1)|| of v, "
           "at the control rate"),
    Series("v_cmd", ("v_cmd1", "v_cmd2", "v_cmd3"), ("N m",) * _N,
           "torque the controller commanded from the sample at t; equals v without hardware effects (issue 12)",
           per_joint=True),
)

SERIES_NAMES = tuple(s.name for s in SERIES)


def layout(n: int, dims: Mapping[str, int]) -> dict[str, int | slice]:
    """Where each series' result sits in a recorded row of an arm with n joints: a column for a scalar series, else
    a slice of its columns (of the first ``dims[kept]`` for a series with ``kept``)."""
    out: dict[str, int | slice] = {}
    start = 0
    for s in SERIES:
        k = dims[s.kept] if s.kept else s.in_row(n)
        out[s.name] = start if s.scalar else slice(start, start + k)
        start += s.in_row(n)
    return out


def row_width(n: int) -> int:
    """The number of floats in one recorded row of an arm with n joints."""
    return sum(s.in_row(n) for s in SERIES)
