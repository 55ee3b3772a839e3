"""Robust tuning's public names: the robust plans (:mod:`tuners.catalogue`) and the held-out closing (:mod:`tuners.closing`).

* :func:`paper_staged_robust` - the six stages of ``paper-staged``, each on a training scenario
  set with a CVaR cost; :func:`square_robust` - the square stage of ``paper-simultaneous`` the
  same way (both built in as ``paper-staged-robust`` and ``paper-simultaneous-robust``);
* :func:`closing_over_scenarios` - final gains flown on the square over a held-out set.
"""

from __future__ import annotations

from tuners.catalogue import ROBUST_SQUARE, ROBUST_STAGED, paper_staged_robust, square_robust
from tuners.closing import HELDOUT_N, HELDOUT_SEED, check_closing_scenarios, closing_over_scenarios
from tuners.results import ScenarioClosing

__all__ = [
    "ROBUST_STAGED",
    "ROBUST_SQUARE",
    "paper_staged_robust",
    "square_robust",
    "ScenarioClosing",
    "HELDOUT_N",
    "HELDOUT_SEED",
    "check_closing_scenarios",
    "closing_over_scenarios",
]
