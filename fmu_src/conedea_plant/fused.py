r"""The DEA dynamics (Eq. 10) and the radiator (Eqs. 11-14, on the axis or at an angle) stepped together by one
compiled call.

:class:`FusedSpeaker` does per communication interval ``[t_k, t_k + dt]`` exactly what the separate
chain does with the radiator stepped before the DEA (``conedea.speaker``'s Gauss-Seidel order):

1. the radiator takes the sample of the element motion at ``t_k`` (the plant outputs of the state at
   ``t_k``), time-stamps it ``t_k`` and evaluates the pressure at ``t_k + dt``
   (:func:`conedea_plant.streaming.push_packed`, the radiator FMU's push on the same packed state);
2. the DEA integrator's committed step advances the state to ``t_k + dt`` at the inputs ``V``,
   ``F`` held over the interval, with its roll-back and its tension check
   (:func:`conedea_plant.integrator.step`, the one :class:`~conedea_plant.integrator.DeaIntegrator` uses);
3. the outputs of the new state (with the mean acceleration over the interval), the charge ``Q = C V``
   and the mean current ``(Q_{k+1} - Q_k) / dt``
   (:func:`conedea_plant.integrator.update_outputs`).

The same kernels on the same doubles: the results equal the separate chain's bit for bit (tested to
round-off). If either part fails nothing is committed: the state stays as it was before the call
(a DEA that fails after the radiator's push takes the push back, :func:`conedea_plant.streaming.unpush`).

Why packed states: numba's dispatcher unboxes every argument of a compiled call (tens of
nanoseconds each). The DEA's whole state is the integrator's packed pair ``fb``, ``ib``
(:data:`conedea_plant.layout.STATE`), the radiator's fixed-size part another pair (the one of
:class:`~conedea_plant.streaming.StreamingRadiator`),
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
from .streaming import _LAST, NEEDS_ROOM, OK as RAD_OK, StreamingRadiator, push_packed, unpush

#: the block's bookkeeping, in arrays that its compiled step updates (FusedSpeaker.scalars, .counters):
#: the pressure at the end of the last interval [Pa]; 1 with the RC line (the history's count and
#: the time of its last sample live in the radiator's packed state, :func:`conedea_plant.streaming.push_packed`)
PRESSURE, WITH_RC = 0, 0
#: what :func:`advance` returns first: done, a part failed (as speaker_step's part), the history is full
DONE, RADIATOR_FAILED, DEA_FAILED, HISTORY_FULL = range(4)


@njit(inline="always")
def _radiate(fb, ib, rfb, rib, arrival, value, t, dt):
    """Step 1 (the module docstring): the sample of the state at ``t``, heard at ``t + dt``, pushed
    into the radiator's packed state (:func:`conedea_plant.streaming.push_packed`, committed only if
    OK); returns ``(status, p, last)``, ``last`` the time of the sample before (for :func:`unpush`)."""
    # the segments needed here alone (the state's other views are made by the integrator's step)
    y = state_segment(fb, ib, lay.SY)
    n = ib[0]
    o_area, o_rmid = lay.y_offset(lay.S, n), lay.y_offset(lay.R_MID, n)
    o_zmid, o_edges = lay.y_offset(lay.Z_MID, n), lay.y_offset(lay.R, n)
    z_disc, v_disc = y[lay.y_offset(lay.Z, n) + n], y[lay.y_offset(lay.VZ, n) + n]
    last = rfb[_LAST]
    status, p = push_packed(rfb, rib, arrival, value, t, t + dt, y[0:o_area], y[o_area:o_rmid], y[o_rmid:o_zmid],
                            y[o_zmid:o_edges], z_disc, v_disc)
    return status, p, last


@njit(cache=True)
def speaker_step(fb, ib, rfb, rib, arrival, value, t, dt, V, F):
    """One communication interval (see the module docstring); returns ``(part, code, info, p)``:
    ``part`` 0 = done, 1 = the radiator failed with ``code`` (``NEEDS_ROOM``: the history must grow),
    2 = the DEA failed with ``code`` (``info``: the element that folded or lost tension; the push is
    undone); ``p`` the pressure at ``t + dt`` [Pa]."""
    status, p, last = _radiate(fb, ib, rfb, rib, arrival, value, t, dt)
    if status != RAD_OK:
        return 1, status, 0, 0.0
    # 2. the DEA: the integrator's committed step (nothing changes if it fails)
    status, info = step(fb, ib, dt, V, F)
    if status != OK:
        unpush(rfb, rib, last)
        return 2, status, info, 0.0
    # 3. the outputs of the new state, the charge and the mean current
    update_outputs(fb, ib, V, dt)
    return 0, 0, 0, p


@njit(cache=True)
def speaker_step_rc(fb, ib, rfb, rib, arrival, value, t, dt, V, F):
    """:func:`speaker_step` with the electrodes' RC line (R_sq > 0, :mod:`conedea_plant.rc_line`):
    its step (``V`` the amplifier's open-circuit voltage) and its charge. A kernel of its own: the
    paper's block does not compile the line."""
    status, p, last = _radiate(fb, ib, rfb, rib, arrival, value, t, dt)
    if status != RAD_OK:
        return 1, status, 0, 0.0
    status, info = step_rc(fb, ib, dt, V, F)
    if status != OK:
        unpush(rfb, rib, last)
        return 2, status, info, 0.0
    update_outputs_rc(fb, ib, dt)
    return 0, 0, 0, p


@njit(cache=True)
def advance(fb, ib, rfb, rib, arrival, value, scalars, counters, t, dt, V, F):
    """:meth:`FusedSpeaker.step`'s compiled body: one interval (:func:`speaker_step`, or
    :func:`speaker_step_rc` with the RC line; ``counters``: :data:`WITH_RC`) and its pressure
    (``scalars``: :data:`PRESSURE`). The history's bookkeeping is the radiator's push (a full history
    drops the samples no longer needed, :func:`conedea_plant.streaming.drop_heard`). Returns
    ``(status, code, info)``: :data:`DONE`; :data:`RADIATOR_FAILED` or :data:`DEA_FAILED` with the
    part's ``code`` and ``info`` (nothing committed); :data:`HISTORY_FULL` (nothing done: the history
    must grow, :meth:`FusedSpeaker.make_room`, then call again)."""
    if counters[WITH_RC] != 0:
        part, code, info, p = speaker_step_rc(fb, ib, rfb, rib, arrival, value, t, dt, V, F)
    else:
        part, code, info, p = speaker_step(fb, ib, rfb, rib, arrival, value, t, dt, V, F)
    if part == 1 and code == NEEDS_ROOM:
        return HISTORY_FULL, 0, 0
    if part != 0:
        return part, code, info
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
        # the radiator's packed state and history (its checks of theta and the disc radius included)
        self._radiator = rad = StreamingRadiator(integrator.model.n, h_r, rho0, c0, disc, disc_radius, capacity,
                                                 theta, n_phi)
        self.n, self.n_sources = rad.n, rad.n_sources
        self.fb, self.ib = integrator.fb.copy(), integrator.ib.copy()
        self.rfb, self.rib = rad.rfb, rad.rib
        views = state_views.py_func(self.fb, self.ib)  # plain NumPy (compiled, it costs seconds a process)
        self.outputs = views.y
        self._stress = views.stress
        self._q, self._v = views.q, views.v
        #: the element voltages [V] (a view; the RC line's, R_sq > 0, else unused)
        self.element_voltages = views.V_el
        self.h_r, self.c0 = rad.h_r, rad.c0
        self.generation = 0
        self.scalars = np.array([0.0])  # PRESSURE
        self.counters = np.array([1 if integrator.rc else 0], dtype=np.int64)  # WITH_RC
        if integrator.rc:
            update_outputs_rc(self.fb, self.ib, 0.0)
        else:
            update_outputs(self.fb, self.ib, float(V), 0.0)

    arrival = property(lambda self: self._radiator.arrival, doc="the history's arrival times [s] (capacity, n_sources)")
    value = property(lambda self: self._radiator.value, doc="the history's contributions [Pa] (capacity, n_sources)")
    count = property(lambda self: self._radiator.count, doc="the samples in the history")
    last_time = property(lambda self: self._radiator.last_time, doc="the time of the last sample [s]")
    p = property(lambda self: float(self.scalars[PRESSURE]), doc="the pressure at the end of the last interval [Pa]")

    def make_room(self) -> None:
        """Room for one more sample in a full history (:func:`conedea_plant.streaming.make_room`)."""
        arrival = self.arrival
        self._radiator._make_room()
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
        return (self.fb.copy(), self.ib.copy(), self.rfb.copy(), self.rib.copy(), self._radiator.snapshot(),
                self.scalars.copy(), self.counters.copy())

    def restore(self, snap: tuple) -> None:
        """Go back to a :meth:`snapshot` (in place: ``outputs`` stays a valid view; the history in
        new arrays)."""
        fb, ib, rfb, rib, radiator, scalars, counters = snap
        self.fb[:], self.ib[:], self.rfb[:], self.rib[:] = fb, ib, rfb, rib
        self.scalars[:], self.counters[:] = scalars, counters
        self._radiator.restore(radiator)
        self.generation += 1
