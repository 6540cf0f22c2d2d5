"""One Euro smoothing: jitter down, little lag, causal, NaN-aware, deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from mocap.puppet.smoothing import OneEuro, OneEuroParams, OneEuroState, alpha, one_euro_step

FPS = 15.0


def run(xs: np.ndarray, params: OneEuroParams | None = None) -> np.ndarray:
    f = OneEuro(params)
    return np.stack([f(x, i / FPS) for i, x in enumerate(xs)])


def test_alpha_is_the_first_order_lowpass_factor():
    # tau = 1 / (2 pi fc); alpha = 1 / (1 + tau / dt)
    assert alpha(1.0, 1 / 15) == pytest.approx(1 / (1 + 15 / (2 * np.pi)))


def test_a_still_point_stays_put_and_jitter_shrinks():
    rng = np.random.default_rng(0)
    still = np.tile([[0.2, -0.1, 1.0]], (300, 1, 1))
    assert np.allclose(run(still), still)
    noisy = still + rng.normal(scale=0.01, size=still.shape)
    raw = np.std(noisy[50:] - still[50:])
    # the defaults are chosen for little lag (a walk's feet within 30 mm): 1 cm of
    # jitter, 0.4 m/s of apparent speed, opens the cutoff; a lower beta smooths more
    assert np.std(run(noisy)[50:] - still[50:]) < 0.75 * raw
    assert np.std(run(noisy, OneEuroParams(beta=2.0))[50:] - still[50:]) < 0.5 * raw


def test_fast_moves_lag_little():
    """A point moving at 2 m/s: One Euro's lag is far below a fixed low-pass at the
    same resting cutoff (whose steady lag is tau = 1 / (2 pi min_cutoff) seconds)."""
    t = np.arange(60) / FPS
    ramp = np.zeros((60, 1, 3))
    ramp[:, 0, 0] = 2.0 * t
    out = run(ramp)
    lag = ramp[-1, 0, 0] - out[-1, 0, 0]
    fixed = run(ramp, OneEuroParams(beta=0.0))
    assert lag < 0.05
    assert lag < 0.3 * (ramp[-1, 0, 0] - fixed[-1, 0, 0])


def test_causal_the_past_does_not_see_the_future():
    rng = np.random.default_rng(1)
    xs = rng.normal(size=(40, 14, 3))
    ys = xs.copy()
    ys[20:] += 5.0
    assert np.array_equal(run(xs)[:20], run(ys)[:20])


def test_nan_rows_pass_through_and_long_gaps_restart():
    p = OneEuroParams(reset_after=0.3)
    f = OneEuro(p)
    f(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), 0.0)
    y = f(np.array([[np.nan] * 3, [1.1, 1.0, 1.0]]), 1 / 15)
    assert np.all(np.isnan(y[0])) and np.all(np.isfinite(y[1]))
    # row 0 back after 2 frames (< reset_after): smoothed from its old state
    y = f(np.array([[0.1, 0.0, 0.0], [1.1, 1.0, 1.0]]), 2 / 15)
    assert 0.0 < y[0, 0] < 0.1
    # then unseen for 1 s: starts afresh at the raw value
    f(np.array([[np.nan] * 3, [1.1, 1.0, 1.0]]), 3 / 15)
    y = f(np.array([[0.5, 0.0, 0.0], [1.1, 1.0, 1.0]]), 1.2)
    assert y[0, 0] == 0.5


def test_pure_step_leaves_the_state_alone():
    s0 = OneEuroState.empty((2, 3))
    x = np.ones((2, 3))
    _, s1 = one_euro_step(x, 0.0, s0, OneEuroParams())
    assert np.all(np.isnan(s0.x)) and np.array_equal(s1.x, x)


@pytest.mark.parametrize("field,value", [("min_cutoff", 0.0), ("beta", -1.0),
                                         ("d_cutoff", float("nan"))])
def test_bad_settings_are_named(field, value):
    with pytest.raises(ValueError, match=field):
        OneEuroParams(**{field: value})
