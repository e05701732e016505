"""numba-compiled right-hand side of the retrieval model, shared by the numba-based peers
(numbalsoda LSODA/DOP853 in ../numbalsoda, SUNDIALS CVODE in ../sundials).

What it is: an **independent implementation of the model** — a line-by-line port of
`scipy_peer.Model.evaluate` (../scipy_peer.py, itself written from docs/model.md and tested
against tether in ../test_scipy_peer.py) to scalar loops that numba compiles to machine code.
It does not call tether-core. The constant set-up (modal roots, mass matrix and its inverse,
stiffness, damping, static initial deflection) is done once by `scipy_peer.Model` in NumPy and
packed, with every parameter the RHS reads, into one float64 array `D` (layout in `pack`), so a
single compiled function serves every preset and can also sit behind a C callback that gets
only a data pointer (numbalsoda).

State convention: the peers integrate tether's *scaled* state (angle rates divided by the orbit
rate ω, everything else in SI), so that one scalar absolute tolerance means what it means in
tether (`ScaledSystem`). `rhs_scaled` takes and returns scaled quantities.

Latches `lat` (float64[5]): in-plane on, out-of-plane on, axial on (1.0 / 0.0), and the time
[s] and deployed length [m] at which the axial thruster latched.

Outputs `out` (float64[4]): tension at the drum exit and at the satellite by momentum balance,
then the same two from the modal strain [N]; `control_tension` picks the one the events use.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
from numba import njit

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
import scipy_peer  # noqa: E402

BASE = scipy_peer.BASE.copy()
RHO0 = scipy_peer.RHO0.copy()
INV_H = scipy_peer.INV_H.copy()
NB = len(BASE)

# Scalar slots of D (arrays follow at OFF_ARRAYS, in the order of `pack`).
(S_NU, S_M, S_RHO, S_L, S_OM, S_LOCKED, S_MTOT, S_EA, S_FA, S_ATM, S_R, S_PHASE, S_EARTH,
 S_DIAM, S_ALT, S_SAT_CD, S_SAT_AREA, S_TETH_CD, S_SIDE_LIM, S_ZETA, S_AXIAL_N, S_VF, S_L0,
 S_RATE, S_KV, S_GAD, S_GBD, S_GA, S_GB, S_TKEY, S_COMPLETE, S_WRAP, S_STOP_SLACK, S_TLIM,
 S_TH_IN, S_TH_IN_THR, S_TH_OUT, S_TH_OUT_THR, S_TH_AX, S_TH_AX_THR, S_MAXSTEP,
 OFF_ARRAYS) = range(42)

TENSION_KEYS = {"exit": 0, "sat": 1, "exit_modal": 2, "sat_modal": 3}


def pack(model: "scipy_peer.Model") -> np.ndarray:
    """Every constant the compiled RHS and event functions read, in one float64 array."""
    P = model.P
    th, c, orb, sat, te, ev = (P["thrusters"], P["control"], P["orbit"], P["satellite"],
                               P["tether"], P["events"])
    s = np.zeros(OFF_ARRAYS)
    s[S_NU], s[S_M], s[S_RHO], s[S_L], s[S_OM] = model.nu, model.m, model.rho, model.L, model.om
    s[S_LOCKED], s[S_MTOT], s[S_EA], s[S_FA] = float(model.locked), model.m_total, model.ea, model.fa
    s[S_ATM], s[S_R], s[S_PHASE], s[S_EARTH] = (model.scale_atm, model.R, orb["phase_rad"],
                                                orb["earth_rate_rad_per_s"])
    s[S_DIAM], s[S_ALT], s[S_SAT_CD], s[S_SAT_AREA] = (te["diameter_m"], orb["altitude_m"],
                                                       sat["drag_coefficient"], sat["drag_area_m2"])
    s[S_TETH_CD], s[S_SIDE_LIM], s[S_ZETA], s[S_AXIAL_N] = (te["drag_coefficient"], th["side_limit_n"],
                                                            th["zeta"], th["axial_thrust_n"])
    s[S_VF], s[S_L0], s[S_RATE], s[S_KV] = (c["final_reel_rate_m_per_s"], P["initial"]["length_m"],
                                            c["retrieval_rate_per_s"], c["final_rate_gain_per_s"])
    s[S_GAD], s[S_GBD], s[S_GA], s[S_GB] = (c["gain_alpha_rate"], c["gain_beta_rate"],
                                            c["gain_alpha"], c["gain_beta"])
    s[S_TKEY] = TENSION_KEYS[model.tension_key]
    s[S_COMPLETE], s[S_WRAP], s[S_STOP_SLACK], s[S_TLIM] = (ev["completion_length_m"], ev["wrapup_limit_rad"],
                                                            float(ev["stop_at_slack"]), ev["time_limit_s"])
    s[S_TH_IN], s[S_TH_IN_THR] = float(th["inplane"]), th["inplane_threshold_rad"]
    s[S_TH_OUT], s[S_TH_OUT_THR] = float(th["outofplane"]), th["outofplane_threshold_rad"]
    s[S_TH_AX], s[S_TH_AX_THR] = float(th["axial"]), th["axial_tension_threshold_n"]
    s[S_MAXSTEP] = P["solver"]["max_step_s"]
    arrays = [model.g, model.sin1, model.cos1, model.K.ravel(), model.C.ravel(),
              model.Minv.ravel(), model.Minv_locked.ravel()]
    return np.concatenate([s] + [np.asarray(a, dtype=np.float64) for a in arrays])


def scale_vector(model: "scipy_peer.Model") -> np.ndarray:
    """physical = scale * internal: the angle rates are scaled by ω (as tether's ScaledSystem)."""
    sc = np.ones(model.dim)
    sc[model.i_ad] = sc[model.i_bd] = model.om
    return sc


def initial_state_scaled(model: "scipy_peer.Model") -> np.ndarray:
    """The peer's initial state (static modal deflection solved by scipy_peer) in scaled units."""
    return model.initial_state() / scale_vector(model)


@njit(cache=True, error_model="numpy")
def band_index(h):
    k = 0
    for i in range(NB):
        if BASE[i] <= h:
            k = i
    return k


@njit(cache=True, error_model="numpy")
def e1c(z):
    """(e^z - 1)/z for complex z, by series where |z| is small."""
    if abs(z) < 1e-2:
        return 1.0 + z * (1.0 / 2.0 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z / 720.0))))
    eiy = complex(math.cos(z.imag), math.sin(z.imag))
    return (math.expm1(z.real) * eiy + (eiy - 1.0)) / z


