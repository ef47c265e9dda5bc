"""How closely an optimization keeps its time budget (goal: within 10 %).

A demonstration whose tolerance lies far below its noise makes the minimum-N search scan on and on;
each run is given a budget and stopped by it. Prints elapsed / budget for each size and budget.
"""

from __future__ import annotations

import time

import numpy as np

from app.errors import BudgetExceededError
from app.splines import Demonstration, OptimizationConfig, optimize_demonstration


def main() -> None:
    rng = np.random.default_rng(0)
    print("elapsed / time budget of optimizations stopped by their budget (goal <= 1.10)")
    for n in (6_000, 57_000):
        t = np.linspace(0, 60, n)
        position = np.c_[0.4 + 0.1 * np.sin(t / 5), 0.1 * np.cos(t / 7), 0.3 + 0 * t]
        demo = Demonstration(t, position + 1e-3 * rng.normal(size=(n, 3)), stiffness=np.ones(n))
        for budget in (0.3, 1.0, 3.0):
            start = time.perf_counter()
            try:
                optimize_demonstration(demo, OptimizationConfig(rho_min=1e-5, rho_max=2e-5, time_budget_s=budget))
                outcome = "finished"
            except BudgetExceededError:
                outcome = "stopped"
            ratio = (time.perf_counter() - start) / budget
            print(f"  {n:>6} samples, budget {budget:>4.1f} s: {outcome}, elapsed / budget = {ratio:.3f}")


if __name__ == "__main__":
    main()
