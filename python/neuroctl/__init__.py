"""neuroctl: neural-network adaptive motion control, from Python.

The papers' plants, controllers and experiments on the same Rust core as the
``neuroctl`` command line: the same scenarios, the same results to the last
bit, and the same one-line error messages.

- Paper A: P.-C. Hsieh and F.-J. Lin, "Robust recurrent-neural-network
  sliding-mode control of the X-Y table of a CNC machine tool" (X-Y table,
  ``rrnn-smc``, ``rnn``, ``smc-pid``).
- Paper B: S.-C. Chen and C.-Y. Kuo, "RBF Neural Network Based Nonlinear Gain
  Controller to Improve Magnetic Levitation System Performance" (maglev ball,
  ``rbf-pid``, ``pid``, ``constant``).

Experiments::

    import neuroctl
    r = neuroctl.run("maglev-sine-1hz", "rbf-pid", set={"plant.mass_kg": 0.8})
    r.status, r.metrics["ss_max_sq_err_mm2"], r.t, r.trace["gap_mm"]
    s = neuroctl.sweep("maglev-sine-1hz", "pid", vary=["plant.mass_kg=scale:0.8:1.2"], samples=20)

From a recording to a model (``neuroctl identify``)::

    m = neuroctl.identify("maglev", "rec/trace.csv", columns="t=t_s,u=dac_v,y=gap_measured_mm",
                          window=(1, 8), out="id")
    m.estimates["force_constant"], m.intervals["force_constant"], m.fit_percent
    neuroctl.design(m.scenario_path); neuroctl.run(m.scenario_path, "rbf-pid")

Steppable objects (close the loop in Python): ``SelfTuningPid``, ``RrnnSmc``,
``MaglevPlant``, ``XyTable``, ``MaglevRig``, ``XyRig``; the sensor polynomial
``gap_mm_from_volts``.

Conventions (python-control's): time first, ``(t, x, u)`` argument order,
states in SI units, result objects with named signals keyed by the CSV column
names (``name_unit``, e.g. ``t_s``, ``gap_mm``).

Errors: bad input raises ``ValueError`` with the CLI's message (file, line,
key, value, rule); a wrong Python type raises ``TypeError``; a rig fault
raises ``RigFault``.
"""

from __future__ import annotations

import operator
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _neuroctl
from ._neuroctl import (
    MaglevPlant,
    MaglevRig,
    RigFault,
    RrnnSmc,
    SelfTuningPid,
    XyRig,
    XyTable,
    __version__,
    controllers,
    describe,
    design,
    gap_mm_from_volts,
    scenarios,
    show,
    systems,
    volts_from_gap_mm,
)

__all__ = [
    "MaglevPlant",
    "MaglevRig",
    "Identification",
    "RigFault",
    "RrnnSmc",
    "RunResult",
    "Result",
    "SelfTuningPid",
    "SweepResult",
    "Trace",
    "XyRig",
    "XyTable",
    "__version__",
    "controllers",
    "describe",
    "design",
    "gap_mm_from_volts",
    "identify",
    "run",
    "scenarios",
    "show",
    "sweep",
    "systems",
    "volts_from_gap_mm",
]

#: A ``set=`` argument: ``{"plant.mass_kg": 0.8}``, ``"plant.mass_kg=0.8"``
#: or a list of such strings (the CLI's ``--set KEY=VALUE``).
Overrides = Union[Mapping[str, Any], str, Iterable[str], None]

_U64_MAX = 2**64 - 1


def _integer(name: str, value: Any, lo: int, hi: int) -> int:
    """An int argument in [lo, hi]; ValueError (TypeError) otherwise."""
    if isinstance(value, bool):
        raise TypeError(f"`{name}` must be an int, got bool")
    try:
        v = operator.index(value)
    except TypeError:
        raise TypeError(f"`{name}` must be an int, got {type(value).__name__}") from None
    if not lo <= v <= hi:
        raise ValueError(f"`{name}` = {v} must be in [{lo}, {hi}]")
    return v


