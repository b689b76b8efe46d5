"""`neuroctl.identify` is `neuroctl identify`: on a recording neuroctl makes
of paper B's rig it recovers the force constant inside its 95 % interval,
gives the CLI's identify.json number for number and its one-line errors
(the row and the column of bad data), and its identified scenario is a
plant `run`, `design` and `show` take. `neuroctl.design` is `neuroctl
design`."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

import neuroctl

#: The scenario's own force constant (maglev-sine-1hz, paper B's rig), N·m²/A².
TRUE_FORCE_CONSTANT = 9.0e-6
#: The held-out fit a grey-box maglev reaches on simulated data (issue 27: ≥ 90 %).
MIN_VALIDATION_FIT_PERCENT = 90.0
COLUMNS = "t=t_s,u=dac_v,y=gap_measured_mm"
#: 3 s of the record after the lift-off: 3000 samples, a fit of well under a second.
WINDOW = "1:4"


@pytest.fixture(scope="module")
def recording(cli):
    """paper B's rig under its designed pid, a 0.5 mm sine about 4 mm, 4 s."""
    out = cli.out_dir()
    cli("run", "maglev-sine-1hz", "--controller", "pid", "--set", "reference.sine.amplitude_mm=0.5",
        "--set", "sim.duration_s=4", "--out", str(out))
    return out / "trace.csv"


@pytest.fixture(scope="module")
def identified(recording, tmp_path_factory):
    out = tmp_path_factory.mktemp("id")
    return neuroctl.identify("maglev", recording, columns=COLUMNS, window=(1, 4), out=out), out


def test_the_force_constant_is_recovered_inside_its_interval(identified):
    m, _ = identified
    assert m.fitted == ["force_constant"]
    lo, hi = m.intervals["force_constant"]
    assert lo < TRUE_FORCE_CONSTANT < hi, (lo, hi)
    assert m.identifiable["force_constant"]
    assert m.std_errors["force_constant"] > 0
    assert hi - lo == pytest.approx(2 * 1.959964 * m.std_errors["force_constant"], rel=1e-6)
    assert m.fit_percent["gap_measured_mm"] >= MIN_VALIDATION_FIT_PERCENT
    assert m.correlation.shape == (1, 1) and m.correlation[0, 0] == pytest.approx(1.0)
    t, (o,) = m.traces["t_s"], m.traces["outputs"]
    assert o["column"] == "gap_measured_mm" and o["unit"] == "m"
    assert len(t) == len(o["measured"]) == len(o["model"]) == m.to_dict()["validation_samples"]
    assert np.all(np.diff(t) > 0) and t[0] >= 1.0


def test_python_and_the_cli_give_the_same_identification(identified, recording, cli):
    m, out = identified
    cli_out = cli.out_dir()
    cli("identify", "maglev", "--data", str(recording), "--columns", COLUMNS, "--window", WINDOW,
        "--out", str(cli_out))
    theirs = json.loads((cli_out / "identify.json").read_text())
    ours = json.loads(Path(m.json_path).read_text())
    assert ours == m.to_dict()
    for doc in (ours, theirs):
        doc["provenance"].pop("version")
    # Everything but the version: the same file, window, estimates, tests.
    assert ours == theirs
    strip = lambda text: [l for l in text.splitlines() if not l.startswith("# Identified by")]
    assert strip(m.scenario) == strip((cli_out / "identified.toml").read_text())


def test_the_identified_scenario_is_a_plant_for_run_design_and_show(identified):
    m, out = identified
    assert m.scenario_path == str(out / "identified.toml")
    assert Path(m.scenario_path).read_text() == m.scenario
    value = m.estimates["force_constant"]
    shown = neuroctl.show(m.scenario_path)
    assert "maglev-sine-1hz-identified" in shown
    (line,) = [l for l in shown.splitlines() if l.startswith("force_constant = ")]
    assert float(line.split("=")[1]) == value
    r = neuroctl.run(m.scenario_path, "rbf-pid")
    assert r.ok, r.fault
    assert r.scenario == "maglev-sine-1hz-identified"


def test_design_is_the_clis_and_designs_on_the_identified_plant(identified, cli):
    m, _ = identified
    d = neuroctl.design(m.scenario_path)
    assert d == json.loads(cli("design", m.scenario_path, "--json").stdout)
    # Designed on the identified plant: the gains `show` derives for it, not the base's.
    kp = lambda scenario: float(re.search(r"^# kp = (\S+)  # derived$", neuroctl.show(scenario), re.M).group(1))
    assert d["gains"]["kp"]["value"] == kp(m.scenario_path) != kp("maglev-sine-1hz")
    assert neuroctl.design("xy-circle", report=True) == cli("design", "xy-circle").stdout
    with pytest.raises(ValueError) as e:
        neuroctl.design("maglev-sine-1hz", set={"plant.mass_kg": -1})
    assert str(e.value) == cli.error("design", "maglev-sine-1hz", "--set", "plant.mass_kg=-1")


