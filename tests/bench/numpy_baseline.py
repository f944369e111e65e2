"""A straightforward vectorized numpy version of the main study's evaluation, the
baseline of BENCHMARKS.md: same shape as `gyrotol bench` (1000 frequencies, all
seven factors random, per-frequency log-binned histograms, yields, moments and
the band-worst). Run: python3 tests/bench/numpy_baseline.py [samples]."""

import sys
import time

import numpy as np

H, A, M, G = 1.5e-3, 1.4e-6, 0.03, 9.80665
WN = H / A
K, W1, WF, ZF = 219.0, 2 * np.pi * 56, 2 * np.pi * 190, 0.47
ARCMIN = np.pi / 180 / 60


def loop(s):
    return K / (1 + s / W1) / (1 + 2 * ZF * s / WF + (s / WF) ** 2) / WN


def basis(freqs):
    s = 2j * np.pi * freqs
    sb = s / WN
    l = loop(s)
    delta = sb**2 * (1 + sb**2) + 2 * sb * l + l * l
    w_yx = sb * l * l / delta
    w_yy = l * (sb * (1 + sb**2) + l) / delta
    t_yx = -l * sb**2 / delta
    t_yy = l * (sb + l) / delta
    return w_yx, np.stack([w_yx, w_yy, s * t_yx, s * t_yy])


def coefficients(rng, n):
    phi = rng.normal(0, 10 * ARCMIN / 3, n)
    d = rng.uniform(0, 5e-3, n)
    a1 = rng.normal(0, 10 * ARCMIN / 3, n)
    a2 = rng.normal(0, 10 * ARCMIN / 3, n)
    k = M * G / H
    sz = k * rng.normal(0, 0.37e-6 / 3, n)
    sq = k * rng.normal(0, 0.37e-6 / 3, n)
    se = k * M * G * rng.normal(0, 0.168e-6 / 3, n)
    sp, cp, s1, c1, s2, c2 = np.sin(phi), np.cos(phi), np.sin(a1), np.cos(a1), np.sin(a2), np.cos(a2)
    # R = Rz Rx Ry; c = R^T e (first row), gamma = c (vertical axis), p = R^T (0, -d, 0).
    cx_m1 = -2 * np.sin(phi / 2) ** 2 * c2 - 2 * np.sin(a2 / 2) ** 2 - sp * s1 * s2
    cx, cy, cz = cp * c2 - sp * s1 * s2, -sp * c1, cp * s2 + sp * s1 * c2
    px, py, pz = -d * (sp * c2 + cp * s1 * s2), -d * cp * c1, -d * (sp * s2 - cp * s1 * c2)
    b3 = (sq * py - sz * px - se * (cx * pz + px * cz)) / G
    b4 = (-sq * px - sz * py - se * (cy * pz + py * cz)) / G
    return np.stack([cx_m1, cy, b3, b4], axis=1)


def main():
    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 200_000
    freqs = np.linspace(0.1, 100, 1000)
    w, b = basis(freqs)
    inv = 1 / np.abs(w)
    band = (freqs >= 10) & (freqs <= 100)
    nbins = 80 * 128 + 2
    counts = np.zeros(len(freqs) * nbins, dtype=np.int64)
    total, total_sq = np.zeros(len(freqs)), np.zeros(len(freqs))
    passed, peak = np.zeros(len(freqs), dtype=np.int64), np.zeros(len(freqs))
    worst = []
    rng = np.random.default_rng(2022)
    chunk = 10_000
    start = time.perf_counter()
    for begin in range(0, n, chunk):
        beta = coefficients(rng, min(chunk, n - begin))
        m = np.abs(beta @ b) * inv
        m2 = m * m
        # Log bins on m^2: 128 per octave from 2^-60 to 2^20.
        mant, expo = np.frexp(m2)
        bins = np.clip((expo - 1 + 60) * 128 + ((mant * 2 - 1) * 128).astype(np.int64) + 1, 0, nbins - 1)
        counts += np.bincount((bins + np.arange(len(freqs)) * nbins).ravel(), minlength=counts.size)
        total += m.sum(0)
        total_sq += m2.sum(0)
        passed += (m <= 0.05).sum(0)
        peak = np.maximum(peak, m.max(0))
        worst.append(m[:, band].max(1))
    elapsed = time.perf_counter() - start
    worst = np.concatenate(worst)
    print(f"numpy {np.__version__}: {n} samples x {len(freqs)} frequencies in {elapsed:.2f} s")
    print(f"{n * len(freqs) / elapsed:.3e} evaluations/s; headline yield {np.mean(worst <= 0.05):.5f}")


if __name__ == "__main__":
    main()
