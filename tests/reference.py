"""Independent reference solutions for the tests: plain numerical ODE integration.

Nothing here uses hopperflow's closed forms or quadrature. The fabric and the
momentum equations of spec §2 are integrated as written, with scipy's DOP853
at rtol 1e-13, and V_hat is found by shooting (brentq on sigma(1) = 0).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

SQRT3 = np.sqrt(3.0)


def fits(mu):
    f = lambda x1, x2, x3: x1 * np.exp(x2 * mu) + x3  # noqa: E731
    return {
        "a3": f(1.57, -4.5, -1.7),
        "b1": f(-0.16, -6, 0.16),
        "b2": f(1.6, -6, -2.9),
        "c1": -0.52,
        "c2": -2.8,
        "c3": 100.0,
    }


def K_of_A(A, c, nsd, geometry="cone"):
    """K from the fabric, as the radial papers write it (cone: Sun & Sundaresan 2012;
    wedge: the plane-strain form sigma_rr = p (1 - eta + e), sigma_thth = p (1 + eta + e))."""
    if geometry == "cone":
        eta = c["b1"] + SQRT3 * c["b2"] * A
        mu_b = SQRT3 * (eta - (c["a3"] * A if nsd else 0.0))
        return (1 + mu_b / 3) / (1 - 2 * mu_b / 3)
    eta = c["b1"] + 2 * c["b2"] * A
    e = 2 / 3 * c["a3"] * A if nsd else 0.0
    return (1 + eta + e) / (1 - eta + e)


def dA_dr(r, A, c, geometry="cone"):
    if geometry == "cone":
        return -(2 * c["c1"] + SQRT3 * c["c2"] * A + 3 * c["c3"] * A * A) / r
    return -(c["c1"] + c["c2"] * A + 2 * c["c3"] * A * A) / r


def _m(geometry):
    return 2 if geometry == "cone" else 1


def rhs(r, y, V, c, nsd, phi, geometry="cone"):
    A, sig = y
    m = _m(geometry)
    K = K_of_A(A, c, nsd, geometry)
    dsig = m * phi * V * V / r ** (2 * m + 1) + m * (K - 1) * sig / r - phi
    return [dA_dr(r, A, c, geometry), dsig]


def shoot(V, mu, r1, nsd, phi=0.6, over=None, geometry="cone"):
    """sigma at r = 1 after integrating down from the free top surface; ``over``
    replaces some of the constants (a3, b1, b2, c1, c2, c3)."""
    c = {**fits(mu), **(over or {})}
    sol = solve_ivp(
        rhs,
        (r1, 1.0),
        [0.0, 0.0],
        args=(V, c, nsd, phi, geometry),
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
    )
    return sol.y[1, -1]


def V_hat_shooting(mu, r1, nsd, over=None, geometry="cone"):
    # sigma(1) is affine in V^2 (the momentum equation is linear): two shots fix it
    s0 = shoot(0.0, mu, r1, nsd, over=over, geometry=geometry)
    s1 = shoot(1.0, mu, r1, nsd, over=over, geometry=geometry)
    return np.sqrt(-s0 / (s1 - s0))


def sigma_shooting(mu, r1, nsd, r, phi=0.6, over=None, geometry="cone"):
    """sigma_rr on the points r, integrated down from the free top with V_hat from
    shooting; sigma(1) = 0 then holds to the shooting error."""
    V = V_hat_shooting(mu, r1, nsd, over, geometry)
    sol = solve_ivp(
        rhs,
        (r1, 1.0),
        [0.0, 0.0],
        args=(V, {**fits(mu), **(over or {})}, nsd, phi, geometry),
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        dense_output=True,
    )
    return sol.sol(r)[1]


def fabric_numerical(r, r1, mu=0.3):
    c = fits(mu)
    sol = solve_ivp(
        lambda x, y: [dA_dr(x, y[0], c)],
        (r1, 1.0),
        [0.0],
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        dense_output=True,
    )
    return sol.sol(r)[0]


def hgt_numerical(K, r1, phi=0.6):
    """HGT flow rate and sigma profile by shooting on the constant-K momentum equation."""

    def f(r, y, V):
        return [2 * phi * V * V / r**5 + 2 * (K - 1) * y[0] / r - phi]

    def end(V):
        return solve_ivp(f, (r1, 1.0), [0.0], args=(V,), method="DOP853", rtol=1e-13, atol=1e-15).y[
            0, -1
        ]

    V = brentq(end, 0.2, 20.0, xtol=1e-15)
    sol = solve_ivp(
        f, (r1, 1.0), [0.0], args=(V,), method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True
    )
    return V, sol.sol


def V_hat_mpmath(mu, r1, nsd, dps=20, geometry="cone"):
    """V_hat to ~dps digits: mpmath's Taylor-series ODE solver on the fabric and the
    integrating-factor integrals, V^2 = int G dr / int m G r^(-2m-1) dr, in s = ln(r1/r)."""
    import mpmath as mp

    m = _m(geometry)
    with mp.workdps(dps):
        mu = mp.mpf(mu)

        def fit(x1, x2, x3):
            return mp.mpf(x1) * mp.exp(mp.mpf(x2) * mu) + mp.mpf(x3)

        a3 = fit("1.57", "-4.5", "-1.7") if nsd else mp.mpf(0)
        b1, b2 = fit("-0.16", "-6", "0.16"), fit("1.6", "-6", "-2.9")
        c1, c2, c3 = mp.mpf("-0.52"), mp.mpf("-2.8"), mp.mpf(100)
        s3 = mp.sqrt(3)
        L = mp.log(mp.mpf(r1))

        def F(s, y):
            A, J, _, _ = y
            if m == 2:
                mu_b = s3 * (b1 + s3 * b2 * A - a3 * A)
                K = (1 + mu_b / 3) / (1 - 2 * mu_b / 3)
                dA = 2 * c1 + s3 * c2 * A + 3 * c3 * A * A
            else:
                eta, e = b1 + 2 * b2 * A, 2 * a3 * A / 3
                K = (1 + eta + e) / (1 - eta + e)
                dA = c1 + c2 * A + 2 * c3 * A * A
            return [
                dA,
                K - 1,
                mp.exp(m * J + (L - s)),
                m * mp.exp(m * J - 2 * m * (L - s)),
            ]

        y = mp.odefun(F, 0, [mp.mpf(0)] * 4)(L)
        return float(mp.sqrt(y[2] / y[3]))


def V_hat_tensor_shooting(mu, r1, nsd, geometry, over=None, top_fabric=None):
    """V_hat of the smooth radial flow from the full 3-D tensor model, by shooting.

    The fabric is integrated as a 3x3 tensor with the general (Jaumann) fabric law of
    :func:`hopperflow.constitutive.fabric_rate` under the radial velocity gradient
    (``v_r = -1/r**m``; no reduction, no closed form), the stress comes from
    :func:`hopperflow.constitutive.stress_over_p`, and the momentum balance
    ``dsigma/dr = m phi V^2 r^(-2m-1) + m (K_bar - 1) sigma / r - phi`` (``m K_bar`` the
    sum of sigma_ii/sigma_rr over the converging directions) is shot from the top.
    """
    import hopperflow as hf
    from hopperflow import constitutive as cm

    m = geometry.m
    P = hf.sun_sundaresan_parameters(mu, **(over or {}))
    conv = list(geometry.converging_axes)
    A0 = np.zeros((3, 3)) if top_fabric is None else np.diag(top_fabric)

    def L_at(r):  # velocity gradient of v_r = -1/r^m in (r, theta, phi|z)
        diag = [m / r ** (m + 1), -1 / r ** (m + 1), -1 / r ** (m + 1) if m == 2 else 0.0]
        return np.diag(diag)

    def rhs(r, y, V):
        A = y[:9].reshape(3, 3)
        L = L_at(r)
        dA_dt = cm.fabric_rate(A, L, P)
        v_r = -1 / r**m
        sig = cm.stress_over_p(A, (L + L.T) / 2, P, nsd)
        Kbar = np.mean([sig[i, i] for i in conv]) / sig[0, 0]
        dsig = m * 0.6 * V * V / r ** (2 * m + 1) + m * (Kbar - 1) * y[9] / r - 0.6
        return [*(dA_dt / v_r).ravel(), dsig]

    def end(V):
        sol = solve_ivp(
            rhs, (r1, 1.0), [*A0.ravel(), 0.0], args=(V,), method="DOP853", rtol=1e-13, atol=1e-15
        )
        return sol.y[9, -1]

    s0, s1 = end(0.0), end(1.0)
    return np.sqrt(-s0 / (s1 - s0))
