"""``bo``: a Bayesian optimiser built for the landscapes of this benchmark.

The paper's GP-BO (``gp-bo``) models the raw cost, whose divergence spikes dwarf the attitude
valleys and whose expected improvement vanishes on the square's plateau. This backend instead
(numerics in :mod:`tuners.gp`):

* models a monotone warping of the log cost (:func:`tuners.gp.warping.warp`): normal scores of the
  ranks by default, so spikes and crashed episodes (the largest, finite, costs) rank last without
  setting the trend; winsorising above ``clip_quantile`` is optional;
* bounds the ARD length scales to [``length_scale_min``, ``length_scale_max``] box widths, so no
  gain is switched off (an optional log-normal prior, :mod:`tuners.gp.map_hyper`);
* maximises log expected improvement (Ament et al. 2023, :mod:`tuners.gp.acquisition`) over a
  vectorised candidate set and polishes the best ``n_polish`` candidates by L-BFGS-B;
* in low dimension, draws uniform candidates plus candidates in boxes of ``local_scales``
  half-widths around the incumbent, reflected into the cube (or clipped onto its faces,
  ``face_points``): the fine convergence the position thresholds need;
* ranks candidates with a single-precision posterior and scores the best ``n_rescore`` again in
  double precision, which decides the choice (the same choice, less time per iteration);
* in high dimension (``d > trust_region_dim``: the 18-D square, not the 3-D stages) searches a
  TuRBO-1 trust region (Eriksson et al. 2019, :mod:`tuners.gp.trust_region`) whose candidates
  perturb about ``perturb_coords`` coordinates of the incumbent; the GP sees at most the
  ``window_best`` best and ``window_recent`` newest points; a collapsed region restarts as
  ``tr_restart`` says.

Constrained (``constrained = True``, docs/constraints.md section 4): on a stage with a
specification the loop tells the constraint values (``tell(..., constraints=c)``) and ``bo``
steers by them (:mod:`tuners.gp.feasibility`):

* one GP per constrained metric (``log(1 + metric)``, the metric recovered from the told value
  and the bound; the specification's ``overshoot<=10`` and the envelope's ``overshoot<=50`` share
  the overshoot GP), on the same points and with the same hyperparameter schedule as the
  objective's; ``+inf`` and NaN values are modelled as the largest finite value plus 1;
* the acquisition is log EI over the best *feasible* point plus the log probability that the
  next observation meets each specification column, plus ``envelope_weight`` times that of each
  envelope column (Gardner et al. 2014's EI times the probability of feasibility, in log space);
  until a feasible point is found (``feasibility_first``) the log probability alone;
* candidates whose probability of staying in the envelope is below ``safe_probability`` rank
  behind every other (a polished point that falls below it is dropped);
* the local candidates and, in high dimension, the trust region are centred on the best
  feasible point, or the least infeasible one (least total violation) while none is feasible,
  and the trust region's success rule counts on that order (SCBO, Eriksson and Poloczek 2021,
  with the probability of feasibility in place of its Thompson samples);
* the first design point is the vehicle's manual gains (``safe_start``, ``context.safe_gains``).

On a stage without a specification (the envelope's columns only) none of this runs: the points
are those of the unconstrained ``bo`` for the same seed, and the paper's plans keep their results.

Seeded and reproducible: the same seed and told values give the same points. One point per ask.
The design, how the defaults were chosen and the alternatives measured and rejected are in
docs/decisions/bo.md and, for the constrained path, docs/decisions/bo-constrained.md.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from tuners.backends.base import BaseOptimizer
from tuners.gp.acquisition import log_expected_improvement, log_expected_improvement_grad
from tuners.gp.columns import parse_columns
from tuners.gp.feasibility import FeasibilityModel, merits
from tuners.gp.hyper import Hyper
from tuners.gp.map_hyper import HyperPrior, fit_map_hyper
from tuners.gp.posterior import Posterior
from tuners.gp.trust_region import TrustRegion, box_candidates, perturbation_candidates
from tuners.gp.warping import WARPINGS, warp
from uuv_envs.validation import check_bool, check_choice, check_int, check_real, check_vector

__all__ = ["BO"]

TR_RESTARTS = ("adaptive", "fresh", "incumbent")
#: The acquisition of a candidate the envelope filter rejects: this plus its log probability of safety.
_UNSAFE = -1e12


@dataclass(frozen=True, kw_only=True)
class _Options:
    """Options of :class:`BO` (all keyword-only; how the defaults were chosen: docs/decisions/bo.md).

    Attributes
    ----------
    n_init : int or None
        Scrambled-Sobol seed points before the GP is used; None: ``min(max(8, d + 2), 20)``
        (8 in 3-D, 20 in 18-D).
    warping : {"rank", "log"}
        Warping of the log cost (:func:`tuners.gp.warping.warp`).
    clip_quantile : float in (0, 1]
        Warped values above this quantile are tied at it (1 keeps all).
    length_scale_min, length_scale_max : float
        Bounds of the ARD length scales, unit-cube widths.
    length_scale_median, length_scale_log_sd : float
        Log-normal prior on each length scale (log_sd 0 disables it).
    n_candidates : int
        Uniform candidates over the box per iteration (low dimension) or in the trust region.
    n_local : int
        Candidates in each local box around the incumbent (low dimension).
    local_scales : tuple of float
        Half-widths of the local boxes, unit-cube widths.
    n_polish : int
        Best candidates polished by L-BFGS-B on log EI (0: none).
    n_rescore : int
        Candidates are ranked by log EI from the single-precision posterior
        (:meth:`Posterior.screen`), and the best ``n_rescore`` of them are scored again in double
        precision, which decides the choice and the polishing starts. 0 scores every candidate in
        double precision (slower; the same choice unless the screening's errors of about 3e-4 in
        the mean and the variance reorder candidates beyond the first ``n_rescore``).
    face_points : bool
        Local candidates beyond a face of the cube are clipped onto it (True) or reflected back
        inside (False). Polishing reaches the faces either way when the optimum is there.
    refit_every : int or None
        Iterations between hyperparameter refits (warm-started); every iteration while there
        are fewer than ``2 n_init + 10`` points. None: 4 without and 20 with the trust region.
    trust_region : {"auto", "on", "off"}
        "auto" uses it when ``d > trust_region_dim``.
    trust_region_dim : int
    tr_length_init, tr_length_min, tr_length_max : float
        Trust-region side (unit-cube widths, before the length-scale weighting).
    tr_success_tolerance : int
        Consecutive successes that double the trust region.
    tr_failure_tolerance : int or None
        Consecutive failures that halve it; None: TuRBO's rule, ``max(4, d)`` (18 on the square).
    tr_restart : {"adaptive", "fresh", "incumbent"}
        What a collapsed trust region restarts from. "fresh" (TuRBO-1): a new scrambled-Sobol
        design of ``n_init`` points, and from then on the GP, the region's centre and its
        success count see only the points of this new life (the earlier points stay in the
        run's record; the loop keeps the overall best). "incumbent": the region reopens at
        ``tr_length_init`` around the best point of its life, with the life's points in the GP.
        "adaptive": "incumbent" when the life that collapsed improved the best of the whole
        run since it began or last reopened (by the success rule's 1e-3 in log cost), else
        "fresh" - a region that keeps finding better points keeps its basin, one stuck on a
        plateau of tied costs moves on.
    perturb_coords : float
        Expected number of perturbed coordinates per trust-region candidate.
    window_best, window_recent : int
        The GP's data once there are more than their sum: the best and the newest points (their
        union), which bounds the cost of an iteration. With a specification, "best" orders
        feasible points by cost before infeasible ones by violation.
    envelope_weight : float >= 0
        Weight of the envelope columns' log probability of being met in the acquisition (the
        specification's weight is 1); 0 leaves the envelope unmodelled unless ``safe_probability``
        asks for it. Used only on a stage with a specification.
    safe_probability : float in [0, 0.999]
        Candidates whose modelled probability of meeting every envelope column is below this
        rank behind every other (0: no filter). Used only on a stage with a specification.
    feasibility_first : bool
        While no told point meets the specification, maximise the probability of meeting it
        (True) rather than EI over the best point times that probability (False).
    safe_start : bool
        On a stage with a specification, the first design point is the vehicle's manual gains
        (``context.safe_gains``, when the context has them) instead of the first Sobol point.
    """

    n_init: int | None = None
    warping: str = "rank"
    clip_quantile: float = 1.0
    length_scale_min: float = 0.01
    length_scale_max: float = 2.0
    length_scale_median: float = 0.5
    length_scale_log_sd: float = 0.0
    n_candidates: int = 3000
    n_local: int = 2000
    local_scales: tuple[float, ...] = (0.15,)
    n_polish: int = 2
    n_rescore: int = 64
    face_points: bool = False
    refit_every: int | None = None
    trust_region: str = "auto"
    trust_region_dim: int = 6
    tr_length_init: float = 0.4
    tr_length_min: float = 0.01
    tr_length_max: float = 1.6
    tr_success_tolerance: int = 3
    tr_failure_tolerance: int | None = None
    tr_restart: str = "adaptive"
    perturb_coords: float = 20.0
    window_best: int = 200
    window_recent: int = 100
    envelope_weight: float = 1.0
    safe_probability: float = 0.9
    feasibility_first: bool = True
    safe_start: bool = True

    def __post_init__(self) -> None:
        o = "BO"
        if self.n_init is not None:
            check_int(self.n_init, "n_init", o, low=1)
        check_choice(self.warping, "warping", o, WARPINGS)
        check_real(self.clip_quantile, "clip_quantile", o, low=0.0, high=1.0, low_open=True)
        check_real(self.length_scale_min, "length_scale_min", o, low=0.0, low_open=True)
        check_real(self.length_scale_max, "length_scale_max", o, low=self.length_scale_min, low_open=True)
        check_real(self.length_scale_median, "length_scale_median", o, low=0.0, low_open=True)
        check_real(self.length_scale_log_sd, "length_scale_log_sd", o, low=0.0)
        check_int(self.n_candidates, "n_candidates", o, low=1)
        check_int(self.n_local, "n_local", o, low=0)
        scales = check_vector(self.local_scales, "local_scales", o, None, low=0.0, high=1.0, low_open=True)
        object.__setattr__(self, "local_scales", scales)
        check_int(self.n_polish, "n_polish", o, low=0)
        check_int(self.n_rescore, "n_rescore", o, low=0)
        check_bool(self.face_points, "face_points", o)
        if self.refit_every is not None:
            check_int(self.refit_every, "refit_every", o, low=1)
        check_choice(self.trust_region, "trust_region", o, ("auto", "on", "off"))
        check_int(self.trust_region_dim, "trust_region_dim", o, low=0)
        check_real(self.tr_length_min, "tr_length_min", o, low=0.0, low_open=True)
        check_real(self.tr_length_init, "tr_length_init", o, low=self.tr_length_min, low_open=True)
        check_real(self.tr_length_max, "tr_length_max", o, low=self.tr_length_init)
        check_int(self.tr_success_tolerance, "tr_success_tolerance", o, low=1)
        if self.tr_failure_tolerance is not None:
            check_int(self.tr_failure_tolerance, "tr_failure_tolerance", o, low=1)
        check_choice(self.tr_restart, "tr_restart", o, TR_RESTARTS)
        check_real(self.perturb_coords, "perturb_coords", o, low=0.0, low_open=True)
        check_int(self.window_best, "window_best", o, low=1)
        check_int(self.window_recent, "window_recent", o, low=0)
        check_real(self.envelope_weight, "envelope_weight", o, low=0.0)
        check_bool(self.feasibility_first, "feasibility_first", o)
        check_real(self.safe_probability, "safe_probability", o, low=0.0, high=0.999)
        check_bool(self.safe_start, "safe_start", o)


_Options.__name__ = "Options"
_Options.__qualname__ = "BO.Options"


class BO(BaseOptimizer):
    """Warped-GP Bayesian optimisation with log EI and, in high dimension, a trust region.

    Parameters
    ----------
    context : OptimizerContext
        The stage (``dim`` is used).
    seed : int
        Seed of every random choice (Sobol scrambling, candidates).
    **options
        Fields of :class:`BO.Options`.

    Notes
    -----
    The GP is told the log cost (``log_cost``: the ranking of the cost, numerically tame for
    the square's eTxIAE); ``cost`` is not used.
    """

    Options = _Options
    #: Told the constraint values (``tell(..., constraints=c)``); used only on a stage with a specification.
    constrained = True

    def __init__(self, *, context, seed: int, **options) -> None:
        self.options = self.Options(**options)
        o = self.options
        self.dim = d = int(context.dim)
        self.rng = np.random.default_rng(seed)
        self.n_init = o.n_init if o.n_init is not None else min(max(8, d + 2), 20)
        self.use_tr = o.trust_region == "on" or (o.trust_region == "auto" and d > o.trust_region_dim)
        self.refit_every = o.refit_every if o.refit_every is not None else (20 if self.use_tr else 4)
        self.prior = HyperPrior(
            length_scale_bounds=(o.length_scale_min, o.length_scale_max),
            length_scale_median=o.length_scale_median,
            length_scale_log_sd=o.length_scale_log_sd,
        )
        self.tr = (
            TrustRegion(
                length_init=o.tr_length_init,
                length_min=o.tr_length_min,
                length_max=o.tr_length_max,
                success_tolerance=o.tr_success_tolerance,
                failure_tolerance=o.tr_failure_tolerance if o.tr_failure_tolerance is not None else max(4, d),
            )
            if self.use_tr
            else None
        )
        self._init_points = self._design()
        self._x = np.empty((0, d))
        self._z = np.empty(0)  # log costs
        self._setup_constraints(context)
        self._life = 0  # index of the first point of the trust region's current life
        self._bar = math.inf  # the run's best when the life began or last reopened
        self.hyper: Hyper | None = None
        self._since_fit = 0
        self.stats = {"iterations": 0, "refits": 0, "tr_restarts": 0, "fresh_restarts": 0}

    def _setup_constraints(self, context) -> None:
        """The constraint path, on a stage whose told columns include a specification (else inactive: as before)."""
        o = self.options
        names = tuple(getattr(context, "constraint_names", None) or ())
        kinds = tuple(getattr(context, "constraint_kinds", None) or ())
        cols = parse_columns(names, kinds) if names else ()
        self._spec = tuple(c for c in cols if c.kind == "specification")
        self._n_cols = len(cols)
        self._c = np.empty((0, len(cols)))
        self._feasible = np.empty(0, dtype=bool)
        self._merit = np.empty(0)  # tuners.gp.feasibility.merits; the log cost without a specification
        self._feas: FeasibilityModel | None = None
        if not self._spec:
            return
        modelled = [c for c in cols if c.kind == "specification" or o.envelope_weight > 0 or o.safe_probability > 0]
        self._feas = FeasibilityModel(modelled, self.prior)
        safe, space = getattr(context, "safe_gains", None), getattr(context, "space", None)
        if o.safe_start and safe is not None and space is not None:
            self._init_points[0] = np.clip(space.to_unit(np.asarray(safe, dtype=float)[None, :])[0], 0.0, 1.0)

    def _merits(self, z: np.ndarray, constraints) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Merit, told values (None without a specification) and feasibility of told rows."""
        if self._feas is None:
            return z, None, np.ones(len(z), dtype=bool)
        if constraints is None:
            raise ValueError(
                "The 'constraints' parameter of BO.tell must be an array of shape (k, m) on a stage with a "
                "specification. Got None instead."
            )
        c = np.asarray(constraints, dtype=float).reshape(len(z), self._n_cols)
        merit, feasible = merits(z, c, self._spec)
        return merit, c, feasible

    def _design(self) -> np.ndarray:
        """``n_init`` scrambled-Sobol points (a fresh scrambling at every call)."""
        sobol = qmc.Sobol(self.dim, scramble=True, seed=self.rng)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance properties need powers of 2
            return sobol.random(self.n_init)

    # ------------------------------------------------------------------ contract
    def ask(self, n: int) -> np.ndarray:
        k = len(self._z) - self._life
        if k < self.n_init:
            return self._init_points[k : k + 1].copy()
        return self.next_point()[None, :]

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray, constraints=None) -> None:
        """Learn the told points; ``constraints`` (k, m) is used on a stage with a specification only."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        z = np.asarray(log_cost, dtype=float).ravel()
        # log_cost is always finite by contract; guard anyway so the GP is never poisoned
        z = np.where(np.isfinite(z), z, np.finfo(float).max / 1e6)
        merit, c, feasible = self._merits(z, constraints)
        for i, (row, v) in enumerate(zip(x, z)):
            restarted = False
            if self.tr is not None and len(self._z) - self._life >= self.n_init:
                best = float(self._merit[self._life :].min())
                # TuRBO's success rule, y < best - 1e-3 |best|, on the cost: 1e-3 in log cost
                # (with a specification, on the merit: feasible first, then the least infeasible)
                before = self.tr.restarts
                self.tr.update(merit[i] < best - 1e-3)
                restarted = self.tr.restarts > before
                self.stats["tr_restarts"] = self.tr.restarts
            self._x = np.vstack([self._x, row[None, :]])
            self._z = np.append(self._z, v)
            self._merit = np.append(self._merit, merit[i])
            self._feasible = np.append(self._feasible, feasible[i])
            if c is not None:
                self._c = np.vstack([self._c, c[i : i + 1]])
            if restarted:
                mode = self.options.tr_restart
                improved = float(self._merit[self._life :].min()) < self._bar - 1e-3
                if mode == "fresh" or (mode == "adaptive" and not improved):
                    self._life = len(self._z)
                    self._init_points = self._design()
                    self.hyper = None
                    self.stats["fresh_restarts"] += 1
                self._bar = float(self._merit.min())

    def observe(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray, constraints=None) -> None:
        """Learn points evaluated outside ask (a stage's initial points) as its own: :meth:`tell`."""
        self.tell(x, cost, log_cost, constraints=constraints)

    # ------------------------------------------------------------------ model
    def _window(self) -> np.ndarray:
        """Indices of the points the GP sees: the current life's, at most the best and the newest."""
        n = len(self._z)
        o = self.options
        life = np.arange(self._life, n)
        if len(life) <= o.window_best + o.window_recent:
            return life
        best = self._life + np.argsort(self._merit[self._life :], kind="stable")[: o.window_best]
        return np.union1d(best, np.arange(n - o.window_recent, n))

    def _posterior(self) -> Posterior:
        idx = self._window()
        x = self._x[idx]
        y = warp(self._z[idx], method=self.options.warping, clip_quantile=self.options.clip_quantile)
        n = len(idx)
        self._since_fit += 1
        if self.hyper is None or n < 2 * self.n_init + 10 or self._since_fit >= self.refit_every:
            fresh = self.hyper is None or self.stats["refits"] % 5 == 0  # a fresh start now and then
            self.hyper = fit_map_hyper(x, y, prior=self.prior, init=self.hyper, fresh=fresh)
            self._since_fit = 0
            self.stats["refits"] += 1
            refit = True
        else:
            refit = False
        h = self.hyper
        if self._feas is not None:
            self._feas.fit(x, self._c[idx], refit=refit)
        self._idx = idx
        return Posterior(x, y, h.length_scale, h.signal_var, h.noise_var)

    # ------------------------------------------------------------------ acquisition
    def _candidates(self, post: Posterior, center: np.ndarray) -> np.ndarray:
        o = self.options
        if self.tr is not None:
            lo, hi = self.tr.bounds(center, post.length_scale)
            return perturbation_candidates(center, lo, hi, o.n_candidates, o.perturb_coords, self.rng)
        parts = [self.rng.random((o.n_candidates, self.dim))]
        parts += [box_candidates(center, s, o.n_local, self.rng, faces=o.face_points) for s in o.local_scales]
        return np.vstack(parts)

    def _polish(self, post: Posterior, starts: np.ndarray, best: float | None, bounds) -> tuple[np.ndarray, float]:
        """L-BFGS-B from each start on the acquisition (log EI, plus the log feasibility on a constrained stage)."""
        noise = post.noise_var
        weights = self._weights

        def neg_acq(u: np.ndarray) -> tuple[float, np.ndarray]:
            f, g = 0.0, np.zeros(u.size)
            if best is not None:
                m, v, dm, dv = post.mean_var_grad(u)
                s = math.sqrt(v + noise)
                f, g = log_expected_improvement_grad(m, s, dm, dv / (2.0 * s), best)
            if self._feas is not None:
                fp, gp = self._feas.log_pof_grad(u, weights)
                f, g = f + fp, g + gp
            return -f, -g

        xb, fb = starts[0], math.inf
        for s in starts:
            r = minimize(neg_acq, s, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": 30})
            if np.isfinite(r.fun) and r.fun < fb:
                xb, fb = np.clip(r.x, 0.0, 1.0), float(r.fun)
        return xb, fb

    def _incumbent(self, post: Posterior) -> tuple[np.ndarray, float | None]:
        """The search's centre (the best point; with a specification the best feasible, else the least
        infeasible) and the EI's incumbent (None: feasibility first, no EI term)."""
        if self._feas is None:
            i_best = int(np.argmin(post.y))
            return post.x[i_best], float(post.y[i_best])
        merit = self._merit[self._idx]
        feasible = self._feasible[self._idx]
        center = post.x[int(np.argmin(merit))]
        if feasible.any():
            return center, float(post.y[feasible].min())
        return center, None if self.options.feasibility_first else float(post.y.min())

    def _acquisition(self, post: Posterior, cand: np.ndarray, best: float | None, *, screen: bool) -> np.ndarray:
        """Log EI (the next observation's: latent plus noise variance) plus the weighted log feasibility."""
        acq = np.zeros(len(cand))
        if best is not None:
            mu, var = post.screen(cand) if screen else post.predict(cand)
            acq = log_expected_improvement(mu, np.sqrt(var + post.noise_var), best)
        if self._feas is not None:
            acq = acq + self._feas.log_pof(cand, self._weights, screen=screen)
            p = self.options.safe_probability
            if p > 0:  # candidates the envelope model finds likely unsafe rank behind every other
                safe = self._feas.log_pof(cand, {"envelope": 1.0}, screen=screen)
                acq = np.where(safe >= math.log(p), acq, _UNSAFE + safe)
        return acq

    def _safe_enough(self, u: np.ndarray) -> bool:
        """Whether a polished point passes the envelope filter (``safe_probability``; always without it)."""
        p = self.options.safe_probability
        if self._feas is None or p <= 0:
            return True
        return bool(self._feas.log_pof(u[None, :], {"envelope": 1.0})[0] >= math.log(p))

    def next_point(self) -> np.ndarray:
        """The next point to evaluate (one iteration)."""
        self.stats["iterations"] += 1
        post = self._posterior()
        center, best = self._incumbent(post)
        self._weights = {"specification": 1.0, "envelope": self.options.envelope_weight}
        cand = self._candidates(post, center)
        # EI of the next observation: latent plus noise variance (the warping ties values, so
        # the fitted noise is the model's own measure of what it cannot resolve)
        n_rescore = self.options.n_rescore
        if 0 < n_rescore < len(cand):
            lei = self._acquisition(post, cand, best, screen=True)
            top = np.argpartition(-lei, n_rescore - 1)[:n_rescore]
            cand = cand[top]
        lei = self._acquisition(post, cand, best, screen=False)
        order = np.argsort(-lei)
        x_best, f_best = cand[order[0]], float(lei[order[0]])
        if self.options.n_polish:
            if self.tr is not None:
                lo, hi = self.tr.bounds(center, post.length_scale)
                bounds = list(zip(lo, hi))
            else:
                bounds = [(0.0, 1.0)] * self.dim
            xp, fp = self._polish(post, cand[order[: self.options.n_polish]], best, bounds)
            if -fp > f_best and self._safe_enough(xp):
                x_best = xp
        return x_best
