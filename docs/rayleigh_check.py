#!/usr/bin/env python3
"""An independent check of `acld eval`'s passive sound power (docs/model.md section 11).

The beam's passive displacement per pascal is sampled at 801 points along it with
`acld frf --at XI` (one call a point, so nothing of the sound-power code is used),
and the radiated power of the baffled strip is computed from it by the Rayleigh
integral in its power form,

    Pi = rho0 omega^2 / (4 pi c) int int v(r) conj(v(r')) sin(k R) / (k R) dS dS',

with v = j omega w uniform across the width b: the two width integrals collapse to
K(xi) = 2 int_0^b (b - eta) sinc(k sqrt(xi^2 + eta^2)) d eta (Gauss-Legendre), and
the two length integrals are Simpson sums over the 801 samples. The result, in dB
re 1e-12 W times the scenario's pressure squared, is compared with
`acld eval SCENARIO --freq F --json` (strategies.passive.sound_power_db).

Usage: python3 docs/rayleigh_check.py [ACLD] [SCENARIO] [F_HZ ...]
(defaults: target/release/acld, paper-ss, 1000 4000 7000 10000). Pure Python 3.11.
"""

import csv
import io
import json
import math
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor

SAMPLES = 801  # an even number of intervals, for Simpson


def gauss_legendre(n):
    """Nodes and weights on [-1, 1] (Newton on P_n)."""
    xs, ws = [], []
    for i in range(1, n + 1):
        x = math.cos(math.pi * (i - 0.25) / (n + 0.5))
        for _ in range(100):
            p0, p1 = 1.0, x
            for k in range(2, n + 1):
                p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
            dp = n * (x * p1 - p0) / (x * x - 1.0)
            dx = p1 / dp
            x -= dx
            if abs(dx) < 1e-16:
                break
        xs.append(x)
        ws.append(2.0 / ((1.0 - x * x) * dp * dp))
    return xs, ws


def sinc(t):
    return 1.0 - t * t / 6.0 if abs(t) < 1e-4 else math.sin(t) / t


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def main():
    acld = sys.argv[1] if len(sys.argv) > 1 else "target/release/acld"
    scenario = sys.argv[2] if len(sys.argv) > 2 else "paper-ss"
    freqs = [float(f) for f in sys.argv[3:]] or [1000.0, 4000.0, 7000.0, 10000.0]

    s = tomllib.loads(run([acld, "-q", "scenario", "show", scenario]))
    a, b = s["beam"]["length"], s["beam"]["width"]
    rho0, c = s["air"]["density"], s["air"]["sound_speed"]
    pressure = s["excitation"]["pressure"]

    xis = [i / (SAMPLES - 1) for i in range(SAMPLES)]

    def frf(xi):
        rows = []
        for f in freqs:
            out = run([acld, "-q", "frf", scenario, "--at", repr(xi), "--from", repr(f),
                       "--to", repr(f), "--points", "1", "--out", "-"])
            row = list(csv.reader(io.StringIO(out)))[1]
            mag, deg = float(row[4]), float(row[5])
            rows.append(mag * complex(math.cos(math.radians(deg)), math.sin(math.radians(deg))))
        return rows

    with ThreadPoolExecutor(max_workers=2) as pool:
        w = list(pool.map(frf, xis))  # w[i][j]: m/Pa at xis[i], freqs[j]

    h = a / (SAMPLES - 1)
    simpson = [h / 3.0 * (1 if i in (0, SAMPLES - 1) else (4 if i % 2 else 2)) for i in range(SAMPLES)]
    gx, gw = gauss_legendre(40)

    print(f"{scenario}: passive sound power, Rayleigh integral over {SAMPLES} `frf --at` samples against `eval`")
    print("freq_hz  rayleigh_db  eval_db  difference_db")
    for j, f in enumerate(freqs):
        omega = 2.0 * math.pi * f
        k = omega / c
        kern = []  # K at lag m h
        for m in range(SAMPLES):
            xi = m * h
            tot = 0.0
            for x, wt in zip(gx, gw):
                eta = 0.5 * b * (x + 1.0)
                tot += 0.5 * b * wt * (b - eta) * sinc(k * math.hypot(xi, eta))
            kern.append(2.0 * tot)
        v = [1j * omega * w[i][j] * pressure * simpson[i] for i in range(SAMPLES)]
        vc = [z.conjugate() for z in v]
        total = 0.0
        for m in range(SAMPLES):
            acc = sum(v[i] * vc[i + m] for i in range(SAMPLES - m))
            total += kern[m] * (acc.real if m == 0 else 2.0 * acc.real)
        power = rho0 * omega * omega / (4.0 * math.pi * c) * total
        db = 10.0 * math.log10(power / 1e-12)
        ev = json.loads(run([acld, "-q", "eval", scenario, "--freq", repr(f), "--json"]))
        edb = ev["strategies"]["passive"]["sound_power_db"]
        print(f"{f:7.0f}  {db:11.6f}  {edb:9.6f}  {db - edb:+.2e}")


if __name__ == "__main__":
    main()
