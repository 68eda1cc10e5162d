"""Values the thesis publishes, typed in from its tables and text, for side-by-side reports."""

from __future__ import annotations

# Tables 3.1-3.3: F_d, F_a, F_gt, F_dev, %F_dev (N, N, N, N, %), deformation, and the
# settling time bound the text gives for the experiment ("within X s following slip").
CH3 = {
    "box1": dict(
        f_d=5.55,
        f_a=5.38,
        f_gt=5.10,
        f_dev=0.28,
        pct=5.49,
        deformation="none",
        settle_within_s=2.5,
        table="3.1",
    ),
    "sand_bottle_284": dict(
        f_d=4.59,
        f_a=4.36,
        f_gt=4.20,
        f_dev=0.16,
        pct=3.80,
        deformation="none",
        settle_within_s=2.5,
        table="3.1",
    ),
    "box2": dict(
        f_d=4.05,
        f_a=3.54,
        f_gt=3.30,
        f_dev=0.24,
        pct=7.27,
        deformation="none",
        settle_within_s=3.5,
        table="3.2",
    ),
    "box3": dict(
        f_d=5.98,
        f_a=5.55,
        f_gt=5.40,
        f_dev=0.15,
        pct=2.78,
        deformation="low",
        settle_within_s=3.5,
        table="3.2",
    ),
    "sand_bottle_113": dict(
        f_d=6.79,
        f_a=7.03,
        f_gt=6.80,
        f_dev=0.23,
        pct=3.38,
        deformation="none",
        settle_within_s=3.5,
        table="3.2",
    ),
    "water_bottle_113": dict(
        f_d=8.49,
        f_a=8.62,
        f_gt=8.00,
        f_dev=0.62,
        pct=7.75,
        deformation="low",
        settle_within_s=3.5,
        table="3.2",
    ),
    "water_bottle_cyl": dict(
        f_d=4.36,
        f_a=4.35,
        f_gt=4.10,
        f_dev=0.25,
        pct=6.1,
        deformation="none",
        settle_within_s=1.7,
        table="3.3",
    ),
    "box3_rolled30": dict(
        f_d=4.57,
        f_a=4.14,
        f_gt=4.0,
        f_dev=0.14,
        pct=3.5,
        deformation="none",
        settle_within_s=2.0,
        table="3.3",
    ),
}

# Chapter 2 simulation (text under table 2.4, figure 2.6): the backstepping law.
CH2_SIM = dict(immobilised_s=0.5, slip_distance_m=0.021, peak_gripper_speed_m_s=0.023, f_gt=3.26)
# The law of [19] (figure 2.7), for reference in reports.
CH2_SIM_REF19 = dict(immobilised_s=0.6, slip_distance_m=0.0228, peak_gripper_speed_m_s=0.020)
# Table 2.5: actual and estimated minimal force of the two bottles.
CH2_BOTTLES = {
    "half_bottle": dict(f_gt=1.8, estimated=2.0),
    "full_bottle": dict(f_gt=3.1, estimated=3.1),
}

# Deformation labels of the thesis mapped to our deformation in mm.
DEFORMATION_MM = {"none": (0.0, 1.0), "low": (1.0, 5.0)}


def deformation_label(mm: float) -> str:
    """Return the thesis' word for a deformation: none (< 1 mm), low (1-5 mm), high."""
    if mm < 1.0:
        return "none"
    return "low" if mm <= 5.0 else "high"
