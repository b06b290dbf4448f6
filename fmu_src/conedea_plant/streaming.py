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


def make_room(arrival, value, count, cursor):
    """Room for one more sample in a full history: drop the samples no longer needed (``cursor`` is
    shifted in place) or, if that frees too little, double the capacity. Returns
    ``(arrival, value, count)``."""
    # keep from one sample before the oldest cursor (the cubic stencil reaches c - 1)
    drop = int(max(0, cursor.min() - 1))
    if drop > arrival.shape[0] // 4:
        keep = count - drop
        arrival[:keep] = arrival[drop:count]
        value[:keep] = value[drop:count]
        cursor -= drop
        return arrival, value, keep
    grow = arrival.shape[0]
    return (np.concatenate([arrival, np.zeros_like(arrival[:grow])]),
            np.concatenate([value, np.zeros_like(value[:grow])]), count)


class StreamingRadiator:
    """The radiator of ``n`` elements (and optionally the disc), fed one sample per call."""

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
        self._sin, self._cos = np.sin(self.theta), np.cos(self.theta)
        self.n_sources = source_count(self.n, self.disc, self.off_axis, self.n_phi)
        self.arrival = np.zeros((capacity, self.n_sources))
        self.value = np.zeros((capacity, self.n_sources))
        self.count = 0
        self.cursor = np.full(self.n_sources, -1, dtype=np.int64)
        self.last_time = -np.inf
        self._dist = np.empty(self.n_sources)
        self._weight = np.empty(self.n_sources)

    def _make_room(self) -> None:
        self.arrival, self.value, self.count = make_room(self.arrival, self.value, self.count, self.cursor)

    def push(self, t_sample: float, t_eval: float, a, S, r_mid, z_mid, z_disc: float = 0.0,
             v_disc: float = 0.0) -> tuple[int, float]:
        """Add the sample at ``t_sample`` [s]; return ``(status, p(t_eval) [Pa])``.

        Samples must come in increasing time (status ``NOT_AFTER_LAST`` otherwise; a master that
        goes back restores a saved state first).
        """
        if self.count > 0 and not t_sample > self.last_time:
            return NOT_AFTER_LAST, 0.0
        if self.count >= self.arrival.shape[0]:
            self._make_room()
        if not self.off_axis:  # the list of Eqs. 11-14 directly (the cheapest call)
            source_list(a, S, r_mid, z_mid, z_disc, v_disc, self.h_r, self.rho0, self.c0, self.disc,
                        self.disc_radius, self._dist, self._weight)
        else:
            sample_sources(np.asarray(a, dtype=float), np.asarray(S, dtype=float), np.asarray(r_mid, dtype=float),
                           np.asarray(z_mid, dtype=float), float(z_disc), float(v_disc), self.h_r, self.rho0,
                           self.c0, self.disc, self.disc_radius, True, self._sin, self._cos, self.n_phi,
                           self._dist, self._weight)
        status, p = push_and_evaluate(self.arrival, self.value, self.count, self.cursor, t_sample,
                                      self._dist, self._weight, self.c0, t_eval)
        if status == OK:
            self.count += 1
            self.last_time = float(t_sample)
        return status, p

    def snapshot(self) -> tuple:
        return (self.arrival[: self.count].copy(), self.value[: self.count].copy(), self.count,
                self.cursor.copy(), self.arrival.shape[0], self.last_time)

    def restore(self, snap: tuple) -> None:
        arrival, value, count, cursor, capacity, self.last_time = snap
        self.arrival = np.zeros((capacity, self.n_sources))
        self.value = np.zeros((capacity, self.n_sources))
        self.arrival[:count] = arrival
        self.value[:count] = value
        self.count = count
        self.cursor = cursor.copy()
