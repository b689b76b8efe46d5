"""Type stubs of the compiled module `neuroctl._neuroctl` (PyO3)."""

from typing import Any, Dict, Iterable, List, Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Overrides = Union[Mapping[str, Any], str, Iterable[str], None]
FloatArray = npt.NDArray[np.float64]

class RigFault(RuntimeError):
    """A simulated rig detected a fault; `str(e)` is the CLI's fault message."""

    reason: str
    t_s: float
    sample: int

def scenarios() -> List[str]:
    """The names of the built-in scenarios."""

def systems() -> Dict[str, Dict[str, Any]]:
    """System name → {title, paper, controllers: {name: summary}, experiments}."""

def controllers(system: Optional[str] = None) -> Dict[str, str]:
    """Controller name → one-line summary, of one system (`maglev`, `xy-table`) or of all."""

def show(scenario: str, set: Overrides = None) -> str:
    """The resolved scenario as TOML, as `neuroctl show` prints it."""

def describe(scenario: str, set: Overrides = None) -> Dict[str, Any]:
    """`[meta]`, `[sim]` and the controllers of a scenario."""

def run(scenario: str, controller: Optional[str], seed: Optional[int], set: Overrides) -> Dict[str, Any]:
    """The raw run (use `neuroctl.run`, which wraps it in a `RunResult`)."""

def sweep(
    scenario: str,
    controller: Optional[str],
    vary: List[str],
    samples: int,
    grid: bool,
    set: Overrides,
    seed: int,
    jobs: Optional[int],
) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """The raw sweep (use `neuroctl.sweep`, which wraps it in a `SweepResult`)."""

def identify(
    system: str,
    data: str,
    columns: str,
    out: Optional[str],
    base: Optional[str],
    set: Overrides,
    model: str,
    fit: Optional[List[str]],
    criterion: str,
    validate_fraction: float,
    dt_s: Optional[float],
    window: Optional[str],
    detrend: Optional[str],
    units: Optional[str],
    drive: Optional[str],
    axis: str,
) -> Dict[str, Any]:
    """The raw identification (use `neuroctl.identify`, which wraps it in an `Identification`)."""

def design(scenario: str, set: Overrides = None, report: bool = False) -> Any:
    """`neuroctl design --json` as Python objects, or with `report=True` the text `neuroctl design` prints."""

def gap_mm_from_volts(v: float) -> float:
    """Gap (mm) from the sensor voltage: paper B's calibration polynomial, eq. (42)."""

def volts_from_gap_mm(gap_mm: float) -> float:
    """Sensor voltage (V) for a gap (mm): eq. (42) inverted."""

