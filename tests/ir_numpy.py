#!/usr/bin/env python3
"""J recomputed with numpy and scipy from the files of `cellc lower --out`.

Usage: python3 tests/ir_numpy.py DIR   (prints J)

This is the recipe of docs/ir.md, runnable: tests/lower_recompute.rs runs it
on exports of both models and compares the result with cellc's J. It reads
only the exported files.
"""
import json
import os
import sys

import numpy as np
import scipy.io
import scipy.sparse


def recurrences(kind, t_o, t_r):
    """P_GA and P_VDA of the slices of one pixel from their transmittances
    (1 - P) along the ray, nearest slice first."""
    m = len(t_o)
    ga, vda = np.zeros(m), np.zeros(m)
    if kind == "depth":
        before_r = np.concatenate(([1.0], np.cumprod(t_r)[:-1]))  # prod_{k<j} (1 - r_k)
        before_o = np.concatenate(([1.0], np.cumprod(t_o)[:-1]))
        onr = (1.0 - t_o) * before_r                                # [15]
        rno = (1.0 - t_r) * before_o                                # [17]
        ga[1:] = 1.0 - np.cumprod(1.0 - onr)[:-1]                   # [16]
        vda[1:] = 1.0 - np.cumprod(1.0 - rno)[:-1]                  # [18]
    else:
        walls = np.flatnonzero(t_o == 0.0)
        h = walls[0] if len(walls) else m                           # first static obstacle
        for j in range(m):
            if j >= h:
                ga[j] = 1.0
                continue
            others = [k for k in range(h) if k != j]
            no_robot = np.prod(t_r[others])                         # [12]
            ga[j] = no_robot * (1.0 - np.prod(t_o[others]))         # [13]
            vda[j] = 1.0 - no_robot                                 # [14]
    return ga, vda


def main(d):
    grid = json.load(open(f"{d}/grid.json"))
    objective = json.load(open(f"{d}/objective.json"))
    sensors = json.load(open(f"{d}/sensors.json"))["sensors"]
    p_o = np.load(f"{d}/p_obstacle.npy")
    p_r = np.load(f"{d}/p_robot.npy")
    n = len(p_o)
    consistent = objective["model"] == "consistent"
    if consistent:
        mu_o = np.load(f"{d}/mu_obstacle.npy")
        mu_r = np.load(f"{d}/mu_robot.npy")
    fused_ga = np.ones(n)
    fused_keep_vda = np.ones(n)
    for sensor in sensors:
        a = scipy.io.mmread(f"{d}/{sensor['incidence_file']}").tocoo()
        rows = np.load(f"{d}/{sensor['slices_file']}")
        # mmread keeps the file's entry order, which is the order of the chords.
        chords = np.load(f"{d}/{sensor['chords_file']}") if consistent else np.ones(a.nnz)
        L = scipy.sparse.csr_matrix((chords, (a.row, a.col)), shape=a.shape)
        A = scipy.sparse.csr_matrix((np.ones(a.nnz), (a.row, a.col)), shape=a.shape)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if consistent:
                # Optical depth of each slice; a wall's infinite attenuation
                # makes its slice's transmittance exactly 0.
                t_o = np.exp(-(L @ mu_o))
                t_r = np.exp(-(L @ mu_r))
            else:
                # prod over the slice's cells of (1 - P), walls exactly 0.
                t_o = np.ones(a.shape[0])
                t_r = np.ones(a.shape[0])
                np.multiply.at(t_o, a.row, 1.0 - p_o[a.col])
                np.multiply.at(t_r, a.row, 1.0 - p_r[a.col])
        ga = np.zeros(a.shape[0])
        vda = np.zeros(a.shape[0])
        pixels = rows[:, 0]
        starts = np.flatnonzero(np.concatenate(([True], pixels[1:] != pixels[:-1])))
        ends = np.concatenate((starts[1:], [len(pixels)]))
        for s, e in zip(starts, ends):
            ga[s:e], vda[s:e] = recurrences(sensor["kind"], t_o[s:e], t_r[s:e])
        weight = L.T @ np.ones(a.shape[0])
        seen = weight > 0
        if consistent:
            f = np.load(f"{d}/{sensor['view_file']}")
            mean_ga = np.where(seen, (L.T @ ga) / np.where(seen, weight, 1), 0)
            mean_vda = np.where(seen, (L.T @ vda) / np.where(seen, weight, 1), 0)
            g = np.where(seen, f * mean_ga + (1 - f), 1.0)
            v = np.where(seen, f * mean_vda, 0.0)
        elif objective["aggregate"] == "union":
            keep = np.ones(n)
            np.multiply.at(keep, a.col, 1.0 - ga[a.row])
            g = np.where(seen, 1 - keep, 1.0)
            keep = np.ones(n)
            np.multiply.at(keep, a.col, 1.0 - vda[a.row])
            v = np.where(seen, 1 - keep, 0.0)
        else:
            count = np.where(seen, weight, 1)
            g = np.where(seen, (A.T @ ga) / count, 1.0)
            v = np.where(seen, (A.T @ vda) / count, 0.0)
        fused_ga *= g                                               # [20], [21]
        fused_keep_vda *= 1 - v
    nx, ny, nz = grid["dims"]
    if objective["quadrature"] == "volume":
        wx, wy, wz = (np.array(w) for w in objective["axis_weights"])
        q = (wz[:, None, None] * wy[None, :, None] * wx[None, None, :]).ravel()
    else:
        q = np.ones(n)
    if os.path.exists(f"{d}/robot_weight.npy"):
        # the consistent model's, point by point, or 1 without a robot
        w = np.load(f"{d}/robot_weight.npy") * q                   # [24]
    else:
        w = np.where(p_r <= 1 - objective["eps"], p_r, 0.0) * q   # [24]
    p_so = fused_ga * (1 - p_o)                                     # [22]
    p_uo = (1 - fused_keep_vda) * p_o                               # [23]
    scale = objective["scale"]
    j = scale * np.sum(w * p_so) + scale * objective["k"] * np.sum(w * p_uo) + objective["penalty"]
    print(repr(float(j)))


if __name__ == "__main__":
    main(sys.argv[1])
