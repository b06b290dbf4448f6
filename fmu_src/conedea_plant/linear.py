r"""Linearisation about a static equilibrium (Eq. 18) and the eigenmodes (Eq. 19).

About the equilibrium ``q0`` at the bias ``V0`` (and a constant disc force ``F0``), with
``V = V0 + dV`` and ``V^2 ~ V0^2 + 2 V0 dV`` (Eq. 17):

    M dq'' + B dq' + K dq = d_V dV + e_n dF
    M = d^2 K / d qdot^2                        (constant, Eqs. 3-4)
    B = J^T D J |_q0 + B_zn e_n e_n^T           (Eqs. 8-9 and the disc damping)
    K = Hess U_m |_q0 - (V0^2/2) Hess C |_q0
    d_V = V0 grad C |_q0                        (misprint 3: the paper prints 2 V0)

The viscous force vanishes with ``qdot`` at the equilibrium, so its q-derivative drops out.

Eigenmodes of the undamped system (Eq. 19): ``K phi_i = omega_i^2 M phi_i``, with mass-normalised
shapes ``phi_i^T M phi_i = 1`` (sign: the largest component positive). Each is classified by how
its kinetic energy ``phi^T M phi = 1`` splits:
- ``pumping`` if the disc carries more than half of it (``M_e phi_zn^2 > 1/2``);
- otherwise ``transverse`` if the motion normal to the equilibrium profile carries more kinetic
  energy than the motion along it (the meridian tangent at each edge, the mean of the adjacent
  element directions), else ``radial`` (in-surface, meridional motion; the paper's "radial" modes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .banded import Band
from .model import ConeDEA
from .statics import Equilibrium, equilibrium

PUMPING, TRANSVERSE, RADIAL = "pumping", "transverse", "radial"


@dataclass(frozen=True)
class LinearModel:
    """The linearised plant ``M dq'' + B dq' + K dq = d_V dV + e_n dF`` at an equilibrium."""

    equilibrium: Equilibrium
    mass: Band
    damping: Band
    stiffness: Band
    d_voltage: np.ndarray  # [N/V]
    d_force: np.ndarray  # [1]

    @property
    def model(self) -> ConeDEA:
        return self.equilibrium.model

    @property
    def bias_voltage(self) -> float:
        return self.equilibrium.voltage

    def input_vectors(self) -> np.ndarray:
        """(N, 2): the forcing of ``dV`` [N/V] and of ``dF`` [N/N]."""
        return np.column_stack([self.d_voltage, self.d_force])

    def current_vector(self) -> np.ndarray:
        """``dC/dq`` [F/m]: the current is ``i = C0 dV' + V0 (dC/dq) . dq'`` (from ``i = d(CV)/dt``)."""
        return self.model.capacitance_gradient(self.equilibrium.q)


def linearize(model: ConeDEA, V0: float, F0: float = 0.0, start: Equilibrium | None = None) -> LinearModel:
    """Linearise the plant at the equilibrium at bias ``V0`` [V] and disc force ``F0`` [N] (Eq. 18)."""
    eq = start if (start is not None and start.voltage == V0 and start.force == F0) else equilibrium(model, V0, F0)
    q0 = eq.q
    K = eq.stiffness()
    B = model.damping_matrix(q0)
    d_V = V0 * model.capacitance_gradient(q0)
    d_F = np.zeros(model.N)
    d_F[model.disc] = 1.0
    return LinearModel(eq, model.mass, B, K, d_V, d_F)


@dataclass(frozen=True)
class Modes:
    """Undamped eigenmodes of the linearised plant, in ascending frequency."""

    frequencies_hz: np.ndarray
    shapes: np.ndarray  # (N, N_modes), mass-normalised, interleaved coordinates
    kinds: tuple[str, ...]
    disc_energy_fraction: np.ndarray  # share of the kinetic energy carried by the disc
    normal_energy_fraction: np.ndarray  # share of the membrane's kinetic energy normal to the profile

    @property
    def angular_frequencies(self) -> np.ndarray:
        return 2.0 * np.pi * self.frequencies_hz


def profile_tangents(model: ConeDEA, q: np.ndarray) -> np.ndarray:
    """Unit meridian tangents (t_r, t_z) at the edges 0..n: the mean of the adjacent element directions."""
    r, z = model.nodes(q)
    d = np.column_stack([np.diff(r), np.diff(z)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = np.empty((model.n + 1, 2))
    t[0], t[-1] = d[0], d[-1]
    t[1:-1] = d[:-1] + d[1:]
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def _tangential_part(model: ConeDEA, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The part of the membrane displacements ``dq`` (N, m) along the profile at each free edge
    (``t t^T dq`` per edge; the disc row is zero, its motion is accounted for separately)."""
    t = profile_tangents(model, q)[1 : model.n]  # free edges 1..n-1
    r, z = dq[0 : 2 * model.n - 2 : 2], dq[1 : 2 * model.n - 2 : 2]
    along = t[:, 0:1] * r + t[:, 1:2] * z
    out = np.zeros_like(dq)
    out[0 : 2 * model.n - 2 : 2] = t[:, 0:1] * along
    out[1 : 2 * model.n - 2 : 2] = t[:, 1:2] * along
    return out


def modes(lin: LinearModel, count: int | None = None) -> Modes:
    """Solve ``K phi = omega^2 M phi`` (Eq. 19) and classify the shapes; only the ``count`` lowest
    modes if given (much cheaper for many elements)."""
    model = lin.model
    K = lin.stiffness.toarray()
    M = lin.mass.toarray()
    subset = None if count is None else [0, min(int(count), model.N) - 1]
    w2, phi = sla.eigh(K, M, subset_by_index=subset)
    if w2[0] <= 0.0:
        raise ValueError(f"the linearised plant is unstable (omega^2 = {w2[0]:.3g} rad^2/s^2)")
    # eigh returns M-orthonormal shapes; fix the sign so that the largest component is positive
    cols = np.arange(phi.shape[1])
    phi *= np.sign(phi[np.argmax(np.abs(phi), axis=0), cols])
    disc = model.params.M_e * phi[model.disc] ** 2
    membrane = phi.copy()
    membrane[model.disc] = 0.0
    tang = _tangential_part(model, lin.equilibrium.q, membrane)
    norm = membrane - tang
    e_t = np.einsum("ij,ij->j", tang, M @ tang)
    e_n = np.einsum("ij,ij->j", norm, M @ norm)
    total = e_t + e_n
    normal = np.divide(e_n, total, out=np.zeros_like(total), where=total > 0)
    kinds = [PUMPING if d > 0.5 else (TRANSVERSE if s > 0.5 else RADIAL) for d, s in zip(disc, normal)]
    return Modes(np.sqrt(w2) / (2.0 * np.pi), phi, tuple(kinds), disc, normal)
