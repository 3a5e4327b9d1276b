"""Derive the polynomial coefficients of abs_gym/physics/fastmath.py (the SIMD-lanes spike, docs/performance.md).

Weighted linear least squares on 400 Chebyshev nodes in 50-digit arithmetic (mpmath), the
weight making the residual the relative error of the final function (near-minimax):

* atan(r) = r + r z P(z), z = r^2, z in [0, tan(pi/8)^2], P of degree 10;
* sin(r) = r + r z S(z), cos(r) = 1 - z/2 + z^2 C(z), z in [0, (pi/4)^2], degree 5;
* exp(r) = 1 + r + r^2 E(r), r in [-ln(2)/2, ln(2)/2], degree 10.

``python scripts/fit_fastmath.py`` prints the coefficients (the module's A*, S*, C*, E*).
"""

from __future__ import annotations

import mpmath as mp

mp.mp.dps = 50


def fit(g, lo, hi, deg, w, npts=400):
    pts = [(lo + hi) / 2 + (hi - lo) / 2 * mp.cos(mp.pi * (k + 0.5) / npts) for k in range(npts)]
    a = mp.matrix(npts, deg + 1)
    b = mp.matrix(npts, 1)
    for i, z in enumerate(pts):
        wz = w(z)
        for j in range(deg + 1):
            a[i, j] = wz * z**j
        b[i] = wz * g(z)
    x, _ = mp.qr_solve(a, b)
    return [float(x[j]) for j in range(deg + 1)]


def g_atan(z):
    if z == 0:
        return mp.mpf(-1) / 3
    r = mp.sqrt(z)
    return (mp.atan(r) - r) / (r * z)


def g_sin(z):
    if z == 0:
        return mp.mpf(-1) / 6
    r = mp.sqrt(z)
    return (mp.sin(r) - r) / (r * z)


def g_cos(z):
    if z == 0:
        return mp.mpf(1) / 24
    r = mp.sqrt(z)
    return (mp.cos(r) - 1 + z / 2) / (z * z)


def g_exp(r):
    if r == 0:
        return mp.mpf(1) / 2
    return (mp.exp(r) - 1 - r) / (r * r)


def main():
    t8 = (mp.sqrt(2) - 1) ** 2
    q = (mp.pi / 4) ** 2
    h = mp.log(2) / 2
    print("A", fit(g_atan, mp.mpf(0), t8, 10, lambda z: z / (1 + z * g_atan(z))))
    print("S", fit(g_sin, mp.mpf(0), q, 5, lambda z: z / (1 + z * g_sin(z))))
    print("C", fit(g_cos, mp.mpf(0), q, 5, lambda z: z * z))
    print("E", fit(g_exp, -h, h, 10, lambda r: r * r / mp.exp(r)))


if __name__ == "__main__":
    main()
