r"""The DEA dynamics (Eq. 10) and the radiator (Eqs. 11-14, on the axis or at an angle) stepped together by one
compiled call.

:class:`FusedSpeaker` does per communication interval ``[t_k, t_k + dt]`` exactly what the separate
chain does with the radiator stepped before the DEA (``conedea.speaker``'s Gauss-Seidel order):

1. the radiator takes the sample of the element motion at ``t_k`` (the plant outputs of the state at
   ``t_k``), time-stamps it ``t_k`` and evaluates the pressure at ``t_k + dt``
   (:func:`conedea_plant.streaming.push_and_evaluate`);
2. the DEA integrator's committed step advances the state to ``t_k + dt`` at the inputs ``V``,
   ``F`` held over the interval, with its roll-back and its tension check
   (:func:`conedea_plant.integrator.step`, the one :class:`~conedea_plant.integrator.DeaIntegrator` uses);
3. the outputs of the new state (with the mean acceleration over the interval), the charge ``Q = C V``
   and the mean current ``(Q_{k+1} - Q_k) / dt``
   (:func:`conedea_plant.integrator.update_outputs`).

The same kernels on the same doubles: the results equal the separate chain's bit for bit (tested to
round-off). If either part fails nothing is committed: the state stays as it was before the call.

Why packed states: numba's dispatcher unboxes every argument of a compiled call (tens of
nanoseconds each). The DEA's whole state is the integrator's packed pair ``fb``, ``ib``
(:data:`conedea_plant.layout.STATE`), the radiator's fixed-size part another pair (:data:`RADIATOR`),
its growing history two more arrays; :func:`speaker_step` calls the kernels on views of them,
without dispatch. (It compiles the integrator's step into itself, and numba keys its on-disk cache on
this file alone: after a change to :mod:`conedea_plant.integrator` alone, clear the cache.)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as lay
from .integrator import OK, DeaIntegrator, state_segment, state_views, status_text, step, update_outputs
from .rc_line import step_rc, update_outputs_rc
from .streaming import NOT_AFTER_LAST, OK as RAD_OK, drop_heard, make_room, push_and_evaluate, sample_sources, source_count

#: the radiator's fixed-size state: float segments (size as a function of the number of sources ns)
RADIATOR = (lay.Segment("dist", lambda ns: ns, "m", "distance of every source of the last sample"),
            lay.Segment("weight", lambda ns: ns, "Pa", "its contribution"),
            lay.Segment("scalars", lambda ns: 6, "-", "h_r [m], rho0 [kg/m3], c0 [m/s], disc radius [m], "
                        "sin and cos of the receptor angle"))
#: and integer segments: the cursors of every source, and their copy before the step (roll-back)
RADIATOR_INT = (lay.Segment("flags", lambda ns: 3, "1", "1: the disc radiates; 1: off the axis; azimuth sources n_phi"),
                lay.Segment("cursor", lambda ns: ns, "1", "last sample of each source heard"),
                lay.Segment("cursor_saved", lambda ns: ns, "1", "the cursors before the step"))
_H_R, _RHO0, _C0, _R_DISC, _SIN, _COS = range(6)
_DISC, _OFF_AXIS, _N_PHI = range(3)
_NSC, _NFLAGS = 6, 3
#: the block's bookkeeping, in arrays that its compiled step updates (FusedSpeaker.scalars, .counters):
#: the time of the last sample [s] and the pressure at the end of the last interval [Pa]; the
#: samples in the history and 1 with the RC line
LAST_TIME, PRESSURE = range(2)
COUNT, WITH_RC = range(2)
#: what :func:`advance` returns first: done, a part failed (as speaker_step's part), the history is full
DONE, RADIATOR_FAILED, DEA_FAILED, HISTORY_FULL = range(4)


def _packed(segments, ns, dtype):
    """A zero array of the segments' total size for ``ns`` sources."""
    return np.zeros(sum(seg.size(ns) for seg in segments), dtype=dtype)


