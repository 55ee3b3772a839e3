"""GP models of a stage's constraint columns, the certified (safe) set and SafeOpt's expanders.

The numerics of the ``safe-bo`` backend (:mod:`tuners.backends.safe_bo`; the design and the
guarantees are in docs/decisions/safe-bo.md):

* the *transform* a told column's model sees (:meth:`tuners.gp.columns.Column.to_model`):
  ``log(1 + metric)`` for a ``<=`` bound on a non-negative metric (an overshoot spans 0 to
  3,500 % over the attitude boxes, its log a few units), the metric itself otherwise. The
  transform is strictly increasing, so ``t(metric) <= t(bound)`` is exactly the constraint;
  columns of one metric share one model (the specification's ``overshoot<=10`` and the
  envelope's ``overshoot<=50``).
* :func:`metric_targets` - the transformed values of a metric's model, a crash, a NaN and +inf
  (an unmeasured metric) all set to a cap above every bound: unsafe data, never dropped.
* :func:`fit_metric` - the GP of one metric: a constant prior mean at its tightest safety bound
  (an unexplored point is as likely unsafe as safe), MAP hyperparameters, no standardisation.
* :func:`within` - the candidates within an L-infinity radius of some point (the step and the
  Lipschitz rules); :func:`data_window` - the rows the GPs see in high dimension.
* :func:`expansion_counts` - per candidate expander, how many uncertified candidates an
  optimistic observation there (at its lower confidence bound) would certify: Sui et al. 2015's
  expanders, computed by a rank-one update of every model's posterior.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import cholesky, solve_triangular

from tuners.gp.columns import Column
from tuners.gp.hyper import Hyper
from tuners.gp.map_hyper import HyperPrior, fit_map_hyper
from tuners.gp.posterior import Posterior, matern52

__all__ = ["Metric", "cap_of", "metric_targets", "fit_metric", "posterior_cov", "expansion_counts", "within", "data_window"]

#: How far above the highest bound (transformed units) a crash, NaN or +inf is put: e^3 - 1 =
#: 19 times the bound plus one on the log scale (an overshoot of 1,000 % against 50 %).
CAP = 3.0


class Metric:
    """The columns of one metric, its model's prior mean and its last hyperparameters."""

    def __init__(self, columns: list[Column]) -> None:
        self.columns = columns
        safety = [c.t_bound for c in columns if c.kind == "envelope"]
        self.safety_bound = min(safety) if safety else None
        self.prior_mean = self.safety_bound if safety else min(c.t_bound for c in columns)
        self.spec_bounds = [c.t_bound for c in columns if c.kind == "specification"]
        self.hyper: Hyper | None = None
        #: the model's targets of every observed row (the last fit's)
        self.targets: np.ndarray = np.empty(0)


def cap_of(columns: Sequence[Column]) -> float:
    """The value a crash, NaN or +inf takes in the model of ``columns`` (one metric)."""
    top = max(c.t_bound for c in columns)
    scale = 1.0 if columns[0].log else max(1.0, max(abs(c.t_bound) for c in columns))
    return top + CAP * scale


def metric_targets(columns: Sequence[Column], values: np.ndarray, crashed: np.ndarray) -> np.ndarray:
    """The model's targets of one metric: its transformed values, capped, a crashed row at the cap.

    Parameters
    ----------
    columns : sequence of Column
        The columns of one metric (one key); the first one's values are used (they agree).
    values : ndarray, shape (n, m)
        Told values.
    crashed : ndarray of bool, shape (n,)

    Returns
    -------
    ndarray, shape (n,)
        Finite; at most :func:`cap_of` ``(columns)``.
    """
    cap = cap_of(columns)
    t = columns[0].to_model(values[:, columns[0].index])
    t = np.where(crashed, cap, t)
    return np.minimum(np.nan_to_num(t, nan=cap, posinf=cap), cap)


def fit_metric(x: np.ndarray, y: np.ndarray, prior_mean: float, prior: HyperPrior, init: Hyper | None) -> tuple[Posterior, Hyper]:
    """The GP of one metric (prior mean ``prior_mean``, MAP hyperparameters warm-started at ``init``)."""
    h = fit_map_hyper(x, y - prior_mean, prior=prior, init=init, fresh=init is None or len(y) % 10 == 0)
    return Posterior(x, y, h.length_scale, h.signal_var, h.noise_var, mean=prior_mean), h


