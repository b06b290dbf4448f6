r"""The on-axis pressure computed sample by sample from a history buffer (Eqs. 11-14, streaming).

The offline reference is :func:`conedea_plant.radiator.retarded_pressure`; this is the same sum for a
caller that delivers one sample at a time (a co-simulation radiator). Every sample ``j`` of a source
arrives at the receptor at ``t_j + d_j/c0`` with the contribution ``w_j``; the pressure at ``t`` is
the sum over sources of their contributions interpolated at ``t`` in arrival time (exact retarded
times for motion slower than sound). Sources, with the element mid-point ``(rm, zm)``, area ``S``,
normal acceleration ``a`` and the receptor at ``h_r`` on the axis (Eq. 14):

- element ``k``, direct:  ``d = sqrt(rm^2 + (h_r + zm)^2)``,  ``w = rho0 S a / (4 pi d)``
- element ``k``, image:   ``d = sqrt(rm^2 + (h_r - zm)^2)``,  ``w = rho0 S a / (4 pi d)``
- optionally the rigid disc (radius ``r_i`` at ``z_n``, normal velocity ``u = -zdot_n``), direct and
  image, each the exact piston pair ``(rho0 c0 / 2) [u(t - h/c0) - u(t - sqrt(h^2 + r_i^2)/c0)]``
  with ``h = h_r +- z_n`` (the time-domain form of :func:`conedea_plant.radiator.disc_kernel`).

Interpolation: 4-point Lagrange (cubic, error O(dt^4 w'''')) on the non-uniform arrival times,
centred on the interval that contains ``t``, one-sided at the ends of the history; linear with 2 or 3
samples. Before a source's first arrival it contributes 0 (at rest). A time later than the newest
arrival cannot be computed (the communication step exceeds the shortest delay): status
``BEYOND_HISTORY``. Samples no longer needed are dropped when the buffer is full; it grows if needed.

Off the axis (receptor angle ``theta``, :mod:`conedea_plant.directivity`): each element's ring is
``n_phi`` azimuth sources per side at ``d_k(phi)`` with weight ``rho0 S_k a_k / (n_phi 4 pi d)``
(:func:`conedea_plant.elements.ring_source_list`); the disc, if it radiates, per side its direct
wave (if the receptor's foot is on the disc) and ``n_phi`` edge-wave sources on its rim, weights
``(rho0 c0 / 2) g u`` (:func:`conedea_plant.elements.disc_edge_sources`, the exact piston integral
that the frequency-domain directivity uses; on the axis it is the piston pair above).
:func:`sample_sources` chooses the list; the streaming radiator and the fused block both call it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as lay
from .elements import disc_edge_sources, ring_source_list, source_list

OK, BEYOND_HISTORY, NOT_FINITE, NOT_AFTER_LAST = 0, 1, 2, 3


def source_count(n: int, disc: bool, off_axis: bool, n_phi: int) -> int:
    """The number of sources of one sample: ``n`` elements (and the disc) on or off the axis."""
    if not off_axis:
        return 2 * n + (4 if disc else 0)
    return 2 * n * n_phi + (2 * (n_phi + 1) if disc else 0)


@njit(cache=True)
def sample_sources(a, S, rm, zm, z_disc, v_disc, h_r, rho0, c0, disc, r_disc, off_axis, sin_theta, cos_theta,
                   n_phi, dist, weight):
    """Distances [m] and contributions [Pa] of one sample of every source (:func:`source_count` of
    them): on the axis the list of Eqs. 11-14 (:func:`conedea_plant.elements.source_list`), off it
    the elements' azimuth sources and the disc's edge-wave sources (module docstring)."""
    if not off_axis:
        source_list(a, S, rm, zm, z_disc, v_disc, h_r, rho0, c0, disc, r_disc, dist, weight)
        return
    ring_source_list(a, S, rm, zm, h_r, sin_theta, cos_theta, rho0, n_phi, dist, weight)
    if disc:
        m = 2 * a.shape[0] * n_phi
        disc_edge_sources(z_disc, h_r, sin_theta, cos_theta, r_disc, n_phi, dist[m:], weight[m:])
        u = 0.5 * rho0 * c0 * -v_disc  # the disc's normal velocity towards the listener is -zdot_n
        for i in range(m, m + 2 * (n_phi + 1)):
            weight[i] *= u


@njit(cache=True)
def _lagrange(x, t0, t1, t2, t3, y0, y1, y2, y3):
    l0 = (x - t1) * (x - t2) * (x - t3) / ((t0 - t1) * (t0 - t2) * (t0 - t3))
    l1 = (x - t0) * (x - t2) * (x - t3) / ((t1 - t0) * (t1 - t2) * (t1 - t3))
    l2 = (x - t0) * (x - t1) * (x - t3) / ((t2 - t0) * (t2 - t1) * (t2 - t3))
    l3 = (x - t0) * (x - t1) * (x - t2) / ((t3 - t0) * (t3 - t1) * (t3 - t2))
    return l0 * y0 + l1 * y1 + l2 * y2 + l3 * y3


@njit(cache=True)
def push_and_evaluate(arrival, value, count, cursor, t_sample, dist, weight, c0, t_eval):
    """Append one sample taken at ``t_sample`` and return ``(status, p(t_eval))``.

    ``arrival``, ``value`` (capacity, n_sources) hold ``count`` samples; ``cursor[s]`` is the index
    of the last sample of source ``s`` that arrived by the previous evaluation (-1: none yet). The
    caller makes sure ``count < capacity`` before the call.
    """
    ns = dist.shape[0]
    for s in range(ns):
        arrival[count, s] = t_sample + dist[s] / c0
        value[count, s] = weight[s]
        if not (np.isfinite(dist[s]) and np.isfinite(weight[s])):
            return NOT_FINITE, 0.0
    m = count + 1
    p = 0.0
    for s in range(ns):
        c = cursor[s]
        while c >= 0 and arrival[c, s] > t_eval:  # a master that retries a shorter step
            c -= 1
        while c + 1 < m and arrival[c + 1, s] <= t_eval:
            c += 1
        cursor[s] = c
        if c < 0:
            continue  # nothing has arrived yet: at rest
        if c == m - 1:
            if arrival[c, s] == t_eval:
                p += value[c, s]
                continue
            return BEYOND_HISTORY, 0.0
        if m >= 4:
            j0 = min(max(c - 1, 0), m - 4)
            p += _lagrange(t_eval, arrival[j0, s], arrival[j0 + 1, s], arrival[j0 + 2, s],
                           arrival[j0 + 3, s], value[j0, s], value[j0 + 1, s], value[j0 + 2, s],
                           value[j0 + 3, s])
        else:
            w = (t_eval - arrival[c, s]) / (arrival[c + 1, s] - arrival[c, s])
            p += (1.0 - w) * value[c, s] + w * value[c + 1, s]
    return OK, p


#: the packed state of :class:`StreamingRadiator` (what :func:`push_packed` and a compiled step read):
#: floats ``[last_time, h_r, rho0, c0, disc radius, sin theta, cos theta, dist (ns), weight (ns)]``,
#: integers ``[count, disc, off_axis, n_phi, cursor (ns), the cursors before the push (ns)]``
_LAST, _H_R, _RHO0, _C0, _R_DISC, _SIN, _COS = range(7)
_COUNT, _DISC, _OFF_AXIS, _N_PHI = range(4)
_NF, _NI = 7, 4
#: status of :func:`push_packed`: the history is full (:func:`make_room` first, in Python)
NEEDS_ROOM = 4


@njit(cache=True, inline="always")
def push_packed(rfb, rib, arrival, value, t_sample, t_eval, a, S, rm, zm, z_disc, v_disc):
    """:meth:`StreamingRadiator.push` on its packed state: the sample at ``t_sample`` and ``(status,
    p(t_eval))``, committed (count, last time) only if the status is OK; otherwise nothing changes
    (the cursors are restored; a full history is compacted first, as :func:`make_room` would).
    ``NEEDS_ROOM`` if the history is full and :func:`make_room` must grow it."""
    # views without reference counts (:func:`conedea_plant.layout.borrowed`): their slices and the
    # kernels below cost no atomic counting (the fused block's step calls this once a step)
    rfb, rib, arrival, value = lay.borrowed(rfb), lay.borrowed(rib), lay.borrowed(arrival), lay.borrowed(value)
    ns = (rfb.shape[0] - _NF) // 2
    count = rib[_COUNT]
    if count > 0 and not t_sample > rfb[_LAST]:
        return NOT_AFTER_LAST, 0.0
    dist, weight = rfb[_NF:_NF + ns], rfb[_NF + ns:_NF + 2 * ns]
    cursor, saved = rib[_NI:_NI + ns], rib[_NI + ns:_NI + 2 * ns]
    if count >= arrival.shape[0]:  # full: drop what every source has heard, as make_room would
        count = drop_heard(arrival, value, count, cursor)
        if count < 0:
            return NEEDS_ROOM, 0.0  # that frees too little: make_room grows it (Python)
        rib[_COUNT] = count
    sample_sources(a, S, rm, zm, z_disc, v_disc, rfb[_H_R], rfb[_RHO0], rfb[_C0], rib[_DISC] != 0, rfb[_R_DISC],
                   rib[_OFF_AXIS] != 0, rfb[_SIN], rfb[_COS], rib[_N_PHI], dist, weight)
    for s in range(ns):
        saved[s] = cursor[s]
    status, p = push_and_evaluate(arrival, value, count, cursor, t_sample, dist, weight, rfb[_C0], t_eval)
    if status != OK:
        _restore_cursors(rfb, rib)
        return status, 0.0
    rib[_COUNT] = count + 1
    rfb[_LAST] = t_sample
    return OK, p


@njit(inline="always")
def _restore_cursors(rfb, rib):
    ns = (rfb.shape[0] - _NF) // 2
    for s in range(ns):
        rib[_NI + s] = rib[_NI + ns + s]


@njit(cache=True, inline="always")
def unpush(rfb, rib, last_time):
    """Take back the last push that :func:`push_packed` committed (a caller whose own step then failed,
    the fused block): the cursors of before it, the count, and the time of the sample before it,
    ``last_time`` [s] (``rfb[_LAST]`` before the push). A compaction that push made stays: it drops
    only samples no source needs."""
    _restore_cursors(rfb, rib)
    rib[_COUNT] -= 1
    rfb[_LAST] = last_time


@njit(cache=True)
def push_inputs(rfb, rib, arrival, value, t_sample, t_eval, u):
    """:func:`push_packed` with the radiator FMU's input array ``u`` (``a_n``, ``S``, ``r_mid``,
    ``z_mid`` of the ``n`` elements, then ``z_disc``, ``v_disc``)."""
    n = (u.shape[0] - 2) // 4
    return push_packed(rfb, rib, arrival, value, t_sample, t_eval, u[0:n], u[n:2 * n], u[2 * n:3 * n],
                       u[3 * n:4 * n], u[4 * n], u[4 * n + 1])


@njit(cache=True)
def drop_heard(arrival, value, count, cursor):
    """:func:`make_room`'s first way, compiled (so that a compiled step makes room itself): drop the
    samples no source needs any more, in place (``cursor`` shifted); returns the new count, or -1 if
    that would free too little (nothing changed: :func:`make_room` doubles the capacity)."""
    low = cursor[0]
    for s in range(1, cursor.shape[0]):
        low = min(low, cursor[s])
    drop = max(0, low - 1)  # keep from one sample before the oldest cursor (the cubic stencil reaches c - 1)
    if not drop > arrival.shape[0] // 4:
        return -1
    keep = count - drop
    for i in range(keep):
        for s in range(arrival.shape[1]):
            arrival[i, s] = arrival[i + drop, s]
            value[i, s] = value[i + drop, s]
    for s in range(cursor.shape[0]):
        cursor[s] -= drop
    return keep


def make_room(arrival, value, count, cursor):
    """Room for one more sample in a full history: drop the samples no longer needed (``cursor`` is
    shifted in place, :func:`drop_heard`) or, if that frees too little, double the capacity. Returns
    ``(arrival, value, count)``."""
    keep = drop_heard(arrival, value, count, cursor)
    if keep >= 0:
        return arrival, value, keep
    grow = arrival.shape[0]
    return (np.concatenate([arrival, np.zeros_like(arrival[:grow])]),
            np.concatenate([value, np.zeros_like(value[:grow])]), count)


class StreamingRadiator:
    """The radiator of ``n`` elements (and optionally the disc), fed one sample per call. Its state is
    the packed pair ``rfb``, ``rib`` (:func:`push_packed`) and the history ``arrival``, ``value``
    (capacity, n_sources); ``count``, ``last_time`` and ``cursor`` live in the packed pair."""

    def __init__(self, n: int, h_r: float, rho0: float, c0: float, disc: bool = False,
                 disc_radius: float = 0.0, capacity: int = 256, theta: float = 0.0, n_phi: int = 12):
        self.n = int(n)
        self.h_r, self.rho0, self.c0 = float(h_r), float(rho0), float(c0)
        self.disc = bool(disc)
        self.disc_radius = float(disc_radius)
        #: receptor angle from the axis [rad]: 0 on the axis (one source per element and side), else
        #: ``n_phi`` azimuth sources per element and side (12: below 1e-11 up to k rm = 3.3, 3 kHz
        #: at 90 deg for Table 1; tests/test_directivity.py) and as many on the disc's rim
        self.theta = float(theta)
        if not (np.isfinite(self.theta) and 0.0 <= self.theta <= 0.5 * np.pi):
            raise ValueError(f"receptor angle theta = {self.theta} rad violates 0 <= theta <= pi/2")
        self.off_axis = self.theta != 0.0
        if self.off_axis and self.disc and not (np.isfinite(self.disc_radius) and self.disc_radius > 0.0):
            raise ValueError(f"disc radius = {self.disc_radius} m must be > 0 for the disc's radiation off the axis")
        self.n_phi = int(n_phi) if self.off_axis else 1
        ns = self.n_sources = source_count(self.n, self.disc, self.off_axis, self.n_phi)
        self.rfb = np.zeros(_NF + 2 * ns)
        self.rfb[:_NF] = (-np.inf, self.h_r, self.rho0, self.c0, self.disc_radius, np.sin(self.theta),
                          np.cos(self.theta))
        self.rib = np.zeros(_NI + 2 * ns, dtype=np.int64)
        self.rib[:_NI] = (0, int(self.disc), int(self.off_axis), self.n_phi)
        self.cursor = self.rib[_NI:_NI + ns]  # a view
        self.cursor[:] = -1
        self.arrival = np.zeros((capacity, ns))
        self.value = np.zeros((capacity, ns))

    count = property(lambda self: int(self.rib[_COUNT]), lambda self, k: self.rib.__setitem__(_COUNT, k),
                     doc="the number of samples in the history")
    last_time = property(lambda self: float(self.rfb[_LAST]), lambda self, t: self.rfb.__setitem__(_LAST, t),
                         doc="the time of the newest sample [s] (-inf: none)")

    def _make_room(self) -> None:
        self.arrival, self.value, self.count = make_room(self.arrival, self.value, self.count, self.cursor)

    def push(self, t_sample: float, t_eval: float, a, S, r_mid, z_mid, z_disc: float = 0.0,
             v_disc: float = 0.0) -> tuple[int, float]:
        """Add the sample at ``t_sample`` [s]; return ``(status, p(t_eval) [Pa])``.

        Samples must come in increasing time (status ``NOT_AFTER_LAST`` otherwise; a master that
        goes back restores a saved state first). Nothing changes unless the status is OK.
        """
        args = (float(t_sample), float(t_eval), np.asarray(a, dtype=float), np.asarray(S, dtype=float),
                np.asarray(r_mid, dtype=float), np.asarray(z_mid, dtype=float), float(z_disc), float(v_disc))
        status, p = push_packed(self.rfb, self.rib, self.arrival, self.value, *args)
        if status == NEEDS_ROOM:
            self._make_room()
            status, p = push_packed(self.rfb, self.rib, self.arrival, self.value, *args)
        return status, p

    def push_inputs(self, t_sample: float, t_eval: float, u: np.ndarray) -> tuple[int, float]:
        """:meth:`push` of the radiator FMU's input array ``u`` (float64; :func:`push_inputs`)."""
        status, p = push_inputs(self.rfb, self.rib, self.arrival, self.value, t_sample, t_eval, u)
        if status == NEEDS_ROOM:
            self._make_room()
            status, p = push_inputs(self.rfb, self.rib, self.arrival, self.value, t_sample, t_eval, u)
        return status, p

    def snapshot(self) -> tuple:
        return (self.arrival[: self.count].copy(), self.value[: self.count].copy(), self.count,
                self.cursor.copy(), self.arrival.shape[0], self.last_time)

    def restore(self, snap: tuple) -> None:
        arrival, value, count, cursor, capacity, last_time = snap
        self.arrival = np.zeros((capacity, self.n_sources))
        self.value = np.zeros((capacity, self.n_sources))
        self.arrival[:count] = arrival
        self.value[:count] = value
        self.count, self.last_time = count, last_time
        self.cursor[:] = cursor  # in place: a view of the packed state
