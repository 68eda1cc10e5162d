"""The ten human factors of chapter 4, their order, tests and (synthetic-data) units."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Factor:
    """One measured human factor (thesis section "Measurement of Human Factors")."""

    name: str
    label: str
    test: str
    unit: str


FACTOR_INFO: tuple[Factor, ...] = (
    Factor("RT", "Reaction time", "simple visual reaction time test", "ms"),
    Factor("SpO", "Spatial orientation", "Cube Comparison test", "score (right minus wrong)"),
    Factor("SpV", "Spatial visualisation", "Paper Folding test", "score (right minus wrong/4)"),
    Factor(
        "VP",
        "Visual perception",
        "Motor-Free Visual Perception Test (MVPT)",
        "standard score (norm mean 100, SD 15)",
    ),
    Factor("WM", "Working memory", "NAB backward digit span", "digits (longest span)"),
    Factor("GD", "Gross dexterity", "Purdue Pegboard (right + left + both hands)", "pins"),
    Factor("FD", "Fine dexterity", "Purdue Pegboard assembly", "pieces in 60 s"),
    Factor("WV", "Weakest vision", "Snellen chart, worse eye", "decimal acuity (1.0 = 20/20)"),
    Factor("SV", "Strongest vision", "Snellen chart, better eye", "decimal acuity (1.0 = 20/20)"),
    Factor("DP", "Depth perception", "Randot Stereotest", "log10 stereo threshold (arcsec)"),
)

FACTORS: tuple[str, ...] = tuple(f.name for f in FACTOR_INFO)
"""Column names in the order of tables 4.2-4.8."""

INFO_BY_NAME: dict[str, Factor] = {f.name: f for f in FACTOR_INFO}