class SelfTuningPid:
    """Paper B's RBF-NN self-tuning incremental PID (any SISO plant).

    Keywords (defaults `SelfTuningPidParams::paper_b()`; `.params` returns
    them all): dt_s, kp, ki, kd, tuning (bool), eta_p, eta_i, eta_d,
    learning_rate, momentum, min_width, centres (3 × 2), widths (3),
    weights (3), identifier_input ("command": X1 = U(k-1), the default |
    "pid-output": the filtered PID output, eq. 16 as printed),
    measurement_filter_hz (None: no filter), output_filter_hz, prewarp,
    action ("direct" | "reverse"), bias, bias_per_reference (None: fixed
    bias), output_min, output_max; the robust modifications of the gain law
    (docs/robust-adaptation.md; all off by default, the paper's law):
    sigma_per_s (σ-modification towards the designed gains, 1/s), e_sigma
    (e-modification, 1/(s·unit of e)), dead_zone (on e, measurement units),
    saturation_rule ("ignore" | "freeze" | "conditional"), normalization
    (γ_n: the step over 1 + γ_n J²‖x‖²), gain_bound ("clamp" | "project" |
    "off"), gain_max_ratio (the upper end over the designed gain; 0: none),
    projection_band (fraction of the designed gain).
    """

    def __init__(
        self,
        *,
        dt_s: float = ...,
        kp: float = ...,
        ki: float = ...,
        kd: float = ...,
        tuning: bool = ...,
        eta_p: Optional[float] = ...,
        eta_i: Optional[float] = ...,
        eta_d: Optional[float] = ...,
        learning_rate: float = ...,
        momentum: float = ...,
        min_width: float = ...,
        centres: Sequence[Sequence[float]] = ...,
        widths: Sequence[float] = ...,
        weights: Sequence[float] = ...,
        identifier_input: Literal["command", "pid-output"] = ...,
        measurement_filter_hz: Optional[float] = ...,
        output_filter_hz: Optional[float] = ...,
        prewarp: bool = ...,
        action: Literal["direct", "reverse"] = ...,
        bias: float = ...,
        bias_per_reference: Optional[float] = ...,
        output_min: float = ...,
        output_max: float = ...,
        sigma_per_s: float = ...,
        e_sigma: float = ...,
        dead_zone: float = ...,
        saturation_rule: Literal["ignore", "freeze", "conditional"] = ...,
        normalization: float = ...,
        gain_bound: Literal["clamp", "project", "off"] = ...,
        gain_max_ratio: float = ...,
        projection_band: float = ...,
    ) -> None: ...
    @staticmethod
    def from_scenario(
        scenario: str, controller: str = "rbf-pid", set: Overrides = None, **overrides: Any
    ) -> "SelfTuningPid":
        """The controller a maglev scenario builds (`rbf-pid` or `pid`), with
        the keywords of `__init__` as overrides."""
    def update(self, reference: float, measurement: float) -> Tuple[float, Dict[str, float]]:
        """One sample: (command, diagnostics: measurement, measurement_filtered,
        error, u, u_filtered, p, i, d, kp, ki, kd, jacobian, identifier_error, rejected)."""
    def reset(self) -> None: ...
    @property
    def params(self) -> Dict[str, Any]:
        """Every keyword of `__init__` and its value: `SelfTuningPid(**params)` rebuilds it."""
    @property
    def gains(self) -> Tuple[float, float, float]: ...

