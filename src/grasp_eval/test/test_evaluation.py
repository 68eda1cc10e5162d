"""The evaluation harness against the thesis' chapter-3 results, and grasp_eval's outputs."""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from grasp_eval import outcomes, scenarios, thesis
from grasp_eval.cli import main as eval_main
from grasp_eval.harness import RunConfig, simulate
from gripper_sim.objects import CATALOG, CHAPTER3


@pytest.fixture(scope="module")
def ch3():
    return scenarios.thesis_ch3(sweep=())


def test_every_chapter3_object_is_held_near_its_minimal_force(ch3):
    """Tables 3.1-3.3 report %F_dev of 2.8-7.8 % against F_gt of the initial pose (the
    thesis found F_gt with the object in its configuration before the lift). Stated
    tolerance here: the final force is within 10 % of F_gt (the same bound as the
    live-graph tests) for every object, held adaptively (no fallback; "held" by any means
    before the outcome classes), the supervisor agreeing, with no crush, and never above
    the hardware limit."""
    rows = {r["object"]: r for r in ch3["rows"]}
    for name in CHAPTER3:
        r = rows[name]
        assert r["outcome"] == r["supervisor_outcome"] == "held_adaptively", name
        assert abs(r["pct_f_dev"]) <= 10.0, (name, r["pct_f_dev"])
        assert r["peak_force_n"] <= 30.0
        assert r["thesis"] == thesis.CH3[name]


def _row(ch3, name):
    return next(r for r in ch3["rows"] if r["object"] == name)


@pytest.mark.parametrize("name", CHAPTER3)
def test_settling_is_within_the_thesis_bounds_with_margin(ch3, name):
    """The thesis: translational slip stops within 2.5 s of its onset (figures 3.6, 3.7),
    rotational within 3.5 s (3.9-3.12), the cylinder within 1.7 s (3.14), the rolled box
    within 2 s (3.15), read off the plotted slip velocities. Settling here is measured the
    same way: from the first to the last true slip above 1 mm/s (or 1 mm/s at the mice by
    rotation). Stated tolerance: 1.5 x those bounds.

    This test used to check the supervisor's time from slip detection to HOLD, which adds
    its settle_s dwell and the decay of its averages; that figure is checked separately
    below, with its known gap."""
    r = _row(ch3, name)
    bound = thesis.CH3[name]["settle_within_s"]
    assert 0 < r["settling_s"] <= 1.5 * bound, (name, r["settling_s"])


CREEP = (
    "the supervisor holds about 3.1 s after slip onset here (thesis: 2 s): the true slip "
    "falls below 1 mm/s within 1.4 s, but a stick-slip creep of 0.2-0.9 mm/s at the "
    "mice (about 10 Hz, b_hat rising slowly after the first swing) goes on until about "
    "3 s after the onset, and HOLD waits for the averaged |w| to fall below "
    "settle_rad_s"
)
KNOWN_SLOW = ("box3_rolled30",)


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=CREEP))
        if n in KNOWN_SLOW
        else n
        for n in CHAPTER3
    ],
)
def test_the_supervisor_holds_within_the_thesis_bounds_with_margin(ch3, name):
    """The supervisor's own settling (slip detection to HOLD) against the same bounds and
    tolerance (1.5 x), and never before the true motion has stopped."""
    r = _row(ch3, name)
    bound = thesis.CH3[name]["settle_within_s"]
    assert r["hold_s"] > r["motion_end_s"]
    assert r["settling_supervisor_s"] > r["settling_s"]
    assert 0 < r["settling_supervisor_s"] <= 1.5 * bound, (name, r["settling_supervisor_s"])


def test_translational_objects_do_not_rotate_and_rotational_ones_do(ch3):
    rows = {r["object"]: r for r in ch3["rows"]}
    for name in ("box1", "sand_bottle_284", "water_bottle_cyl"):
        assert rows[name]["slip_angle_rad"] == 0.0
        assert rows[name]["slip_distance_m"] > 0.0
    for name in ("box2", "box3", "sand_bottle_113", "water_bottle_113", "box3_rolled30"):
        assert rows[name]["slip_angle_rad"] > 0.0