def posterior_cov(post: Posterior, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The latent posterior covariance between the rows of ``a`` (p, d) and ``b`` (q, d), shape (p, q)."""
    k = matern52(post.x, post.x, post.length_scale, post.signal_var)
    k[np.diag_indices_from(k)] += post.noise_var
    jitter = 0.0
    for _ in range(6):
        try:
            chol = cholesky(k + jitter * np.eye(len(k)), lower=True, check_finite=False)
            break
        except np.linalg.LinAlgError:
            jitter = max(1e-10, 10 * jitter) * post.signal_var
    va = solve_triangular(chol, matern52(post.x, a, post.length_scale, post.signal_var), lower=True, check_finite=False)
    vb = solve_triangular(chol, matern52(post.x, b, post.length_scale, post.signal_var), lower=True, check_finite=False)
    return matern52(a, b, post.length_scale, post.signal_var) - va.T @ vb


def expansion_counts(
    posts: Sequence[Posterior], bounds: Sequence[float], expanders: np.ndarray, outside: np.ndarray, beta: float
) -> np.ndarray:
    """Per expander, the number of ``outside`` points certified after an optimistic observation there.

    Each model ``posts[i]`` (safe iff its latent function is <= ``bounds[i]``) is told the
    expander's lower confidence bound ``mu - beta sd`` as a noisy observation; an outside point
    counts if its upper confidence bound ``mu + beta sd`` is then <= the bound in every model
    (Sui et al. 2015, the set G of expanders).

    Parameters
    ----------
    posts : sequence of Posterior
    bounds : sequence of float
    expanders : ndarray, shape (p, d)
        Certified candidates.
    outside : ndarray, shape (q, d)
        Uncertified candidates.
    beta : float

    Returns
    -------
    ndarray of int, shape (p,)
    """
    ok = np.ones((len(expanders), len(outside)), dtype=bool)
    for post, bound in zip(posts, bounds):
        mu_e, var_e = post.predict(expanders)
        mu_z, var_z = post.predict(outside)
        cov = posterior_cov(post, expanders, outside)  # (p, q)
        denom = (var_e + post.noise_var)[:, None]
        shift = -beta * np.sqrt(var_e)[:, None]  # observed lower bound minus the mean
        mu_new = mu_z[None, :] + cov / denom * shift
        var_new = np.maximum(var_z[None, :] - cov * cov / denom, 0.0)
        ok &= mu_new + beta * np.sqrt(var_new) <= bound
    return ok.sum(axis=1)


def within(points: np.ndarray, cand: np.ndarray, radius: float | np.ndarray) -> np.ndarray:
    """True for each candidate within L-infinity distance ``radius`` (one, or one per point) of some point.

    Parameters
    ----------
    points : ndarray, shape (k, d)
    cand : ndarray, shape (n, d)
    radius : float or ndarray of shape (k,)
        Unit-cube widths; a negative radius admits nothing.
    """
    r = np.broadcast_to(np.asarray(radius, dtype=float), (len(points),))
    ok = np.zeros(len(cand), bool)
    for p, rp in zip(points, r):
        ok |= np.abs(cand - p).max(axis=1) <= rp
    return ok


def data_window(x: np.ndarray, center: np.ndarray, unsafe: np.ndarray, window: int, recent: int) -> np.ndarray:
    """The rows a windowed GP sees: the ``window`` nearest ``center`` (L-infinity), the ``recent`` newest, every unsafe one.

    Every row while there are at most ``window + recent``. A candidate far from the window's data
    is at the prior, so dropping rows never certifies more where they were (the unsafe ones are kept).
    """
    n = len(x)
    if n <= window + recent:
        return np.arange(n)
    near = np.argsort(np.abs(x - center).max(axis=1), kind="stable")[:window]
    return np.union1d(np.union1d(near, np.flatnonzero(unsafe)), np.arange(n - recent, n))
