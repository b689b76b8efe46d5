"""neuroctl's controller FMUs under a real FMI importer (FMPy).

Run by ``crates/fmu/ci.sh`` (which builds and packages the FMUs first, and
installs the ``neuroctl`` Python package into the venv if it is missing):

    NEUROCTL_BIN=target/release/neuroctl NEUROCTL_FMU_DIR=target/fmu pytest crates/fmu/python

(a) FMPy's validator accepts every FMU; (b) FMPy stepping the rbf-pid FMU
around ``neuroctl.MaglevRig("maglev-sine-1hz")`` — the simulation's own rig:
plant, sensor chain with its seeded noise, ADC, DAC — with the scenario's
controller parameters reproduces ``neuroctl run maglev-sine-1hz --controller
rbf-pid``; (c) two rrnn-smc FMU instances (x and y) around
``neuroctl.XyRig("xy-circle")`` — the coupled table, encoders, DACs and
drives, the computation delay — each preloaded with the rig's initial drive
current, reproduce ``neuroctl run xy-circle --controller rrnn-smc``;
(d) two instances in one process do not interfere; (e) a bad parameter
makes exitInitializationMode fail with a logged message; (f) a wrong step
size is rejected; and the FMU state, reset and ``--set`` behave as FMI says.

The plant side is the Python package's rigs, not a Python copy of the
plants, so these loops follow the simulation as it changes; only the
controller is the FMU.
"""

import csv
import math
import os
import shutil
import subprocess
import tomllib
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

try:
    import neuroctl
except ImportError as e:  # pragma: no cover - ci.sh installs it
    raise ImportError(
        "the closed-loop FMU tests need the neuroctl Python package: run crates/fmu/ci.sh (which installs it "
        "into the venv) or `pip install ./python`"
    ) from e

ROOT = Path(__file__).resolve().parents[3]
BIN = Path(os.environ.get("NEUROCTL_BIN", ROOT / "target" / "release" / "neuroctl"))
FMU_DIR = Path(os.environ.get("NEUROCTL_FMU_DIR", ROOT / "target" / "fmu"))
CONTROLLERS = ["rbf-pid", "pid", "rrnn-smc"]

# (b) and (c): the FMU runs the same Rust controller code as the CLI on the
# same inputs, and the rigs are the CLI's own, so the traces agree to the
# last bit (measured: max |Δ| = 0 in every column). The bounds are far below
# what the loop resolves (the ADC's 76 µV is about 0.3 µm of gap; the
# DAC's 0.6 mV; the encoder's 1 µm; the drive DAC's 2.4 mA), and a
# difference in one bit would not stay below them: through the quantizers
# and the closed loop it grows to a count.
MAGLEV_GAP_TOLERANCE_MM = 1e-9
MAGLEV_DAC_TOLERANCE_V = 1e-9
XY_POSITION_TOLERANCE_UM = 1e-9
XY_COMMAND_TOLERANCE_A = 1e-12
XY_SLIDING_TOLERANCE_RAD_S = 1e-9


def fmu_path(name):
    p = FMU_DIR / f"{name}.fmu"
    if not p.is_file():
        pytest.fail(f"{p} is missing: run crates/fmu/ci.sh (or `neuroctl fmu {name} --out {p}`)")
    return p


