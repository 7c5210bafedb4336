"""The optimisers: one objective, scipy's differential evolution then a Nelder-Mead polish;
several, pymoo's NSGA-II. Both seeded; each generation is one batch of the engine
(records in the order asked), so the designs do not depend on the number of workers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pkm.synthesis.evaluate import Problem, evaluate_design, score
from pkm.synthesis.parametric import require

__all__ = ["DEFAULT_BUDGET", "differential_evolution", "nsga2", "pareto_mask"]

#: Evaluations of a run by default (the polish adds at most half as many again).
DEFAULT_BUDGET = 200


def _population(problem: Problem, budget: int) -> tuple[int, int]:
    """(popsize multiplier, generations after the first) of about ``budget`` evaluations."""
    n = len(problem.parameters)
    per = max(5, min(15, budget // (4 * n) or 1))
    size = per * n
    return per, max(1, budget // size - 1)


def differential_evolution(problem: Problem, engine, budget: int = DEFAULT_BUDGET, seed: int = 0) -> dict:
    """Minimise the one objective (its penalised score): DE over the parameter box, then polish.

    Returns:
        ``{"x": best vector, "score": its score, "de_evaluations", "polish_evaluations"}``.
    """
    from scipy.optimize import Bounds, minimize
    from scipy.optimize import differential_evolution as de

    lo, hi = problem.lower, problem.upper
    span = hi - lo
    counts = {"de": 0, "polish": 0}

    def batch(xs) -> list[float]:
        recs = engine.map(evaluate_design, problem, [list(map(float, x)) for x in xs])
        return [score(problem, r)[0] for r in recs]

    def mapper(_func, xs):
        xs = list(xs)
        counts["de"] += len(xs)
        return batch(xs)

    per, gens = _population(problem, budget)

    def one(x) -> float:  # called by scipy only through the mapper
        return batch([x])[0]

    res = de(
        one,
        Bounds(lo, hi),
        seed=seed,
        popsize=per,
        maxiter=gens,
        tol=0.0,
        atol=0.0,
        polish=False,
        updating="deferred",
        workers=mapper,
        init="latinhypercube",
    )
    best_x, best_f = np.array(res.x, float), float(res.fun)
    floor = 1.0 + 1e-9 if problem.objectives[0] in ("isotropy", "kappa_max") else -math.inf  # kappa >= 1
    if (
        floor < best_f < 1e5
    ):  # a feasible design not at the floor: polish it (normalised coordinates, clipped to the box)
        state: dict[str, Any] = {"x": best_x, "f": best_f}

        def f(u):
            x = np.clip(lo + np.asarray(u) * span, lo, hi)
            counts["polish"] += 1
            v = batch([x])[0]
            if v < state["f"]:
                state["x"], state["f"] = x, v
            return v

        u0 = (best_x - lo) / span
        n = len(u0)
        step = 0.25 / max(1, per * n) ** (1.0 / n)
        simplex = [u0] + [
            np.clip(u0 + step * np.eye(n)[i], 0, 1) if u0[i] + step <= 1 else u0 - step * np.eye(n)[i] for i in range(n)
        ]
        minimize(
            f,
            u0,
            method="Nelder-Mead",
            options={
                "initial_simplex": np.array(simplex),
                "xatol": 1e-9,
                "fatol": 1e-12,
                "maxfev": max(30, math.ceil(budget / 2)),
            },
        )
        best_x, best_f = state["x"], state["f"]
    return {"x": best_x, "score": best_f, "de_evaluations": counts["de"], "polish_evaluations": counts["polish"]}


def pareto_mask(F: np.ndarray) -> np.ndarray:
    """Rows of ``F`` (minimised columns) that no other row dominates (ties kept)."""
    F = np.asarray(F, float)
    keep = np.ones(len(F), bool)
    for i in range(len(F)):
        dom = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        keep[i] = not dom.any()
    return keep


def nsga2(problem: Problem, engine, budget: int = DEFAULT_BUDGET, seed: int = 0) -> dict:
    """A Pareto front of the objectives (pymoo's NSGA-II, seeded).

    Returns:
        ``{"generations", "population"}``; the front is taken over every evaluated
        design by the run (:func:`pareto_mask`), so no evaluated design dominates it.
    """
    require("pymoo", "a multi-objective synthesis")
    from pymoo.algorithms.moo.nsga2 import NSGA2  # type: ignore[import-untyped]
    from pymoo.core.problem import Problem as PymooProblem  # type: ignore[import-untyped]
    from pymoo.optimize import minimize  # type: ignore[import-untyped]

    n_obj = len(problem.objectives)
    pop = max(8, min(40, budget // 5))
    gens = max(1, budget // pop)

    class _Batch(PymooProblem):
        def __init__(self):
            super().__init__(n_var=len(problem.parameters), n_obj=n_obj, xl=problem.lower, xu=problem.upper)

        def _evaluate(self, X, out, *args, **kwargs):
            recs = engine.map(evaluate_design, problem, [list(map(float, x)) for x in X])
            out["F"] = np.array([score(problem, r) for r in recs], float)

    minimize(_Batch(), NSGA2(pop_size=pop), ("n_gen", gens), seed=seed, verbose=False)
    return {"generations": gens, "population": pop}
