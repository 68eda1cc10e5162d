"""Factorised joint distribution: fit, likelihood, sampling, conditional inference."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hf_analysis.joint import FactorisedJoint


@pytest.fixture(scope="module")
def model(analysis):
    return analysis.model


def _by_factor(predictions):
    return {p.factor: p for p in predictions}


def test_marginals_are_the_sample_moments(model, shipped):
    pred = _by_factor(model.condition({}))
    for f in ("RT", "SpV", "DP"):
        assert pred[f].source == "marginal"
        assert pred[f].mean == pytest.approx(shipped.frame[f].mean())
        assert pred[f].sd == pytest.approx(shipped.frame[f].std(ddof=1))
        assert pred[f].upper - pred[f].lower == pytest.approx(2 * 1.959964 * pred[f].sd)


def test_conditioning_shrinks_a_correlated_factor(model, shipped):
    before = _by_factor(model.condition({}))["SpV"]
    after = _by_factor(model.condition({"SpO": 35.0}))["SpV"]
    r = shipped.frame["SpO"].corr(shipped.frame["SpV"])
    assert after.source == "conditional"
    assert after.sd == pytest.approx(before.sd * np.sqrt(1 - r**2))
    assert after.upper - after.lower < before.upper - before.lower
    assert after.mean > before.mean  # SpO above its mean, r > 0


def test_conditioning_in_another_group_leaves_it_unchanged(model):
    before = _by_factor(model.condition({}))["SpV"]
    after = _by_factor(model.condition({"RT": 250.0, "GD": 50.0}))["SpV"]
    assert after == before


def test_given_factors_are_echoed(model):
    pred = _by_factor(model.condition({"RT": 310.0, "SpO": 22.0}))
    assert pred["RT"].source == "given" and pred["RT"].mean == 310.0
    assert len(pred) == 10


@pytest.mark.parametrize("given", [{"XX": 1.0}, {"RT": float("nan")}])
def test_bad_given_is_rejected(model, given):
    with pytest.raises(ValueError):
        model.condition(given)


def test_log_likelihood_is_sum_of_group_terms(model, shipped, analysis):
    ll = model.log_likelihood(shipped.frame)
    assert np.isfinite(ll)
    assert ll < analysis.full_gaussian_log_likelihood  # nested model, fewer parameters
    assert model.n_parameters == 9 + 5 + 5 + 2 + 2 + 2


def test_sampling_reproduces_the_group_covariance(model):
    draws = model.sample(20000, seed=3)
    r = draws.corr()
    assert r.loc["SpO", "SpV"] == pytest.approx(0.671, abs=0.02)
    assert abs(r.loc["RT", "SpO"]) < 0.03  # independent groups


def test_model_round_trips_through_json(model):
    again = FactorisedJoint.from_dict(json.loads(json.dumps(model.to_dict())))
    assert again.condition({"SpO": 30.0}) == model.condition({"SpO": 30.0})


def test_kde_model_conditions_and_shrinks(shipped):
    kde = FactorisedJoint.fit(shipped.frame, [("SpO", "SpV", "VP"), ("RT",)], kind="kde")
    assert np.isfinite(kde.log_likelihood(shipped.frame))
    before = _by_factor(kde.condition({}))["SpV"]
    after = _by_factor(kde.condition({"SpO": 35.0}))["SpV"]
    assert after.upper - after.lower < before.upper - before.lower
    assert before.lower < after.mean < before.upper
    again = FactorisedJoint.from_dict(json.loads(json.dumps(kde.to_dict())))
    assert again.condition({"SpO": 35.0})[1].mean == pytest.approx(after.mean)
