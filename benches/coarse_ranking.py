#!/usr/bin/env python3
"""How well the coarse resolution of coarse-to-fine ranks placements the way
the scenario's resolution does (docs/solver.md, "Coarse-to-fine").

For each scenario: J at N uniform random feasible placements (bounds only:
the paper's examples have no other rows) at the fine resolution (the
scenario's, or --fine-cell/--fine-image) and at the coarse one (twice the
cell side, image sides divided by 4, as `cellc solve` does by default), then
- Spearman's rank correlation of the two,
- the regret: fine J at the coarse ranking's best point over the fine best,
- the same within a box of +-0.04 (scaled units) around the coarse best
  point, where the final phase of coarse-to-fine searches.

Usage: benches/coarse_ranking.py [--points 32] [--seed 0] SCENARIO...
Needs numpy and scipy; build first (cargo build --release).
"""

import argparse
import json
import os
import subprocess

import numpy as np
from scipy.stats import spearmanr

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CELLC = os.environ.get("CELLC", os.path.join(HERE, "target", "release", "cellc"))


def problem(scenario):
    out = subprocess.run(
        [CELLC, "solve", scenario, "--json", "--max-evaluations", "1", "--global", "off",
         "--coarse", "off"],
        capture_output=True, text=True, check=True,
    )
    doc = json.loads(out.stdout)
    return doc["problem"]["parameters"], doc["search"]["final"]


def evaluate(scenario, points, overrides):
    lines = "".join(json.dumps({"s": [float(v) for v in p]}) + "\n" for p in points)
    out = subprocess.run(
        [CELLC, "eval", scenario, "--stdin", *overrides],
        input=lines, capture_output=True, text=True, check=True,
    )
    return np.array([json.loads(l).get("J", np.nan) for l in out.stdout.splitlines()])


def resolution_overrides(cell_m, width, height):
    return ["--cell-size", f"{cell_m * 100:g}cm", "--image-size", f"{width}x{height}"]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenarios", nargs="+")
    parser.add_argument("--points", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"{'scenario':<22} {'where':<8} {'points':>6} {'spearman':>9} {'regret':>8}")
    for scenario in args.scenarios:
        params, final = problem(scenario)
        lower = np.array([p["lower"] for p in params])
        upper = np.array([p["upper"] for p in params])
        cell_m = final["cell_m"]
        width, height = next(iter(final["images"].values()))
        fine = resolution_overrides(cell_m, width, height)
        coarse = resolution_overrides(2 * cell_m, max(-(-width // 4), 8), max(-(-height // 4), 8))
        rng = np.random.default_rng(args.seed)
        points = lower + rng.random((args.points, len(params))) * (upper - lower)
        jf, jc = evaluate(scenario, points, fine), evaluate(scenario, points, coarse)
        rho = spearmanr(jf, jc).statistic
        regret = jf[np.argmin(jc)] / jf.min() - 1
        name = os.path.basename(scenario)
        print(f"{name:<22} {'global':<8} {len(points):>6} {rho:9.3f} {100 * regret:7.2f}%")
        centre = points[np.argmin(jc)]
        width_s = 0.04 * (upper - lower)
        local = np.clip(
            centre + (2 * rng.random((args.points // 2, len(params))) - 1) * width_s, lower, upper
        )
        jf, jc = evaluate(scenario, local, fine), evaluate(scenario, local, coarse)
        rho = spearmanr(jf, jc).statistic
        regret = jf[np.argmin(jc)] / jf.min() - 1
        print(f"{name:<22} {'local':<8} {len(local):>6} {rho:9.3f} {100 * regret:7.2f}%")


if __name__ == "__main__":
    main()
