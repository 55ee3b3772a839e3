"""``safe-bo``: safe Bayesian optimisation from the vehicle's manual gains (SafeOpt-style).

A constrained backend (``constrained = True``; the loop tells it every constraint column). Its
safety constraints are the stage's envelope columns (``constraint_kinds == "envelope"``: a crash,
``overshoot <= 50``, ``error_growth <= 1`` on a step), its feasibility the specification's. It

* asks first for the safe seed, the vehicle's manual gains of the tuned loops
  (``context.safe_gains``, mapped to the unit cube and clipped; a stage's initial points are
  observed before it, as data);
* models each safety metric with a GP on ``log(1 + metric)`` (:mod:`tuners.gp.safe_set`; a
  crash, NaN or +inf is unsafe data at a cap), with its prior mean at the safety bound;
* asks only candidates it *certifies*: ``mu + beta sd <= bound`` for every safety metric's GP
  (Sui et al. 2015), ``t(p) + L |x - p| <= bound`` for some observed safe point ``p`` (the
  Lipschitz rule, ``lipschitz``), and within ``max_step`` of an observed safe point; the
  candidates are uniform points, boxes around the incumbent and around observed safe points (low
  dimension) or a trust region around the incumbent (high dimension);
* chooses among the certified candidates by the constrained acquisition, log EI of the warped log
  cost (as ``bo``) plus the log probability of meeting the specification (the probability alone
  while nothing feasible is known); every ``expand_every``-th iteration it takes instead the
  SafeOpt expander (a certified candidate whose optimistic observation would certify new ones)
  of the largest normalised safety uncertainty (Berkenkamp et al. 2016's choice among G);
* when nothing is certified, asks again for the incumbent, the best feasible point or else the
  observed safe point of least violation (a repeat is safe on a deterministic plant); when no
  safe point is known at all (an unsafe seed) it asks for nothing and the stage ends.

``beta`` is an option (default from ``delta``: the per-evaluation union bound, see
:class:`SafeBO.Options`); docs/decisions/safe-bo.md states which guarantee holds under which
assumption, and why a fitted-hyperparameter GP with a fixed beta keeps none in the worst case
(Fiedler et al. 2024). One point per ask; seeded and reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.special import log_ndtr, ndtri

from tuners.backends.base import BaseOptimizer
from tuners.gp.acquisition import log_expected_improvement
from tuners.gp.columns import parse_columns
from tuners.gp.hyper import Hyper
from tuners.gp.lipschitz import stage_constants
from tuners.gp.map_hyper import HyperPrior, fit_map_hyper
from tuners.gp.posterior import Posterior
from tuners.gp.safe_set import Metric, data_window, expansion_counts, fit_metric, metric_targets, within
from tuners.gp.trust_region import TrustRegion, box_candidates, line_candidates, perturbation_candidates
from tuners.gp.warping import warp
from uuv_envs.validation import check_int, check_real, check_vector

__all__ = ["SafeBO", "DEFAULT_LIPSCHITZ"]

#: The Lipschitz constant of a safety metric the measured table does not describe (transformed
#: units per unit-cube width): the VITA-1 attitude boxes' trade-off between safety and expansion
#: (docs/decisions/safe-bo.md).
DEFAULT_LIPSCHITZ = 250.0


@dataclass(frozen=True, kw_only=True)
class _Options:
    """Options of :class:`SafeBO` (keyword-only; the choices are in docs/decisions/safe-bo.md).

    Attributes
    ----------
    beta : float or None
        Confidence multiplier of the certification ``mu + beta sd <= bound``. None: from
        ``delta``, ``beta = Phi^-1(1 - delta / (budget m))`` with ``m`` the modelled safety metrics.
    delta : float in (0, 1)
        The nominal probability that a run asks an unsafe point *if* the safety metrics are draws
        of the GPs with their hyperparameters (the union bound over the budget and the metrics).
    safe_seed : tuple of float or None
        The seed in the unit cube; None: ``context.safe_gains`` mapped by ``context.space``.
    max_step : float or None
        A candidate is certified only within this L-infinity distance (unit cube) of an observed
        safe point as well: the models' confidence is trusted near the data only. None: no limit.
    lipschitz : "measured", float, mapping or None
        The Lipschitz constant ``L`` assumed of a safety model's transformed metric in the
        L-infinity unit-cube distance: a candidate is certified only if, for some observed safe
        point ``p``, ``t(p) + L |x - p|_inf <= bound`` in each such model as well (Sui et al.
        2015's Lipschitz safe set). ``"measured"`` (the default): the constants measured on the
        stage's box (:func:`tuners.gp.lipschitz.stage_constants`: a shipped vehicle's nominal step
        stage, twice the largest slope over a Sobol sample of its box), and
        :data:`DEFAULT_LIPSCHITZ` for a metric or a stage the table does not describe. A float
        applies to every safety metric; a mapping gives the constant per metric (``{"overshoot":
        250.0}``), the metrics it leaves out certified by their GP alone. None: the GP alone.
    expand_every : int
        Every this many iterations the iteration is an expansion step (0: never).
    n_expanders : int
        Certified candidates of the largest safety uncertainty tried as expanders.
    n_candidates : int
        Uniform candidates per iteration (low dimension) or trust-region candidates (high).
    n_local : int
        Candidates in each local box (around the incumbent, the newest safe point and three other
        observed safe points).
    local_scales : tuple of float
        Half-widths of the local boxes, unit-cube widths.
    length_scale_min, length_scale_max : float
        Bounds of every GP's ARD length scales (unit-cube widths).
    safety_length_scale_median, safety_length_scale_log_sd : float
        Log-normal prior on the safety models' length scales (unit-cube widths).
    safety_length_scale_max : float
        Upper bound of the safety models' length scales (unit-cube widths).
    refit_every : int
        Iterations between hyperparameter refits once there are 30 points (every one before).
    trust_region_dim : int
        Above this dimension the candidates are a trust region around the incumbent and lines
        through the incumbent and observed safe points (:func:`tuners.gp.trust_region.line_candidates`).
    tr_length_init, tr_length_min, tr_length_max : float
        Its side (unit-cube widths).
    n_lines, n_line_steps : int
        High dimension: lines per iteration, and points on either side of each line's anchor.
    line_step_min : float
        High dimension: the shortest distance along a line (unit-cube widths); the longest is
        half the trust region's side.
    window : int or None
        High dimension: the GPs see at most the ``window`` observed points nearest the incumbent
        (L-infinity), the ``window_recent`` newest and every unsafe one; None: every point. A
        candidate far from the window's data is at the prior, whose mean is the safety bound, so
        it is not certified: the window makes the GP rule more conservative away from the
        incumbent, never less (the unsafe points are always seen). The Lipschitz rule uses every
        observed safe point.
    window_recent : int
        High dimension: the newest points every window keeps.
    """

    beta: float | None = None
    delta: float = 0.1
    safe_seed: tuple[float, ...] | None = None
    max_step: float | None = 0.1
    lipschitz: str | float | Mapping[str, float] | None = "measured"
    expand_every: int = 3
    n_expanders: int = 32
    n_candidates: int = 256
    n_local: int = 256
    local_scales: tuple[float, ...] = (0.03, 0.1)
    length_scale_min: float = 0.01
    length_scale_max: float = 1.0
    safety_length_scale_median: float = 0.1
    safety_length_scale_max: float = 0.5
    safety_length_scale_log_sd: float = 1.0
    refit_every: int = 4
    trust_region_dim: int = 6
    tr_length_init: float = 0.2
    tr_length_min: float = 0.01
    tr_length_max: float = 0.8
    n_lines: int = 32
    n_line_steps: int = 12
    line_step_min: float = 1e-3
    window: int | None = 300
    window_recent: int = 50

    def __post_init__(self) -> None:
        o = "SafeBO"
        if self.beta is not None:
            check_real(self.beta, "beta", o, low=0.0, low_open=True)
        check_real(self.delta, "delta", o, low=0.0, high=1.0, low_open=True)
        if self.delta >= 1.0:
            raise ValueError(f"The 'delta' parameter of {o} must be a float in the range (0, 1). Got {self.delta!r} instead.")
        if self.safe_seed is not None:
            # a point of the unit cube (the stage's dimension is checked against the context)
            object.__setattr__(self, "safe_seed", check_vector(self.safe_seed, "safe_seed", o, None, low=0.0, high=1.0))
        if self.max_step is not None:
            check_real(self.max_step, "max_step", o, low=0.0, high=1.0, low_open=True)
        if isinstance(self.lipschitz, Mapping):
            for k, v in self.lipschitz.items():
                if not isinstance(k, str):
                    raise TypeError(f"The 'lipschitz' parameter of {o} must map metric names to floats. Got key {k!r}.")
                check_real(v, f"lipschitz[{k!r}]", o, low=0.0, low_open=True)
            object.__setattr__(self, "lipschitz", {k: float(v) for k, v in self.lipschitz.items()})
        elif isinstance(self.lipschitz, str):
            if self.lipschitz != "measured":
                raise ValueError(
                    f"The 'lipschitz' parameter of {o} must be 'measured', a float > 0, a mapping of metric names to "
                    f"floats or None. Got {self.lipschitz!r} instead."
                )
        elif self.lipschitz is not None:
            check_real(self.lipschitz, "lipschitz", o, low=0.0, low_open=True)
        check_int(self.expand_every, "expand_every", o, low=0)
        check_int(self.n_expanders, "n_expanders", o, low=1)
        check_int(self.n_candidates, "n_candidates", o, low=1)
        check_int(self.n_local, "n_local", o, low=0)
        scales = check_vector(self.local_scales, "local_scales", o, None, low=0.0, high=1.0, low_open=True)
        object.__setattr__(self, "local_scales", scales)
        check_real(self.length_scale_min, "length_scale_min", o, low=0.0, low_open=True)
        check_real(self.length_scale_max, "length_scale_max", o, low=self.length_scale_min, low_open=True)
        check_real(self.safety_length_scale_median, "safety_length_scale_median", o, low=0.0, low_open=True)
        check_real(self.safety_length_scale_max, "safety_length_scale_max", o, low=self.length_scale_min, low_open=True)
        check_real(self.safety_length_scale_log_sd, "safety_length_scale_log_sd", o, low=0.0)
        check_int(self.refit_every, "refit_every", o, low=1)
        check_int(self.trust_region_dim, "trust_region_dim", o, low=0)
        check_real(self.tr_length_min, "tr_length_min", o, low=0.0, low_open=True)
        check_real(self.tr_length_init, "tr_length_init", o, low=self.tr_length_min, low_open=True)
        check_real(self.tr_length_max, "tr_length_max", o, low=self.tr_length_init)
        check_int(self.n_lines, "n_lines", o, low=0)
        check_int(self.n_line_steps, "n_line_steps", o, low=1)
        check_real(self.line_step_min, "line_step_min", o, low=0.0, high=self.tr_length_min / 2, low_open=True)
        if self.window is not None:
            check_int(self.window, "window", o, low=10)
        check_int(self.window_recent, "window_recent", o, low=0)


_Options.__name__ = "Options"
_Options.__qualname__ = "SafeBO.Options"


class SafeBO(BaseOptimizer):
    """Safe Bayesian optimisation: certified candidates only, expanding from the safe seed.

    Parameters
    ----------
    context : OptimizerContext
        ``dim``, ``budget``, ``space`` and ``safe_gains`` (or the option ``safe_seed``) are used;
        ``constraint_names`` and ``constraint_kinds`` name the told columns (without them every
        column is a safety constraint ``c <= 0`` on its raw value).
    seed : int
        Seed of every random choice.
    **options
        Fields of :class:`SafeBO.Options`.
    """

    Options = _Options
    constrained = True

    def __init__(self, *, context, seed: int, **options) -> None:
        self.options = o = self.Options(**options)
        self.dim = d = int(context.dim)
        self.budget = int(getattr(context, "budget", 200))
        self.rng = np.random.default_rng(seed)
        self.seed_point = self._seed_point(context)
        #: metric -> the Lipschitz constant measured on this stage's box (empty unless ``lipschitz="measured"``)
        self.measured_lipschitz: dict[str, float] = stage_constants(context) if o.lipschitz == "measured" else {}
        self._names = getattr(context, "constraint_names", None)
        self._kinds = getattr(context, "constraint_kinds", None)
        self._x = np.empty((0, d))
        self._z = np.empty(0)
        self._c: np.ndarray | None = None
        self._metrics: list[Metric] | None = None
        self._crash: list[int] = []
        self._cost_hyper: Hyper | None = None
        self._since_fit = 0
        self._seed_asked = False
        #: the largest ``mu + beta sd - bound`` of the safety models at the last asked point (<= 0:
        #: certified), None for the seed and for a repeat of a safe point
        self.last_certificate: float | None = None
        self.use_tr = d > o.trust_region_dim
        self.tr = TrustRegion(length_init=o.tr_length_init, length_min=o.tr_length_min, length_max=o.tr_length_max,
                              failure_tolerance=max(4, d)) if self.use_tr else None
        self.prior = HyperPrior(length_scale_bounds=(o.length_scale_min, o.length_scale_max), length_scale_log_sd=0.0)
        self.safety_prior = HyperPrior(
            length_scale_bounds=(o.length_scale_min, o.safety_length_scale_max),
            length_scale_median=o.safety_length_scale_median,
            length_scale_log_sd=o.safety_length_scale_log_sd,
        )
        self.stats = {"iterations": 0, "expansions": 0, "fallbacks": 0, "certified": 0}

    def _seed_point(self, context) -> np.ndarray:
        if self.options.safe_seed is not None:
            if len(self.options.safe_seed) != self.dim:
                raise ValueError(
                    f"The 'safe_seed' parameter of SafeBO must have {self.dim} coordinates (the stage's dimension). "
                    f"Got {len(self.options.safe_seed)} instead."
                )
            return np.array(self.options.safe_seed)
        gains = getattr(context, "safe_gains", None)
        if gains is None:
            raise ValueError(
                "SafeBO needs a safe seed: the context's 'safe_gains' (the vehicle's manual gains) or the option "
                "'safe_seed' (unit cube). Got neither."
            )
        u = np.asarray(context.space.to_unit(np.asarray(gains, dtype=float)[None, :]), dtype=float).reshape(-1)
        return np.clip(u, 0.0, 1.0)

    @property
    def beta(self) -> float:
        """The certification's confidence multiplier (the option, or from ``delta``)."""
        if self.options.beta is not None:
            return float(self.options.beta)
        m = max(1, sum(1 for mt in self._metrics or [] if mt.safety_bound is not None))
        return float(ndtri(1.0 - self.options.delta / (max(self.budget, 1) * m)))

    # ------------------------------------------------------------------ contract
    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray, constraints: np.ndarray | None = None) -> None:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        z = np.asarray(log_cost, dtype=float).ravel()
        z = np.where(np.isfinite(z), z, np.finfo(float).max / 1e6)
        c = np.zeros((len(x), 0)) if constraints is None else np.asarray(constraints, dtype=float).reshape(len(x), -1)
        if self._c is None:
            self._c = np.empty((0, c.shape[1]))
            self._build_metrics(c.shape[1])
        if c.shape[1] != self._c.shape[1]:
            raise ValueError(f"SafeBO was told {self._c.shape[1]} constraint columns before and {c.shape[1]} now.")
        self._x = np.vstack([self._x, x])
        self._z = np.append(self._z, z)
        self._c = np.vstack([self._c, c])
        if self.tr is not None and len(self._z) > len(z):
            self.tr.update(bool(self._feasible_best(len(self._z) - len(z)) > self._feasible_best(len(self._z))))

    def observe(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray, constraints: np.ndarray | None = None) -> None:
        """Initial points are data like the asked ones (they come before the seed is asked)."""
        self.tell(x, cost, log_cost, constraints=constraints)

    def ask(self, n: int) -> np.ndarray:
        self.last_certificate = None
        if not self._seed_asked:
            self._seed_asked = True
            if not len(self._x) or not np.any(np.all(np.isclose(self._x, self.seed_point, atol=1e-12), axis=1)):
                return self.seed_point[None, :].copy()
        if self._c is None:  # asked again before any tell: the seed again
            return self.seed_point[None, :].copy()
        if not self._safe_rows().any():
            return np.empty((0, self.dim))  # no safe point known: nothing can be certified, the stage ends
        return self.next_point()[None, :]

    # ------------------------------------------------------------------ data
    def _build_metrics(self, m: int) -> None:
        cols = parse_columns(self._names, self._kinds, m)
        self._crash = [c.index for c in cols if c.crash and c.kind == "envelope"]
        groups: dict = {}
        for c in cols:
            if not (c.crash and c.kind == "envelope" and any(not k.crash for k in cols if k.kind == "envelope")):
                groups.setdefault(c.key, []).append(c)
        self._metrics = [Metric(g) for g in groups.values()]

    def _crashed(self) -> np.ndarray:
        """Rows told a crash (any crash column > 0, or not finite)."""
        if not self._crash:
            return np.zeros(len(self._z), bool)
        v = self._c[:, self._crash]
        return np.any(~(v <= 0.0), axis=1)

    def _safe_rows(self) -> np.ndarray:
        safety = [c.index for mt in self._metrics for c in mt.columns if c.kind == "envelope"] + self._crash
        return np.all(self._c[:, safety] <= 0.0, axis=1) if safety else np.ones(len(self._z), bool)

    def _feasible_rows(self) -> np.ndarray:
        return np.all(self._c <= 0.0, axis=1) if self._c.shape[1] else np.ones(len(self._z), bool)

    def _feasible_best(self, k: int) -> float:
        """The least log cost of the first ``k`` rows that are feasible and safe (+inf if none)."""
        ok = self._feasible_rows()[:k]
        return float(self._z[:k][ok].min()) if ok.any() else math.inf

    def _incumbent(self) -> int:
        """The feasible row of least cost, else the safe row of least specification violation (then cost)."""
        feas = self._feasible_rows()
        if feas.any():
            return int(np.flatnonzero(feas)[np.argmin(self._z[feas])])
        safe = self._safe_rows()
        viol = np.maximum(np.nan_to_num(self._c, nan=1e300, posinf=1e300), 0.0).sum(axis=1)
        pool = np.flatnonzero(safe) if safe.any() else np.arange(len(self._z))
        return int(pool[np.lexsort((self._z[pool], viol[pool]))[0]])

    # ------------------------------------------------------------------ models
    def _window(self, center: np.ndarray) -> np.ndarray:
        """Rows the GPs see: all, or in high dimension the window around ``center`` (option ``window``)."""
        o = self.options
        if not self.use_tr or o.window is None:
            return np.arange(len(self._z))
        return data_window(self._x, center, ~self._safe_rows(), o.window, o.window_recent)

    def _fit(self, idx: np.ndarray) -> tuple[Posterior, list[tuple[Metric, Posterior]]]:
        """The cost GP and each metric's GP on the rows ``idx``."""
        n = len(self._z)
        x = self._x[idx]
        self._since_fit += 1
        refit = self._cost_hyper is None or n < 30 or self._since_fit >= self.options.refit_every
        y = warp(self._z[idx], method="rank")
        if refit:
            self._cost_hyper = fit_map_hyper(x, y, prior=self.prior, init=self._cost_hyper, fresh=n % 10 == 0)
        h = self._cost_hyper
        cost = Posterior(x, y, h.length_scale, h.signal_var, h.noise_var)
        crashed = self._crashed()
        models = []
        for mt in self._metrics:
            t = metric_targets(mt.columns, self._c, crashed)
            mt.targets = t
            if refit or mt.hyper is None:
                post, mt.hyper = fit_metric(x, t[idx], mt.prior_mean, self.safety_prior, mt.hyper)
            else:
                post = Posterior(x, t[idx], mt.hyper.length_scale, mt.hyper.signal_var, mt.hyper.noise_var,
                                 mean=mt.prior_mean)
            models.append((mt, post))
        if refit:
            self._since_fit = 0
        return cost, models

    def _candidates(self, center: np.ndarray, cost: Posterior) -> np.ndarray:
        o = self.options
        safe = np.flatnonzero(self._safe_rows())
        if self.tr is not None:
            lo, hi = self.tr.bounds(center, cost.length_scale)
            parts = [perturbation_candidates(center, lo, hi, o.n_candidates, min(20.0, self.dim), self.rng)]
            if o.n_lines:
                picks = self.rng.choice(safe, size=min(3, len(safe)), replace=False) if len(safe) else []
                anchors = np.vstack([center] + [self._x[i] for i in [*picks, *safe[-1:]]])
                parts.append(line_candidates(anchors, o.n_lines, o.n_line_steps, o.line_step_min,
                                             max(0.5 * self.tr.length, 2 * o.line_step_min), min(20.0, self.dim),
                                             self.rng))
            return np.vstack(parts)
        picks = self.rng.choice(safe, size=min(3, len(safe)), replace=False) if len(safe) else []
        anchors = [center] + [self._x[i] for i in [*picks, *safe[-1:]]]
        parts = [self.rng.random((o.n_candidates, self.dim))]
        parts += [box_candidates(a, s, o.n_local, self.rng) for a in anchors for s in o.local_scales]
        return np.vstack(parts)

    def _near_safe(self, cand: np.ndarray, step: float) -> np.ndarray:
        """Candidates within L-infinity distance ``step`` of an observed safe point."""
        return within(self._x[self._safe_rows()], cand, step)

    def _lipschitz_of(self, metric: str) -> float | None:
        """The assumed Lipschitz constant of ``metric``'s model (None: none assumed)."""
        lip = self.options.lipschitz
        if isinstance(lip, str):  # "measured"
            return self.measured_lipschitz.get(metric, DEFAULT_LIPSCHITZ)
        return lip.get(metric) if isinstance(lip, Mapping) else lip

    def _lipschitz_safe(self, cand: np.ndarray, safety: list) -> np.ndarray:
        """Candidates an observed safe point certifies under the assumed Lipschitz constants.

        ``safety``: (targets of every observed row, bound, constant) of each safety model that has a constant.
        """
        rows = np.flatnonzero(self._safe_rows())
        if not safety:
            return np.ones(len(cand), bool)
        margin = np.min([(b - t[rows]) / lip for t, b, lip in safety], axis=0)
        return within(self._x[rows], cand, margin)

    # ------------------------------------------------------------------ one iteration
    def next_point(self) -> np.ndarray:
        """The next point to evaluate: a certified candidate (or the incumbent again if none is certified)."""
        self.stats["iterations"] += 1
        inc = self._incumbent()
        rows = self._window(self._x[inc])
        cost, models = self._fit(rows)
        cand = self._candidates(self._x[inc], cost)
        safety = [(post, mt.safety_bound) for mt, post in models if mt.safety_bound is not None]
        geo = np.ones(len(cand), bool)
        if self.options.max_step is not None:
            geo &= self._near_safe(cand, self.options.max_step)
        if self.options.lipschitz is not None:
            lipschitz = [(mt.targets, mt.safety_bound, self._lipschitz_of(mt.columns[0].metric)) for mt, post in models
                         if mt.safety_bound is not None and self._lipschitz_of(mt.columns[0].metric) is not None]
            geo[geo] = self._lipschitz_safe(cand[geo], lipschitz)
        excluded, cand = cand[~geo], cand[geo]
        beta = self.beta
        margin = np.full(len(cand), -np.inf)  # the largest mu + beta sd - bound over the safety models
        log_pof = np.zeros(len(cand))
        width = np.zeros(len(cand))
        for mt, post in models:
            mu, var = post.predict(cand)
            sd = np.sqrt(var)
            if mt.safety_bound is not None:
                margin = np.maximum(margin, mu + beta * sd - mt.safety_bound)
                width = np.maximum(width, sd / math.sqrt(post.signal_var))
            for b in mt.spec_bounds:
                log_pof += log_ndtr((b - mu) / np.sqrt(var + post.noise_var))
        ok = margin <= 0.0
        self.stats["certified"] = int(ok.sum())
        self.last_certificate = None
        if not ok.any():
            self.stats["fallbacks"] += 1
            return self._x[inc].copy()

        every = self.options.expand_every
        if every and self.stats["iterations"] % every == 0:
            x = self._expander(cand, ok, width, np.vstack([excluded, cand[~ok]]), safety, beta)
            if x is not None:
                self.stats["expansions"] += 1
                self.last_certificate = float(margin[x])
                return cand[x].copy()
        idx = np.flatnonzero(ok)
        acq = log_pof[idx]
        feas = self._feasible_rows()
        if feas.any():
            mu, var = cost.predict(cand[idx])
            best = float(cost.y[feas[rows]].min())  # the incumbent, feasible, is in every window
            acq = acq + log_expected_improvement(mu, np.sqrt(var + cost.noise_var), best)
        i = int(idx[int(np.argmax(acq))])
        self.last_certificate = float(margin[i])
        return cand[i].copy()

    def _expander(self, cand, ok, width, outside, safety, beta) -> int | None:
        """The certified candidate of largest safety width among those that would certify new candidates.

        ``outside``: the candidates not certified, by the geometric rules (``max_step``,
        ``lipschitz``) or by the GPs; an expander must make the GPs certify one of them.
        """
        inside = np.flatnonzero(ok)
        if not len(outside) or not safety:
            return None
        top = inside[np.argsort(-width[inside], kind="stable")[: self.options.n_expanders]]
        if len(outside) > 1024:
            outside = outside[self.rng.choice(len(outside), size=1024, replace=False)]
        counts = expansion_counts([p for p, _ in safety], [b for _, b in safety], cand[top], outside, beta)
        if not counts.any():
            return None
        grow = top[counts > 0]
        return int(grow[int(np.argmax(width[grow]))])