class Logged:
    """FMI callbacks whose logger records (status, category, message)."""

    def __init__(self):
        self.messages = []

        def logger(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._keep = [
            fmi2CallbackLoggerTYPE(logger),
            fmi2CallbackAllocateMemoryTYPE(calloc),
            fmi2CallbackFreeMemoryTYPE(free),
        ]
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger, self.callbacks.allocateMemory, self.callbacks.freeMemory = self._keep
        # FMPy's native proxy formats the printf-style message for Python.
        addLoggerProxy(byref(self.callbacks))

    def errors(self):
        return [m for s, _, m in self.messages if s >= 3]


class Fmu:
    """One FMU extracted once; instances made with FMPy's FMU2Slave."""

    def __init__(self, name, tmp):
        self.path = fmu_path(name)
        self.dir = extract(str(self.path), unzipdir=str(tmp / name))
        self.md = read_model_description(self.path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.dt = float(self.md.defaultExperiment.stepSize)

    def instance(self, name="i", logged=None):
        s = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        logged = logged or Logged()
        s.instantiate(callbacks=logged.callbacks)
        s.logged = logged
        return s

    def set(self, s, values):
        """Sets parameters/inputs by name with the right FMI function."""
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                s.setReal([v.valueReference], [float(value)])
            elif v.type == "Boolean":
                s.setBoolean([v.valueReference], [bool(value)])
            else:
                s.setInteger([v.valueReference], [int(value)])

    def start(self, s, params=None):
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        self.set(s, params or {})
        s.exitInitializationMode()


def run_cli(*args):
    r = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    return r


def run_trace(scenario, controller, out):
    r = run_cli("run", scenario, "--controller", controller, "--out", out)
    assert r.returncode == 0, r.stderr
    with open(Path(out) / "trace.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def enum_value(f, name, item):
    """The FMI value of enumeration item `item` of variable `name`, from the
    model description (a `-` in the item read as `_`, as `--set` does)."""
    items = [i.name for i in f.vars[name].declaredType.items]
    return items.index(item.replace("-", "_")) + 1


def parameters_of(f):
    return {v.name for v in f.md.modelVariables if v.causality == "parameter"}


def stp_fmu_params(f, p):
    """The rbf-pid FMU's parameters from `neuroctl.SelfTuningPid(...).params`
    (the keywords of the controller the scenario builds), by name."""
    out = {
        "dt_s": p["dt_s"],
        "gains.kp": p["kp"],
        "gains.ki": p["ki"],
        "gains.kd": p["kd"],
        "tuning.eta_p": p["eta_p"],
        "tuning.eta_i": p["eta_i"],
        "tuning.eta_d": p["eta_d"],
        "identifier.learning_rate": p["learning_rate"],
        "identifier.momentum": p["momentum"],
        "identifier.min_width": p["min_width"],
        "identifier_input": enum_value(f, "identifier_input", p["identifier_input"]),
        # An optional value is off at 0 in the FMU, None in Python.
        "measurement_filter_hz": p["measurement_filter_hz"] or 0.0,
        "output_filter_hz": p["output_filter_hz"] or 0.0,
        "prewarp": p["prewarp"],
        "action": enum_value(f, "action", p["action"]),
        "bias": p["bias"],
        "bias_per_reference": p["bias_per_reference"] or 0.0,
        "output_min": p["output_min"],
        "output_max": p["output_max"],
        "robust.saturation": enum_value(f, "robust.saturation", p["saturation_rule"]),
        "robust.gain_bound": enum_value(f, "robust.gain_bound", p["gain_bound"]),
    }
    out.update({f"robust.{k}": p[k] for k in ("sigma_per_s", "e_sigma", "dead_zone", "normalization",
                                               "gain_max_ratio", "projection_band")})
    for j in range(3):
        for i in range(2):
            out[f"identifier.initial.centres[{j + 1},{i + 1}]"] = p["centres"][j][i]
        out[f"identifier.initial.widths[{j + 1}]"] = p["widths"][j]
        out[f"identifier.initial.weights[{j + 1}]"] = p["weights"][j]
    # Every parameter of the FMU comes from the scenario (none left at the
    # FMU's own default), and every name is one of the FMU's.
    assert set(out) == parameters_of(f), set(out) ^ parameters_of(f)
    return out


def rrnn_fmu_params(f, ctrl, initial_command_a):
    """The rrnn-smc FMU's parameters from a `neuroctl.RrnnSmc` (the scenario's
    axis controller) and the steady command the axis starts with."""
    p = ctrl.params
    out = {k: p[k] for k in ("dt_s", "lambda_per_s", "ks", "per_sample_rates", "e_scale_rad", "edot_scale_rad_s",
                             "u_max_a", "delta_min", "r_max", "velocity_filter_hz", "model_feedforward", "a_n", "b_n")}
    out["law"] = enum_value(f, "law", ctrl.law)
    out.update({f"alpha[{i + 1}]": a for i, a in enumerate(p["alpha"])})
    out["initial_command_a"] = initial_command_a
    out.update({f"robust.{k}": p[k] for k in ("sigma_per_s", "e_sigma", "dead_zone_rad_s", "projection_band")})
    out["robust.saturation"] = enum_value(f, "robust.saturation", p["saturation_rule"])
    out.update({f"robust.{b}": enum_value(f, f"robust.{b}", p[b]) for b in ("phi_bound", "h_bound", "r_bound",
                                                                          "delta_bound")})
    assert set(out) == parameters_of(f), set(out) ^ parameters_of(f)
    return out


# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_fmpy_validates_every_fmu(name):
    problems = validate_fmu(str(fmu_path(name)))
    assert problems == [], problems


@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_step_size_is_the_sample_period_and_every_diagnostic_is_an_output(name, tmp_path):
    f = Fmu(name, tmp_path)
    assert f.dt == float(f.vars["dt_s"].start)
    assert not f.md.coSimulation.canHandleVariableCommunicationStepSize
    assert f.md.coSimulation.canGetAndSetFMUstate
    outputs = [v.name for v in f.md.modelVariables if v.causality == "output"]
    pid_diag = "measurement measurement_filtered error u u_filtered p i d gains.kp gains.ki gains.kd jacobian " \
        "identifier_error rejected"
    diag = "u s e edot w_rnn h_hat phi_norm rejected" if name == "rrnn-smc" else pid_diag
    assert sorted(outputs) == sorted(["command"] + ["diag." + d for d in diag.split()])
    for v in f.md.modelVariables:
        if v.causality == "parameter" and v.type == "Real":
            assert v.start is not None and v.unit is not None or v.name in UNITLESS, v.name


UNITLESS = {
    "identifier.learning_rate", "identifier.momentum", "identifier.min_width", "identifier.initial.widths[1]",
    "identifier.initial.widths[2]", "identifier.initial.widths[3]", "delta_min", "r_max",
    "robust.gain_max_ratio", "robust.projection_band",
}


def test_b_rbf_pid_fmu_around_the_maglev_rig_reproduces_neuroctl_run(tmp_path):
    scenario = "maglev-sine-1hz"
    trace = run_trace(scenario, "rbf-pid", tmp_path / "run")
    # The sensor noise is on (the rig draws it with the run's seed).
    assert tomllib.loads(neuroctl.show(scenario))["sensor"]["noise_v_rms"] > 0
    pid = neuroctl.SelfTuningPid.from_scenario(scenario, "rbf-pid")
    f = Fmu("rbf-pid", tmp_path)
    fmu = f.instance()
    f.start(fmu, stp_fmu_params(f, pid.params))
    rig = neuroctl.MaglevRig(scenario)  # the scenario's seed, as `neuroctl run` without --seed
    n = rig.samples
    assert fmu.getReal([f.vr["dt_s"]]) == [rig.dt_s]
    gap, measured, dac, kp = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    vr_in = [f.vr["reference"], f.vr["measurement"]]
    vr_out = [f.vr[k] for k in ("command", "diag.measurement", "diag.gains.kp")]
    for k in range(n):
        # The CLI's sample k: row k holds the gap at t_k, before actuation.
        t = rig.t_s
        gap[k] = rig.gap_mm
        y_mm = neuroctl.gap_mm_from_volts(rig.measure())  # eq. (42), as the rig's controller side
        fmu.setReal(vr_in, [rig.reference(t), y_mm])
        fmu.doStep(t, rig.dt_s)
        u, measured[k], kp[k] = fmu.getReal(vr_out)
        dac[k], _ = rig.actuate(u)
    assert rig.take_fault() is None
    fmu.terminate()
    fmu.freeInstance()

    assert n == len(trace["gap_mm"])
    d_gap = np.max(np.abs(gap - trace["gap_mm"]))
    d_meas = np.max(np.abs(measured - trace["gap_measured_mm"]))
    d_dac = np.max(np.abs(dac - trace["dac_v"]))
    d_kp = np.max(np.abs(kp - trace["kp"]))
    print(f"\n{scenario} rbf-pid FMU + MaglevRig (noise on), {n} samples: max |Δ gap| = {d_gap:.3e} mm, "
          f"max |Δ measured gap| = {d_meas:.3e} mm, max |Δ dac| = {d_dac:.3e} V, max |Δ kp| = {d_kp:.3e}")
    assert d_gap <= MAGLEV_GAP_TOLERANCE_MM
    assert d_meas <= MAGLEV_GAP_TOLERANCE_MM
    assert d_dac <= MAGLEV_DAC_TOLERANCE_V
    assert d_kp <= 1e-9 * np.max(np.abs(trace["kp"]))
    # The run did something: the gains adapted, the ball tracked the sine,
    # and the noise reached the measurement.
    assert np.ptp(trace["kp"]) > 0 and np.ptp(trace["gap_mm"]) > 0.05
    assert np.max(np.abs(trace["gap_measured_mm"] - trace["gap_mm"])) > 1e-4


# The rig's state vector (crates/core/src/plants/xy_table.rs): the drive
# currents i_q,x and i_q,y, which start at the steady values of the clean
# start.
X_CURRENT, Y_CURRENT = 2, 5


def test_c_two_rrnn_smc_fmus_around_the_xy_rig_reproduce_neuroctl_run(tmp_path):
    scenario = "xy-circle"
    trace = run_trace(scenario, "rrnn-smc", tmp_path / "run")
    rig = neuroctl.XyRig(scenario)  # the default coupling, ripple, friction, DACs and delay
    start = np.array(rig.state)
    steady = (start[X_CURRENT], start[Y_CURRENT])
    # A start that needs the preload (the table moves at t = 0).
    assert max(abs(i) for i in steady) > 0.01, steady
    f = Fmu("rrnn-smc", tmp_path)
    axes = []
    for a, axis in enumerate("xy"):
        ctrl = neuroctl.RrnnSmc.from_scenario(scenario, axis, "rrnn-smc")
        # The Python package preloads the same steady current the state holds.
        assert ctrl.initial_command_a == steady[a]
        fmu = f.instance(axis)
        f.start(fmu, rrnn_fmu_params(f, ctrl, steady[a]))
        # Before the first sample the FMU's command is the steady one.
        assert fmu.getReal([f.vr["command"]]) == [steady[a]]
        axes.append(fmu)
    rad_per_m = rig.rad_per_m
    n = rig.samples
    pos_um, cmd, s_diag = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    vr_in = [f.vr[k] for k in ("reference.angle_rad", "reference.rate_rad_s", "reference.accel_rad_s2",
                               "measurement.angle_rad")]
    vr_out = [f.vr["command"], f.vr["diag.s"]]
    for k in range(n):
        t = rig.t_s
        theta = rig.table_angle_rad
        enc = rig.measure()
        pos, vel, acc = rig.reference(t)
        u = [0.0, 0.0]
        for a, fmu in enumerate(axes):
            # XyControl::update: the contour point in motor radians.
            fmu.setReal(vr_in, [pos[a] * rad_per_m[a], vel[a] * rad_per_m[a], acc[a] * rad_per_m[a], enc[a]])
            fmu.doStep(t, rig.dt_s)
            u[a], s_diag[k, a] = fmu.getReal(vr_out)
            pos_um[k, a] = theta[a] / rad_per_m[a] * 1e6
        cmd[k] = rig.actuate(u)
    assert rig.take_fault() is None
    for fmu in axes:
        fmu.terminate()
        fmu.freeInstance()

    assert n == len(trace["t_s"])
    report = []
    for a, axis in enumerate("xy"):
        d_pos = np.max(np.abs(pos_um[:, a] - trace[f"{axis}_um"]))
        d_cmd = np.max(np.abs(cmd[:, a] - trace[f"{axis}_u_a"]))
        d_s = np.max(np.abs(s_diag[:, a] - trace[f"{axis}_s_rad_s"]))
        report.append(f"{axis}: max |Δ position| = {d_pos:.3e} µm, max |Δ command| = {d_cmd:.3e} A, "
                      f"max |Δ S| = {d_s:.3e} rad/s")
        assert d_pos <= XY_POSITION_TOLERANCE_UM, report[-1]
        assert d_cmd <= XY_COMMAND_TOLERANCE_A, report[-1]
        assert d_s <= XY_SLIDING_TOLERANCE_RAD_S, report[-1]
    print(f"\n{scenario} 2 × rrnn-smc FMU + XyRig, {n} samples: " + "; ".join(report))
    # The table went round the circle (±20 mm on both axes) and the
    # controllers worked.
    assert np.ptp(trace["x_um"]) > 30_000 and np.ptp(trace["y_um"]) > 30_000
    assert np.ptp(trace["x_u_a"]) > 0 and np.ptp(trace["y_u_a"]) > 0


def test_c_without_the_preload_the_first_commands_are_not_the_runs(tmp_path):
    # The preload is what makes (c) exact: an FMU left at initial_command_a
    # = 0 commands about 0 A at the first sample, against the steady current.
    scenario = "xy-circle"
    rig = neuroctl.XyRig(scenario)
    steady = np.array(rig.state)[[X_CURRENT, Y_CURRENT]]
    a = int(np.argmax(np.abs(steady)))
    f = Fmu("rrnn-smc", tmp_path)
    fmu = f.instance()
    ctrl = neuroctl.RrnnSmc.from_scenario(scenario, "xy"[a], "rrnn-smc")
    f.start(fmu, rrnn_fmu_params(f, ctrl, 0.0))
    pos, vel, acc = rig.reference(0.0)
    rad = rig.rad_per_m[a]
    fmu.setReal([f.vr[k] for k in ("reference.angle_rad", "reference.rate_rad_s", "reference.accel_rad_s2",
                                   "measurement.angle_rad")],
                [pos[a] * rad, vel[a] * rad, acc[a] * rad, rig.measure()[a]])
    fmu.doStep(0.0, rig.dt_s)
    (u,) = fmu.getReal([f.vr["command"]])
    fmu.freeInstance()
    assert abs(u - steady[a]) > 0.5 * abs(steady[a]), (u, steady[a])


def drive(f, s, n, wobble):
    """n samples of a pid/rbf-pid FMU with a measurement that wobbles."""
    out = []
    vr_in, vr_out = [f.vr["reference"], f.vr["measurement"]], [f.vr["command"], f.vr["diag.gains.kp"]]
    for k in range(n):
        s.setReal(vr_in, [4.0, 4.0 + wobble * math.sin(0.02 * k)])
        s.doStep(k * f.dt, f.dt)
        out.append(tuple(s.getReal(vr_out)))
    return out


def test_d_two_instances_in_one_process_are_independent(tmp_path):
    f = Fmu("rbf-pid", tmp_path)
    alone = []
    for wobble, kp in [(0.2, 8.0), (0.05, 5.0)]:
        s = f.instance("alone")
        f.start(s, {"gains.kp": kp})
        alone.append(drive(f, s, 300, wobble))
        s.terminate()
        s.freeInstance()
    a, b = f.instance("a"), f.instance("b")
    f.start(a, {"gains.kp": 8.0})
    f.start(b, {"gains.kp": 5.0})
    together = ([], [])
    for k in range(300):
        # Interleaved, one sample each.
        for s, wobble, acc in [(a, 0.2, together[0]), (b, 0.05, together[1])]:
            s.setReal([f.vr["reference"], f.vr["measurement"]], [4.0, 4.0 + wobble * math.sin(0.02 * k)])
            s.doStep(k * f.dt, f.dt)
            acc.append(tuple(s.getReal([f.vr["command"], f.vr["diag.gains.kp"]])))
    assert together[0] == alone[0]
    assert together[1] == alone[1]
    assert together[0] != together[1]
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_e_a_bad_parameter_fails_exit_initialization_with_a_logged_message(tmp_path):
    f = Fmu("rbf-pid", tmp_path)
    s = f.instance()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    f.set(s, {"output_max": -1.0})
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    errors = s.logged.errors()
    assert any("fmi2ExitInitializationMode" in m and "output_max" in m for m in errors), errors
    # A NaN is caught the same way, after a reset.
    s.reset()
    s.enterInitializationMode()
    f.set(s, {"gains.kd": float("nan")})
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert any("gains.kd" in m for m in s.logged.errors())
    # An enumeration value that does not exist is refused when set.
    s.reset()
    with pytest.raises(FMICallException):
        f.set(s, {"action": 3})
    assert any("enumeration" in m for m in s.logged.errors())
    # A fixed parameter cannot change after initialization.
    s.reset()
    f.start(s)
    with pytest.raises(FMICallException):
        f.set(s, {"gains.kp": 1.0})
    assert any("fixed parameter" in m for m in s.logged.errors())
    s.freeInstance()


def test_f_a_step_other_than_the_sample_period_is_rejected(tmp_path):
    f = Fmu("rrnn-smc", tmp_path)
    s = f.instance()
    f.start(s)
    s.doStep(0.0, f.dt)
    with pytest.raises(FMICallException):
        s.doStep(f.dt, 2.0 * f.dt)
    assert any("communicationStepSize" in m for m in s.logged.errors()), s.logged.messages
    s.freeInstance()
    # Another dt_s set before initialization is then the only step.
    s = f.instance()
    f.start(s, {"dt_s": 5e-4})
    s.doStep(0.0, 5e-4)
    with pytest.raises(FMICallException):
        s.doStep(5e-4, 1e-3)
    s.freeInstance()


def test_f_a_negative_or_non_finite_communication_point_is_rejected_with_a_logged_message(tmp_path):
    f = Fmu("pid", tmp_path)
    for t, needle in [(-1.0, "negative"), (math.nan, "not finite"), (math.inf, "not finite"), (1e308, "too large")]:
        s = f.instance()
        f.start(s)
        with pytest.raises(FMICallException):
            s.doStep(t, f.dt)
        assert any("currentCommunicationPoint" in m and needle in m for m in s.logged.errors()), s.logged.messages
        s.freeInstance()


def test_an_unknown_value_reference_is_an_error_not_a_crash(tmp_path):
    f = Fmu("pid", tmp_path)
    s = f.instance()
    f.start(s)
    with pytest.raises(FMICallException):
        s.getReal([len(f.vars) + 10])
    assert any("does not exist" in m for m in s.logged.errors())
    s.freeInstance()


def test_fmu_state_replays_and_reset_restarts(tmp_path):
    f = Fmu("rbf-pid", tmp_path)
    s = f.instance()
    f.start(s)
    drive(f, s, 100, 0.2)
    state = s.getFMUstate()
    first = drive(f, s, 100, 0.1)
    s.setFMUstate(state)
    again = drive(f, s, 100, 0.1)
    s.freeFMUstate(state)
    assert first == again
    s.reset()
    f.start(s)
    fresh = drive(f, s, 100, 0.2)
    s2 = f.instance("other")
    f.start(s2)
    assert fresh == drive(f, s2, 100, 0.2)
    s.freeInstance()
    s2.freeInstance()


def test_set_changes_the_start_value_in_the_description_and_the_binary(tmp_path):
    out = tmp_path / "fast.fmu"
    r = run_cli("fmu", "pid", "--out", out, "--set", "gains.kp=5", "--set", "action=direct", "--set", "bias=0.5")
    assert r.returncode == 0, r.stderr
    md = read_model_description(str(out))
    starts = {v.name: v.start for v in md.modelVariables}
    assert float(starts["gains.kp"]) == 5.0 and starts["action"] in (1, "1")
    shutil.copy(out, FMU_DIR / "fast-test.fmu")
    try:
        f = Fmu("fast-test", tmp_path)
        s = f.instance()
        f.start(s)
        # The binary starts from the same values (its resources say so).
        assert s.getReal([f.vr["gains.kp"]]) == [5.0]
        assert s.getInteger([f.vr["action"]]) == [1]
        assert s.getReal([f.vr["command"]]) == [0.5]
        s.freeInstance()
    finally:
        (FMU_DIR / "fast-test.fmu").unlink()
    bad = run_cli("fmu", "pid", "--out", tmp_path / "bad.fmu", "--set", "gains.kp=-1")
    assert bad.returncode == 2 and "gains.kp" in bad.stderr
    assert not (tmp_path / "bad.fmu").exists()
