"""Item 7: the fixed-step plant against the DOP853 reference, in the same closed loop."""

from __future__ import annotations

from hha_ctrl.config import CONTROLLER_NAMES
from hha_ctrl.controllers import make_controller
from hha_experiments.bench.settings import BenchSettings
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, rk4_step


def bench_accuracy(cfg: BenchSettings) -> dict[str, float]:
    """Item 7: fixed-step plant vs the DOP853 reference, same closed loop, per controller."""
    from hha_plant.reference import reference_step

    p = ArmParams()
    h = 1e-3
    n_steps = round(cfg.accuracy_t_end / h)
    out = {}
    for name in CONTROLLER_NAMES:
        ours, ref = make_controller(name), make_controller(name)
        q_a = q_b = PAPER_INITIAL_POSITION
        v_a = v_b = (0.0, 0.0, 0.0)
        ours.reset(q_a, v_a)
        ref.reset(q_b, v_b)
        worst = 0.0
        for n in range(n_steps):
            t = n * h
            step_a = rk4_step(t, q_a, v_a, ours.step(t, q_a, v_a).thrust, h, p)
            step_b = reference_step(q_b, v_b, ref.step(t, q_b, v_b).thrust, h, p)
            q_a, v_a, q_b, v_b = step_a.q, step_a.dq, step_b.q, step_b.dq
            worst = max(worst, *(abs(a - b) for a, b in zip(q_a, q_b, strict=True)))
        out[name] = worst
    return out
