"""Probability of feasibility from one GP per constrained metric, for the constrained ``bo``.

A constrained backend is told constraint values ``c`` (``<= 0`` met) in columns named
``<metric><op><bound>`` (:mod:`uuv_envs.constraints`). This module models the *metric* behind
each column, not the value: the columns of one metric (a specification's ``overshoot<=10`` and
the envelope's ``overshoot<=50``) share one GP, and each column's bound is a threshold on it.

* metric: ``value + bound`` for ``<=``, ``bound - value`` for ``>=``;
* transform: ``log(1 + max(metric, 0))`` (every metric of :data:`uuv_envs.constraints.METRICS` is
  non-negative; the log tames the overshoot of 1000 % beside the 10 % that matters), and the
  metric itself for a 0-or-1 metric (``crashed``, ``completion``), whose threshold is then 0.5;
* an infinite or NaN value (an unmeasured metric, an infinite settling time) is set to the
  largest finite transformed value plus 1 (a constant when none is finite);
* the transformed values are standardised and fitted by the MAP hyperparameters of
  :mod:`tuners.gp.map_hyper` (warm-started, refitted when the caller says), and the probability
  that the *next observation* meets the bound is ``Phi((t - mu) / s)`` (``<=``) or
  ``Phi((mu - t) / s)`` (``>=``), with ``s^2`` the latent plus the fitted noise variance, as
  the objective's expected improvement uses.

A metric with a constant transformed value (every evaluation met a bound, none crashed) gets no
GP: its columns add a constant (0) to the log probability.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.special import log_ndtr

from tuners.gp.columns import Column
from tuners.gp.hyper import Hyper
from tuners.gp.map_hyper import HyperPrior, fit_map_hyper
from tuners.gp.posterior import Posterior

__all__ = ["INFEASIBLE", "violation", "merits", "FeasibilityModel"]

#: The merit of an infeasible point is this plus its violation: behind every feasible log cost.
INFEASIBLE = 1e6

_LOG_INV_SQRT_2PI = -0.5 * math.log(2.0 * math.pi)


def violation(columns: Sequence[Column], values: np.ndarray, cap: float = 10.0) -> np.ndarray:
    """Total violation per row over ``columns``: ``sum min(max(v, 0) / scale, cap)`` (inf and NaN count ``cap``)."""
    v = np.asarray(values, dtype=float)
    total = np.zeros(len(v))
    for c in columns:
        over = np.maximum(v[:, c.index], 0.0) / c.scale
        total += np.minimum(np.nan_to_num(over, nan=cap, posinf=cap), cap)
    return total


def merits(log_cost: np.ndarray, values: np.ndarray, spec: Sequence[Column]) -> tuple[np.ndarray, np.ndarray]:
    """The order of told points with a specification, and their feasibility.

    A feasible point's merit is its log cost; an infeasible one's (a NaN value is not met) is
    :data:`INFEASIBLE` plus its :func:`violation` of the ``spec`` columns.
    """
    v = np.asarray(values, dtype=float)
    feasible = np.all(v[:, [c.index for c in spec]] <= 0.0, axis=1)
    return np.where(feasible, np.asarray(log_cost, dtype=float), INFEASIBLE + violation(spec, v)), feasible


def _transform(metric: np.ndarray, binary: bool) -> np.ndarray:
    """The modelled values of one metric; non-finite ones at the largest finite value plus 1."""
    m = np.asarray(metric, dtype=float)
    t = m.copy() if binary else np.log1p(np.maximum(np.where(np.isnan(m), np.inf, m), 0.0))
    t = np.where(np.isnan(t), np.inf, t)
    finite = np.isfinite(t)
    cap = float(t[finite].max()) + 1.0 if finite.any() else 0.0
    return np.where(finite, t, cap)


class FeasibilityModel:
    """One GP per constrained metric over the told columns; log probabilities of feasibility.

    Parameters
    ----------
    columns : sequence of Column
        The modelled columns (a backend may leave some out).
    prior : HyperPrior
        Hyperparameter bounds and prior, as the objective's.
    """

    def __init__(self, columns: Sequence[Column], prior: HyperPrior) -> None:
        self.columns = tuple(columns)
        self.prior = prior
        self.metrics = tuple(dict.fromkeys(c.metric for c in self.columns))
        self.hyper: dict[str, Hyper | None] = {m: None for m in self.metrics}
        self.refits = 0
        # metric -> (posterior, [(column, threshold in standardised units)])
        self._models: dict[str, tuple[Posterior, list[tuple[Column, float]]]] = {}

    def fit(self, x: np.ndarray, values: np.ndarray, *, refit: bool) -> None:
        """Condition on the points ``x`` (n, d) and their told ``values`` (n, m); refit hyperparameters if ``refit``."""
        self._models = {}
        for metric in self.metrics:
            cols = [c for c in self.columns if c.metric == metric and c.threshold() is not None]
            if not cols:
                continue
            t = _transform(cols[0].metric_values(values[:, cols[0].index]), cols[0].binary)
            sd = float(t.std())
            if not sd > 1e-12:
                continue
            mean = float(t.mean())
            y = (t - mean) / sd
            h = self.hyper[metric]
            if h is None or refit:
                h = fit_map_hyper(x, y, prior=self.prior, init=h, fresh=h is None or self.refits % 5 == 0)
                self.hyper[metric] = h
            post = Posterior(x, y, h.length_scale, h.signal_var, h.noise_var)
            self._models[metric] = (post, [(c, (c.threshold() - mean) / sd) for c in cols])
        if refit:
            self.refits += 1

    def log_pof(self, xc: np.ndarray, weights: dict[str, float], *, screen: bool = False) -> np.ndarray:
        """``sum_j w_j log P(column j met)`` at candidates ``xc`` (m, d); ``weights`` by kind (absent: 0).

        ``screen`` uses the single-precision posterior (:meth:`Posterior.screen`).
        """
        out = np.zeros(len(xc))
        for post, cols in self._models.values():
            ws = [(c, t, weights.get(c.kind, 0.0)) for c, t in cols]
            if not any(w for _, _, w in ws):
                continue
            mu, var = post.screen(xc) if screen else post.predict(xc)
            s = np.sqrt(np.maximum(var, 0.0) + post.noise_var)
            for c, t, w in ws:
                if w:
                    z = (t - mu) / s if c.op == "<=" else (mu - t) / s
                    out += w * log_ndtr(z)
        return out

    def log_pof_grad(self, u: np.ndarray, weights: dict[str, float]) -> tuple[float, np.ndarray]:
        """:meth:`log_pof` at one point ``u`` (d,) and its gradient."""
        val, grad = 0.0, np.zeros(u.size)
        for post, cols in self._models.values():
            ws = [(c, t, weights.get(c.kind, 0.0)) for c, t in cols]
            if not any(w for _, _, w in ws):
                continue
            m, v, dm, dv = post.mean_var_grad(u)
            s = math.sqrt(max(v, 0.0) + post.noise_var)
            ds = dv / (2.0 * s)
            for c, t, w in ws:
                if not w:
                    continue
                sign = 1.0 if c.op == "<=" else -1.0
                z = sign * (t - m) / s
                lp = float(log_ndtr(z))
                dz = (-sign * dm - z * ds) / s
                val += w * lp
                grad += w * math.exp(_LOG_INV_SQRT_2PI - 0.5 * z * z - lp) * dz
        return val, grad