@njit(cache=True, error_model="numpy")
def tether_integrals(h_exit, kappa, l, g, xe, scale, jsin):
    """[∫ρ ds, ∫ρ s ds] over s in [0, l] with h(s) = h_exit - kappa s, and ∫ρ sin(g_k (s + xe)) ds
    into jsin: exact band by band (scipy_peer.tether_integrals, one band at a time)."""
    nu = g.shape[0]
    for i in range(nu):
        jsin[i] = 0.0
    if scale == 0.0 or l <= 0.0:
        return 0.0, 0.0
    k0 = band_index(h_exit)
    k1 = band_index(h_exit - kappa * l)
    step = -1 if k1 < k0 else 1
    i0 = 0.0
    i1 = 0.0
    s_a = 0.0
    k = k0
    while True:
        if k == k1:
            s_b = l
        else:
            upper = max(k, k + step)
            s_b = min(max((h_exit - BASE[upper]) / kappa, 0.0), l)
        w = s_b - s_a
        h_a = h_exit - kappa * s_a
        rho_a = RHO0[k] * math.exp(-(h_a - BASE[k]) * INV_H[k])
        x = kappa * INV_H[k] * w
        if abs(x) < 1e-3:
            e1 = 1.0 + x / 2.0 + x * x / 6.0
            f = 0.5 + x / 3.0 + x * x / 8.0
        else:
            em = math.expm1(x)
            e1 = em / x
            f = (x * em - em + x) / (x * x)
        rw = rho_a * w
        i0 += rw * e1
        i1 += rw * (s_a * e1 + w * f)
        for m in range(nu):
            ph = s_a * g[m] + g[m] * xe
            z = complex(x, w * g[m])
            jsin[m] += (rw * complex(math.cos(ph), math.sin(ph)) * e1c(z)).imag
        if k == k1:
            break
        s_a = s_b
        k += step
    for m in range(nu):
        jsin[m] *= scale
    return scale * i0, scale * i1


@njit(cache=True, error_model="numpy")
def density(h, scale):
    k = band_index(h)
    return scale * RHO0[k] * math.exp(-(h - BASE[k]) * INV_H[k])