def bad_copy(recording, tmp_path, name, edit):
    """The recording's first 600 rows with `edit(rows)` applied."""
    lines = recording.read_text().splitlines()[:601]
    header = lines[0].split(",")
    rows = [l.split(",") for l in lines[1:]]
    edit(header, rows)
    path = tmp_path / name
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    return path


def test_bad_data_gives_the_cli_line_naming_the_row_and_the_column(recording, tmp_path, cli):
    def nan_gap(header, rows):
        rows[40][header.index("gap_measured_mm")] = "nan"

    def time_back(header, rows):
        rows[99][0], rows[100][0] = rows[100][0], rows[99][0]

    def no_dac(header, rows):
        header[header.index("dac_v")] = "dac_volts"

    cases = [
        ("nan.csv", nan_gap, ["row 42", "gap_measured_mm"]),
        ("back.csv", time_back, ["row 102", "t_s", "not increasing"]),
        ("missing.csv", no_dac, ["dac_v"]),
    ]
    for name, edit, words in cases:
        path = bad_copy(recording, tmp_path, name, edit)
        with pytest.raises(ValueError) as e:
            neuroctl.identify("maglev", path, columns=COLUMNS)
        message = str(e.value)
        assert "\n" not in message and str(path) in message
        for w in words:
            assert w in message, (name, message)
        assert message == cli.error("identify", "maglev", "--data", str(path), "--columns", COLUMNS,
                                    "--out", str(tmp_path / "never"))
    assert not (tmp_path / "never").exists()


def test_bad_options_give_the_cli_messages(recording, cli, tmp_path):
    cases = [
        (dict(fit="force_constant,no_such"), ["--fit", "force_constant,no_such"]),
        (dict(criterion="best"), ["--criterion", "best"]),
        (dict(window="4:1"), ["--window", "4:1"]),
        (dict(validate_fraction=0.95), ["--validate-fraction", "0.95"]),
        (dict(model="arx:2"), ["--model", "arx:2"]),
        (dict(drive="hydraulic"), ["--drive", "hydraulic"]),
        (dict(detrend="mean"), ["--detrend", "mean"]),
        (dict(base="xy-circle"), ["--base", "xy-circle"]),
        (dict(set={"plant.mass_kg": -1}), ["--set", "plant.mass_kg=-1"]),
        (dict(units={"y": "rad"}), ["--units", "y=rad"]),
    ]
    for kwargs, args in cases:
        with pytest.raises(ValueError) as e:
            neuroctl.identify("maglev", recording, columns=COLUMNS, **kwargs)
        assert str(e.value) == cli.error("identify", "maglev", "--data", str(recording), "--columns", COLUMNS,
                                         *args, "--out", str(tmp_path / "never")), kwargs
    with pytest.raises(ValueError) as e:
        neuroctl.identify("ball-beam", recording, columns=COLUMNS)
    assert str(e.value) == cli.error("identify", "ball-beam", "--data", str(recording), "--columns", COLUMNS,
                                     "--out", str(tmp_path / "never"))
    for kwargs in [dict(columns=3), dict(columns=COLUMNS, window=(1, "x")), dict(columns=COLUMNS, fit=[1]),
                   dict(columns=COLUMNS, validate_fraction="0.3")]:
        with pytest.raises(TypeError):
            neuroctl.identify("maglev", recording, **kwargs)


def test_the_dict_and_the_cli_forms_of_the_options_agree(recording):
    a = neuroctl.identify("maglev", recording, columns={"t": "t_s", "u": "dac_v", "y": "gap_measured_mm"},
                          window="1:4", fit=["force_constant"], units={"y": "mm"})
    b = neuroctl.identify("maglev", str(recording), columns=COLUMNS + ":mm", window=(1.0, 4.0), fit="force_constant")
    da, db = a.to_dict(), b.to_dict()
    assert da["parameters"] == db["parameters"] and da["outputs"] == db["outputs"]
    assert a.scenario_path is None and a.json_path is None and a.scenario is not None


def test_a_black_box_model_has_no_scenario(recording):
    m = neuroctl.identify("maglev", recording, columns=COLUMNS, model="arx:2,2,1", window=(1, 4))
    assert m.model == "arx" and m.scenario is None and len(m.fitted) == 4
    assert m.correlation.shape == (4, 4)
    assert np.allclose(np.diag(m.correlation), 1.0)