class Trace(dict):
    """A run's trace: ``{header: numpy array}``, keyed by the CSV headers
    (``t_s``, ``gap_mm``). A missing key raises a ``KeyError`` that lists the
    columns and, for a signal name (``gap``), names its header (``gap_mm``)."""

    __slots__ = ("_columns",)

    def __init__(self, data: Dict[str, np.ndarray], columns: List[Tuple[str, str, str]]) -> None:
        super().__init__(data)
        self._columns = columns

    def __missing__(self, key: Any) -> np.ndarray:
        headers = [h for h, _, _ in self._columns]
        named = [h for h, n, _ in self._columns if n == key]
        hint = f" (the signal {key!r} is the column {named[0]!r})" if named else ""
        raise KeyError(f"no column {key!r}{hint}; columns: {', '.join(headers)}")


class RunResult:
    """One run: the ``result.json`` content plus the trace.

    Attributes:
        scenario, controller, seed, status ("ok" or "fault"), fault (the
        fault message or None), metrics (the paper's metrics as a dict;
        None where the CLI writes null), trace (``{column: numpy array}``,
        keyed by the CSV headers, e.g. ``t_s``, ``gap_mm``), columns
        (``[(header, name, unit)]``).
    """

    __slots__ = ("scenario", "controller", "seed", "status", "fault", "metrics", "trace", "columns")

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.scenario: str = raw["scenario"]
        self.controller: str = raw["controller"]
        self.seed: int = raw["seed"]
        self.status: str = raw["status"]
        self.fault: Optional[str] = raw["fault"]
        self.metrics: Dict[str, Any] = raw["metrics"]
        self.columns: List[Tuple[str, str, str]] = [tuple(c) for c in raw["columns"]]
        self.trace: Trace = Trace(raw["trace"], self.columns)

    @property
    def t(self) -> np.ndarray:
        """The time array (s): the first column."""
        return self.trace[self.columns[0][0]]

    @property
    def ok(self) -> bool:
        """True when the run ended without a fault."""
        return self.status == "ok"

    @property
    def units(self) -> Dict[str, str]:
        """Column header → unit ("" for dimensionless)."""
        return {h: u for h, _, u in self.columns}

    def __getitem__(self, name: str) -> np.ndarray:
        """A signal by its header (``gap_mm``) or its name (``gap``)."""
        if name in self.trace:
            return self.trace[name]
        for header, n, _ in self.columns:
            if n == name:
                return self.trace[header]
        raise KeyError(f"no signal {name!r}; columns: {', '.join(h for h, _, _ in self.columns)}")

    def to_dict(self) -> Dict[str, Any]:
        """The ``result.json`` object (scenario, controller, seed, status, fault, metrics)."""
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "seed": self.seed,
            "status": self.status,
            "fault": self.fault,
            "metrics": self.metrics,
        }

    def to_pandas(self):  # -> pandas.DataFrame
        """The trace as a ``pandas.DataFrame`` (pandas is imported here, lazily)."""
        import pandas as pd

        return pd.DataFrame({h: self.trace[h] for h, _, _ in self.columns})

    def __repr__(self) -> str:
        n = len(self.t)
        return (
            f"RunResult({self.scenario!r}, controller={self.controller!r}, seed={self.seed}, "
            f"status={self.status!r}, samples={n}, metrics={list(self.metrics)})"
        )


#: python-control style alias.
Result = RunResult


def run(
    scenario: str,
    controller: Optional[str] = None,
    seed: Optional[int] = None,
    set: Overrides = None,
) -> RunResult:
    """Runs one experiment, as ``neuroctl run`` does, and returns its result.

    Args:
        scenario: a built-in scenario name (``neuroctl.scenarios()``) or a TOML file.
        controller: a controller of the scenario's system (default: the
            scenario's ``meta.controller``).
        seed: the run's noise seed (default: the scenario's ``sim.seed``,
            as the CLI without ``--seed``).
        set: overrides, as ``--set KEY=VALUE``: ``{"plant.mass_kg": 0.8}``.

    The GIL is released while the simulation runs.

    Raises:
        ValueError: an unknown scenario or controller, a bad override, or a
            value that breaks a rule (the CLI's message, naming the key).
    """
    if seed is not None:
        seed = _integer("seed", seed, 0, _U64_MAX)
    return RunResult(_neuroctl.run(scenario, controller, seed, set))


