"""Normalisation and the piecewise-linear basis of one lambda per fluent.

A lambda is stored by its knot positions t_0 < ... < t_{K-1} on the normalised fluent
z = (f - lo) / (hi - lo) and its values theta_k at the knots, with theta_0 = 0 (a constant
per fluent does not change any ranking). Written in increments d_k = theta_{k+1} - theta_k,
lambda(z) = sum_k d_k * ramp_k(z) with ramp_k(z) = clip((z - t_k) / (t_{k+1} - t_k), 0, 1),
so U is linear in d and the fit is a linear ranking SVM in d.

Outside the training range a piecewise lambda is held constant (a state beyond every
demonstration gets no more credit than the furthest one did). The linear rankSVM baseline
is the special case K = 2 with linear extrapolation.
"""

import numpy as np

MAX_KNOTS = 100   # knots per lambda: more pieces than a demonstration set can rank
PLACEMENTS = ("uniform", "quantile")


def normaliser(values):
    """Min-max range of each column; a constant column gets scale 1 (it ranks nothing)."""
    lo = values.min(axis=0)
    hi = values.max(axis=0)
    hi = np.where(hi - lo > 1e-12, hi, lo + 1.0)
    return lo, hi


def normalise(values, lo, hi):
    return (np.asarray(values, float) - lo) / (hi - lo)


def knot_positions(z_column, n_knots, placement="uniform"):
    """Knots on the normalised axis: evenly spaced on [0, 1], or at training quantiles."""
    if not 2 <= n_knots <= MAX_KNOTS:
        raise ValueError(f"a piecewise-linear function needs 2 to {MAX_KNOTS} knots")
    if placement == "uniform":
        return np.linspace(0.0, 1.0, n_knots)
    if placement == "quantile":
        t = np.quantile(z_column, np.linspace(0.0, 1.0, n_knots))
        t[0], t[-1] = 0.0, 1.0
        t = np.unique(np.round(t, 9))
        return t if len(t) >= 2 else np.array([0.0, 1.0])
    raise ValueError(f"unknown knot placement {placement!r} (uniform or quantile)")


def ramp_features(z, knots, extrapolate=False):
    """(n, K-1) ramp features of one normalised fluent column."""
    z = np.asarray(z, float)[:, None]
    t0, t1 = knots[:-1][None, :], knots[1:][None, :]
    r = (z - t0) / (t1 - t0)
    if not extrapolate:
        return np.clip(r, 0.0, 1.0)
    # Linear extrapolation: first ramp may go below 0, last above 1, inner ones clip.
    out = np.clip(r, 0.0, 1.0)
    out[:, 0] = np.where(z[:, 0] < knots[0], r[:, 0], out[:, 0])
    out[:, -1] = np.where(z[:, 0] > knots[-1], r[:, -1], out[:, -1])
    return out


def evaluate_lambda(z, knots, values, extrapolate=False):
    """lambda(z) from knots and knot values (values[0] is 0 by construction)."""
    z = np.asarray(z, float)
    y = np.interp(z, knots, values)
    if extrapolate:
        lo_slope = (values[1] - values[0]) / (knots[1] - knots[0])
        hi_slope = (values[-1] - values[-2]) / (knots[-1] - knots[-2])
        y = np.where(z < knots[0], values[0] + (z - knots[0]) * lo_slope, y)
        y = np.where(z > knots[-1], values[-1] + (z - knots[-1]) * hi_slope, y)
    return y


def second_differences(knots):
    """(K-2, K-1) matrix S with S @ d the second differences of the knot values of one
    lambda, from its increments d: h * (d_k / h_k - d_{k-1} / h_{k-1}) for the inner knots,
    h the mean knot spacing (on uniform knots exactly theta_{k+1} - 2 theta_k + theta_{k-1}).
    A smoothness penalty on ||S d||^2 is the discrete form of the integral of lambda''^2
    that regularises lambda as a function rather than each knot alone (paper eq. 2)."""
    h = np.diff(np.asarray(knots, float))
    k = len(h)
    S = np.zeros((max(k - 1, 0), k))
    for i in range(k - 1):
        S[i, i], S[i, i + 1] = -h.mean() / h[i], h.mean() / h[i + 1]
    return S