class RrnnSmc:
    """Paper A's per-axis controller: `rrnn-smc`, `rnn` or `smc-pid` (10 hidden neurons).

    Keywords (defaults `AxisControllerParams::paper_a_x()` / `paper_a_y()`;
    `.params` returns them all): dt_s, lambda_per_s, ks, alpha (5),
    per_sample_rates, e_scale_rad, edot_scale_rad_s, u_max_a, delta_min,
    r_max, velocity_filter_hz, model_feedforward, a_n, b_n; the robust
    modifications of the adaptation (docs/robust-adaptation.md; all off by
    default, the paper's laws): sigma_per_s (σ-modification towards the
    initial network, 1/s), e_sigma (e-modification, 1/rad: a leak of
    e_sigma·|S|), dead_zone_rad_s (on S), saturation_rule ("ignore" |
    "freeze" | "conditional"), phi_bound, h_bound, r_bound, delta_bound
    ("clamp" | "project" | "off": how |Φ_k| ≤ u_max_a, |Ĥ| ≤ u_max_a,
    |r_k| ≤ r_max, δ ≥ delta_min are kept), projection_band.
    """

    def __init__(
        self,
        axis: Literal["x", "y"] = "x",
        law: Literal["rrnn-smc", "rnn", "smc-pid"] = "rrnn-smc",
        *,
        dt_s: float = ...,
        lambda_per_s: float = ...,
        ks: float = ...,
        alpha: Sequence[float] = ...,
        per_sample_rates: bool = ...,
        e_scale_rad: float = ...,
        edot_scale_rad_s: float = ...,
        u_max_a: float = ...,
        delta_min: float = ...,
        r_max: float = ...,
        velocity_filter_hz: float = ...,
        model_feedforward: bool = ...,
        a_n: float = ...,
        b_n: float = ...,
        sigma_per_s: float = ...,
        e_sigma: float = ...,
        dead_zone_rad_s: float = ...,
        saturation_rule: Literal["ignore", "freeze", "conditional"] = ...,
        phi_bound: Literal["clamp", "project", "off"] = ...,
        h_bound: Literal["clamp", "project", "off"] = ...,
        r_bound: Literal["clamp", "project", "off"] = ...,
        delta_bound: Literal["clamp", "project", "off"] = ...,
        projection_band: float = ...,
    ) -> None: ...
    @staticmethod
    def from_scenario(
        scenario: str, axis: str = "x", controller: Optional[str] = None, set: Overrides = None, **overrides: Any
    ) -> "RrnnSmc":
        """The controller an X-Y scenario builds for `axis`, with the keywords
        of `__init__` as overrides, preloaded with the steady drive current
        the scenario's rig starts with (the clean start of `neuroctl run`)."""
    def update(
        self, reference: Union[float, Sequence[float]], measurement: Union[float, Sequence[float]]
    ) -> Tuple[float, Dict[str, float]]:
        """reference: angle (rad) or (angle, rate, accel); measurement: encoder
        angle (rad) or (angle, rate). Returns (U (A), diagnostics: u, s, e,
        edot, w_rnn, h_hat, phi_norm, rejected)."""
    def preload_command(self, u_a: float) -> None:
        """Preloads the integral so that the first command on the trajectory
        (e = ė = 0) is `u_a` (A); `reset()` keeps it. ValueError if `u_a` is
        not finite or beyond ±u_max_a, or if ks·lambda_per_s² = 0."""
    def reset(self) -> None:
        """Back to the initial state, the preload (from `from_scenario` or
        `preload_command`) re-applied."""
    def lyapunov(self) -> float: ...
    @property
    def initial_command_a(self) -> Optional[float]:
        """The preloaded steady command (A), or None."""
    @property
    def law(self) -> str: ...
    @property
    def params(self) -> Dict[str, Any]:
        """Every keyword of `__init__` but `axis` and `law`: `RrnnSmc(law=c.law, **c.params)` rebuilds it."""

class MaglevPlant:
    """Paper B's maglev ball: state [Y (m), Ẏ (m/s), I (A)], input I_cmd (A).

    Keywords (defaults `MaglevParams::default()`): mass_kg, force_constant,
    gravity_m_s2, coil_resistance_ohm, coil_inductance_h, amp_gain_v_per_a,
    rail_v, floor_m, y_min_m, force_model ("inverse-square" or
    {l_inf_h, l0_h, a_m}), state.
    """

    state: FloatArray
    t_s: float
    def __init__(self, **params: Any) -> None: ...
    @staticmethod
    def from_scenario(scenario: str, set: Overrides = None) -> "MaglevPlant": ...
    def derivative(self, t: float, x: Sequence[float], u: float) -> FloatArray: ...
    def step(self, u: float, dt_s: float, n_sub: int = 4) -> FloatArray: ...
    def force(self, gap_m: float, current_a: float) -> float: ...
    def equilibrium_current(self, gap_mm: float) -> float: ...
    def linearize(self, gap_mm: float = 4.0) -> Tuple[FloatArray, FloatArray, FloatArray, FloatArray]: ...
    @property
    def gap_mm(self) -> float: ...
    @property
    def states(self) -> List[Tuple[str, str]]: ...
    @property
    def params(self) -> Dict[str, Any]: ...