class SweepResult:
    """A sweep: the ``sweep.json`` content as Python objects.

    Attributes:
        scenario, controller, seed, spec (varied keys, distributions, fixed
        overrides, sizes), samples (one dict per sample: index, params,
        status, reason, metrics), summary (per-metric count, min, median,
        p95, max; fault and failed fractions), table (the ``sweep.csv``
        columns: index, varied keys, status, failure (what the sample lost,
        e.g. ``limit-cycle@3mm``; empty when nothing), flattened metrics;
        NumPy arrays).
    """

    __slots__ = ("scenario", "controller", "seed", "spec", "samples", "summary", "table", "_doc")

    def __init__(self, doc: Dict[str, Any], table: Dict[str, Any]) -> None:
        self._doc = doc
        self.scenario: str = doc["scenario"]
        self.controller: str = doc["controller"]
        self.seed: int = doc["seed"]
        self.spec: Dict[str, Any] = doc["spec"]
        self.samples: List[Dict[str, Any]] = doc["samples"]
        self.summary: Dict[str, Any] = doc["summary"]
        self.table: Dict[str, np.ndarray] = {
            k: (np.asarray(v, dtype=object) if k in ("status", "failure") else np.asarray(v))
            for k, v in table.items()
        }

    def to_dict(self) -> Dict[str, Any]:
        """The ``sweep.json`` document."""
        return self._doc

    def to_pandas(self):  # -> pandas.DataFrame
        """The ``sweep.csv`` table as a ``pandas.DataFrame`` (lazy pandas import)."""
        import pandas as pd

        return pd.DataFrame(self.table)

    def __len__(self) -> int:
        return len(self.samples)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"SweepResult({self.scenario!r}, controller={self.controller!r}, samples={s['samples']}, "
            f"fault_fraction={s['fault_fraction']}, failed_fraction={s['failed_fraction']})"
        )


def sweep(
    scenario: str,
    controller: Optional[str] = None,
    vary: Union[Sequence[str], Mapping[str, str]] = (),
    samples: int = 100,
    grid: bool = False,
    set: Overrides = None,
    seed: int = 1,
    jobs: Optional[int] = None,
) -> SweepResult:
    """A Monte Carlo or grid study, as ``neuroctl sweep`` (same samples, same summary).

    Args:
        scenario: built-in name or TOML file.
        controller: default: the scenario's.
        vary: ``["KEY=DIST", ...]`` with DIST ``uniform:LO:HI``,
            ``normal:MEAN:SD``, ``scale:LO:HI`` or ``list:A,B,C``
            (``K1+K2=DIST``: one draw for several keys); or a dict
            ``{"KEY": "DIST"}``.
        samples: random samples (ignored with ``grid``).
        grid: the Cartesian grid of every ``list:`` (all must be lists).
        set: fixed overrides for every sample.
        seed: the sweep seed.
        jobs: worker threads (default: all cores); results do not depend on it.

    The GIL is released while the samples run.
    """
    if isinstance(vary, str):
        vary = [vary]
    elif isinstance(vary, Mapping):
        vary = [f"{k}={v}" for k, v in vary.items()]
    vary = list(vary)
    if not vary:
        raise ValueError("give at least one vary=[\"KEY=DIST\"], e.g. \"plant.mass_kg=scale:0.8:1.2\"")
    for v in vary:
        if not isinstance(v, str):
            raise TypeError(f"vary: expected \"KEY=DIST\" strings, got {type(v).__name__}")
    samples = _integer("samples", samples, 0, 2**63 - 1)
    seed = _integer("seed", seed, 0, _U64_MAX)
    if jobs is not None:
        jobs = _integer("jobs", jobs, 1, 4096)
    if not isinstance(grid, bool):
        raise TypeError(f"`grid` must be a bool, got {type(grid).__name__}")
    doc, table = _neuroctl.sweep(scenario, controller, vary, samples, grid, set, seed, jobs)
    return SweepResult(doc, table)