@njit(cache=True, error_model="numpy")
def _pq(D, g, q, xe, l, pq):
    """pq = P q with P_ij = ∫_{xe}^{L} φ_i φ_j dx (closed form)."""
    nu = g.shape[0]
    L = D[S_L]
    for i in range(nu):
        acc = 0.0
        for j in range(nu):
            gi, gj = g[i], g[j]
            if i == j:
                pij = 0.5 * (l - (math.sin(2 * gi * L) - math.sin(2 * gi * xe)) / (2 * gi))
            else:
                d, s = gi - gj, gi + gj
                pij = 0.5 * ((math.sin(d * L) - math.sin(d * xe)) / d - (math.sin(s * L) - math.sin(s * xe)) / s)
            acc += pij * q[j]
        pq[i] = acc


@njit(cache=True, error_model="numpy")
def data_len(nu):
    """Length of the packed constants D for nu modes."""
    return OFF_ARRAYS + 3 * nu + 2 * nu * nu + (nu + 1) ** 2 + nu * nu


WORK_LEN = 96  # workspace: 7 nu + 2 for evaluate(), the state (2 nu + 9) for rhs_scaled, nu <= 5


@njit(cache=True, error_model="numpy")
def evaluate(t, y, lat, D, dy, out, W):
    """dy/dt (physical) and the four tensions at physical state y: scipy_peer.Model.evaluate.
    W is a float64 workspace of WORK_LEN (no allocation per call)."""
    nu = int(D[S_NU])
    o = OFF_ARRAYS
    g = D[o:o + nu]
    sin1 = D[o + nu:o + 2 * nu]
    cos1 = D[o + 2 * nu:o + 3 * nu]
    oK = o + 3 * nu
    oC = oK + nu * nu
    oMi = oC + nu * nu
    n1 = nu + 1
    oMl = oMi + n1 * n1
    phi_int = W[0:nu]
    s_int = W[nu:2 * nu]
    ce = W[2 * nu:3 * nu]
    pq = W[3 * nu:4 * nu]
    jsin = W[4 * nu:5 * nu]
    rhs = W[5 * nu:6 * nu + 1]
    acc = W[6 * nu + 1:7 * nu + 2]
    m, rho, L, om = D[S_M], D[S_RHO], D[S_L], D[S_OM]
    locked = D[S_LOCKED] != 0.0
    om2 = om * om
    l = y[0]
    q = y[1:nu + 1]
    alpha, beta = y[nu + 1], y[nu + 2]
    u1 = 0.0 if locked else y[nu + 3]
    uq = y[nu + 4:2 * nu + 4]
    ad, bd = y[2 * nu + 4], y[2 * nu + 5]

    xe = L - l
    for i in range(nu):
        se = math.sin(g[i] * xe)
        ce[i] = math.cos(g[i] * xe)
        phi_int[i] = (ce[i] - cos1[i]) / g[i]
        s_int[i] = -l * cos1[i] / g[i] + (sin1[i] - se) / (g[i] * g[i])
    _pq(D, g, q, xe, l, pq)
    w_l = wd_l = q_phi = q_s = q_pq = uq_s = uq_pq = 0.0
    for i in range(nu):
        w_l += q[i] * sin1[i]
        wd_l += uq[i] * sin1[i]
        q_phi += q[i] * phi_int[i]
        q_s += q[i] * s_int[i]
        q_pq += q[i] * pq[i]
        uq_s += uq[i] * s_int[i]
        uq_pq += uq[i] * pq[i]
    y_l = l + w_l
    ud_l = u1 + wd_l
    i1 = rho * (0.5 * l * l + q_phi) + m * y_l
    i2 = rho * (l ** 3 / 3.0 + 2.0 * q_s + q_pq) + m * y_l * y_l
    i3 = rho * (0.5 * u1 * l * l + u1 * q_phi + uq_s + uq_pq) + m * y_l * ud_l

    sa, ca = math.sin(alpha), math.cos(alpha)
    sb, cb = math.sin(beta), math.cos(beta)
    cc = ca * cb
    w = ad - om
    kin = bd * bd + w * w * cb * cb

    fgrav = om2 * (3.0 * cc * cc - 1.0)
    g1 = fgrav * i1
    g_alpha = -3.0 * om2 * i2 * cb * cb * sa * ca
    g_beta = -3.0 * om2 * i2 * ca * ca * sb * cb
    g3_sat = fgrav * y_l

    q1a = qaa = qba = aero3_sat = 0.0
    hh = cdf = w3 = 0.0
    for i in range(nu):
        jsin[i] = 0.0
    if D[S_ATM] > 0.0:
        r = D[S_R]
        swt = math.sin(om * t + D[S_PHASE])
        big_om = D[S_EARTH]
        w3 = om * r * sa * cb - big_om * r * sb * swt
        vperp2 = ((om * r) ** 2 * (1.0 - sa * sa * cb * cb) + (big_om * r) ** 2 * cb * cb * swt * swt
                  + 2.0 * om * big_om * r * r * sa * sb * cb * swt)
        f = D[S_DIAM] * math.sqrt(max(vperp2, 0.0))
        h_exit = D[S_ALT]
        kappa = cc * y_l / l
        j0, j1 = tether_integrals(h_exit, kappa, l, g, xe, D[S_ATM], jsin)
        rho_s = density(h_exit - cc * y_l, D[S_ATM])
        vw = math.sqrt((om * r) ** 2 + (big_om * r * swt) ** 2)
        hh = D[S_SAT_CD] * rho_s * D[S_SAT_AREA] * vw
        cdf = D[S_TETH_CD] * f
        q1a = -0.5 * w3 * (cdf * j0 + hh)
        q_jsin = 0.0
        for i in range(nu):
            q_jsin += q[i] * jsin[i]
        lever = cdf * (j1 + q_jsin) + hh * y_l
        qaa = -0.5 * om * r * ca * cb * lever
        qba = 0.5 * (big_om * r * swt * cb + om * r * sa * sb) * lever
        aero3_sat = -0.5 * hh * w3

    # Thrust laws (30)-(35).
    axial_on = lat[2] != 0.0
    delta = (m + 0.5 * rho * l) * l * u1 / (m * l * l + rho * l ** 3 / 3.0) if l > 0 else 0.0
    f1 = f2 = 0.0
    lim = D[S_SIDE_LIM]
    if lat[0] != 0.0:
        fal = 2.0 * (delta - D[S_ZETA] * om * math.sqrt(3.0)) * ad
        f1 = min(max(fal * i2 * cb / y_l, -lim), lim)
    if lat[1] != 0.0:
        fb = 2.0 * (delta - 2.0 * D[S_ZETA] * om) * bd
        f2 = min(max(-fb * i2 / y_l, -lim), lim)
    tau = D[S_AXIAL_N] if axial_on else 0.0

    # Torque law (28)-(29) and the terminal reel-speed servo.
    vf = D[S_VF]
    if axial_on and vf > 0.0:
        lc = lat[4] - vf * (t - lat[3])
        lc_dot = -vf
    else:
        lc = D[S_L0] * math.exp(-D[S_RATE] * t)
        lc_dot = 0.0
    rate_servo = axial_on and vf > 0.0 and D[S_KV] > 0.0
    if rate_servo:
        accel_cmd = D[S_KV] * (-vf - u1)
    else:
        accel_cmd = (4.0 * om2 * (lc - l) + 4.0 * om * (lc_dot - u1)
                     - lc * (D[S_GAD] * om * ad + D[S_GBD] * om * bd + D[S_GA] * om2 * alpha + D[S_GB] * om2 * beta))
    feedforward = -tau if rate_servo else 0.0
    drum_force = -3.0 * (m + 0.5 * rho * l) * om2 * l + feedforward + D[S_MTOT] * accel_cmd

    # Mass-matrix system.
    rhs[0] = kin * i1 + g1 + q1a + drum_force + tau
    for i in range(nu):
        i3i = rho * (s_int[i] + pq[i]) + m * y_l * sin1[i]
        qqa = -0.5 * w3 * (cdf * jsin[i] + hh * sin1[i])
        kc = 0.0
        for j in range(nu):
            kc += D[oK + i * nu + j] * q[j] + D[oC + i * nu + j] * uq[j]
        rhs[i + 1] = kin * i3i + fgrav * i3i + qqa + tau * sin1[i] - kc
    for i in range(n1):
        acc[i] = 0.0
    if locked:
        for i in range(nu):
            for j in range(nu):
                acc[i + 1] += D[oMl + i * nu + j] * rhs[j + 1]
    else:
        for i in range(n1):
            for j in range(n1):
                acc[i] += D[oMi + i * n1 + j] * rhs[j]

    tb = sb / cb
    q_alpha = g_alpha + qaa + y_l * cb * f1
    q_beta = g_beta + qba - y_l * f2
    add = 2.0 * w * bd * tb - 2.0 * (i3 / i2) * w + q_alpha / (i2 * cb * cb)
    bdd = -w * w * sb * cb - 2.0 * (i3 / i2) * bd + q_beta / i2

    dy[0] = u1
    for i in range(nu):
        dy[1 + i] = uq[i]
        dy[nu + 4 + i] = acc[1 + i]
    dy[nu + 1] = ad
    dy[nu + 2] = bd
    dy[nu + 3] = acc[0]
    dy[2 * nu + 4] = add
    dy[2 * nu + 5] = bdd
    dy[2 * nu + 6] = abs(f1)
    dy[2 * nu + 7] = abs(f2)
    dy[2 * nu + 8] = tau

    wdd_l = phi_acc = st_ce = st_c1 = 0.0
    for i in range(nu):
        wdd_l += sin1[i] * acc[1 + i]
        phi_acc += phi_int[i] * acc[1 + i]
        strain = D[S_EA] * q[i] + D[S_FA] * uq[i]
        st_ce += strain * g[i] * ce[i]
        st_c1 += strain * g[i] * cos1[i]
    dep_acc = rho * l * acc[0] + m * acc[0] + rho * phi_acc + m * wdd_l
    out[0] = kin * i1 + g1 + q1a + tau - dep_acc
    out[1] = m * (kin * y_l + g3_sat - (acc[0] + wdd_l)) + tau + aero3_sat
    out[2] = st_ce
    out[3] = st_c1


