"""Elo by maximum likelihood recovers known ratings from synthetic games."""

from __future__ import annotations

import numpy as np
import pytest

from videoworld.evaluate.elo import expected_score, fit_elo


def _simulate(ratings: dict[str, float], games_per_pair: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    names = list(ratings)
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            p = expected_score(ratings[a], ratings[b])
            for _ in range(games_per_pair):
                out.append((a, b, float(rng.random() < p)))
    return out


def test_recovers_known_ratings():
    truth = {"anchor": 1800.0, "weak": 1500.0, "mid": 1700.0, "strong": 2000.0}
    est = fit_elo(_simulate(truth, 400), anchor="anchor", anchor_elo=1800.0, prior_sd=5000.0)
    assert est["anchor"].elo == 1800.0
    for name, elo in truth.items():
        assert abs(est[name].elo - elo) < 40, (name, est[name])
        if name != "anchor":  # within ~3 standard deviations
            assert abs(est[name].elo - elo) < 1.6 * est[name].half_width, (name, est[name])
            assert 10 < est[name].half_width < 60


def test_intervals_cover_the_truth_95_percent():
    truth = {"anchor": 1800.0, "weak": 1500.0, "mid": 1700.0, "strong": 2000.0}
    hits = total = 0
    for seed in range(40):
        est = fit_elo(_simulate(truth, 200, seed), anchor="anchor", prior_sd=5000.0)
        for name, elo in truth.items():
            if name != "anchor":
                hits += est[name].lo < elo < est[name].hi
                total += 1
    assert 0.88 <= hits / total <= 1.0, hits / total


def test_interval_shrinks_with_more_games():
    truth = {"anchor": 1800.0, "x": 1900.0}
    few = fit_elo(_simulate(truth, 20), anchor="anchor")["x"]
    many = fit_elo(_simulate(truth, 500), anchor="anchor")["x"]
    assert many.half_width < few.half_width / 3


def test_perfect_record_stays_finite():
    games = [("random", "anchor", 0.0)] * 30
    est = fit_elo(games, anchor="anchor", anchor_elo=1800.0)
    assert np.isfinite(est["random"].elo) and est["random"].elo < 1300


def test_draws_mean_equal_strength():
    est = fit_elo([("a", "anchor", 0.5)] * 50, anchor="anchor", anchor_elo=1000.0)
    assert est["a"].elo == pytest.approx(1000.0, abs=1e-6)


def test_anchor_must_play():
    with pytest.raises(ValueError, match="anchor"):
        fit_elo([("a", "b", 1.0)], anchor="c")