class Identification:
    """An identification: the ``identify.json`` content as Python objects.

    Attributes:
        system, base (the base scenario), model (``maglev``, ``xy-axis``,
        ``arx``, ``oe``), structure, criterion, predictor, dt_s;
        parameters (one dict per fitted parameter: name, unit, initial,
        value, std_error, ci95, identifiable, warning);
        estimates, std_errors, intervals (name → (low, high), 95 %),
        identifiable (name → bool), fitted (the names, in the order of
        the correlation matrix), correlation (NumPy array);
        warnings, notes (lists of str); outputs (per output: fit_percent,
        whiteness and cross-correlation tests, noise_std);
        fit_percent (column → NRMSE fit % on the validation data);
        scenario (identified.toml's text; None for a black-box model);
        scenario_path, json_path (the files written into ``out``, else None);
        traces (the validation data: ``t_s`` and per output ``measured``
        and ``model``, NumPy arrays in SI units).
    """

    __slots__ = (
        "system", "base", "model", "structure", "criterion", "predictor", "dt_s", "parameters",
        "estimates", "std_errors", "intervals", "identifiable", "fitted", "correlation", "warnings",
        "notes", "outputs", "fit_percent", "scenario", "scenario_path", "json_path", "traces", "_doc",
    )

    def __init__(self, raw: Dict[str, Any]) -> None:
        doc = raw["doc"]
        self._doc = doc
        self.system: str = raw["system"]
        self.base: str = raw["base"]
        self.model: str = doc["model"]
        self.structure: str = doc["structure"]
        self.criterion: str = doc["criterion"]
        self.predictor: str = doc["predictor"]
        self.dt_s: float = doc["dt_s"]
        self.parameters: List[Dict[str, Any]] = doc["parameters"]
        self.fitted: List[str] = [p["name"] for p in self.parameters]
        self.estimates: Dict[str, float] = {p["name"]: p["value"] for p in self.parameters}
        self.std_errors: Dict[str, float] = {p["name"]: p["std_error"] for p in self.parameters}
        self.intervals: Dict[str, Tuple[float, float]] = {p["name"]: tuple(p["ci95"]) for p in self.parameters}
        self.identifiable: Dict[str, bool] = {p["name"]: p["identifiable"] for p in self.parameters}
        n = len(self.parameters)
        self.correlation: np.ndarray = np.asarray(doc["correlation"], dtype=np.float64).reshape(n, n)
        self.warnings: List[str] = doc["warnings"]
        self.notes: List[str] = doc["notes"]
        self.outputs: List[Dict[str, Any]] = doc["outputs"]
        self.fit_percent: Dict[str, float] = {o["column"]: o["fit_percent"] for o in self.outputs}
        self.scenario: Optional[str] = raw["scenario"]
        self.scenario_path: Optional[str] = raw["files"].get("scenario")
        self.json_path: Optional[str] = raw["files"].get("json")
        self.traces: Dict[str, Any] = raw["traces"]

    def to_dict(self) -> Dict[str, Any]:
        """The ``identify.json`` document."""
        return self._doc

    def __repr__(self) -> str:
        est = ", ".join(f"{k}={v:.6g}" for k, v in self.estimates.items())
        fit = ", ".join(f"{k}: {v:.1f} %" for k, v in self.fit_percent.items())
        return f"Identification({self.model!r}, {est}; validation fit {fit}; warnings={len(self.warnings)})"


