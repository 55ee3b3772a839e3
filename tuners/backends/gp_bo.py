"""GP Bayesian optimisation with MATLAB bayesopt's expected-improvement-plus (TUNERS.md 1).

The algorithm the paper ran: 4 random seed points; an ARD Matern 5/2 GP with a constant mean and
estimated noise (scikit-learn's kernels and marginal-likelihood fit, :mod:`tuners.gp.hyper`);
expected improvement measured from the lowest posterior mean; the acquisition maximised by
dense random sampling plus local polishing; and the "plus" over-exploitation rule: when the
latent std at the chosen point is below ``exploration_ratio`` x the noise std, the length
scales are divided by the iteration number and the point is chosen again, each retry dividing by
a further 10, at most 5 times (the last choice is kept).

Speed (for 1000-evaluation 18-D runs): at most ``active_set`` points in the model (MATLAB's
``GPActiveSetSize`` = 300, keeping the best and newest points), hyperparameters refitted on a
geometric schedule with warm starts, and a vectorised posterior (:mod:`tuners.gp.posterior`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from tuners.gp.hyper import Hyper, fit_hyper
from tuners.gp.posterior import Posterior, expected_improvement, expected_improvement_grad

__all__ = ["GPBO"]


class GPBO:
    """GP-BO with expected-improvement-plus, one point per ask.

    Parameters
    ----------
    context : OptimizerContext
    seed : int
    n_seed_points : int
        Uniform random points before the GP is used (MATLAB: 4).
    transform : {"none", "log"}
        Objective the GP models: the raw cost (the paper) or its log (recommended for the square
        task's eTxIAE, SPEC 7.9).
    exploration_ratio : float
        The plus rule's threshold on latent std / noise std (MATLAB: 0.5).
    max_plus_retries : int
        Length-scale changes per iteration before the point is accepted (MATLAB: 5).
    active_set : int
        Largest number of observations in the GP (MATLAB: 300).
    n_candidates : int
        Uniform candidates scored per acquisition step.
    n_polish : int
        Best candidates polished by L-BFGS-B (for both the mean and the EI).
    refit_growth : float
        Hyperparameters are refitted when the data grew by this fraction since the last fit
        (every iteration while fewer than 30 points).
    noise_std_floor : float
        Lower bound of the estimated noise std, as a fraction of the observations' std. MATLAB
        bounds it too (``SigmaLowerBound``, value not documented). The plus rule compares the
        latent std with the noise std, so this floor sets how often it explores: with 0.01
        (fitrgp's documented default) the GP stayed on the 25-IAE plateau of the attitude stages
        in 4 of 6 seeds, against none of the 6 recorded MATLAB attitude runs; 0.1 (the default)
        finds the low-IAE region in 5 of 6, as MATLAB did.
    """

    def __init__(
        self,
        *,
        context,
        seed: int,
        n_seed_points: int = 4,
        transform: str = "none",
        exploration_ratio: float = 0.5,
        max_plus_retries: int = 5,
        active_set: int = 300,
        n_candidates: int = 2000,
        n_polish: int = 3,
        refit_growth: float = 0.05,
        noise_std_floor: float = 0.1,
    ) -> None:
        from uuv_envs.validation import check_choice

        check_choice(transform, "transform", "GPBO", ("none", "log"))
        if isinstance(exploration_ratio, bool) or not isinstance(exploration_ratio, (int, float)) or not (
            math.isfinite(exploration_ratio) and exploration_ratio >= 0
        ):
            raise ValueError(
                f"The 'exploration_ratio' option of GPBO must be a finite float >= 0. Got {exploration_ratio!r} instead."
            )
        for name, v, lo in (
            ("n_seed_points", n_seed_points, 1),
            ("active_set", active_set, 10),
            ("n_candidates", n_candidates, 10),
            ("n_polish", n_polish, 0),
            ("max_plus_retries", max_plus_retries, 0),
        ):
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"The {name!r} option of GPBO must be an int >= {lo}. Got {v!r} instead.")
        self.dim = int(context.dim)
        self.rng = np.random.default_rng(seed)
        self.n_seed_points = n_seed_points
        self.transform = transform
        self.exploration_ratio = float(exploration_ratio)
        self.max_plus_retries = max_plus_retries
        self.active_set = active_set
        self.n_candidates = n_candidates
        self.n_polish = n_polish
        self.refit_growth = float(refit_growth)
        if isinstance(noise_std_floor, bool) or not isinstance(noise_std_floor, (int, float)) or not (
            0 < noise_std_floor < 1
        ):
            raise ValueError(
                f"The 'noise_std_floor' option of GPBO must be a float in (0, 1). Got {noise_std_floor!r} instead."
            )
        self.noise_floor = float(noise_std_floor) ** 2  # variance, standardised units
        self._x: list[np.ndarray] = []
        self._y: list[float] = []
        self.hyper: Hyper | None = None
        self._refit_n = 0
        self._random_active: np.ndarray = np.zeros(0, dtype=int)
        self.stats = {"iterations": 0, "refits": 0, "plus_fired": 0, "plus_retries": 0, "plus_gave_up": 0}

    # ------------------------------------------------------------------ contract
    def ask(self, n: int) -> np.ndarray:
        if len(self._y) < self.n_seed_points:
            return self.rng.random((1, self.dim))
        return self.next_point()[None, :]

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        values = np.asarray(log_cost if self.transform == "log" else cost, dtype=float)
        # never poison the GP: the loop gives finite crash penalties; guard overflowed costs too
        values = np.where(np.isfinite(values), values, np.finfo(float).max / 1e3)
        for row, v in zip(np.asarray(x, float), values):
            self._x.append(row.copy())
            self._y.append(float(v))

    observe = tell

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ model
    def _active(self) -> np.ndarray:
        """Indices of the observations in the GP: all, or the best, the newest and a random rest."""
        n = len(self._y)
        if n <= self.active_set:
            return np.arange(n)
        y = np.asarray(self._y)
        keep_best, keep_new = self.active_set // 10, self.active_set // 15
        protected = set(np.argsort(y, kind="stable")[:keep_best].tolist()) | set(range(n - keep_new, n))
        rest = [i for i in self._random_active.tolist() if i not in protected]
        need = self.active_set - len(protected)
        if len(rest) < need:  # draw a new random subset (at refits, or when too few remain)
            pool = np.array([i for i in range(n) if i not in protected])
            rest = self.rng.choice(pool, size=need, replace=False).tolist()
            self._random_active = np.array(rest)
        return np.array(sorted(protected | set(rest[:need])))

    def _posterior(self) -> Posterior:
        n = len(self._y)
        due = self.hyper is None or n < 30 or n - self._refit_n >= max(1, int(self.refit_growth * self._refit_n))
        if due and n > self.active_set:
            self._random_active = np.zeros(0, dtype=int)  # resample the random part with the refit
        idx = self._active()
        x = np.asarray(self._x)[idx]
        y = np.asarray(self._y)[idx]
        # standardise; divide by the largest magnitude first so that costs near the float range
        # (eTxIAE of long episodes) cannot overflow the variance
        scale = float(np.max(np.abs(y)))
        y = y / scale if scale > 0 else y
        mu, sd = float(y.mean()), float(y.std())
        sd = sd if sd > 0 and math.isfinite(sd) else 1.0
        ys = (y - mu) / sd
        if due:
            # warm start, plus a fresh start while the data are few and at every 4th refit after
            fresh = n <= 60 or self.stats["refits"] % 4 == 0
            self.hyper = fit_hyper(x, ys, init=self.hyper, fresh=fresh, noise_floor=self.noise_floor)
            self._refit_n = n
            self.stats["refits"] += 1
        h = self.hyper
        return Posterior(x, ys, h.length_scale, h.signal_var, h.noise_var)

    # ------------------------------------------------------------------ acquisition
    def _polish(self, fun, starts: np.ndarray) -> tuple[np.ndarray, float]:
        best_x, best_f = starts[0], math.inf
        bounds = [(0.0, 1.0)] * self.dim
        for s in starts:
            r = minimize(fun, s, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": 25})
            f = float(r.fun)
            if f < best_f:
                best_x, best_f = np.clip(r.x, 0.0, 1.0), f
        return best_x, best_f

    def _acquire(self, post: Posterior, cand: np.ndarray) -> tuple[np.ndarray, float]:
        """Maximise EI; return the point and its latent std."""
        noise = post.noise_var
        mu_c, var_c = post.predict(cand)
        mu_x, _ = post.predict(post.x, return_var=False)
        # 1) mu_best: the lowest posterior mean, from the best candidates and observations, polished
        pool = np.vstack([cand, post.x])
        mu_pool = np.concatenate([mu_c, mu_x])
        starts = pool[np.argsort(mu_pool)[: max(1, self.n_polish)]]
        if self.n_polish:
            _, mu_best = self._polish(lambda z: post.mean_grad(z), starts)
            mu_best = min(mu_best, float(mu_pool.min()))
        else:
            mu_best = float(mu_pool.min())
        # 2) EI measured from mu_best, with the observation std sigma_Q = sqrt(sigma_F^2 + sigma^2)
        ei = expected_improvement(mu_c, np.sqrt(var_c + noise), mu_best)
        order = np.argsort(-ei)
        x_best, f_best = cand[order[0]], -float(ei[order[0]])
        if self.n_polish:

            def neg_ei(z):
                m, v, dm, dv = post.mean_var_grad(z)
                s = math.sqrt(v + noise)
                e, de = expected_improvement_grad(m, s, dm, dv / (2.0 * s), mu_best)
                return -e, -de

            x_pol, f_pol = self._polish(neg_ei, cand[order[: self.n_polish]])
            if f_pol < f_best:
                x_best = x_pol
        _, var_x = post.predict(x_best[None, :])
        return x_best, math.sqrt(float(var_x[0]))

    def next_point(self) -> np.ndarray:
        """The next point to evaluate (one iteration of expected-improvement-plus)."""
        self.stats["iterations"] += 1
        post = self._posterior()
        cand = self.rng.random((self.n_candidates, self.dim))
        x, sig_f = self._acquire(post, cand)
        noise_sd = math.sqrt(post.noise_var)
        if sig_f >= self.exploration_ratio * noise_sd or self.max_plus_retries == 0:
            return x
        # the "plus" rule: over-exploiting -> shorten the length scales and choose again
        self.stats["plus_fired"] += 1
        factor = float(len(self._y))
        first = 0
        if math.sqrt(post.signal_var) < self.exploration_ratio * noise_sd:
            # sigma_F <= sigma_f for any length scales, so every retry but the last must fail and
            # only the last one's point is kept: go straight to it (same point, 5x less work)
            first = self.max_plus_retries - 1
            factor *= 10.0**first
            self.stats["plus_retries"] += first
        for _ in range(first, self.max_plus_retries):
            mod = post.with_length_scale(post.length_scale / factor)
            x, sig_f = self._acquire(mod, cand)
            self.stats["plus_retries"] += 1
            if sig_f >= self.exploration_ratio * noise_sd:
                return x
            factor *= 10.0
        self.stats["plus_gave_up"] += 1
        return x
