"""Causal smoothing for live use: the One Euro filter (Casiez, Roussel, Vogel, CHI 2012).

An adaptive low-pass filter: at low speed a low cutoff removes jitter, at high speed
the cutoff rises with the speed so fast moves are not lagged. Per frame::

    dx    = (x - x_prev) / dt                      derivative of the raw signal
    dx_s  = lowpass(dx, alpha(d_cutoff))           smoothed derivative
    fc    = min_cutoff + beta * |dx_s|             adaptive cutoff, Hz
    x_s   = lowpass(x, alpha(fc))                  the output
    alpha(fc) = 1 / (1 + tau / dt),  tau = 1 / (2 pi fc)

Here a *row* is one point (a landmark's x, y, z): the speed ``|dx_s|`` is the norm of
the row's velocity (m/s for positions), so the three coordinates share one cutoff.
A NaN row passes through as NaN and leaves that row's state untouched; a row that
comes back after more than ``reset_after`` seconds starts afresh (no smoothing across
a long gap). Time comes from the caller (each sample's timestamp): nothing reads a clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap.errors import InputError


@dataclass(frozen=True)
class OneEuroParams:
    """One Euro settings; the defaults suit landmarks in metres at 15 fps.

    Attributes:
        min_cutoff: cutoff at rest, Hz (lower: less jitter, more lag when slow).
        beta: cutoff increase per unit of speed, Hz per (m/s) (higher: less lag
            when fast).
        d_cutoff: cutoff of the derivative's own low-pass, Hz.
        reset_after: a row unseen for longer than this, seconds, restarts unsmoothed.
    """

    min_cutoff: float = 1.0
    beta: float = 8.0
    d_cutoff: float = 1.0
    reset_after: float = 0.5

    def __post_init__(self) -> None:
        for name in ("min_cutoff", "d_cutoff", "reset_after"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"OneEuroParams: field '{name}': expected > 0, got {v!r}")
        if not (np.isfinite(self.beta) and self.beta >= 0):
            raise InputError(f"OneEuroParams: field 'beta': expected >= 0, got {self.beta!r}")


def alpha(cutoff: np.ndarray | float, dt: np.ndarray | float) -> np.ndarray:
    """Smoothing factor in (0, 1] of a first-order low-pass at ``cutoff`` Hz, step ``dt`` s."""
    tau = 1.0 / (2.0 * np.pi * np.asarray(cutoff, dtype=np.float64))
    return 1.0 / (1.0 + tau / np.asarray(dt, dtype=np.float64))


@dataclass
class OneEuroState:
    """Per row: the last output (N, D), the last smoothed derivative (N, D) and the
    time of the last sample (N,), seconds (NaN: never seen)."""

    x: np.ndarray
    dx: np.ndarray
    t: np.ndarray

    @classmethod
    def empty(cls, shape: tuple[int, int]) -> OneEuroState:
        n, d = shape
        return cls(np.full((n, d), np.nan), np.zeros((n, d)), np.full(n, np.nan))


def one_euro_step(
    x: np.ndarray, t: float, state: OneEuroState, params: OneEuroParams
) -> tuple[np.ndarray, OneEuroState]:
    """Filter one sample.

    Args:
        x: (N, D) float64 sample (e.g. (14, 3) landmarks, metres); NaN rows = missing.
        t: its time, seconds (strictly increasing from sample to sample).
        state: the state after the previous sample (:meth:`OneEuroState.empty` first).
    Returns:
        ``(y, new_state)``: y (N, D) float64 filtered, NaN where ``x`` is.
    """
    x = np.asarray(x, dtype=np.float64)
    seen = np.all(np.isfinite(x), axis=1)
    dt = t - state.t
    fresh = seen & ~(np.isfinite(dt) & (dt > 1e-9) & (dt <= params.reset_after))
    run = seen & ~fresh
    y = np.full_like(x, np.nan)
    new = OneEuroState(state.x.copy(), state.dx.copy(), state.t.copy())
    y[fresh] = x[fresh]
    new.x[fresh], new.dx[fresh], new.t[fresh] = x[fresh], 0.0, t
    if np.any(run):
        dtr = dt[run][:, None]
        raw_dx = (x[run] - state.x[run]) / dtr
        dx = state.dx[run] + alpha(params.d_cutoff, dtr) * (raw_dx - state.dx[run])
        speed = np.linalg.norm(dx, axis=1, keepdims=True)
        a = alpha(params.min_cutoff + params.beta * speed, dtr)
        y[run] = state.x[run] + a * (x[run] - state.x[run])
        new.x[run], new.dx[run], new.t[run] = y[run], dx, t
    return y, new


class OneEuro:
    """Thin state around :func:`one_euro_step` for a stream of (N, D) samples."""

    def __init__(self, params: OneEuroParams | None = None) -> None:
        self.params = params or OneEuroParams()
        self.state: OneEuroState | None = None

    def reset(self) -> None:
        self.state = None

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        """Filter sample ``x`` (N, D) taken at ``t`` seconds; returns (N, D)."""
        x = np.asarray(x, dtype=np.float64)
        if self.state is None or self.state.x.shape != x.shape:
            self.state = OneEuroState.empty(x.shape)
        y, self.state = one_euro_step(x, t, self.state, self.params)
        return y
