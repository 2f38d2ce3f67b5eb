"""The study the paper leaves open: does any FSMC-ESO tuning reach the headline?

The three controllers are tuned with the same rules (:func:`hha_experiments.tune` docs,
docs/tune.md): same plant and reading, same objectives, same ranges per gain group, same
trial budget, seed and batch. The headline, as the claims scorecard scores it, is
"FSMC-ESO chatters least and overshoots least", on every joint: FSMC-ESO's chattering
index and overshoot below both SMC's and SMC-ESO's, joint by joint. It is checked against
the other two controllers at two operating points each: their **paper gains** and their
**best compromise** (:func:`hha_experiments.tune.pareto.compromise`). An FSMC-ESO
candidate is any *feasible* trial of its study (not only its Pareto points: the Pareto set
is of worst-joint ratios, the headline is joint by joint). The cost is the RMS tracking
error of the qualifying FSMC-ESO trial with the smallest worst-joint RMS error, against the
others' at the same operating point.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

OTHERS: tuple[str, ...] = ("smc", "smc-eso")
HEADLINE_METRICS: tuple[str, ...] = ("chattering", "overshoot")


def operating_points(summary: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``paper`` and ``compromise`` of one controller's summary: {trial, metrics}."""
    comp = summary["compromise"]
    return {
        "paper": {"trial": None, "metrics": summary["reference"]["metrics"]},
        "compromise": None if comp is None else {"trial": comp["trial"],
                                                  "metrics": comp["metrics"]},
    }  # fmt: skip


def _beats(candidate: Mapping[str, Sequence[float]],
           rivals: Sequence[Mapping[str, Sequence[float]]],
           metrics: Sequence[str] = HEADLINE_METRICS) -> bool:  # fmt: skip
    return all(
        candidate[m][j] < min(r[m][j] for r in rivals)
        for m in metrics for j in range(3)
    )  # fmt: skip


def headline(summaries: Mapping[str, Mapping[str, Any]],
             fsmc_points: Sequence[Mapping[str, Any]]) -> dict[str, Any]:  # fmt: skip
    """The answer per operating point of the others (``paper``, ``compromise``): the
    FSMC-ESO trials that beat both on chattering and overshoot on every joint, how many,
    and the cheapest of them in RMS error with the numbers beside the others' (or the
    closest miss), and how many trials hold each half of the headline alone."""
    feasible = [p for p in fsmc_points if p["feasible"]]
    out: dict[str, Any] = {"candidates": len(feasible)}
    for where in ("paper", "compromise"):
        rivals = {n: operating_points(summaries[n])[where] for n in OTHERS}
        if any(r is None for r in rivals.values()):
            out[where] = {"reached": False, "why": "a rival has no feasible trial"}
            continue
        rival_metrics = [r["metrics"] for r in rivals.values()]
        winners = [p for p in feasible if _beats(p["metrics"], rival_metrics)]
        entry: dict[str, Any] = {
            "reached": bool(winners), "trials": [p["trial"] for p in winners],
            "alone": {m: sum(_beats(p["metrics"], rival_metrics, (m,)) for p in feasible)
                      for m in HEADLINE_METRICS},
            "rivals": {n: {"trial": r["trial"], **_numbers(r["metrics"])}
                       for n, r in rivals.items()},
        }  # fmt: skip
        if winners:
            best = min(winners, key=lambda p: (max(p["metrics"]["rms_error"]), p["trial"]))
            rms_best = [min(r["rms_error"][j] for r in rival_metrics) for j in range(3)]
            entry["cheapest"] = {
                "trial": best["trial"], **_numbers(best["metrics"]),
                "parameters": best["parameters"],
                "rms_ratio_to_best_rival": [
                    best["metrics"]["rms_error"][j] / rms_best[j] for j in range(3)
                ],
            }  # fmt: skip
        else:
            entry["closest"] = _closest(feasible, rival_metrics)
        out[where] = entry
    return out


def _numbers(metrics: Mapping[str, Sequence[float]]) -> dict[str, list[float]]:
    return {m: list(metrics[m]) for m in ("chattering", "overshoot", "rms_error")}


def _closest(feasible: Sequence[Mapping[str, Any]],
             rivals: Sequence[Mapping[str, Sequence[float]]]) -> dict[str, Any] | None:  # fmt: skip
    """The FSMC-ESO trial whose worst ratio (its metric / the best rival's, over the
    headline metrics and joints) is smallest: how far the headline is missed."""
    def worst(p: Mapping[str, Any]) -> float:
        return max(p["metrics"][m][j] / min(r[m][j] for r in rivals)
                   for m in HEADLINE_METRICS for j in range(3))  # fmt: skip

    if not feasible:
        return None
    best = min(feasible, key=lambda p: (worst(p), p["trial"]))
    return {"trial": best["trial"], "worst_ratio": worst(best), **_numbers(best["metrics"])}


def _mm(v: Sequence[float]) -> str:
    return "/".join(f"{x * 1e3:.3f}" for x in v)


def _ns(v: Sequence[float]) -> str:
    return "/".join(f"{x:.3g}" for x in v)


def comparison_markdown(summaries: Mapping[str, Mapping[str, Any]],
                        answer: Mapping[str, Any]) -> str:  # fmt: skip
    """The comparison as Markdown: each controller's operating points, then the answer."""
    lines = ["| controller | point | trial | chattering TV(tau)/s (N/s) | overshoot (mm) | "
             "RMS error 1-4 s (mm) | feasible / trials |", "|---|---|---|---|---|---|---|"]
    for name, s in summaries.items():
        for where, p in operating_points(s).items():
            if p is None:
                lines.append(f"| {name} | {where} | none feasible | | | | |")
                continue
            m = p["metrics"]
            trial = "-" if p["trial"] is None else str(p["trial"])
            lines.append(f"| {name} | {where} | {trial} | {_ns(m['chattering'])} | "
                         f"{_mm(m['overshoot'])} | {_mm(m['rms_error'])} | "
                         f"{s['feasible']} / {s['trials']} |")  # fmt: skip
    lines.append("")
    for where in ("paper", "compromise"):
        a = answer[where]
        label = "at their paper gains" if where == "paper" else "at their own best compromise"
        if a.get("reached"):
            c = a["cheapest"]
            lines.append(
                f"- Against SMC and SMC-ESO {label}: **reached** by {len(a['trials'])} of "
                f"{answer['candidates']} feasible FSMC-ESO trials. The one with the least RMS "
                f"error (trial {c['trial']}): chattering {_ns(c['chattering'])} N/s, overshoot "
                f"{_mm(c['overshoot'])} mm, RMS error {_mm(c['rms_error'])} mm, "
                f"{'/'.join(f'{r:.2f}' for r in c['rms_ratio_to_best_rival'])} x the better "
                "rival's RMS error per joint."
            )
        else:
            c = a.get("closest")
            near = "" if not c else (
                f" Closest: trial {c['trial']}, worst ratio {c['worst_ratio']:.3g} (its metric "
                f"/ the better rival's, over chattering and overshoot and the joints; < 1 "
                f"would reach it): chattering {_ns(c['chattering'])} N/s, overshoot "
                f"{_mm(c['overshoot'])} mm."
            )
            alone = a.get("alone", {})
            split = "" if not alone else (
                f" Each half alone: {alone['chattering']} trials chatter least, "
                f"{alone['overshoot']} overshoot least, on every joint."
            )
            n = answer["candidates"]
            lines.append(f"- Against SMC and SMC-ESO {label}: **not reached** by any of {n} "
                         f"feasible FSMC-ESO trials.{split}{near}")  # fmt: skip
    return "\n".join(lines) + "\n"