def _role_map(name: str, value: Any) -> Optional[str]:
    """A ``role=...`` list given as the CLI's string or as a dict."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        for k, v in value.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise TypeError(f"{name}: expected {{role: str}}, got {type(k).__name__}: {type(v).__name__}")
        return ",".join(f"{k}={v}" for k, v in value.items())
    raise TypeError(f"{name}: expected a str or a dict, got {type(value).__name__}")


def identify(
    system: str,
    data: Union[str, "os.PathLike[str]"],
    columns: Union[str, Mapping[str, str]],
    *,
    out: Union[str, "os.PathLike[str]", None] = None,
    base: Optional[str] = None,
    set: Overrides = None,
    model: str = "grey",
    fit: Union[str, Sequence[str], None] = None,
    criterion: str = "prediction",
    validate_fraction: float = 0.3,
    dt_s: Optional[float] = None,
    window: Union[str, Tuple[float, float], None] = None,
    detrend: Optional[str] = None,
    units: Union[str, Mapping[str, str], None] = None,
    drive: Optional[str] = None,
    axis: str = "x",
) -> Identification:
    """Fits a model of a rig to a recording, as ``neuroctl identify`` does
    (the same code, numbers and one-line errors; docs/identification.md).

    Args:
        system: ``maglev`` or ``xy-table``.
        data: the recording, a CSV file with a header.
        columns: ``"t=t_s,u=dac_v,y=gap_measured_mm"`` or
            ``{"t": "t_s", "u": "dac_v", "y": "gap_measured_mm"}``; roles
            t, u, y, i (a maglev's coil current), load (an axis' known
            torque); ``column:unit`` gives a unit.
        out: a directory to write ``identify.json`` and, for a grey-box
            model, ``identified.toml`` into (``scenario_path``; the CLI's
            figure is not drawn).
        base: the scenario the initial values come from and
            identified.toml builds on (default maglev-sine-1hz, xy-circle).
        set: overrides of the base scenario (as ``run``'s).
        model: ``grey`` (the system's physical model), ``arx:NA,NB,NK``
            or ``oe:NB,NF,NK``.
        fit: the parameters to fit, ``"a,b"`` or a list (default: maglev
            force_constant, plus coil_inductance_h and coil_resistance_ohm
            when voltage-driven; X-Y kt_nm_per_a, inertia_kg_m2,
            damping_nm_s_per_rad).
        criterion: ``prediction`` (default) or ``simulation``.
        validate_fraction: the last fraction of the window held out.
        dt_s: the sample time if the data have no time column.
        window: ``"START:END"`` or ``(start, end)`` in seconds.
        detrend: ``none``, ``mean`` or ``linear`` (black-box models).
        units: ``"y=mm,i=mA"`` or a dict (else from the column names).
        drive: maglev ``current-amplifier`` or ``voltage`` (default the base's).
        axis: xy-table: ``x`` or ``y``.

    The GIL is released while the fit runs.

    Raises:
        ValueError: bad data (the message names the row and the column), a
            bad option, a base scenario that does not load — the CLI's line.
        TypeError: an argument of the wrong Python type.
    """
    data = os.fspath(data)
    if out is not None:
        out = os.fspath(out)
    columns = _role_map("columns", columns)
    units = _role_map("units", units)
    if isinstance(fit, str):
        fit = [f.strip() for f in fit.split(",") if f.strip()]
    elif fit is not None:
        fit = list(fit)
        for f in fit:
            if not isinstance(f, str):
                raise TypeError(f"fit: expected parameter names (str), got {type(f).__name__}")
    if window is not None and not isinstance(window, str):
        try:
            start, end = window
        except (TypeError, ValueError):
            raise TypeError(f"window: expected \"START:END\" or (start, end), got {window!r}") from None
        for v in (start, end):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TypeError(f"window: expected numbers (s), got {type(v).__name__}")
        # An int as written (the provenance keeps the window as given), a
        # float by its shortest round-trip text.
        window = ":".join(repr(v) if isinstance(v, int) else repr(float(v)) for v in (start, end))
    if isinstance(validate_fraction, bool):
        raise TypeError("validate_fraction: expected a number, got bool")
    raw = _neuroctl.identify(system, data, columns, out, base, set, model, fit, criterion,
                             validate_fraction, dt_s, window, detrend, units, drive, axis)
    return Identification(raw)
