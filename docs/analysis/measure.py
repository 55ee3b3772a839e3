"""Figures of docs/analysis/README.md: model-based gains vs manual on the six steps and the square,
and the small-step agreement of the linear closed loop with the compiled simulation.

Run: NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 .venv/bin/python docs/analysis/measure.py
"""

from __future__ import annotations

import warnings

import control
import numpy as np

from tuners.paper import REPORTED, STAGED
from uuv_envs import DOFS, MANUAL_GAINS, SquareTask, StepTask, simulate
from uuv_envs.analysis import closed_loop, design_gains, linearization, sampled_step_response
from uuv_envs.tasks import STEP_AMPLITUDES

warnings.filterwarnings("ignore")


def small_step_table(gains, scale):
    lin = linearization()
    t_cl = closed_loop(lin.system, gains)
    base = simulate(gains, StepTask(dof="x", amplitude=0.0), record_trail=True).trail
    rows = []
    for i, d in enumerate(DOFS):
        a = scale * STEP_AMPLITUDES[d]
        tr = simulate(gains, StepTask(dof=d, amplitude=a), record_trail=True).trail
        dy = (tr.measurement - base.measurement)[:, i]
        iae_nl = np.trapezoid(np.abs(tr.reference[:, i] - dy), tr.t_s)
        tl = tr.t_s[tr.t_s >= 1.0] - 1.0
        resp = control.forced_response(t_cl[i, i], T=tl, U=np.full(tl.size, a))
        iae_l = np.trapezoid(np.abs(a - np.asarray(resp.outputs).reshape(-1)), tl)
        rows.append((d, iae_nl / abs(scale), iae_l / abs(scale), iae_l / iae_nl - 1.0))
    return rows


def sampled_table(gains, scale, t_step_s=1.0):
    lin = linearization(include_delay=False)
    d_s = t_step_s + 19.0
    base = simulate(gains, StepTask(dof="x", amplitude=0.0, t_step_s=t_step_s, duration_s=d_s), record_trail=True).trail
    rows = []
    for i, d in enumerate(DOFS):
        a = scale * STEP_AMPLITUDES[d]
        tr = simulate(gains, StepTask(dof=d, amplitude=a, t_step_s=t_step_s, duration_s=d_s), record_trail=True).trail
        dy = (tr.measurement - base.measurement)[:, i]
        iae_nl = np.trapezoid(np.abs(tr.reference[:, i] - dy), tr.t_s)
        t, r, y = sampled_step_response(lin, gains, d, a, t_step_s=t_step_s, duration_s=d_s)
        iae_l = np.trapezoid(np.abs(r[:, i] - y[:, i]), t)
        rows.append((d, iae_nl / abs(scale), iae_l / abs(scale), iae_l / iae_nl - 1.0))
    return rows


def main() -> None:
    mb, designs = design_gains()
    print("model-based designs (kp, ki, kd; crossover rad/s; PM at crossover; worst PM; kick fraction):")
    for d in DOFS:
        x = designs[d]
        print(f"  {d:5s} {np.array2string(x.gains, precision=4)} wc={x.crossover:.3g} pm={x.phase_margin:.1f} "
              f"worst={x.worst_margin:.1f} crossings={x.n_crossings} kick={x.kick:.3f}")
    lin = linearization()
    for label, g in (("model-based", mb), ("manual", np.array(MANUAL_GAINS))):
        cl = closed_loop(lin.system, g)
        lam = np.linalg.eigvals(np.asarray(cl.A))
        print(f"{label}: linear MIMO closed loop max Re(eig) = {lam.real.max():.4g}")
        iae = [simulate(g, StepTask(dof=d)).cost for d in DOFS]
        print(f"{label}: step IAE " + ", ".join(f"{d} {v:.3f}" for d, v in zip(DOFS, iae)))
        ep = simulate(g, SquareTask(max_duration_s=300.0))
        print(f"{label}: square completed={ep.completed} completion={ep.completion_time_s:.2f} s "
              f"ln eTxIAE={ep.log_cost:.2f} crashed={ep.crashed}")
    rep = REPORTED[STAGED]
    print(f"paper ({STAGED}): completion {rep['completion_s']} s, eTxIAE {rep['etxiae']:.3g} "
          f"(ln {np.log(rep['etxiae']):.2f}); manual reported {REPORTED['manual']['completion_s']} s")
    for scale in (0.01, 0.001):
        print(f"manual gains, steps of {scale:g} x the paper's: IAE / scale (nonlinear, continuous linear, rel. diff)")
        for d, a, b, r in small_step_table(np.array(MANUAL_GAINS), scale):
            print(f"  {d:5s} {a:.4f} {b:.4f} {r:+.3%}")
    for scale, ts in ((0.01, 1.0), (0.001, 1.0), (0.001, 30.0)):
        print(f"manual gains, steps of {scale:g} x the paper's at t = {ts:g} s: IAE / scale (nonlinear, sampled linear, diff)")
        for d, a, b, r in sampled_table(np.array(MANUAL_GAINS), scale, ts):
            print(f"  {d:5s} {a:.4f} {b:.4f} {r:+.3%}")


if __name__ == "__main__":
    main()
