"""Calibration models, fitting with cross-validation, YAML files and the fsr_calibrate tool."""

from __future__ import annotations

import subprocess
import sys
from importlib.resources import files

import numpy as np
import pytest

from fsr_driver import calibrate_cli
from fsr_driver.calibration import (
    FORMAT,
    CalibratedStream,
    Calibration,
    CalibrationError,
    G,
    fit,
    nominal,
    simulate_readings,
)
from fsr_driver.fsr_model import FsrParams, force_resolution, voltage_to_force

EXAMPLE = files("fsr_driver") / "data" / "example_calibration.csv"
EXAMPLE_SEED = 1  # the seed named in the CSV header


def load_example():
    data = np.loadtxt(str(EXAMPLE), delimiter=",", comments="#", skiprows=4)
    return data[:, 0], data[:, 1]


def test_nominal_equals_fsr_model_curve():
    v = np.linspace(0.0, 5.0, 101)
    assert np.allclose(nominal().to_force(v), voltage_to_force(v), rtol=1e-12, atol=1e-12)
    p = FsrParams(exponent=0.7, supply_v=3.3)
    ratio = np.linspace(0.0, 1.0, 51)
    assert np.allclose(
        nominal(p, "ratio").to_force(ratio),
        voltage_to_force(ratio * 3.3, p),
        rtol=1e-12,
        atol=1e-12,
    )


def test_example_csv_is_the_documented_simulation():
    masses, volts = load_example()
    assert masses.min() == 0 and masses.max() == 1000  # the thesis' 0-1000 g weights
    assert np.allclose(volts, simulate_readings(masses, "voltage", seed=EXAMPLE_SEED), atol=5e-7)


def test_fit_recovers_the_fsr_model_from_the_example():
    masses, volts = load_example()
    result = fit(masses, volts, "voltage")
    cal = result.calibration
    assert cal.model == "power"
    # b = 1/n of the model (n = 0.85) within 1 %: 33 points, noise well below one code
    assert cal.parameters[1] == pytest.approx(1 / 0.85, rel=0.01)
    v = np.linspace(*cal.valid_range, 200)
    err = np.abs(cal.to_force(v) - voltage_to_force(v))
    # within the calibrated span the fitted curve must be better than one ADC code at 1 N
    # (the sensor's own resolution there, ~0.06 N)
    assert err.max() < float(force_resolution(1.0))
    assert result.best.cv_max_abs_error_n < 0.15  # per-point error: noise + quantisation
    assert set(result.candidates) == {"power", "poly2", "poly3"}
    assert cal.fit_stats["cv"]["method"] == "leave-one-out"


def test_cross_validation_picks_a_polynomial_for_polynomial_data():
    x = np.linspace(0.1, 2.0, 15)
    force = 1.0 + 3.0 * x + 4.0 * x**2
    result = fit(force / G * 1e3, x, "voltage")
    assert result.calibration.model in ("poly2", "poly3")
    assert result.best.cv_rmse_n < 1e-6
    assert result.candidates["power"].cv_rmse_n > 0.1


def test_leave_one_out_errors_are_refits_without_the_point():
    rng = np.random.default_rng(3)
    x = np.linspace(0.2, 3.0, 8)
    force = 0.5 + 2.0 * x + 0.3 * x**2 + 0.05 * rng.standard_normal(8)
    masses = force / G * 1e3
    cand = fit(masses, x, "voltage", models=("poly2",)).candidates["poly2"]
    for i in range(x.size):
        keep = np.arange(x.size) != i
        coef = np.polyfit(x[keep], force[keep], 2)
        assert cand.cv_errors_n[i] == pytest.approx(np.polyval(coef, x[i]) - force[i], abs=1e-9)


def test_polynomial_extrapolates_along_its_tangent_and_clips():
    cal = Calibration("poly2", (0.0, 10.0, 5.0), "voltage", 5.0, (0.0, 1.0))
    assert float(cal.to_force(1.0)) == pytest.approx(15.0)
    # slope at 1 V is 10 + 2*5 = 20 N/V
    assert float(cal.to_force(2.0)) == pytest.approx(35.0)
    assert bool(cal.out_of_range(2.0)) and not bool(cal.out_of_range(0.5))
    assert float(cal.to_force(5.0)) == pytest.approx(95.0)
    assert float(cal.to_force(9.0)) == pytest.approx(95.0)  # reading clipped to 5 V
    assert bool(cal.saturated(5.0)) and not bool(cal.saturated(4.0))
    big = Calibration("power", (50.0, 1.0), "voltage", 5.0, (0.0, 5.0))
    assert float(big.to_force(4.0)) == 111.0 and bool(big.saturated(4.0))
    assert float(big.to_force(-1.0)) == 0.0


def test_ratio_and_voltage_readings_convert_with_supply():
    cal = nominal()
    assert float(cal.to_force(0.4, kind="ratio")) == pytest.approx(float(cal.to_force(2.0)))
    rcal = nominal(kind="ratio")
    assert float(rcal.to_force(2.0, kind="voltage")) == pytest.approx(float(cal.to_force(2.0)))


