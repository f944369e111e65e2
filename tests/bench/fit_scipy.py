"""An independent fit of a bench record (BENCHMARKS.md, "Fitting a bench
record"): the MG-4 loop (gain, lag, filter, filter damping) and the case
rotation phi by scipy.optimize.least_squares, from the closed-loop formulas
of MODEL.md §2 written here again, with the residuals taken along and across
each measured ratio as gyrotol takes them. Prints both fits side by side.

    python3 tests/bench/fit_scipy.py RECORD.csv FIT_DIR/fit.json
"""
import json
import sys
import time

import numpy as np
from scipy.optimize import least_squares

H, A = 1.5e-3, 1.4e-6
WN = H / A


def responses(theta, f):
    gain, lag, filt, zeta, phi = theta
    s = 2j * np.pi * f
    w1, wf = 2 * np.pi * lag, 2 * np.pi * filt
    w = 1.0 / ((1 + s / w1) * (1 + 2 * zeta * s / wf + (s / wf) ** 2))
    l = gain * w / WN
    sb = s / WN
    rotor = sb * (sb * sb + 1)
    delta = sb * rotor + 2 * sb * l + l * l
    wxx = l * (rotor + l) / delta
    wyx = sb * l * l / delta
    # The bench's rate about x seen in the rotated case: ω_x = Ω cos φ, ω_y = −Ω sin φ.
    y = wyx * np.cos(phi) - wxx * np.sin(phi)
    x = wxx * np.cos(phi) + wyx * np.sin(phi)
    return y, x


def read(path):
    rows = [l for l in open(path) if not l.startswith("#")]
    names = rows[0].strip().split(",")
    data = np.array([[float(v) for v in r.strip().split(",")] for r in rows[1:]])
    c = {n: data[:, i] for i, n in enumerate(names)}
    ref = c["ref_amplitude_deg_s"]
    y = c["y_amplitude_deg_s"] / ref * np.exp(1j * np.radians(c["y_phase_deg"]))
    x = c["x_amplitude_deg_s"] / ref * np.exp(1j * np.radians(c["x_phase_deg"]))
    sy = (c["u_y_amplitude_deg_s"] / ref, np.abs(y) * np.radians(c["u_y_phase_deg"]))
    sx = (c["u_x_amplitude_deg_s"] / ref, np.abs(x) * np.radians(c["u_x_phase_deg"]))
    return c["freq_hz"], y, x, sy, sx


def main():
    record, fit_json = sys.argv[1], sys.argv[2]
    f, y, x, sy, sx = read(record)

    def residuals(theta):
        ym, xm = responses(theta, f)
        ry = (y - ym) * np.conj(y) / np.abs(y)
        rx = (x - xm) * np.conj(x) / np.abs(x)
        return np.concatenate([ry.real / sy[0], ry.imag / sy[1], rx.real / sx[0], rx.imag / sx[1]])

    start = np.array([219.0, 56.0, 190.0, 0.47, 0.0])
    t0 = time.perf_counter()
    r = least_squares(residuals, start, method="lm", x_scale=np.array([219.0, 56.0, 190.0, 0.47, 1e-3]),
                      xtol=1e-15, ftol=1e-15, gtol=1e-15)
    elapsed = time.perf_counter() - t0
    dof = r.fun.size - start.size
    chi2 = float(r.fun @ r.fun)
    cov = np.linalg.inv(r.jac.T @ r.jac) * max(1.0, chi2 / dof)
    u = np.sqrt(np.diag(cov))
    g = json.load(open(fit_json))
    print(f"scipy {r.nfev} evaluations in {elapsed * 1e3:.1f} ms; chi2/dof {chi2 / dof:.6f} "
          f"(gyrotol {g['chi2_per_dof']:.6f})")
    print("| parameter | scipy value | gyrotol value | difference / u | scipy u | gyrotol u | ratio of u |")
    print("|---|---|---|---|---|---|---|")
    for k, name in enumerate(["gain", "lag", "filter", "filter_damping", "phi"]):
        p = g["parameters"][name]
        print(f"| {name} | {r.x[k]:.12g} | {p['value']:.12g} | {(p['value'] - r.x[k]) / u[k]:.1e} "
              f"| {u[k]:.6g} | {p['u']:.6g} | {p['u'] / u[k]:.6f} |")


if __name__ == "__main__":
    main()