@njit(inline="always")
def _radiate(fb, ib, rfb, rib, arrival, value, count, t, dt):
    """Step 1 (the module docstring): the sample of the state at ``t``, heard at ``t + dt``; returns
    ``(status, p)``, the cursors saved for :func:`_restore_cursors` (and restored on failure)."""
    # views without reference counts (:func:`conedea_plant.layout.borrowed`), as the DEA state's
    rfb, rib, arrival, value = lay.borrowed(rfb), lay.borrowed(rib), lay.borrowed(arrival), lay.borrowed(value)
    ns = (rfb.shape[0] - _NSC) // 2
    dist, weight, sc = rfb[0:ns], rfb[ns:2 * ns], rfb[2 * ns:2 * ns + _NSC]
    cursor, saved = rib[_NFLAGS:_NFLAGS + ns], rib[_NFLAGS + ns:_NFLAGS + 2 * ns]
    # the segments needed here alone (the state's other views are made by the integrator's step)
    y = state_segment(fb, ib, lay.SY)
    n = ib[0]
    o_area, o_rmid = lay.y_offset(lay.S, n), lay.y_offset(lay.R_MID, n)
    o_zmid, o_edges = lay.y_offset(lay.Z_MID, n), lay.y_offset(lay.R, n)
    z_disc, v_disc = y[lay.y_offset(lay.Z, n) + n], y[lay.y_offset(lay.VZ, n) + n]
    sample_sources(y[0:o_area], y[o_area:o_rmid], y[o_rmid:o_zmid], y[o_zmid:o_edges], z_disc, v_disc,
                   sc[_H_R], sc[_RHO0], sc[_C0], rib[_DISC] != 0, sc[_R_DISC], rib[_OFF_AXIS] != 0, sc[_SIN],
                   sc[_COS], rib[_N_PHI], dist, weight)
    for i in range(ns):
        saved[i] = cursor[i]
    status, p = push_and_evaluate(arrival, value, count, cursor, t, dist, weight, sc[_C0], t + dt)
    if status != RAD_OK:
        _restore_cursors(rfb, rib)
    return status, p


@njit(inline="always")
def _restore_cursors(rfb, rib):
    ns = (rfb.shape[0] - _NSC) // 2
    for i in range(ns):
        rib[_NFLAGS + i] = rib[_NFLAGS + ns + i]


@njit(cache=True)
def speaker_step(fb, ib, rfb, rib, arrival, value, count, t, dt, V, F):
    """One communication interval (see the module docstring); returns ``(part, code, info, p)``:
    ``part`` 0 = done, 1 = the radiator failed with ``code``, 2 = the DEA failed with ``code``
    (``info``: the element that folded or lost tension); ``p`` the pressure at ``t + dt`` [Pa]."""
    status, p = _radiate(fb, ib, rfb, rib, arrival, value, count, t, dt)
    if status != RAD_OK:
        return 1, status, 0, 0.0
    # 2. the DEA: the integrator's committed step (nothing changes if it fails)
    status, info = step(fb, ib, dt, V, F)
    if status != OK:
        _restore_cursors(rfb, rib)
        return 2, status, info, 0.0
    # 3. the outputs of the new state, the charge and the mean current
    update_outputs(fb, ib, V, dt)
    return 0, 0, 0, p


@njit(cache=True)
def speaker_step_rc(fb, ib, rfb, rib, arrival, value, count, t, dt, V, F):
    """:func:`speaker_step` with the electrodes' RC line (R_sq > 0, :mod:`conedea_plant.rc_line`):
    its step (``V`` the amplifier's open-circuit voltage) and its charge. A kernel of its own: the
    paper's block does not compile the line."""
    status, p = _radiate(fb, ib, rfb, rib, arrival, value, count, t, dt)
    if status != RAD_OK:
        return 1, status, 0, 0.0
    status, info = step_rc(fb, ib, dt, V, F)
    if status != OK:
        _restore_cursors(rfb, rib)
        return 2, status, info, 0.0
    update_outputs_rc(fb, ib, dt)
    return 0, 0, 0, p


