#!/usr/bin/env python3
"""SciPy peer of `tether`: the same Banerjee-Kane retrieval model (docs/model.md,
crates/core/src/model.rs) and the same driver logic (crates/core/src/simulate/driver.rs), written the
way a researcher would write it with NumPy and `scipy.integrate.solve_ivp`.

* Parameters come from `tether config --preset NAME` (TOML), so they cannot drift from the
  engine's presets.
* Same equations: constant (u1, q) mass matrix inverted once, modal integrals in closed form,
  Vallado Table 8-4 atmosphere with closed-form band-by-band integrals along the tether,
  gravity gradient, torque law (28)-(29) with the terminal 1 m/s ramp, thrust laws (30)-(35)
  with 5 N saturation, momentum-balance tension at the drum exit for slack and the 2 N switch.
* Same events: completion (length), slack, wrap-up (alpha, beta), and the three latches
  (in-plane, out-of-plane, axial) located with `solve_ivp` events; at a latch the integration
  restarts from the event state with the latch on.
* Same error norm: the state is integrated in physical units with a per-component absolute
  tolerance atol * scale (scale = omega for the angle rates, 1 elsewhere), which is the norm
  tether applies to its scaled state.

Usage:
  python3 scipy_peer.py --preset paper-thrust [--method DOP853|LSODA|RK45] [--rtol 1e-6]
      [--atol 1e-8] [--tether PATH] [--config FILE] [--reps 1] [--json]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib  # type: ignore

import numpy as np
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


def tether_bin(explicit: str | None = None) -> str:
    if explicit:
        return explicit
    if os.environ.get("TETHER_BIN"):
        return os.environ["TETHER_BIN"]
    return os.path.join(ROOT, "target", "release", "tether")


def load_params(preset: str | None, config: str | None, binary: str | None) -> dict:
    if config:
        with open(config, "rb") as f:
            data = f.read()
        if config.endswith(".json"):
            return json.loads(data)
        return tomllib.loads(data.decode())
    text = subprocess.run(
        [tether_bin(binary), "config", "--preset", preset],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return tomllib.loads(text)


# --------------------------------------------------------------------------------------------
# Atmosphere: Vallado Table 8-4, closed-form integrals along a straight tether
# --------------------------------------------------------------------------------------------

VALLADO = np.array(
    [
        [0.0, 1.225, 7.249],
        [25.0, 3.899e-2, 6.349],
        [30.0, 1.774e-2, 6.682],
        [40.0, 3.972e-3, 7.554],
        [50.0, 1.057e-3, 8.382],
        [60.0, 3.206e-4, 7.714],
        [70.0, 8.770e-5, 6.549],
        [80.0, 1.905e-5, 5.799],
        [90.0, 3.396e-6, 5.382],
        [100.0, 5.297e-7, 5.877],
        [110.0, 9.661e-8, 7.263],
        [120.0, 2.438e-8, 9.473],
        [130.0, 8.484e-9, 12.636],
        [140.0, 3.845e-9, 16.149],
        [150.0, 2.070e-9, 22.523],
        [180.0, 5.464e-10, 29.740],
        [200.0, 2.789e-10, 37.105],
        [250.0, 7.248e-11, 45.546],
        [300.0, 2.418e-11, 53.628],
        [350.0, 9.518e-12, 53.298],
        [400.0, 3.725e-12, 58.515],
        [450.0, 1.585e-12, 60.828],
        [500.0, 6.967e-13, 63.822],
        [600.0, 1.454e-13, 71.835],
        [700.0, 3.614e-14, 88.667],
        [800.0, 1.170e-14, 124.64],
        [900.0, 5.245e-15, 181.05],
        [1000.0, 3.019e-15, 268.00],
    ]
)
BASE = VALLADO[:, 0] * 1e3
RHO0 = VALLADO[:, 1]
INV_H = 1.0 / (VALLADO[:, 2] * 1e3)
NB = len(BASE)


def band_index(h: float) -> int:
    """Last band whose base is <= h (0 below the table)."""
    return max(int(np.searchsorted(BASE, h, side="right")) - 1, 0)


def density(h: float, scale: float) -> float:
    k = band_index(h)
    return scale * RHO0[k] * math.exp(-(h - BASE[k]) * INV_H[k])


def _e1(z):
    """(e^z - 1)/z for a complex array z, by series where |z| is small."""
    small = np.abs(z) < 1e-2
    zs = np.where(small, 1.0, z)
    eiy = np.exp(1j * zs.imag)
    direct = (np.expm1(zs.real) * eiy + (eiy - 1.0)) / zs
    series = 1.0 + z * (1.0 / 2.0 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z / 720.0))))
    return np.where(small, series, direct)


def tether_integrals(h_exit: float, kappa: float, l: float, g: np.ndarray, c: np.ndarray, scale: float):
    """[∫ρ ds, ∫ρ s ds, ∫ρ sin(g_k s + c_k) ds] over s in [0, l], h(s) = h_exit - kappa s.

    Exact band by band: in band k the density is rho0_k exp(-(h - h0_k)/H_k), so on a piece
    [s_a, s_a + w] it is rho_a exp(x t / w) with x = kappa w / H_k, and every integral is an
    elementary function of x (and of x + i g w for the sine-weighted ones). All pieces and modes
    at once with NumPy.
    """
    if scale == 0.0 or l <= 0.0:
        return 0.0, 0.0, np.zeros_like(g)
    h_end = h_exit - kappa * l
    k0, k1 = band_index(h_exit), band_index(h_end)
    if k0 == k1:
        ks = np.array([k0])
        edges = np.array([0.0, l])
    else:
        step = -1 if k1 < k0 else 1
        ks = np.arange(k0, k1 + step, step)
        # Edge between consecutive bands: base of the upper one.
        upper = np.maximum(ks[:-1], ks[1:])
        cross = (h_exit - BASE[upper]) / kappa
        edges = np.concatenate(([0.0], np.clip(cross, 0.0, l), [l]))
    s_a = edges[:-1]
    w = np.diff(edges)
    h_a = h_exit - kappa * s_a
    rho_a = RHO0[ks] * np.exp(-(h_a - BASE[ks]) * INV_H[ks])
    x = kappa * INV_H[ks] * w
    # E1(x) = (e^x - 1)/x and F(x) = ∫_0^1 u e^{xu} du, with series near 0.
    sm = np.abs(x) < 1e-3
    xs = np.where(sm, 1.0, x)
    em = np.expm1(xs)
    e1 = np.where(sm, 1.0 + x / 2.0 + x * x / 6.0, em / xs)
    f = np.where(sm, 0.5 + x / 3.0 + x * x / 8.0, (xs * em - em + xs) / (xs * xs))
    rw = rho_a * w
    i0 = np.sum(rw * e1)
    i1 = np.sum(rw * (s_a * e1 + w * f))
    # ∫_0^w e^{x t/w} e^{i(phi + g t)} dt = w e^{i phi} E1(x + i g w), phi = g s_a + c.
    z = x[:, None] + 1j * (w[:, None] * g[None, :])
    phase = np.exp(1j * (s_a[:, None] * g[None, :] + c[None, :]))
    isin = np.sum(rw[:, None] * phase * _e1(z), axis=0).imag
    return scale * i0, scale * i1, scale * isin


# --------------------------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------------------------


def modal_roots(mu: float, n: int) -> np.ndarray:
    """First n roots of gamma tan gamma = mu (bisection, as in model.rs)."""
    f = lambda g: g * math.sin(g) - mu * math.cos(g)
    out = []
    for k in range(n):
        a = k * math.pi
        b = a + math.pi / 2
        if k == 0:
            a = 0.0
        fa = f(a)
        for _ in range(200):
            mid = 0.5 * (a + b)
            fm = f(mid)
            if fm == 0.0:
                a = b = mid
                break
            if (fm > 0.0) == (fa > 0.0):
                a, fa = mid, fm
            else:
                b = mid
            if b - a < 1e-15 * max(b, 1.0):
                break
        out.append(0.5 * (a + b))
    return np.array(out)


def sin_sin(gi, gj, length):
    if abs(gi - gj) < 1e-12:
        return 0.5 * length * (1.0 - math.sin(2 * gi) / (2 * gi))
    return 0.5 * length * (math.sin(gi - gj) / (gi - gj) - math.sin(gi + gj) / (gi + gj))


def cos_cos(gi, gj, length):
    if abs(gi - gj) < 1e-12:
        return 0.5 * length * (1.0 + math.sin(2 * gi) / (2 * gi))
    return 0.5 * length * (math.sin(gi - gj) / (gi - gj) + math.sin(gi + gj) / (gi + gj))


class Model:
    def __init__(self, P: dict):
        self.P = P
        te, sat, orb, drum = P["tether"], P["satellite"], P["orbit"], P["drum"]
        self.nu = nu = int(te["modes"])
        self.m = m = sat["mass_kg"]
        self.rho = rho = te["linear_density_kg_per_m"]
        self.L = L = te["length_m"]
        area = math.pi * te["diameter_m"] ** 2 / 4.0
        self.R = orb["earth_radius_m"] + orb["altitude_m"]
        self.om = math.sqrt(orb["mu_m3_per_s2"] / self.R**3)
        self.gamma = gam = modal_roots(rho * L / m, nu)
        self.g = gam / L
        self.sin1 = np.sin(gam)
        self.cos1 = np.cos(gam)
        self.locked = bool(drum["locked"])
        self.m_total = m + rho * L + drum["inertia_kg_m2"] / drum["radius_m"] ** 2
        M = np.zeros((nu + 1, nu + 1))
        M[0, 0] = self.m_total
        for i in range(nu):
            c = m * self.sin1[i] + rho * L * (1 - self.cos1[i]) / gam[i]
            M[0, i + 1] = M[i + 1, 0] = c
            for j in range(nu):
                M[i + 1, j + 1] = m * self.sin1[i] * self.sin1[j] + rho * sin_sin(gam[i], gam[j], L)
        self.ea = te["elastic_modulus_pa"] * area
        self.fa = te["damping_pa_s"] * area
        K = np.array(
            [[self.ea * gam[i] * gam[j] / L**2 * cos_cos(gam[i], gam[j], L) for j in range(nu)] for i in range(nu)]
        )
        self.K = K
        self.C = (self.fa / self.ea) * K
        self.Minv = np.linalg.inv(M)
        self.Minv_locked = np.linalg.inv(M[1:, 1:])
        gi, gj = np.meshgrid(self.g, self.g, indexing="ij")
        self._gi, self._gj = gi, gj
        self._diag = np.eye(nu, dtype=bool)
        self.scale_atm = P["environment"]["density_scale"]
        if P["environment"]["gravity"] != "gradient":
            raise NotImplementedError("the peer implements the gravity-gradient model only")
        ev = P["events"]
        if ev["tension_model"] != "momentum":
            self.tension_key = "exit_modal" if ev["tension_station"] == "exit" else "sat_modal"
        else:
            self.tension_key = "exit" if ev["tension_station"] == "exit" else "sat"
        # Indices.
        self.i_alpha, self.i_beta, self.i_u1 = nu + 1, nu + 2, nu + 3
        self.i_ad, self.i_bd = 2 * nu + 4, 2 * nu + 5
        self.dim = 2 * nu + 9

    # Deployed-part modal integrals P_ij = ∫_{xe}^{L} φ_i φ_j dx (closed form, vectorised).
    def _pij(self, xe, l):
        gi, gj = self._gi, self._gj
        L = self.L
        d = np.where(self._diag, 1.0, gi - gj)
        s = gi + gj
        off = 0.5 * ((np.sin(d * L) - np.sin(d * xe)) / d - (np.sin(s * L) - np.sin(s * xe)) / s)
        on = 0.5 * (l - (np.sin(2 * gi * L) - np.sin(2 * gi * xe)) / (2 * gi))
        return np.where(self._diag, on, off)

    def evaluate(self, t, y, lat):
        """dy/dt and outputs (dict) at (t, y) with latches lat = (inplane, outofplane, axial)."""
        P = self.P
        nu, m, rho, L, om = self.nu, self.m, self.rho, self.L, self.om
        om2 = om * om
        l = y[0]
        q = y[1 : nu + 1]
        alpha, beta = y[nu + 1], y[nu + 2]
        u1 = 0.0 if self.locked else y[nu + 3]
        uq = y[nu + 4 : 2 * nu + 4]
        ad, bd = y[2 * nu + 4], y[2 * nu + 5]
        g, sin1, cos1 = self.g, self.sin1, self.cos1

        xe = L - l
        se = np.sin(g * xe)
        ce = np.cos(g * xe)
        phi_int = (ce - cos1) / g
        s_int = -l * cos1 / g + (sin1 - se) / (g * g)
        Pij = self._pij(xe, l)
        w_l = q @ sin1
        wd_l = uq @ sin1
        y_l = l + w_l
        ud_l = u1 + wd_l
        Pq = Pij @ q
        i1 = rho * (0.5 * l * l + q @ phi_int) + m * y_l
        i2 = rho * (l**3 / 3.0 + 2.0 * (q @ s_int) + q @ Pq) + m * y_l * y_l
        i3 = rho * (0.5 * u1 * l * l + u1 * (q @ phi_int) + uq @ s_int + uq @ Pq) + m * y_l * ud_l
        i3i = rho * (s_int + Pq) + m * y_l * sin1

        sa, ca = math.sin(alpha), math.cos(alpha)
        sb, cb = math.sin(beta), math.cos(beta)
        cc = ca * cb
        w = ad - om
        kin = bd * bd + w * w * cb * cb

        # Gravity gradient.
        fgrav = om2 * (3.0 * cc * cc - 1.0)
        g1 = fgrav * i1
        gq = fgrav * i3i
        g_alpha = -3.0 * om2 * i2 * cb * cb * sa * ca
        g_beta = -3.0 * om2 * i2 * ca * ca * sb * cb
        g3_sat = fgrav * y_l

        # Aerodynamics.
        q1a = 0.0
        qqa = np.zeros(nu)
        qaa = qba = aero3_sat = 0.0
        if self.scale_atm > 0.0:
            orb = P["orbit"]
            r = self.R
            swt = math.sin(om * t + orb["phase_rad"])
            big_om = orb["earth_rate_rad_per_s"]
            w3 = om * r * sa * cb - big_om * r * sb * swt
            vperp2 = (
                (om * r) ** 2 * (1.0 - sa * sa * cb * cb)
                + (big_om * r) ** 2 * cb * cb * swt * swt
                + 2.0 * om * big_om * r * r * sa * sb * cb * swt
            )
            f = P["tether"]["diameter_m"] * math.sqrt(max(vperp2, 0.0))
            h_exit = orb["altitude_m"]
            kappa = cc * y_l / l
            j0, j1, jsin = tether_integrals(h_exit, kappa, l, g, g * xe, self.scale_atm)
            rho_s = density(h_exit - cc * y_l, self.scale_atm)
            vw = math.sqrt((om * r) ** 2 + (big_om * r * swt) ** 2)
            sat = P["satellite"]
            hh = sat["drag_coefficient"] * rho_s * sat["drag_area_m2"] * vw
            cdf = P["tether"]["drag_coefficient"] * f
            q1a = -0.5 * w3 * (cdf * j0 + hh)
            qqa = -0.5 * w3 * (cdf * jsin + hh * sin1)
            lever = cdf * (j1 + q @ jsin) + hh * y_l
            qaa = -0.5 * om * r * ca * cb * lever
            qba = 0.5 * (big_om * r * swt * cb + om * r * sa * sb) * lever
            aero3_sat = -0.5 * hh * w3

        # Thrust laws (30)-(35).
        th = P["thrusters"]
        inplane, outofplane, axial = lat
        delta = (m + 0.5 * rho * l) * l * u1 / (m * l * l + rho * l**3 / 3.0) if l > 0 else 0.0
        f1 = f2 = 0.0
        lim = th["side_limit_n"]
        if inplane:
            fal = 2.0 * (delta - th["zeta"] * om * math.sqrt(3.0)) * ad
            f1 = min(max(fal * i2 * cb / y_l, -lim), lim)
        if outofplane:
            fb = 2.0 * (delta - 2.0 * th["zeta"] * om) * bd
            f2 = min(max(-fb * i2 / y_l, -lim), lim)
        tau = th["axial_thrust_n"] if axial is not None else 0.0

        # Torque law (28)-(29); terminal phase below.
        c = P["control"]
        if axial is not None and c["final_reel_rate_m_per_s"] > 0.0:
            t0, l0 = axial
            lc = l0 - c["final_reel_rate_m_per_s"] * (t - t0)
            lc_dot = -c["final_reel_rate_m_per_s"]
        else:
            lc = P["initial"]["length_m"] * math.exp(-c["retrieval_rate_per_s"] * t)
            lc_dot = 0.0
        # Terminal reel-speed servo (docs/model.md §4): du1/dt = k_v(-v_f - u1), tau fed forward.
        rate_servo = axial is not None and c["final_reel_rate_m_per_s"] > 0.0 and c["final_rate_gain_per_s"] > 0.0
        if rate_servo:
            accel_cmd = c["final_rate_gain_per_s"] * (-c["final_reel_rate_m_per_s"] - u1)
        else:
            accel_cmd = (
                4.0 * om2 * (lc - l)
                + 4.0 * om * (lc_dot - u1)
                - lc
                * (
                    c["gain_alpha_rate"] * om * ad
                    + c["gain_beta_rate"] * om * bd
                    + c["gain_alpha"] * om2 * alpha
                    + c["gain_beta"] * om2 * beta
                )
            )
        feedforward = -tau if rate_servo else 0.0
        drum_force = -3.0 * (m + 0.5 * rho * l) * om2 * l + feedforward + self.m_total * accel_cmd

        # Mass-matrix system.
        rhs = np.empty(nu + 1)
        rhs[0] = kin * i1 + g1 + q1a + drum_force + tau
        rhs[1:] = kin * i3i + gq + qqa + tau * sin1 - (self.K @ q + self.C @ uq)
        if self.locked:
            acc = np.concatenate(([0.0], self.Minv_locked @ rhs[1:]))
        else:
            acc = self.Minv @ rhs

        tb = sb / cb
        q_alpha = g_alpha + qaa + y_l * cb * f1
        q_beta = g_beta + qba - y_l * f2
        add = 2.0 * w * bd * tb - 2.0 * (i3 / i2) * w + q_alpha / (i2 * cb * cb)
        bdd = -w * w * sb * cb - 2.0 * (i3 / i2) * bd + q_beta / i2

        dy = np.empty(self.dim)
        dy[0] = u1
        dy[1 : nu + 1] = uq
        dy[nu + 1] = ad
        dy[nu + 2] = bd
        dy[nu + 3] = acc[0]
        dy[nu + 4 : 2 * nu + 4] = acc[1:]
        dy[2 * nu + 4] = add
        dy[2 * nu + 5] = bdd
        dy[2 * nu + 6] = abs(f1)
        dy[2 * nu + 7] = abs(f2)
        dy[2 * nu + 8] = tau

        wdd_l = sin1 @ acc[1:]
        dep_acc = rho * l * acc[0] + m * acc[0] + rho * (phi_int @ acc[1:]) + m * wdd_l
        strain = self.ea * q + self.fa * uq
        out = {
            "exit": kin * i1 + g1 + q1a + tau - dep_acc,
            "sat": m * (kin * y_l + g3_sat - (acc[0] + wdd_l)) + tau + aero3_sat,
            "exit_modal": float(strain @ (g * ce)),
            "sat_modal": float(strain @ (g * cos1)),
            "rhs": rhs,
        }
        return dy, out

    def initial_state(self):
        P = self.P
        nu = self.nu
        ini = P["initial"]
        y = np.zeros(self.dim)
        y[0] = ini["length_m"]
        y[nu + 1] = ini["alpha_rad"]
        y[nu + 2] = ini["beta_rad"]
        y[nu + 3] = 0.0 if self.locked else ini["length_rate_m_per_s"]
        y[2 * nu + 4] = ini["alpha_rate_rad_per_s"]
        y[2 * nu + 5] = ini["beta_rate_rad_per_s"]
        if ini["modes"] == "static":
            Kinv = np.linalg.inv(self.K)
            for _ in range(20):
                _, out = self.evaluate(0.0, y, (False, False, None))
                f = out["rhs"][1:] + self.K @ y[1 : nu + 1]
                qn = Kinv @ f
                change = np.max(np.abs(qn - y[1 : nu + 1]))
                y[1 : nu + 1] = qn
                if change < 1e-12:
                    break
        return y


# --------------------------------------------------------------------------------------------
# Driver: events, latches and restarts as in simulate/driver.rs
# --------------------------------------------------------------------------------------------

EVENTS = ["complete", "slack", "wrap_a", "wrap_b", "inplane", "outofplane", "axial"]


class Run:
    def __init__(self, model: Model):
        self.md = model
        self.lat = [False, False, None]
        self.nfev_total = 0
        self._key = None
        self._val = None

    def _eval(self, t, y):
        # Events and the RHS share one evaluation per (t, y).
        key = (t, y.tobytes())
        if key != self._key:
            self._val = self.md.evaluate(t, y, tuple(self.lat))
            self._key = key
            self.nfev_total += 1
        return self._val

    def rhs(self, t, y):
        return self._eval(t, y)[0]

    def tension(self, t, y):
        return self._eval(t, y)[1][self.md.tension_key]

    def event_values(self, t, y):
        P, md = self.md.P, self.md
        ev, th = P["events"], P["thrusters"]
        nu = md.nu
        ten = self.tension(t, y)
        g = {
            "complete": 1.0 if md.locked else y[0] - ev["completion_length_m"],
            "slack": ten,
            "wrap_a": ev["wrapup_limit_rad"] - abs(y[nu + 1]),
            "wrap_b": ev["wrapup_limit_rad"] - abs(y[nu + 2]),
            "inplane": y[nu + 1] - th["inplane_threshold_rad"] if th["inplane"] and not self.lat[0] else 1.0,
            "outofplane": th["outofplane_threshold_rad"] - abs(y[nu + 2])
            if th["outofplane"] and not self.lat[1]
            else 1.0,
            "axial": ten - th["axial_tension_threshold_n"] if th["axial"] and self.lat[2] is None else 1.0,
        }
        return g

    def make_events(self):
        fns = []
        for name in EVENTS:
            def f(t, y, name=name):
                return self.event_values(t, y)[name]
            f.terminal = True
            f.direction = -1
            fns.append(f)
        return fns

    def run(self, method="DOP853", rtol=1e-6, atol=1e-8):
        md = self.md
        P = md.P
        nu = md.nu
        scale = np.ones(md.dim)
        scale[2 * nu + 4] = scale[2 * nu + 5] = md.om
        atol_v = atol * scale
        ev = P["events"]
        sol_opts = dict(method=method, rtol=rtol, atol=atol_v, max_step=P["solver"]["max_step_s"])
        if method == "LSODA":
            sol_opts["min_step"] = 0.0
        t = 0.0
        y = md.initial_state()
        res = {"outcome": "timeout", "retrieval_time_s": None, "slack_time_s": None, "steps": 0, "rhs_evals": 0}
        # Latches met at t = 0.
        while True:
            g = self.event_values(t, y)
            changed = False
            if g["inplane"] <= 0.0:
                self.lat[0] = True
                changed = True
            if g["outofplane"] <= 0.0:
                self.lat[1] = True
                changed = True
            if g["axial"] <= 0.0:
                self.lat[2] = (t, y[0])
                changed = True
            if not changed:
                break
            self._key = None
        g = self.event_values(t, y)
        if g["slack"] <= 0.0 and ev["stop_at_slack"]:
            res["outcome"] = "slack"
        if g["wrap_a"] <= 0.0 or g["wrap_b"] <= 0.0:
            res["outcome"] = "wrapup"
        t_end = ev["time_limit_s"]
        events = self.make_events()
        while res["outcome"] == "timeout" and t < t_end:
            self._key = None
            sol = solve_ivp(self.rhs, (t, t_end), y, events=events, **sol_opts)
            res["steps"] += len(sol.t) - 1
            if sol.status == -1:
                res["outcome"] = "failed"
                break
            if sol.status == 0:
                t, y = sol.t[-1], sol.y[:, -1]
                break
            # Earliest event (all are terminal: solve_ivp stopped at the first one).
            hits = [(te[0], k) for k, te in enumerate(sol.t_events) if len(te)]
            te, k = min(hits)
            y = sol.y_events[k][0].copy()
            t = te
            name = EVENTS[k]
            self._key = None
            if name == "complete":
                res["outcome"] = "completed"
                res["retrieval_time_s"] = t
            elif name == "slack":
                res["slack_time_s"] = t
                if ev["stop_at_slack"]:
                    res["outcome"] = "slack"
            elif name in ("wrap_a", "wrap_b"):
                res["outcome"] = "wrapup"
            elif name == "inplane":
                self.lat[0] = True
            elif name == "outofplane":
                self.lat[1] = True
            elif name == "axial":
                self.lat[2] = (t, y[0])
        res["end_time_s"] = t
        res["final_length_m"] = y[0]
        res["impulse_inplane_n_s"] = y[2 * nu + 6]
        res["impulse_outofplane_n_s"] = y[2 * nu + 7]
        res["impulse_axial_n_s"] = y[2 * nu + 8]
        res["total_impulse_n_s"] = y[2 * nu + 6] + y[2 * nu + 7] + y[2 * nu + 8]
        res["rhs_evals"] = self.nfev_total
        return res


def simulate(P: dict, method="DOP853", rtol=1e-6, atol=1e-8):
    return Run(Model(P)).run(method=method, rtol=rtol, atol=atol)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="paper-thrust")
    ap.add_argument("--config", help="parameter TOML, or JSON if it ends in .json (default: `tether config --preset PRESET`)")
    ap.add_argument("--tether", help="tether binary (default $TETHER_BIN or target/release/tether)")
    ap.add_argument("--method", default="DOP853")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    ap.add_argument("--reps", type=int, default=1)
    a = ap.parse_args(argv)
    P = load_params(a.preset, a.config, a.tether)
    best = math.inf
    for _ in range(a.reps):
        t0 = time.perf_counter()
        res = simulate(P, a.method, a.rtol, a.atol)
        best = min(best, time.perf_counter() - t0)
    res.update({"impl": f"scipy-{a.method.lower()}", "preset": a.preset, "method": a.method,
                "rtol": a.rtol, "atol": a.atol, "modes": int(P["tether"]["modes"]), "wall_s": best})
    print(json.dumps(res))


if __name__ == "__main__":
    main()
