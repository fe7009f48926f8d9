#!/usr/bin/env python3
"""The solver against established peers on a scenario, through `cellc eval
--stdin` (docs/solver.md, "Against other solvers").

For each seed: `cellc solve` with its defaults (and with `--global off`),
and Powell's LINCOA (PDFO) restarted from uniform random points in the
feasible box until a budget is spent. Reported per run: the J reached, the
evaluations it took to come within 1 % of the best J known, and the total.
The best J known is the least value any run (or `--long`, a long global
cellc solve) ever evaluated.

Usage: benches/peers.py SCENARIO [--cell-size 9cm --image-size 80x60]
       [--seeds 3] [--budget 1500] [--long]
Needs numpy and pdfo; pdfo's wheels are built against NumPy 1, so use a
virtual environment: python3 -m venv V && V/bin/pip install "numpy<2" "scipy<1.14"
pdfo, then V/bin/python benches/peers.py ... Build first (cargo build --release).
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CELLC = os.environ.get("CELLC", os.path.join(HERE, "target", "release", "cellc"))


class Evaluator:
    """One long-lived `cellc eval --stdin`; every value it returns is kept."""

    def __init__(self, scenario, overrides, lower, upper):
        self.lower, self.upper = lower, upper
        self.proc = subprocess.Popen(
            [CELLC, "eval", scenario, "--stdin", *overrides],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            bufsize=1,
        )
        self.values = []

    def __call__(self, x):
        # Peers may step outside the bounds by rounding: clip into them (a
        # point outside a general constraint is an error, counted as 1.0).
        x = np.clip(x, self.lower, self.upper)
        self.proc.stdin.write(json.dumps({"s": [float(v) for v in x]}) + "\n")
        self.proc.stdin.flush()
        answer = json.loads(self.proc.stdout.readline())
        value = answer.get("J")
        if value is None:  # infeasible or failed: a bad value, still counted
            value = 1.0
        self.values.append(value)
        return value

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def solve(scenario, overrides, extra):
    out = subprocess.run(
        [CELLC, "solve", scenario, "--json", *overrides, *extra],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


def first_within(values, target):
    best = float("inf")
    for i, v in enumerate(values):
        best = min(best, v)
        if best <= target:
            return i + 1
    return None


def lincoa_restarts(scenario, overrides, problem, seed, budget):
    from pdfo import pdfo

    params = problem["parameters"]
    lower = np.array([p["lower"] for p in params])
    upper = np.array([p["upper"] for p in params])
    a = np.array(problem["A"]).reshape(-1, len(params)) if problem["A"] else None
    b = np.array(problem["b"]) if problem["b"] else None
    rng = np.random.default_rng(seed)
    f = Evaluator(scenario, overrides, lower, upper)
    x0 = np.array([p["start"] for p in params])
    while len(f.values) < budget:
        constraints = []
        if a is not None:
            from scipy.optimize import LinearConstraint

            constraints = [LinearConstraint(a, -np.inf, b)]
        left = budget - len(f.values)
        pdfo(
            f,
            x0,
            method="lincoa",
            bounds=list(zip(lower, upper)),
            constraints=constraints,
            options={"maxfev": max(left, len(params) + 3), "rhobeg": 0.25 * min(upper - lower)},
        )
        while True:
            x0 = lower + rng.random(len(params)) * (upper - lower)
            if a is None or np.all(a @ x0 <= b):
                break
    f.close()
    return f.values[:budget]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenario")
    parser.add_argument("--cell-size")
    parser.add_argument("--image-size")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--budget", type=int, default=1500)
    parser.add_argument("--long", action="store_true")
    args = parser.parse_args()
    overrides = []
    if args.cell_size:
        overrides += ["--cell-size", args.cell_size]
    if args.image_size:
        overrides += ["--image-size", args.image_size]
    problem = solve(args.scenario, overrides, ["--max-evaluations", "1", "--global", "off"])[
        "problem"
    ]
    runs = []
    for seed in range(args.seeds):
        for name, extra in [
            ("cellc", ["--seed", str(seed)]),
            ("cellc --global off", ["--seed", str(seed), "--global", "off"]),
        ]:
            doc = solve(args.scenario, overrides, extra)
            values = [h["best_J"] for h in doc["history"]]
            evals = [h["evaluations"] for h in doc["history"]]
            runs.append((name, seed, doc["J_star"], doc["evaluations"], list(zip(evals, values))))
        values = lincoa_restarts(args.scenario, overrides, problem, seed, args.budget)
        running = np.minimum.accumulate(values)
        runs.append(("LINCOA restarts", seed, float(running[-1]), len(values), list(enumerate(running, 1))))
    best = min(r[2] for r in runs)
    if args.long:
        doc = solve(
            args.scenario,
            overrides,
            ["--samples", "2000", "--starts", "20", "--max-evaluations", "20000"],
        )
        best = min(best, doc["J_star"])
        print(f"long run: J {doc['J_star']:.6e} in {doc['evaluations']} evaluations")
    target = 1.01 * best
    print(f"{args.scenario} {' '.join(overrides)}: best J known {best:.6e}, target {target:.6e}")
    print(f"{'solver':<20} {'seed':>4} {'J':>12} {'vs best':>8} {'to 1 %':>7} {'total':>6}")
    for name, seed, j, total, trace in runs:
        reach = next((e for e, v in trace if v is not None and v <= target), None)
        print(
            f"{name:<20} {seed:>4} {j:12.6e} {100 * (j / best - 1):7.2f}% "
            f"{reach if reach is not None else '-':>7} {total:>6}"
        )


if __name__ == "__main__":
    sys.exit(main())