def test_yaml_round_trip(tmp_path):
    masses, volts = load_example()
    cal = fit(masses, volts, "voltage", source="example").calibration
    path = tmp_path / "cal.yaml"
    cal.save(path)
    back = Calibration.load(path)
    assert back == cal
    assert back.fit_stats["n_points"] == masses.size
    assert "format: fsr_calibration/1" in path.read_text()


@pytest.mark.parametrize(
    "text, message",
    [
        ("format: other/1\n", "format must be"),
        (f"format: {FORMAT}\nmodel: power\nparameters: [1, 1]\n", "missing key 'input'"),
        (
            f"format: {FORMAT}\nmodel: spline\nparameters: [1]\ninput: {{kind: voltage, "
            f"valid_range: [0, 1]}}\n",
            "model must be one of",
        ),
        (
            f"format: {FORMAT}\nmodel: poly2\nparameters: [1, 2]\ninput: {{kind: voltage, "
            f"valid_range: [0, 1]}}\n",
            "needs 3 parameters",
        ),
        (
            f"format: {FORMAT}\nmodel: power\nparameters: [1, 2]\ninput: {{kind: current, "
            f"valid_range: [0, 1]}}\n",
            "input kind",
        ),
        ("a: [1, 2\n", "not valid YAML"),
    ],
)
def test_bad_calibration_files_are_rejected_clearly(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=message):
        Calibration.load(path)
    with pytest.raises(CalibrationError, match="cannot read"):
        Calibration.load(tmp_path / "missing.yaml")


@pytest.mark.parametrize(
    "masses, readings, message",
    [
        ([0, 100, -5, 300], [0, 0.1, 0.2, 0.3], "negative mass"),
        ([0, 100, 200, 300, 400], [0, 0.2, 0.1, 0.05, 0.3], "not increasing"),
        ([0, 100], [0.0, 0.1], "too few"),
        ([0, 100, 200, float("nan")], [0, 0.1, 0.2, 0.3], "finite"),
        ([0, 100, 200, 300], [0, 0.1, 0.2, 7.5], "outside the voltage span"),
        ([0, 100, 200], [0, 0.1], "3 masses but 2 readings"),
        ([0, 100, 200, 300], [0.2, 0.2, 0.2, 0.2], "do not change"),
    ],
)
def test_bad_fit_input_is_rejected_clearly(masses, readings, message):
    with pytest.raises(CalibrationError, match=message):
        fit(masses, readings, "voltage")


def test_calibrated_stream_staleness_drain_and_counts():
    stream = CalibratedStream(nominal(), "ratio", stale_after_s=0.05)
    assert stream.latest(0.0) is None
    s = stream.push(0.5, t=1.0)
    assert s.force_n == pytest.approx(float(voltage_to_force(2.5)))
    assert stream.latest(1.04) is s and stream.latest(1.06) is None
    stream.push(1.0, t=1.01)
    assert stream.saturated == 1 and stream.readings == 2
    assert [x.reading for x in stream.drain()] == pytest.approx([2.5, 5.0])
    assert stream.drain() == []
    stream.push(0.1, t=2.0)
    stream.invalidate()
    assert stream.latest(2.0) is None


# --- the command-line tool -----------------------------------------------------------------
def run_cli(capsys, *argv):
    with pytest.raises(SystemExit) as exit_info:
        calibrate_cli.main(list(argv))
    out = capsys.readouterr()
    return exit_info.value.code, out.out, out.err


def test_cli_fits_the_example(tmp_path, capsys):
    out_yaml = tmp_path / "cal.yaml"
    code, out, err = run_cli(capsys, str(EXAMPLE), "-o", str(out_yaml))
    assert code == 0, err
    assert "<- chosen" in out and "max error" in out
    cal = Calibration.load(out_yaml)
    assert cal.model == "power" and cal.input_kind == "voltage"
    assert (tmp_path / "cal.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "body, message",
    [
        ("mass,voltage\n0,0\n100,0.1\n", "no 'mass_g' column"),
        ("mass_g,current\n0,0\n", "'voltage' or 'ratio' column"),
        ("mass_g,voltage\n0,0\n100,abc\n", "line 3: 'abc' in column voltage is not a number"),
        ("mass_g,voltage\n0,0\n-100,0.1\n200,0.2\n300,0.3\n", "negative mass"),
        ("mass_g,voltage\n0,0\n100,0.1\n", "too few"),
        ("mass_g,ratio\n0,0\n100,0.3\n200,0.1\n300,0.05\n400,0.4\n", "not increasing"),
        ("mass_g,voltage\n", "no data rows"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys, body, message):
    csv_path = tmp_path / "data.csv"
    csv_path.write_text(body)
    code, _, err = run_cli(capsys, str(csv_path), "-o", str(tmp_path / "c.yaml"))
    assert code == 2
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert not (tmp_path / "c.yaml").exists()


def test_console_script_entry_point_runs(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "fsr_driver.calibrate_cli",
            str(EXAMPLE),
            "-o",
            str(tmp_path / "c.yaml"),
            "--no-plot",
            "--model",
            "poly3",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert Calibration.load(tmp_path / "c.yaml").model == "poly3"
    missing = subprocess.run(
        [sys.executable, "-m", "fsr_driver.calibrate_cli", str(tmp_path / "nope.csv")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert missing.returncode == 2 and "cannot read" in missing.stderr
    assert "Traceback" not in missing.stderr