class XyTable:
    """Paper A's X-Y table: state [θx, θ̇x, i_q,x, θy, θ̇y, i_q,y, θl,x, θ̇l,x,
    θl,y, θ̇l,y] (rad, rad/s, A; the last four are the table sides of a
    two-mass axis, unused by a rigid one).

    `x=` / `y=`: dicts of kt_nm_per_a, inertia_kg_m2, damping_nm_s_per_rad,
    lead_m, travel_m, torque_lag_s, friction ({coulomb_nm, static_nm,
    stribeck_rad_s, viscous_nm_s_per_rad, smooth_sign_rad_s}), compliance
    (None: rigid, the default; or {resonance_hz, table_inertia_frac,
    damping_ratio}: the two-mass axis); `coupling=`: {kappa_a, kappa_v,
    ripple_nm}.
    """

    state: FloatArray
    t_s: float
    def __init__(
        self,
        x: Optional[Mapping[str, Any]] = None,
        y: Optional[Mapping[str, Any]] = None,
        coupling: Optional[Mapping[str, float]] = None,
        state: Optional[Sequence[float]] = None,
    ) -> None: ...
    @staticmethod
    def from_scenario(scenario: str, set: Overrides = None) -> "XyTable": ...
    def derivative(
        self, t: float, x: Sequence[float], u: Sequence[float], load_nm: Tuple[float, float] = (0.0, 0.0)
    ) -> FloatArray: ...
    def step(
        self, u: Sequence[float], dt_s: float, n_sub: int = 4, load_nm: Tuple[float, float] = (0.0, 0.0)
    ) -> FloatArray: ...
    @property
    def position_m(self) -> Tuple[float, float]:
        """The table positions (m): the table-side angles over rad_per_m."""
    @property
    def rad_per_m(self) -> Tuple[float, float]: ...
    @property
    def states(self) -> List[Tuple[str, str]]: ...
    @property
    def params(self) -> Dict[str, Any]: ...

class MaglevRig:
    """Paper B's simulated rig of a scenario: plant, seeded sensor noise, ADC,
    DAC, the computation delay, faults. The CLI's sample k is
    `t = rig.t_s; y = rig.measure(); u = controller(rig.reference(t), y); rig.actuate(u)`."""

    def __init__(self, scenario: str, seed: Optional[int] = None, set: Overrides = None) -> None: ...
    def measure(self) -> float:
        """The ADC voltage at t_k (V); raises RigFault."""
    def actuate(self, u_v: float) -> Tuple[float, float]:
        """Writes the DAC at t_k, integrates to t_k + T (the previous command
        acting until t_k + sim.computation_delay_s); returns (dac_v, i_cmd_a)."""
    def take_fault(self) -> Optional[str]: ...
    def reference(self, t_s: float) -> float:
        """The scenario's reference r(t) (mm)."""
    @property
    def t_s(self) -> float: ...
    @property
    def sample(self) -> int: ...
    @property
    def samples(self) -> int: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def state(self) -> FloatArray: ...
    @property
    def gap_mm(self) -> float: ...

class XyRig:
    """Paper A's simulated rig of a scenario: table, encoders, DACs and drives,
    the computation delay, faults; at t = 0 the table is on the contour with
    the steady drive currents (`state[2]`, `state[5]`)."""

    def __init__(self, scenario: str, seed: Optional[int] = None, set: Overrides = None) -> None: ...
    def measure(self) -> Tuple[float, float]:
        """Both encoder angles at t_k (rad); raises RigFault."""
    def actuate(self, command_a: Sequence[float]) -> Tuple[float, float]:
        """Writes (U_x, U_y) (A) at t_k through the DACs and drives, integrates
        to t_k + T (the previous currents acting until t_k +
        sim.computation_delay_s); returns them after the limits."""
    def take_fault(self) -> Optional[str]: ...
    def reference(self, t_s: float) -> Tuple[Tuple[float, float], Tuple[float, float], Tuple[float, float]]:
        """The contour at t: ((x, y) m, (ẋ, ẏ) m/s, (ẍ, ÿ) m/s²)."""
    @property
    def rad_per_m(self) -> Tuple[float, float]: ...
    @property
    def table_angle_rad(self) -> Tuple[float, float]:
        """The table-side angles at t_k (rad): θ, or θ_l of a two-mass axis."""
    @property
    def t_s(self) -> float: ...
    @property
    def sample(self) -> int: ...
    @property
    def samples(self) -> int: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def state(self) -> FloatArray: ...