@njit(cache=True)
def advance(fb, ib, rfb, rib, arrival, value, scalars, counters, t, dt, V, F):
    """:meth:`FusedSpeaker.step`'s compiled body: one interval (:func:`speaker_step`, or
    :func:`speaker_step_rc` with the RC line) and the bookkeeping of the history (``counters``:
    :data:`COUNT`, :data:`WITH_RC`; ``scalars``: :data:`LAST_TIME`, :data:`PRESSURE`; a full history
    drops the samples no longer needed, :func:`conedea_plant.streaming.drop_heard`). Returns
    ``(status, code, info)``: :data:`DONE`; :data:`RADIATOR_FAILED` or :data:`DEA_FAILED` with the
    part's ``code`` and ``info`` (nothing committed); :data:`HISTORY_FULL` (nothing done: the history
    must grow, :meth:`FusedSpeaker.make_room`, then call again)."""
    count = counters[COUNT]
    if count > 0 and not t > scalars[LAST_TIME]:
        return RADIATOR_FAILED, NOT_AFTER_LAST, 0
    if count >= arrival.shape[0]:
        count = drop_heard(arrival, value, count, rib[_NFLAGS:_NFLAGS + arrival.shape[1]])
        if count < 0:
            return HISTORY_FULL, 0, 0
        counters[COUNT] = count
    if counters[WITH_RC] != 0:
        part, code, info, p = speaker_step_rc(fb, ib, rfb, rib, arrival, value, count, t, dt, V, F)
    else:
        part, code, info, p = speaker_step(fb, ib, rfb, rib, arrival, value, count, t, dt, V, F)
    if part != 0:
        return part, code, info
    counters[COUNT] = count + 1
    scalars[LAST_TIME] = t
    scalars[PRESSURE] = p
    return DONE, 0, 0