@njit(cache=True, error_model="numpy")
def rhs_scaled(t, z, lat, D, dz, out, W):
    """evaluate() on tether's scaled state: angle rates are z * ω. W: WORK_LEN + state size."""
    nu = int(D[S_NU])
    om = D[S_OM]
    n = z.shape[0]
    y = W[W.shape[0] - n:]
    for i in range(n):
        y[i] = z[i]
    y[2 * nu + 4] *= om
    y[2 * nu + 5] *= om
    evaluate(t, y, lat, D, dz, out, W)
    dz[2 * nu + 4] /= om
    dz[2 * nu + 5] /= om


# Event functions, in tether's order; each crosses from > 0 to <= 0 at its event.
EVENTS = ["complete", "slack", "wrap_a", "wrap_b", "inplane", "outofplane", "axial"]
N_EVENTS = 7


@njit(cache=True, error_model="numpy")
def event_values(z, lat, D, out, slack_on, g):
    """tether's seven event functions at scaled state z, given the outputs of evaluate there."""
    nu = int(D[S_NU])
    ten = out[int(D[S_TKEY])]
    g[0] = 1.0 if D[S_LOCKED] != 0.0 else z[0] - D[S_COMPLETE]
    g[1] = ten if slack_on else 1.0
    g[2] = D[S_WRAP] - abs(z[nu + 1])
    g[3] = D[S_WRAP] - abs(z[nu + 2])
    g[4] = z[nu + 1] - D[S_TH_IN_THR] if (D[S_TH_IN] != 0.0 and lat[0] == 0.0) else 1.0
    g[5] = D[S_TH_OUT_THR] - abs(z[nu + 2]) if (D[S_TH_OUT] != 0.0 and lat[1] == 0.0) else 1.0
    g[6] = ten - D[S_TH_AX_THR] if (D[S_TH_AX] != 0.0 and lat[2] == 0.0) else 1.0


@njit(cache=True, error_model="numpy")
def apply_event(k, t, z, lat):
    """Latch switched on by event k at (t, z); returns True when the event ends the run
    (completion, slack, wrap-up)."""
    if k == 4:
        lat[0] = 1.0
    elif k == 5:
        lat[1] = 1.0
    elif k == 6:
        lat[2] = 1.0
        lat[3] = t
        lat[4] = z[0]
    else:
        return True
    return False


OUTCOMES = {0: "completed", 1: "slack", 2: "wrapup", 3: "wrapup"}


@njit(cache=True, error_model="numpy")
def initial_latches(t, z, lat, D):
    """Latches already met at the start are switched on before integrating, as tether does;
    returns the RHS evaluations spent."""
    n = z.shape[0]
    dz = np.empty(n)
    out = np.empty(4)
    W = np.empty(WORK_LEN)
    g = np.empty(N_EVENTS)
    evals = 0
    while True:
        rhs_scaled(t, z, lat, D, dz, out, W)
        evals += 1
        event_values(z, lat, D, out, True, g)
        changed = False
        for k in (4, 5, 6):
            if g[k] <= 0.0:
                apply_event(k, t, z, lat)
                changed = True
        if not changed:
            return evals
