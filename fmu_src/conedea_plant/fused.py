r"""The DEA dynamics (Eq. 10) and the on-axis radiator (Eqs. 11-14) stepped together by one compiled call.

:class:`FusedSpeaker` does per communication interval ``[t_k, t_k + dt]`` exactly what the separate
chain does with the radiator stepped before the DEA (``conedea.speaker``'s Gauss-Seidel order):

1. the radiator takes the sample of the element motion at ``t_k`` (the plant outputs of the state at
   ``t_k``), time-stamps it ``t_k`` and evaluates the pressure at ``t_k + dt``
   (:func:`conedea_plant.streaming.push_and_evaluate`);
2. the DEA integrator advances the state to ``t_k + dt`` at the inputs ``V``, ``F`` held over the
   interval (:func:`conedea_plant.integrator.advance`);
3. the plant outputs of the new state are computed (:func:`conedea_plant.integrator.plant_outputs`),
   with the charge ``Q = C V`` and the mean current ``(Q_{k+1} - Q_k) / dt``.

The same kernels on the same doubles: the results equal the separate chain's bit for bit (tested to
round-off). If either part fails nothing is committed: the state stays as it was before the call.

Why one packed state: numba's dispatcher unboxes every argument of a compiled call (tens of
nanoseconds each); ``advance`` takes 37 of them (about 1.8 us a call measured, more than the
radiator's arithmetic). Here the whole fixed-size state (integrator state, Newton factor, mass factor, model
constants, tableau, outputs, radiator scratch) lives in one float array and one integer array, the
radiator's growing history in two more; :func:`speaker_step` slices them into views
(:func:`_views`) and calls the kernels directly, without dispatch.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as lay
from .integrator import OK, DeaIntegrator, advance, charge_outputs, plant_outputs
from .streaming import NOT_AFTER_LAST, OK as RAD_OK, make_room, push_and_evaluate, source_samples

#: length of the scalar segment (18 used: the indices below)
N_SCALARS = 20
_R_O, _R_I, _LAM_P, _C10, _C20, _C30, _K_E, _L_E, _ETA, _B_ZN = range(10)
_RTOL, _H_MAX, _ERR_EXP, _H_NEXT, _H_R, _RHO0, _C0, _R_DISC = range(10, 18)


@njit(cache=True)
def float_sizes(n, s, ns):
    """Lengths of the float segments (see :func:`_views`)."""
    N = 2 * n - 1
    ny = lay.y_offset(lay.I, n) + 1
    return (N, N, N, 5, 10 * N, 7 * N, 2, 7 * N, 10 * N, s * s, s, s, n, n, n, n, ny, ns, ns,
            N_SCALARS, N, N, N, 5)


#: the integer array's header: n, stages, sources, disc flag, then the offsets of the float segments
#: (25) and of the integer segments (7)
_HEADER = 4 + 25 + 7


@njit(cache=True)
def int_sizes(n, ns):
    N = 2 * n - 1
    return (_HEADER, N, N, 4 * n, ns, ns)


def _header(n, s, ns, disc):
    fo = np.concatenate([[0], np.cumsum(float_sizes(n, s, ns))])
    io = np.concatenate([[0], np.cumsum(int_sizes(n, ns))])
    return np.concatenate([[n, s, ns, 1 if disc else 0], fo, io]).astype(np.int64)


@njit(cache=True)
def _views(fb, ib):
    n, s = ib[0], ib[1]
    N = 2 * n - 1
    o = ib[4:29]  # offsets written once by _header: no allocation per step
    q, v, a, stats = fb[o[0]:o[1]], fb[o[1]:o[2]], fb[o[2]:o[3]], fb[o[3]:o[4]]
    W = fb[o[4]:o[5]].reshape((N, 10))
    dfdq = fb[o[5]:o[6]].reshape((7, N))
    jac_info = fb[o[6]:o[7]]
    mass_ab = fb[o[7]:o[8]].reshape((7, N))
    mass_W = fb[o[8]:o[9]].reshape((N, 10))
    A = fb[o[9]:o[10]].reshape((s, s))
    b, bhat = fb[o[10]:o[11]], fb[o[11]:o[12]]
    H, Sig, Omega, cap = fb[o[12]:o[13]], fb[o[13]:o[14]], fb[o[14]:o[15]], fb[o[15]:o[16]]
    y, dist, weight, sc = fb[o[16]:o[17]], fb[o[17]:o[18]], fb[o[18]:o[19]], fb[o[19]:o[20]]
    q2, v2, a2, stats2 = fb[o[20]:o[21]], fb[o[21]:o[22]], fb[o[22]:o[23]], fb[o[23]:o[24]]
    p = ib[29:36]
    piv, mass_piv = ib[p[1]:p[2]], ib[p[2]:p[3]]
    dof = ib[p[3]:p[4]].reshape((n, 4))
    cursor, cursor2 = ib[p[4]:p[5]], ib[p[5]:p[6]]
    return (q, v, a, stats, W, dfdq, jac_info, mass_ab, mass_W, A, b, bhat, H, Sig, Omega, cap, y,
            dist, weight, sc, q2, v2, a2, stats2, piv, mass_piv, dof, cursor, cursor2)


@njit(cache=True)
def speaker_step(fb, ib, arrival, value, count, t, dt, V, F):
    """One communication interval (see the module docstring); returns ``(part, code, info, p)``:
    ``part`` 0 = done, 1 = the radiator failed with ``code``, 2 = the DEA failed with ``code``
    (``info``: the element that folded); ``p`` the pressure at ``t + dt`` [Pa]."""
    (q, v, a, stats, W, dfdq, jac_info, mass_ab, mass_W, A, b, bhat, H, Sig, Omega, cap, y, dist,
     weight, sc, q2, v2, a2, stats2, piv, mass_piv, dof, cursor, cursor2) = _views(fb, ib)
    n = ib[0]
    disc = ib[3] != 0
    o_area, o_rmid = lay.y_offset(lay.S, n), lay.y_offset(lay.R_MID, n)
    o_zmid, o_edges = lay.y_offset(lay.Z_MID, n), lay.y_offset(lay.R, n)
    z_disc, v_disc = y[lay.y_offset(lay.Z, n) + n], y[lay.y_offset(lay.VZ, n) + n]
    # 1. the radiator: the sample of the state at t, heard at t + dt
    source_samples(y[0:o_area], y[o_area:o_rmid], y[o_rmid:o_zmid], y[o_zmid:o_edges], z_disc, v_disc,
                   sc[_H_R], sc[_RHO0], sc[_C0], disc, sc[_R_DISC], dist, weight)
    for i in range(cursor.shape[0]):
        cursor2[i] = cursor[i]
    status, p = push_and_evaluate(arrival, value, count, cursor, t, dist, weight, sc[_C0], t + dt)
    if status != RAD_OK:
        for i in range(cursor.shape[0]):
            cursor[i] = cursor2[i]
        return 1, status, 0, 0.0
    # 2. the DEA, on copies of the state (the Newton factor may change even in a failed call; a
    #    stale one is only slower, as in DeaIntegrator.step)
    for i in range(q.shape[0]):
        q2[i] = q[i]
        v2[i] = v[i]
        a2[i] = a[i]
    for i in range(5):
        stats2[i] = stats[i]
    status, h_next, info = advance(q2, v2, a2, dt, V, F, sc[_H_NEXT], sc[_RTOL], sc[_H_MAX], A, b,
                                   bhat, sc[_ERR_EXP], n, sc[_R_O], sc[_R_I], H, Sig, Omega, cap,
                                   sc[_LAM_P], sc[_C10], sc[_C20], sc[_C30], sc[_K_E], sc[_L_E],
                                   sc[_ETA], sc[_B_ZN], dof, mass_ab, mass_W, mass_piv, stats2, W,
                                   piv, dfdq, jac_info)
    if status != OK:
        for i in range(cursor.shape[0]):
            cursor[i] = cursor2[i]
        return 2, status, info, 0.0
    for i in range(q.shape[0]):
        q[i] = q2[i]
        v[i] = v2[i]
        a[i] = a2[i]
    for i in range(5):
        stats[i] = stats2[i]
    sc[_H_NEXT] = h_next
    # 3. the outputs of the new state, the charge and the mean current
    plant_outputs(q, v, a, n, sc[_R_O], sc[_R_I], H, Sig, Omega, cap, sc[_LAM_P], y)
    charge_outputs(y, n, V, dt)
    return 0, 0, 0, p


class FusedSpeaker:
    """The DEA of ``integrator`` (its current state) and a radiator (``h_r`` [m], ``rho0``
    [kg/m^3], ``c0`` [m/s], the disc's radiation ``disc`` with its radius ``disc_radius`` [m]) as
    one block; ``V`` [V] is the voltage at the start (for the charge ``Q``).

    ``outputs`` is a view of the outputs at the current state: the layout of
    :func:`conedea_plant.integrator.plant_outputs` followed by ``Q`` [C] and the mean current ``i``
    [A] of the last interval; ``p`` the pressure [Pa] at the end of the last interval.
    """

    def __init__(self, integrator: DeaIntegrator, h_r: float, rho0: float, c0: float,
                 disc: bool = False, disc_radius: float = 0.0, V: float = 0.0, capacity: int = 256):
        model = integrator.model
        n = model.n
        A, b, bhat = integrator._A, integrator._b, integrator._bhat
        s = A.shape[0]
        ns = 2 * n + (4 if disc else 0)
        self.n, self.n_sources = n, ns
        self.fb = np.zeros(sum(float_sizes(n, s, ns)))
        self.ib = np.zeros(sum(int_sizes(n, ns)), dtype=np.int64)
        self.ib[:_HEADER] = _header(n, s, ns, disc)
        views = _views(self.fb, self.ib)
        (q, v, a, stats, W, dfdq, jac_info, mass_ab, mass_W, A_, b_, bhat_, H, Sig, Omega, cap, y,
         dist, weight, sc, q2, v2, a2, stats2, piv, mass_piv, dof, cursor, cursor2) = views
        st = integrator.state
        q[:], v[:], a[:], stats[:] = st.q, st.v, st.a, st.stats
        W[:], dfdq[:], jac_info[:], piv[:] = st.W, st.dfdq, st.jac_info, st.piv
        mass_ab[:], mass_W[:], mass_piv[:] = integrator._mass_ab, integrator._mass_W, integrator._mass_piv
        A_[:], b_[:], bhat_[:] = A, b, bhat
        H[:], Sig[:], Omega[:], cap[:], dof[:] = model.H, model.Sig, model.Omega, model.cap, model.dof
        p_ = model.params
        sc[:18] = (p_.r_o, p_.r_i, p_.lambda_p, p_.C10, p_.C20, p_.C30, p_.k_e, p_.l_e, p_.eta, p_.B_zn,
                   integrator.rtol, integrator.h_max, integrator._err_exp, st.h, h_r, rho0, c0,
                   disc_radius)
        cursor[:] = -1
        self._cursor = cursor
        self.outputs = y
        self.h_r, self.c0 = float(h_r), float(c0)
        self.arrival = np.zeros((capacity, ns))
        self.value = np.zeros((capacity, ns))
        self.count = 0
        self.last_time = -np.inf
        self.p = 0.0
        plant_outputs(q, v, a, n, p_.r_o, p_.r_i, H, Sig, Omega, cap, p_.lambda_p, y)
        charge_outputs(y, n, V, 0.0)

    def step(self, t: float, dt: float, V: float, F: float = 0.0) -> tuple[str | None, int, int]:
        """Advance ``[t, t + dt]`` [s] at ``V`` [V], ``F`` [N]. Returns ``(None, 0, 0)`` on success
        (the pressure at ``t + dt`` is then in ``p``), else ``(part, code, info)`` with ``part``
        ``"radiator"`` (a code of :mod:`conedea_plant.streaming`) or ``"dea"`` (a code of
        :mod:`conedea_plant.integrator`, ``info`` the element that folded); nothing is committed then."""
        if self.count > 0 and not t > self.last_time:
            return "radiator", NOT_AFTER_LAST, 0
        if self.count >= self.arrival.shape[0]:
            self.arrival, self.value, self.count = make_room(self.arrival, self.value, self.count,
                                                             self._cursor)
        part, code, info, p = speaker_step(self.fb, self.ib, self.arrival, self.value, self.count,
                                           t, dt, V, F)
        if part:
            return ("radiator" if part == 1 else "dea"), code, info
        self.count += 1
        self.last_time = t
        self.p = p
        return None, 0, 0

    @property
    def state_vector(self) -> np.ndarray:
        """``(q, v)`` at the current state (a copy)."""
        views = _views(self.fb, self.ib)
        return np.concatenate([views[0], views[1]])

    def snapshot(self) -> tuple:
        """Everything needed to continue exactly from here (copies)."""
        return (self.fb.copy(), self.ib.copy(), self.arrival[: self.count].copy(),
                self.value[: self.count].copy(), self.count, self.arrival.shape[0], self.last_time,
                self.p)

    def restore(self, snap: tuple) -> None:
        """Go back to a :meth:`snapshot` (in place: ``outputs`` stays a valid view)."""
        fb, ib, arrival, value, count, capacity, self.last_time, self.p = snap
        self.fb[:] = fb
        self.ib[:] = ib
        self.arrival = np.zeros((capacity, self.n_sources))
        self.value = np.zeros((capacity, self.n_sources))
        self.arrival[:count] = arrival
        self.value[:count] = value
        self.count = count
