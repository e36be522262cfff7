"""The in-process engine's compiled kernel (numba): the whole 1 kHz loop in one function.

It is a line-by-line transcription of the pure-Python core (``core.model``, ``core.plant``,
``core.controller``, ``core.decouplers``, ``core.linalg4``, ``gaits.schedule``,
``core.references``) with the same floating-point operations in the same order, so it produces
the same numbers bit for bit (``tests/engine/test_kernel.py`` holds old against new). The
Python core stays the reference and what the nodes run; this is only the engine's fast path.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is optional
    njit = None

SPIN = (-1.0, 1.0, -1.0, 1.0)
# Status bits, as in core.controller.
SINGULAR, SATURATED, NONFINITE, LATERAL_FORCE_SINGULAR, TILT_REF_CLIPPED = 1, 2, 4, 8, 16
# Vehicle parameter vector layout.
P_M, P_L, P_G, P_KF, P_KM, P_IX, P_IY, P_IZ, P_GYRO = range(9)
# Controller parameter vector layout.
(C_MODIFIED, C_KP, C_KD, C_FF_RATE, C_TILT_RATE_FF, C_LIM, C_THRESH, C_DAMP, C_WMIN, C_WMAX,
 C_DT) = range(11)  # fmt: skip
# Reference kinds.
REF_LINE, REF_CIRCLE, REF_HOVER = 0, 1, 2


def _identity(f=None, **kwargs):
    return f if f is not None else (lambda g: g)


jit = njit(cache=True, fastmath=False, error_model="python") if njit else _identity


@jit
def _sc_mats(s, c, kf, km, arm, F, T):
    """F and tau of eqs. (3), (5) from sines and cosines, into F[3,4] and T[3,4]."""
    s1, s2, s3, s4 = s[0], s[1], s[2], s[3]
    c1, c2, c3, c4 = c[0], c[1], c[2], c[3]
    F[0, 0] = 0.0
    F[0, 1] = kf * s2
    F[0, 2] = 0.0
    F[0, 3] = -kf * s4
    F[1, 0] = kf * s1
    F[1, 1] = 0.0
    F[1, 2] = -kf * s3
    F[1, 3] = 0.0
    F[2, 0] = -kf * c1
    F[2, 1] = kf * c2
    F[2, 2] = -kf * c3
    F[2, 3] = kf * c4
    lk = arm * kf
    T[0, 0] = 0.0
    T[0, 1] = lk * c2 - km * s2
    T[0, 2] = 0.0
    T[0, 3] = -lk * c4 + km * s4
    T[1, 0] = lk * c1 + km * s1
    T[1, 1] = 0.0
    T[1, 2] = -lk * c3 - km * s3
    T[1, 3] = 0.0
    T[2, 0] = lk * s1 - km * c1
    T[2, 1] = -lk * s2 - km * c2
    T[2, 2] = lk * s3 - km * c3
    T[2, 3] = -lk * s4 - km * c4


@jit
def _matvec(M, v, out):
    for i in range(3):
        out[i] = M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2] + M[i, 3] * v[3]


@jit
def _quat_to_rot(qw, qx, qy, qz, R):
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    R[0] = 1.0 - 2.0 * (yy + zz)
    R[1] = 2.0 * (xy - wz)
    R[2] = 2.0 * (xz + wy)
    R[3] = 2.0 * (xy + wz)
    R[4] = 1.0 - 2.0 * (xx + zz)
    R[5] = 2.0 * (yz - wx)
    R[6] = 2.0 * (xz - wy)
    R[7] = 2.0 * (yz + wx)
    R[8] = 1.0 - 2.0 * (xx + yy)


@jit
def _derivative(x, u, p, dx, F, T, R, w, s, c, fb, tb):
    for j in range(4):
        o = x[13 + j]
        w[j] = o * abs(o)
        s[j] = math.sin(x[17 + j])
        c[j] = math.cos(x[17 + j])
    _sc_mats(s, c, p[P_KF], p[P_KM], p[P_L], F, T)
    _matvec(F, w, fb)
    _matvec(T, w, tb)
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    _quat_to_rot(qw, qx, qy, qz, R)
    m = p[P_M]
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    dx[3] = (R[0] * fb[0] + R[1] * fb[1] + R[2] * fb[2]) / m
    dx[4] = (R[3] * fb[0] + R[4] * fb[1] + R[5] * fb[2]) / m
    dx[5] = (R[6] * fb[0] + R[7] * fb[1] + R[8] * fb[2]) / m - p[P_G]
    ix, iy, iz = p[P_IX], p[P_IY], p[P_IZ]
    tx, ty, tz = tb[0], tb[1], tb[2]
    if p[P_GYRO] != 0.0:
        hx, hy, hz = ix * wx, iy * wy, iz * wz
        tx -= wy * hz - wz * hy
        ty -= wz * hx - wx * hz
        tz -= wx * hy - wy * hx
    dx[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dx[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[8] = 0.5 * (qw * wy + qz * wx - qx * wz)
    dx[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    dx[10] = tx / ix
    dx[11] = ty / iy
    dx[12] = tz / iz
    for j in range(8):
        dx[13 + j] = u[j]


@jit
def _plant_step(x, cmd, alpha, alpha_dot, p, dt, rk4, ws):
    F, T = ws[0], ws[1]
    R, w, s, c, fb, tb = ws[2], ws[3], ws[4], ws[5], ws[6], ws[7]
    x0 = x.copy()
    for j in range(4):
        x0[17 + j] = alpha[j]
    u = np.empty(8)
    for j in range(4):
        u[j] = (cmd[j] - x0[13 + j]) / dt
        u[4 + j] = alpha_dot[j]
    n = x.shape[0]
    k1, k2, k3 = np.empty(n), np.empty(n), np.empty(n)
    _derivative(x0, u, p, k1, F, T, R, w, s, c, fb, tb)
    if rk4:
        k4 = np.empty(n)
        _derivative(x0 + (0.5 * dt) * k1, u, p, k2, F, T, R, w, s, c, fb, tb)
        _derivative(x0 + (0.5 * dt) * k2, u, p, k3, F, T, R, w, s, c, fb, tb)
        _derivative(x0 + dt * k3, u, p, k4, F, T, R, w, s, c, fb, tb)
        x1 = x0 + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    else:
        _derivative(x0 + (0.5 * dt) * k1, u, p, k2, F, T, R, w, s, c, fb, tb)
        _derivative(x0 + (0.75 * dt) * k2, u, p, k3, F, T, R, w, s, c, fb, tb)
        x1 = x0 + dt * ((2.0 / 9.0) * k1 + (1.0 / 3.0) * k2 + (4.0 / 9.0) * k3)
    qw, qx, qy, qz = x1[6], x1[7], x1[8], x1[9]
    nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    x1[6], x1[7], x1[8], x1[9] = qw / nq, qx / nq, qy / nq, qz / nq
    for j in range(4):
        x1[13 + j] = cmd[j]
    return x1


@jit
def _solve_det(A, b, out):
    """As core.linalg4.solve_det; returns (ok, det) and writes x into ``out``."""
    n = 4
    M = np.empty((4, 5))
    for i in range(4):
        for j in range(4):
            M[i, j] = A[i, j]
        M[i, 4] = b[i]
    det = 1.0
    for cc in range(n):
        piv = cc
        for r in range(cc + 1, n):
            if abs(M[r, cc]) > abs(M[piv, cc]):
                piv = r
        if M[piv, cc] == 0.0:
            return False, 0.0
        if piv != cc:
            for k in range(5):
                tmp = M[cc, k]
                M[cc, k] = M[piv, k]
                M[piv, k] = tmp
            det = -det
        pc = M[cc, cc]
        det *= pc
        for r in range(cc + 1, n):
            f = M[r, cc] / pc
            if f != 0.0:
                for k in range(cc, n + 1):
                    M[r, k] -= f * M[cc, k]
    for r in range(n - 1, -1, -1):
        s = M[r, n]
        for k in range(r + 1, n):
            s -= M[r, k] * out[k]
        out[r] = s / M[r, r]
    return True, det


@jit
def _hadamard(A, d):
    prod = 1.0
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc += A[i, j] * A[i, j]
        prod *= math.sqrt(acc)
    return d / prod if prod > 0.0 else 0.0


@jit
def _hover_matrix(s, c, p, M, F, T):
    _sc_mats(s, c, p[P_KF], p[P_KM], p[P_L], F, T)
    for j in range(4):
        M[0, j] = T[0, j] / p[P_IX]
        M[1, j] = T[1, j] / p[P_IY]
        M[2, j] = T[2, j] / p[P_IZ]
        M[3, j] = F[2, j] / p[P_M]


@jit
def _lateral_force(alpha, alpha_dot, want_rate, p, out):
    """As core.decouplers.hover_lateral_force; out = (fx, fy, fxd, fyd); returns ok."""
    s, c = np.empty(4), np.empty(4)
    for j in range(4):
        s[j] = math.sin(alpha[j])
        c[j] = math.cos(alpha[j])
    M, F, T = np.empty((4, 4)), np.empty((3, 4)), np.empty((3, 4))
    _hover_matrix(s, c, p, M, F, T)
    rhs = np.array([0.0, 0.0, 0.0, p[P_G]])
    wh = np.empty(4)
    ok, d = _solve_det(M, rhs, wh)
    out[0] = out[1] = out[2] = out[3] = 0.0
    if not ok or abs(_hadamard(M, d)) < 1e-3:
        return False
    fx = 0.0
    fy = 0.0
    for j in range(4):
        fx += F[0, j] * wh[j]
    for j in range(4):
        fy += F[1, j] * wh[j]
    out[0], out[1] = fx, fy
    if not want_rate:
        return True
    sd, cd = np.empty(4), np.empty(4)
    for j in range(4):
        sd[j] = c[j] * alpha_dot[j]
        cd[j] = -s[j] * alpha_dot[j]
    Md, Fd, Td = np.empty((4, 4)), np.empty((3, 4)), np.empty((3, 4))
    _hover_matrix(sd, cd, p, Md, Fd, Td)
    Mdw = np.empty(4)
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc += Md[i, j] * wh[j]
        Mdw[i] = -acc
    whd = np.empty(4)
    _solve_det(M, Mdw, whd)
    fxd = 0.0
    fyd = 0.0
    for j in range(4):
        fxd += Fd[0, j] * wh[j] + F[0, j] * whd[j]
    for j in range(4):
        fyd += Fd[1, j] * wh[j] + F[1, j] * whd[j]
    out[2], out[3] = fxd, fyd
    return True


@jit
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@jit
def _control(x, alpha, alpha_dot, ref, p, cp, c2, c1, c0, out_cmd, out_accel, info):
    """As core.controller.control_step for the engine's observation of state ``x``.

    ``ref`` [4, 4] = (x, y, z, yaw) axes; info = (det, det_n, status, phi_r, theta_r, psi_r,
    z_ref, fx, fy, ax, ay)."""
    status = 0
    g, m = p[P_G], p[P_M]
    R = np.empty(9)
    # observe(): body velocity from the state's world velocity.
    _quat_to_rot(x[6], x[7], x[8], x[9], R)
    vx, vy, vz = x[3], x[4], x[5]
    vb0 = R[0] * vx + R[3] * vy + R[6] * vz
    vb1 = R[1] * vx + R[4] * vy + R[7] * vz
    vb2 = R[2] * vx + R[5] * vy + R[8] * vz
    # control_step()
    _quat_to_rot(x[6], x[7], x[8], x[9], R)
    r31 = max(-1.0, min(1.0, R[6]))
    phi = math.atan2(R[7], R[8])
    theta = -math.asin(r31)
    psi = math.atan2(R[3], R[0])
    V0 = R[0] * vb0 + R[1] * vb1 + R[2] * vb2
    V1 = R[3] * vb0 + R[4] * vb1 + R[5] * vb2
    V2 = R[6] * vb0 + R[7] * vb1 + R[8] * vb2
    wb0, wb1, wb2 = x[10], x[11], x[12]
    omega = x[13:17]
    w, s, c = np.empty(4), np.empty(4), np.empty(4)
    for j in range(4):
        o = omega[j]
        w[j] = o * abs(o)
        s[j] = math.sin(alpha[j])
        c[j] = math.cos(alpha[j])
    F, T = np.empty((3, 4)), np.empty((3, 4))
    _sc_mats(s, c, p[P_KF], p[P_KM], p[P_L], F, T)
    fb, tb = np.empty(3), np.empty(3)
    _matvec(F, w, fb)
    _matvec(T, w, tb)
    acc0 = (R[0] * fb[0] + R[1] * fb[1] + R[2] * fb[2]) / m
    acc1 = (R[3] * fb[0] + R[4] * fb[1] + R[5] * fb[2]) / m
    acc2 = (R[6] * fb[0] + R[7] * fb[1] + R[8] * fb[2]) / m - g
    ix, iy, iz = p[P_IX], p[P_IY], p[P_IZ]
    wd0, wd1, wd2 = tb[0] / ix, tb[1] / iy, tb[2] / iz

    kp, kd = cp[C_KP], cp[C_KD]
    ff_rate = cp[C_FF_RATE] != 0.0
    ax = ref[0, 2] + kd * (ref[0, 1] - V0) + kp * (ref[0, 0] - x[0])
    ay = ref[1, 2] + kd * (ref[1, 1] - V1) + kp * (ref[1, 0] - x[1])
    lf = np.zeros(4)
    if cp[C_MODIFIED] != 0.0 and not _lateral_force(alpha, alpha_dot, ff_rate, p, lf):
        status |= LATERAL_FORCE_SINGULAR
    fx, fy, fxd, fyd = lf[0], lf[1], lf[2], lf[3]
    mg = m * g
    sp, cps = math.sin(psi), math.cos(psi)
    phi_r = (ax * sp - ay * cps) / g + fy / mg
    theta_r = (ax * cps + ay * sp) / g - fx / mg
    phi_rd = 0.0
    theta_rd = 0.0
    if ff_rate:
        axd = ref[0, 3] + kd * (ref[0, 2] - acc0) + kp * (ref[0, 1] - V0)
        ayd = ref[1, 3] + kd * (ref[1, 2] - acc1) + kp * (ref[1, 1] - V1)
        psid = wb2
        phi_rd = (axd * sp - ayd * cps) / g + fyd / mg
        theta_rd = (axd * cps + ayd * sp) / g - fxd / mg
        sp2, cp2 = math.sin(psi), math.cos(psi)
        phi_rd += (ax * cp2 + ay * sp2) * psid / g
        theta_rd += (-ax * sp2 + ay * cp2) * psid / g
    lim = cp[C_LIM]
    if abs(phi_r) > lim:
        phi_r, phi_rd = math.copysign(lim, phi_r), 0.0
        status |= TILT_REF_CLIPPED
    if abs(theta_r) > lim:
        theta_r, theta_rd = math.copysign(lim, theta_r), 0.0
        status |= TILT_REF_CLIPPED
    refs = np.empty((4, 4))
    refs[0, 0], refs[0, 1], refs[0, 2], refs[0, 3] = phi_r, phi_rd, 0.0, 0.0
    refs[1, 0], refs[1, 1], refs[1, 2], refs[1, 3] = theta_r, theta_rd, 0.0, 0.0
    for k in range(4):
        refs[2, k] = ref[3, k]
        refs[3, k] = ref[2, k]

    y = (phi, theta, psi, x[2])
    yd = (wb0, wb1, wb2, V2)
    ydd = (wd0, wd1, wd2, acc2)
    v = np.empty(4)
    for i in range(4):
        r0, r1, r2, r3 = refs[i, 0], refs[i, 1], refs[i, 2], refs[i, 3]
        e0 = _wrap(r0 - y[i]) if i == 2 else r0 - y[i]
        v[i] = r3 + c2[i] * (r2 - ydd[i]) + c1[i] * (r1 - yd[i]) + c0[i] * e0

    e0r, e1r, e2r = R[6], R[7], R[8]
    cx = wb1 * fb[2] - wb2 * fb[1]
    cy = wb2 * fb[0] - wb0 * fb[2]
    cz = wb0 * fb[1] - wb1 * fb[0]
    ma_z = (e0r * cx + e1r * cy + e2r * cz) / m
    ma = np.array([0.0, 0.0, 0.0, ma_z])
    if cp[C_TILT_RATE_FF] != 0.0:
        sd, cd = np.empty(4), np.empty(4)
        for j in range(4):
            sd[j] = c[j] * alpha_dot[j]
            cd[j] = -s[j] * alpha_dot[j]
        Fd, Td = np.empty((3, 4)), np.empty((3, 4))
        _sc_mats(sd, cd, p[P_KF], p[P_KM], p[P_L], Fd, Td)
        fbd, tbd = np.empty(3), np.empty(3)
        _matvec(Fd, w, fbd)
        _matvec(Td, w, tbd)
        ma[0] += tbd[0] / ix
        ma[1] += tbd[1] / iy
        ma[2] += tbd[2] / iz
        ma[3] += (e0r * fbd[0] + e1r * fbd[1] + e2r * fbd[2]) / m
    b = np.empty(4)
    for i in range(4):
        b[i] = v[i] - ma[i]
    # decoupling_matrix()
    D = np.empty((4, 4))
    for j in range(4):
        D[0, j] = T[0, j] / ix
        D[1, j] = T[1, j] / iy
        D[2, j] = T[2, j] / iz
        D[3, j] = (e0r * F[0, j] + e1r * F[1, j] + e2r * F[2, j]) / m
    for i in range(4):
        for j in range(4):
            D[i, j] = D[i, j] * (2.0 * abs(omega[j]))
    U = np.empty(4)
    ok, det = _solve_det(D, b, U)
    det_n = _hadamard(D, det)
    if not ok or not (abs(det_n) >= cp[C_THRESH]):
        status |= SINGULAR
        Dn = np.empty((4, 4))
        bn = np.empty(4)
        for i in range(4):
            acc = 0.0
            for j in range(4):
                acc += D[i, j] * D[i, j]
            nrm = math.sqrt(acc)
            if nrm == 0.0:
                nrm = 1.0
            for j in range(4):
                Dn[i, j] = D[i, j] / nrm
            bn[i] = b[i] / nrm
        lam = cp[C_DAMP]
        AAt = np.empty((4, 4))
        for i in range(4):
            for j in range(4):
                acc = 0.0
                for k in range(4):
                    acc += Dn[i, k] * Dn[j, k]
                AAt[i, j] = acc + (lam * lam if i == j else 0.0)
        yv = np.empty(4)
        ok2, _ = _solve_det(AAt, bn, yv)
        for i in range(4):
            acc = 0.0
            if ok2:
                for k in range(4):
                    acc += Dn[k, i] * yv[k]
            U[i] = acc

    dt = cp[C_DT]
    cmd = np.empty(4)
    for i in range(4):
        cmd[i] = omega[i] + U[i] * dt
    finite = math.isfinite(det)
    for i in range(4):
        finite = finite and math.isfinite(cmd[i]) and math.isfinite(v[i])
    if not finite:
        status |= NONFINITE
        om_ok = True
        for i in range(4):
            om_ok = om_ok and math.isfinite(omega[i])
        for i in range(4):
            cmd[i] = omega[i] if om_ok else SPIN[i] * cp[C_WMIN]
        if not math.isfinite(det):
            det = 0.0
        if not math.isfinite(det_n):
            det_n = 0.0
    for i in range(4):
        mag = SPIN[i] * cmd[i]
        if mag < cp[C_WMIN] or mag > cp[C_WMAX]:
            status |= SATURATED
            cmd[i] = SPIN[i] * min(max(mag, cp[C_WMIN]), cp[C_WMAX])
    acc_ok = True
    for i in range(4):
        out_accel[i] = (cmd[i] - omega[i]) / dt
        acc_ok = acc_ok and math.isfinite(out_accel[i])
    if not acc_ok:
        for i in range(4):
            out_accel[i] = 0.0
    for i in range(4):
        out_cmd[i] = cmd[i]
    a0, a1, a2 = refs[0, 0], refs[1, 0], refs[2, 0]
    if not (math.isfinite(a0) and math.isfinite(a1) and math.isfinite(a2) and math.isfinite(ax)
            and math.isfinite(ay) and math.isfinite(fx) and math.isfinite(fy)):  # fmt: skip
        status |= NONFINITE
        a0 = a0 if math.isfinite(a0) else 0.0
        a1 = a1 if math.isfinite(a1) else 0.0
        a2 = a2 if math.isfinite(a2) else 0.0
    info[0], info[1], info[2] = det, det_n, float(status)
    info[3], info[4], info[5] = a0, a1, a2
    info[6] = refs[3, 0]
    info[7], info[8], info[9], info[10] = fx, fy, ax, ay


@jit
def _gait(t, period, knots, coef, cubic, alpha, rate):
    ph = (t / period) % 1.0
    if ph < knots[0]:
        ph += 1.0
    nseg = coef.shape[0]
    i = np.searchsorted(knots, ph, side="right") - 1
    if i > nseg - 1:
        i = nseg - 1
    d = ph - knots[i]
    per = 1.0 / period
    for j in range(4):
        if cubic:
            c0, c1, c2, c3 = coef[i, j, 0], coef[i, j, 1], coef[i, j, 2], coef[i, j, 3]
            alpha[j] = c0 + d * (c1 + d * (c2 + d * c3))
            rate[j] = (c1 + d * (2.0 * c2 + d * 3.0 * c3)) * per
        else:
            a0, sl = coef[i, j, 0], coef[i, j, 1]
            alpha[j] = a0 + sl * d
            rate[j] = sl * per


@jit
def _reference(kind, rp, t, ref):
    for a in range(4):
        for k in range(4):
            ref[a, k] = 0.0
    if kind == REF_LINE:
        vx, vy, x0, y0, z = rp[0], rp[1], rp[2], rp[3], rp[4]
        ref[0, 0], ref[0, 1] = x0 + vx * t, vx
        ref[1, 0], ref[1, 1] = y0 + vy * t, vy
        ref[2, 0] = z
    elif kind == REF_CIRCLE:
        r, w, z = rp[0], rp[1], rp[2]
        c, s = math.cos(w * t), math.sin(w * t)
        ref[0, 0], ref[0, 1], ref[0, 2], ref[0, 3] = (
            r * c,
            -r * w * s,
            -r * w * w * c,
            r * w * w * w * s,
        )
        ref[1, 0], ref[1, 1], ref[1, 2], ref[1, 3] = (
            r * s,
            r * w * c,
            -r * w * w * s,
            -r * w * w * w * c,
        )
        ref[2, 0] = z
    else:
        ref[0, 0], ref[1, 0], ref[2, 0], ref[3, 0] = rp[0], rp[1], rp[2], rp[3]


@jit
def run(x, n, dt_ns, p, cp, c2, c1, c0, period, knots, coef, cubic, ref_kind, rp, rk4, limit, out):
    """Fly ``n`` steps from state ``x``; fills the history arrays in ``out``; returns rows."""
    t_a, pos, quat, vbody, rates, rotors, tilt, ref_xy, cmd_a, att, detn, bits = out
    dt = dt_ns / 1e9
    ws = (np.empty((3, 4)), np.empty((3, 4)), np.empty(9), np.empty(4), np.empty(4), np.empty(4),
          np.empty(3), np.empty(3))  # fmt: skip
    alpha, rate = np.empty(4), np.empty(4)
    ref = np.empty((4, 4))
    cmd, accel, info = np.empty(4), np.empty(4), np.empty(11)
    R = np.empty(9)
    for k in range(n):
        stamp = k * dt_ns
        tk = stamp / 1e9
        _gait(tk, period, knots, coef, cubic, alpha, rate)
        _reference(ref_kind, rp, tk, ref)
        _control(x, alpha, rate, ref, p, cp, c2, c1, c0, cmd, accel, info)
        _quat_to_rot(x[6], x[7], x[8], x[9], R)
        t_a[k] = tk
        for j in range(3):
            pos[k, j] = x[j]
            rates[k, j] = x[10 + j]
        vbody[k, 0] = R[0] * x[3] + R[3] * x[4] + R[6] * x[5]
        vbody[k, 1] = R[1] * x[3] + R[4] * x[4] + R[7] * x[5]
        vbody[k, 2] = R[2] * x[3] + R[5] * x[4] + R[8] * x[5]
        for j in range(4):
            quat[k, j] = x[6 + j]
            rotors[k, j] = x[13 + j]
            tilt[k, j] = alpha[j]
            cmd_a[k, j] = cmd[j]
        ref_xy[k, 0], ref_xy[k, 1] = ref[0, 0], ref[1, 0]
        att[k, 0], att[k, 1], att[k, 2] = info[3], info[4], info[5]
        detn[k] = info[1]
        bits[k] = int(info[2])
        x = _plant_step(x, cmd, alpha, rate, p, dt, rk4, ws)
        ok = True
        big = 0.0
        for j in range(21):
            ok = ok and math.isfinite(x[j])
        for j in range(3):
            big = max(big, abs(x[j]))
        if not (ok and big < limit):
            return k + 1, True
    return n, False
