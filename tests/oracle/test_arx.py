"""`neuroctl identify --model arx:NA,NB,NK` against NumPy's least squares
(LAPACK) on the same data: the ARX prediction criterion is the linear
regression y(k) = φ(k)ᵀθ + e(k), so its estimate is `lstsq(Φ, y)` and its
covariance the textbook s²(ΦᵀΦ)⁻¹, s² = ‖y − Φθ‖²/(N − p). The data: a
known ARX(2,2,1) system driven by a random binary input, with white
equation noise, written as CSV with NumPy's own generator.
"""

import json

import numpy as np

# |ours − NumPy| relative: Levenberg–Marquardt stops within ftol = 1e-12 of
# the least-squares optimum of a linear problem.
ESTIMATE_TOLERANCE = 1e-7
# The standard errors come from a finite-difference Jacobian (exact for a
# linear model up to rounding) and an SVD.
SE_TOLERANCE = 1e-6


def regression(u, y, na, nb, nk):
    start = max(na, nk + nb - 1, 1)
    rows = []
    for k in range(start, len(y)):
        past_y = [-y[k - i] for i in range(1, na + 1)]
        past_u = [u[k - nk - j + 1] if k - nk - j + 1 >= 0 else 0.0 for j in range(1, nb + 1)]
        rows.append(past_y + past_u)
    return np.array(rows), np.array(y[start:])


def test_arx_estimate_and_standard_errors_match_numpys_least_squares(cli):
    rng = np.random.default_rng(20261)
    n = 3000
    u = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    e = 0.1 * rng.standard_normal(n)
    y = np.zeros(n)
    for k in range(2, n):
        y[k] = 1.5 * y[k - 1] - 0.7 * y[k - 2] + 1.0 * u[k - 1] + 0.5 * u[k - 2] + e[k]
    data = cli.tmp / "arx.csv"
    with open(data, "w") as f:
        f.write("t_s,u_1,y_1\n")
        for k in range(n):
            f.write(f"{k * 0.01!r},{float(u[k])!r},{float(y[k])!r}\n")
    out = cli.tmp / "arx-id"
    cli(
        "identify", "maglev", "--model", "arx:2,2,1", "--data", str(data),
        "--columns", "t=t_s,u=u_1,y=y_1", "--detrend", "none", "--validate-fraction", "0", "--out", str(out),
    )
    ours = json.loads((out / "identify.json").read_text())
    phi, target = regression(list(u), list(y), 2, 2, 1)
    theta, *_ = np.linalg.lstsq(phi, target, rcond=None)
    resid = target - phi @ theta
    s2 = resid @ resid / (len(target) - len(theta))
    se = np.sqrt(np.diag(s2 * np.linalg.inv(phi.T @ phi)))
    worst_est, worst_se = 0.0, 0.0
    for p, t, s in zip(ours["parameters"], theta, se):
        worst_est = max(worst_est, abs(p["value"] - t) / abs(t))
        worst_se = max(worst_se, abs(p["std_error"] - s) / s)
    print(f"\nARX(2,2,1) vs numpy.linalg.lstsq: worst relative error {worst_est:.2e} (estimates), {worst_se:.2e} (SE)")
    assert [p["name"] for p in ours["parameters"]] == ["a1", "a2", "b1", "b2"]
    assert worst_est < ESTIMATE_TOLERANCE
    assert worst_se < SE_TOLERANCE
