"""fsr_calibrate on a recorded bag: the bag is written with grasp_bringup's writer, so this
test of fsr_driver lives beside the other cross-package tests (a test dependency of
fsr_driver on grasp_bringup would make the two packages depend on each other)."""

from __future__ import annotations

import numpy as np
import pytest

from fsr_driver import calibrate_cli
from fsr_driver.calibration import Calibration, simulate_readings
from fsr_driver.fsr_model import force_resolution, voltage_to_force
from grasp_bag.writer import BagWriter


def run_cli(capsys, *argv):
    with pytest.raises(SystemExit) as exit_info:
        calibrate_cli.main(list(argv))
    out = capsys.readouterr()
    return exit_info.value.code, out.out, out.err


def test_cli_reads_a_calibration_bag(tmp_path, capsys):
    masses = np.arange(0, 1001, 100.0)
    step_s, rate = 1.0, 62.5
    writer = BagWriter(tmp_path / "calib_bag")
    cid = writer.add_topic("fsr/raw", "std_msgs/msg/Float64")
    Float64 = writer.typestore.types["std_msgs/msg/Float64"]
    t0 = 1_700_000_000_000_000_000
    per_step = int(step_s * rate)
    volts = simulate_readings(np.repeat(masses, per_step), "voltage", seed=4)
    for k, v in enumerate(volts):
        data = writer.typestore.serialize_cdr(Float64(data=float(v)), "std_msgs/msg/Float64")
        writer.write(cid, t0 + int(k * 1e9 / rate), bytes(data))
    writer.close()
    steps = tmp_path / "steps.csv"
    # skip 0.2 s after each change of mass (settling), as one would on the real rig
    steps.write_text(
        "start_s,end_s,mass_g\n"
        + "".join(
            f"{i * step_s + 0.2:.3f},{(i + 1) * step_s - 0.02:.3f},{m:g}\n"
            for i, m in enumerate(masses)
        )
    )
    out_yaml = tmp_path / "bag_cal.yaml"
    code, _out, err = run_cli(
        capsys,
        "--bag",
        str(tmp_path / "calib_bag"),
        "--steps",
        str(steps),
        "-o",
        str(out_yaml),
        "--no-plot",
    )
    assert code == 0, err
    cal = Calibration.load(out_yaml)
    assert cal.fit_stats["n_points"] == masses.size
    v = np.linspace(*cal.valid_range, 100)
    # window means average ~49 samples: the curve must match the model as well as above
    assert np.max(np.abs(cal.to_force(v) - voltage_to_force(v))) < float(force_resolution(1.0))
    bad_steps = tmp_path / "bad_steps.csv"
    bad_steps.write_text("start_s,end_s,mass_g\n50,51,100\n")
    code, _, err = run_cli(
        capsys, "--bag", str(tmp_path / "calib_bag"), "--steps", str(bad_steps), "-o", str(out_yaml)
    )
    assert code == 2 and "holds no fsr/raw message" in err