class FusedSpeaker:
    """The DEA of ``integrator`` (a copy of its current state) and a radiator (``h_r`` [m], ``rho0``
    [kg/m^3], ``c0`` [m/s], the disc's radiation ``disc`` with its radius ``disc_radius`` [m], the
    receptor angle ``theta`` [rad] with ``n_phi`` azimuth sources off the axis, as the streaming
    radiator's) as one block; ``V`` [V] is the voltage at the start (for the charge ``Q``).

    ``outputs`` is a view of the outputs at the current state (:data:`conedea_plant.layout.OUTPUTS`,
    ``Q`` [C] and the mean current ``i`` [A] of the last interval included); ``p`` the pressure [Pa]
    at the end of the last interval. Everything a step changes lives in arrays (``fb``, ``ib``,
    ``rfb``, ``rib``, the history ``arrival``, ``value``, and ``scalars``, ``counters``), so that a
    compiled step (:mod:`conedea_plant.fused_native`) can take it through :func:`advance`, the body
    :meth:`step` calls too; only :meth:`make_room` and :meth:`restore` put the history in new arrays
    (``generation`` counts that).
    """

    def __init__(self, integrator: DeaIntegrator, h_r: float, rho0: float, c0: float,
                 disc: bool = False, disc_radius: float = 0.0, V: float = 0.0, capacity: int = 256,
                 theta: float = 0.0, n_phi: int = 12):
        n = integrator.model.n
        theta = float(theta)
        if not (np.isfinite(theta) and 0.0 <= theta <= 0.5 * np.pi):
            raise ValueError(f"receptor angle theta = {theta} rad violates 0 <= theta <= pi/2")
        off_axis = theta != 0.0
        n_phi = int(n_phi) if off_axis else 1
        if off_axis and disc and not (np.isfinite(disc_radius) and disc_radius > 0.0):
            raise ValueError(f"disc radius = {disc_radius} m must be > 0 for the disc's radiation off the axis")
        ns = source_count(n, disc, off_axis, n_phi)
        self.n, self.n_sources = n, ns
        self.fb, self.ib = integrator.fb.copy(), integrator.ib.copy()
        self.rfb = _packed(RADIATOR, ns, float)
        self.rib = _packed(RADIATOR_INT, ns, np.int64)
        self.rfb[2 * ns:] = (h_r, rho0, c0, disc_radius, np.sin(theta), np.cos(theta))
        self.rib[:_NFLAGS] = (1 if disc else 0, 1 if off_axis else 0, n_phi)
        self._cursor = self.rib[_NFLAGS:_NFLAGS + ns]
        self._cursor[:] = -1
        views = state_views.py_func(self.fb, self.ib)  # plain NumPy (compiled, it costs seconds a process)
        self.outputs = views.y
        self._stress = views.stress
        self._q, self._v = views.q, views.v
        #: the element voltages [V] (a view; the RC line's, R_sq > 0, else unused)
        self.element_voltages = views.V_el
        self.h_r, self.c0 = float(h_r), float(c0)
        self.arrival = np.zeros((capacity, ns))
        self.value = np.zeros((capacity, ns))
        self.generation = 0
        self.scalars = np.array([-np.inf, 0.0])  # LAST_TIME, PRESSURE
        self.counters = np.array([0, 1 if integrator.rc else 0], dtype=np.int64)  # COUNT, WITH_RC
        if integrator.rc:
            update_outputs_rc(self.fb, self.ib, 0.0)
        else:
            update_outputs(self.fb, self.ib, float(V), 0.0)

    count = property(lambda self: int(self.counters[COUNT]), lambda self, c: self.counters.__setitem__(COUNT, c),
                     doc="the samples in the history")
    last_time = property(lambda self: float(self.scalars[LAST_TIME]), doc="the time of the last sample [s]")
    p = property(lambda self: float(self.scalars[PRESSURE]), doc="the pressure at the end of the last interval [Pa]")

    def make_room(self) -> None:
        """Room for one more sample in a full history (:func:`conedea_plant.streaming.make_room`)."""
        arrival = self.arrival
        self.arrival, self.value, self.count = make_room(self.arrival, self.value, self.count, self._cursor)
        self.generation += self.arrival is not arrival

    def step(self, t: float, dt: float, V: float, F: float = 0.0) -> tuple[str | None, int, int]:
        """Advance ``[t, t + dt]`` [s] at ``V`` [V], ``F`` [N]. Returns ``(None, 0, 0)`` on success
        (the pressure at ``t + dt`` is then in ``p``), else ``(part, code, info)`` with ``part``
        ``"radiator"`` (a code of :mod:`conedea_plant.streaming`) or ``"dea"`` (a code of
        :mod:`conedea_plant.integrator`, ``info`` the element; :meth:`dea_failure` says it in words);
        nothing is committed then."""
        args = (self.fb, self.ib, self.rfb, self.rib)
        status, code, info = advance(*args, self.arrival, self.value, self.scalars, self.counters, t, dt, V, F)
        if status == HISTORY_FULL:
            self.make_room()
            status, code, info = advance(*args, self.arrival, self.value, self.scalars, self.counters, t, dt, V, F)
        if status == DONE:
            return None, 0, 0
        return ("radiator" if status == RADIATOR_FAILED else "dea"), code, info

    def dea_failure(self, code: int, info: int) -> str:
        """The DEA's failure ``code`` of the last :meth:`step` in words (the integrator's text)."""
        return status_text(code, info, self._stress)

    @property
    def positions(self) -> np.ndarray:
        """``q`` at the current state (a view into the block's state: copy it to keep it)."""
        return self._q

    @property
    def state_vector(self) -> np.ndarray:
        """``(q, v)`` at the current state (a copy)."""
        return np.concatenate([self._q, self._v])

    def snapshot(self) -> tuple:
        """Everything needed to continue exactly from here (copies)."""
        return (self.fb.copy(), self.ib.copy(), self.rfb.copy(), self.rib.copy(),
                self.arrival[: self.count].copy(), self.value[: self.count].copy(), self.count,
                self.arrival.shape[0], self.scalars.copy(), self.counters.copy())

    def restore(self, snap: tuple) -> None:
        """Go back to a :meth:`snapshot` (in place: ``outputs`` stays a valid view; the history in
        new arrays)."""
        fb, ib, rfb, rib, arrival, value, count, capacity, scalars, counters = snap
        self.fb[:], self.ib[:], self.rfb[:], self.rib[:] = fb, ib, rfb, rib
        self.scalars[:], self.counters[:] = scalars, counters
        self.arrival = np.zeros((capacity, self.n_sources))
        self.value = np.zeros((capacity, self.n_sources))
        self.arrival[:count] = arrival
        self.value[:count] = value
        self.generation += 1
