"""The step metrics (crates/analysis/src/step_info.rs) against python-control's
`step_info` on the same signals, to 1e-6: synthetic responses written by
`cargo run --example step_info_cases`, and the levels of real positioning
runs (`neuroctl run maglev-positioning`, result.json `metrics.levels[]`),
each level's step rebuilt from the scenario and trace.csv exactly as the
metrics define it (from the previous level to this one, over the ramp and
the hold, on the true gap, T counted from the start of the ramp).
"""

import csv
import math

import control
import numpy as np
import pytest

# |ours − python-control|, in the quantity's units (s, %).
ORACLE_TOLERANCE = 1e-6

KEYS = {
    "rise_time": "RiseTime",
    "settling_time": "SettlingTime",
    "settling_min": "SettlingMin",
    "settling_max": "SettlingMax",
    "overshoot_pct": "Overshoot",
    "undershoot_pct": "Undershoot",
    "peak": "Peak",
    "peak_time": "PeakTime",
    "steady_state_value": "SteadyStateValue",
}

# The largest error seen, per quantity (printed at the end with -s).
WORST = {}


def python_control(t, y, y_final):
    """control.step_info on time-series data; None where it gives NaN, and
    every value None where it raises (a rise-time limit never reached)."""
    try:
        s = control.step_info(np.asarray(y), T=np.asarray(t), yfinal=y_final)
    except IndexError:
        return None
    return {k: (None if math.isnan(v) else v) for k, v in s.items()}


def compare(ours, theirs, what):
    assert (ours is None) == (theirs is None), f"{what}: ours {ours}, python-control {theirs}"
    if ours is None:
        return
    assert ours.keys() == theirs.keys()
    for k in ours:
        a, b = ours[k], theirs[k]
        assert (a is None) == (b is None), f"{what} {k}: ours {a}, python-control {b}"
        if a is not None:
            err = abs(a - b)
            WORST[k] = max(WORST.get(k, 0.0), err)
            assert err <= ORACLE_TOLERANCE, f"{what} {k}: ours {a}, python-control {b}"


def test_synthetic_step_responses(step_cases):
    assert len(step_cases["cases"]) >= 5
    for c in step_cases["cases"]:
        theirs = python_control(c["t"], c["y"], c["y_final"])
        r = c["rust"]
        ours = None if r["rise_time"] is None else {KEYS[k]: r[k] for k in KEYS}
        compare(ours, theirs, c["name"])
    # One case never settles: the oracle sees it too.
    assert any(c["rust"]["settling_time"] is None for c in step_cases["cases"])


def level_metrics(t, y, r, t_start, y_initial, y_final, dt):
    """The five level metrics by python-control and numpy (module docs)."""
    ts, ys = np.asarray(t) - t_start, np.asarray(y) - y_initial
    s = python_control(ts, ys, y_final - y_initial)
    e = np.asarray(r) - np.asarray(y)
    return {
        "overshoot_pct": None if s is None else s["Overshoot"],
        "rise_time_s": None if s is None else s["RiseTime"],
        "settling_time_s": None if s is None else s["SettlingTime"],
        "iae": float(np.sum(np.abs(e)) * dt),
        "ise": float(np.sum(e * e) * dt),
    }


def compare_level(ours, theirs, what):
    for k, b in theirs.items():
        a = ours[k]
        assert (a is None) == (b is None), f"{what} {k}: ours {a}, python-control {b}"
        if a is not None:
            # IAE/ISE: summation order differs (numpy's pairwise sum); relative.
            tol = ORACLE_TOLERANCE * (max(1.0, abs(b)) if k in ("iae", "ise") else 1.0)
            err = abs(a - b)
            WORST[k] = max(WORST.get(k, 0.0), err)
            assert err <= tol, f"{what} {k}: ours {a}, python-control {b}"


def test_the_synthetic_level_step(step_cases):
    for c in step_cases["levels"]:
        theirs = level_metrics(c["t"], c["y"], c["r"], c["t_start"], c["y_initial"], c["y_final"], c["dt_s"])
        compare_level(c["rust"], theirs, c["name"])


def read_trace(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(head)}


@pytest.mark.parametrize("controller", ["pid", "rbf-pid"])
def test_real_positioning_levels(cli, controller):
    out = cli.tmp / f"run-{controller}"
    cli("run", "maglev-positioning", "--controller", controller, "--out", str(out))
    levels = __import__("json").load(open(out / "result.json"))["metrics"]["levels"]
    tr = read_trace(out / "trace.csv")
    s = cli.show("maglev-positioning")
    p, dt = s["reference"]["positioning"], s["sim"]["dt_s"]
    # The staircase's holds, accumulated as crates/maglev/src/reference.rs does.
    t_acc, holds = p["initial_hold_s"], []
    for level in p["levels_mm"]:
        t_acc += p["ramp_s"]
        start = t_acc
        t_acc += p["hold_s"]
        holds.append((level, start, t_acc))
    assert len(levels) == len(holds)
    t = tr["t_s"]
    for i, ((level, _, end), ours) in enumerate(zip(holds, levels)):
        assert ours["gap_mm"] == level
        if ours["status"] != "ok":
            # A lost level has no held step: no step metrics to compare.
            assert all(ours[k] is None for k in ("overshoot_pct", "rise_time_s", "settling_time_s", "iae", "ise"))
            continue
        y_initial, t0 = (p["start_mm"], p["initial_hold_s"]) if i == 0 else (holds[i - 1][0], holds[i - 1][2])
        # The metric windows' rule: t_k + T/2 inside [t0, end].
        k = (t + 0.5 * dt >= t0) & (t + 0.5 * dt <= end)
        theirs = level_metrics(t[k], tr["gap_mm"][k], tr["ref_gap_mm"][k], t0, y_initial, level, dt)
        compare_level(ours, theirs, f"{controller} {level} mm")


def test_zz_report_the_worst_errors():
    # Printed with `pytest -s`; the asserts above hold every value to ORACLE_TOLERANCE.
    print("\nworst |ours − python-control| per quantity:", {k: f"{v:.3e}" for k, v in sorted(WORST.items())})
    assert WORST, "no comparison ran"