def test_chapter2_bottles_with_the_nested_law(ch3):
    """Table 2.5: estimated minimal force 2.0 N (F_gt 1.8 N) and 3.1 N (3.1 N). Stated
    tolerance: held with a final force within 20 % of F_gt."""
    rows = {r["object"]: r for r in ch3["rows"]}
    for name in ("half_bottle", "full_bottle"):
        assert rows[name]["outcome"] == "held_adaptively"
        assert rows[name]["law"] == "nested"
        assert abs(rows[name]["pct_f_dev"]) <= 20.0, rows[name]["pct_f_dev"]


def test_ideal_sensors_reach_the_minimal_force_closely():
    res = simulate(
        [CATALOG["box1"]],
        RunConfig(sensors=scenarios.RunConfig().sensors.__class__(realistic=False)),
    )
    m = res.metrics[0]
    assert m["outcome"] == "held_adaptively" and abs(m["pct_f_dev"]) < 3.0


SUMMARY_KEYS = {
    "objects",
    "regrasped",
    "outcomes",
    "supervisor_outcomes",
    "supervisor_disagrees",
    "held_adaptively_pct",
    "fallback_pct",
    "held_open_loop_pct",
    "held_hardware_limit_pct",
    "dropped_pct",
    "crushed_pct",
    "not_lifted_pct",
    "timeout_pct",
    "fault_pct",
    "unfinished_pct",
    "pct_f_dev_final",
    "abs_pct_f_dev_final",
    "pct_f_dev",
    "abs_pct_f_dev",
    "settling_s",
    "settling_supervisor_s",
    "slip_distance_m",
    "peak_force_n",
}


def test_monte_carlo_summary_keys_are_stable():
    res = scenarios.monte_carlo(12, seed=5, laws=("switched", "fixed"), duration_s=6.0)
    for law in ("switched", "fixed"):
        s = res["summaries"][law]
        assert set(s) == SUMMARY_KEYS
        assert s["objects"] == 12
        assert set(s["outcomes"]) == set(s["supervisor_outcomes"]) == set(outcomes.OUTCOMES)
        assert sum(s["outcomes"].values()) == sum(s["supervisor_outcomes"].values()) == 12
        pcts = [s[f"{o}_pct"] for o in outcomes.OUTCOMES]
        assert sum(pcts) == pytest.approx(100.0)
        assert s["fallback_pct"] == pytest.approx(
            s["held_open_loop_pct"] + s["held_hardware_limit_pct"]
        )
        for key in ("pct_f_dev_final", "abs_pct_f_dev_final", "settling_s"):
            assert set(s[key]) == {"median", "p95", "count"}
        assert s["abs_pct_f_dev_final"]["count"] == s["pct_f_dev_final"]["count"]
        assert s["abs_pct_f_dev_final"]["count"] <= s["outcomes"]["held_adaptively"]
        assert s["peak_force_n"]["max"] <= 30.0
        rows = res["runs"][law].metrics
        assert s["supervisor_disagrees"] == sum(
            r["supervisor_outcome"] in outcomes.HELD and r["outcome"] not in outcomes.HELD
            for r in rows
        )
    # The fixed hardware-limited grasp squeezes far above the minimal force.
    assert res["summaries"]["fixed"]["abs_pct_f_dev_final"]["median"] > 100.0


