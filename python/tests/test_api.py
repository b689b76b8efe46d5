"""The package's surface: result objects, stubs, the example."""

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import neuroctl
from neuroctl import _neuroctl

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_the_installed_package_is_the_compiled_one():
    assert Path(_neuroctl.__file__).suffix in (".so", ".pyd")
    assert isinstance(neuroctl.__version__, str)


def test_run_result_names_signals_by_their_csv_headers():
    r = neuroctl.run("maglev-sine-10hz", "pid", set={"sim.duration_s": 3.5})
    assert r.ok and r.fault is None
    headers = [h for h, _, _ in r.columns]
    assert headers[0] == "t_s" and "gap_mm" in headers
    assert list(r.trace) == headers
    assert all(h == (f"{n}_{u}" if u else n) for h, n, u in r.columns)
    assert r["gap"] is r.trace["gap_mm"] and r["gap_mm"] is r.trace["gap_mm"]
    assert len(r.t) == 3500 and np.all(np.diff(r.t) > 0)
    assert r.units["gap_mm"] == "mm"
    with pytest.raises(KeyError, match="gap_mm"):
        r["no_such_signal"]
    # The trace dict itself names its columns too, and the header of a name.
    with pytest.raises(KeyError, match=r"'gap'.*the column 'gap_mm'.*columns: t_s, "):
        r.trace["gap"]
    with pytest.raises(KeyError, match="columns: t_s, "):
        r.trace["nope"]
    assert isinstance(r.trace, dict) and r.trace.get("gap") is None
    # None where the CLI writes null.
    assert "reason" in r.metrics and r.metrics["reason"] is None
    # Arrays are the caller's: writable, and a fresh copy per run.
    r.trace["gap_mm"][0] = -1.0
    assert neuroctl.run("maglev-sine-10hz", "pid", set={"sim.duration_s": 3.5}).trace["gap_mm"][0] != -1.0


def test_to_pandas_gives_the_trace_and_the_sweep_table():
    pytest.importorskip("pandas")
    r = neuroctl.run("maglev-sine-10hz", "pid", set={"sim.duration_s": 3.5})
    df = r.to_pandas()
    assert list(df.columns) == list(r.trace) and len(df) == len(r.t)
    s = neuroctl.sweep("maglev-sine-10hz", "pid", vary={"plant.mass_kg": "scale:0.9:1.1"}, samples=3,
                       set={"sim.duration_s": 3.5})
    assert list(s.to_pandas().columns) == list(s.table)


def test_describe_and_systems_come_from_the_registry():
    d = neuroctl.describe("xy-window", set={"sim.duration_s": 2.0, "reference.window.segment_time_s": 0.2})
    assert d["system"] in neuroctl.systems() and d["sim"]["duration_s"] == 2.0
    assert d["controller"] in d["controllers"]
    for name, system in neuroctl.systems().items():
        assert neuroctl.controllers(name) == system["controllers"]
        for scenario, ctrls in system["experiments"]:
            assert scenario in neuroctl.scenarios() and set(ctrls) <= set(system["controllers"])


def test_the_sensor_polynomial_and_its_inverse():
    for mm in np.linspace(0.0, 8.0, 33):
        assert neuroctl.gap_mm_from_volts(neuroctl.volts_from_gap_mm(mm)) == pytest.approx(mm, abs=1e-9)


def test_the_stubs_name_exactly_what_the_compiled_module_has():
    tree = ast.parse((Path(neuroctl.__file__).parent / "_neuroctl.pyi").read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    public = {n for n in dir(_neuroctl) if not n.startswith("_")} | {"__version__"}
    assert stubbed - {"Overrides", "FloatArray"} == public
    for cls in [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name != "RigFault"]:
        methods = {m.name for m in cls.body if isinstance(m, ast.FunctionDef) and not m.name.startswith("_")}
        actual = {m for m in dir(getattr(_neuroctl, cls.name)) if not m.startswith("_")}
        assert methods <= actual, (cls.name, methods - actual)


def test_quickstart_runs(tmp_path):
    out = tmp_path / "quickstart.png"
    p = subprocess.run([sys.executable, str(EXAMPLES / "quickstart.py"), "--samples", "3", "--out", str(out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "ss max sq err" in p.stdout
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "skipping the figure" in p.stdout
    else:
        assert out.stat().st_size > 10_000


def test_vary_and_set_accept_the_dict_and_the_cli_forms_alike():
    common = dict(samples=2, seed=3)
    a = neuroctl.sweep("maglev-sine-10hz", "pid", vary={"plant.mass_kg": "scale:0.9:1.1"},
                       set={"sim.duration_s": 3.5}, **common)
    b = neuroctl.sweep("maglev-sine-10hz", "pid", vary="plant.mass_kg=scale:0.9:1.1",
                       set="sim.duration_s=3.5", **common)
    assert a.to_dict() == b.to_dict()
    assert set(a.table) >= {"index", "plant.mass_kg", "status", "ss_max_sq_err_mm2"}
    assert a.table["plant.mass_kg"].dtype == np.float64 and list(a.table["status"]) == ["ok", "ok"]