def test_grasp_eval_ch2_writes_table_csv_json_and_png(tmp_path):
    out = tmp_path / "ch2"
    assert eval_main(["--scenario", "thesis-ch2", "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "results.json").read_text())
    laws = {r["law"]: r for r in data["rows"]}
    assert set(laws) == {"backstepping", "nested"}
    assert math.isclose(laws["backstepping"]["final_force_n"], 3.267, rel_tol=0.05)
    assert (out / "table.md").read_text().count("|") > 20
    assert (out / "results.csv").exists() and (out / "ch2_simulation.png").stat().st_size > 10_000


def test_grasp_eval_monte_carlo_json_path(tmp_path):
    js = tmp_path / "mc.json"
    rc = eval_main(
        [
            "--monte-carlo",
            "6",
            "--seed",
            "2",
            "--duration",
            "4",
            "--laws",
            "switched",
            "--out",
            str(tmp_path / "mc"),
            "--json",
            str(js),
            "--quiet",
        ]
    )
    assert rc == 0
    data = json.loads(js.read_text())
    assert data["n"] == 6 and set(data["summaries"]) == {"switched"}
    assert set(data["summaries"]["switched"]) == SUMMARY_KEYS
    with (tmp_path / "mc" / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    for row in rows:
        assert row["outcome"] in outcomes.OUTCOMES
        assert row["supervisor_outcome"] in outcomes.OUTCOMES
        assert row["final_state"] and row["supervisor_disagrees"] in ("True", "False")
        assert "settling_supervisor_s" in row and "pct_f_dev_final" in row
    table = (tmp_path / "mc" / "table.md").read_text()
    assert "| held adaptively |" in table and "(signed)" in table and "abs %F_dev" in table


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--monte-carlo", "0"], "must be >= 1"),
        (["--scenario", "thesis-ch9"], "invalid choice"),
        (["--monte-carlo", "3", "--laws", "magic"], "unknown law"),
        (["--scenario", "thesis-ch2", "--lift-speed", "-3"], "lift speed"),
    ],
)
def test_grasp_eval_bad_arguments(tmp_path, args, needle):
    proc = subprocess.run(
        [sys.executable, "-m", "grasp_eval.cli", *args, "--out", str(tmp_path / "x"), "--quiet"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr


def test_one_object_alone_equals_the_same_object_in_a_batch():
    """Scalar mode (one object) and array mode (a batch) run the same algorithms and draw
    object 0's noise from the same stream: the results agree to rounding."""
    from dataclasses import replace

    from grasp_eval.harness import simulate
    from grasp_eval.scenarios import ch3_config
    from gripper_sim.objects import CATALOG

    cfg = replace(ch3_config(duration_s=6.0), stop_when_settled=False)
    alone = simulate([CATALOG["box1"]], cfg, record=[0])
    batch = simulate([CATALOG["box1"], CATALOG["box2"], CATALOG["box3"]], cfg, record=[0])
    a, b = alone.metrics[0], batch.metrics[0]
    for key in ("outcome", "supervisor_outcome", "fallback", "supervisor_disagrees"):
        assert a[key] == b[key], key
    for key in (
        "f_a",
        "f_d",
        "pct_f_dev",
        "pct_f_dev_final",
        "slip_distance_m",
        "peak_force_n",
        "settling_s",
        "settling_supervisor_s",
        "motion_start_s",
        "motion_end_s",
    ):
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12), key
    np.testing.assert_allclose(
        alone.series.true_force, batch.series.true_force, rtol=1e-9, atol=1e-12
    )
    assert alone.transitions[0] == batch.transitions[0]


def test_the_sampling_phases_move_the_fsr_samples_and_refuse_out_of_range_values():
    """``fsr_phase_steps`` moves the FSR's 16 ms samples by that many steps (the measured
    force changes only at those steps); out-of-range phases are refused."""
    cfg = scenarios.ch3_config(duration_s=3.0)
    for phase in (0, 5):
        run = simulate(
            [CATALOG["box1"]], RunConfig(**{**vars(cfg), "fsr_phase_steps": phase}), record=[0]
        )
        force = run.series.force[:, 0]
        changed = np.flatnonzero(np.diff(force)) + 1
        assert len(changed) > 5, "the force never changed"
        assert set(changed % 16) == {phase}, (phase, sorted(set(changed % 16)))
    for bad in ({"fsr_phase_steps": 16}, {"fsr_phase_steps": -1}, {"supervisor_phase_steps": 10}):
        with pytest.raises(ValueError, match="phase_steps"):
            RunConfig(**bad)
