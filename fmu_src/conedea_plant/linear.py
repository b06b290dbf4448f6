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
shapes ``phi_i^T M phi_i = 1`` (sign: the largest component positive). All of them, or the lowest
``count``, or those below ``fmax``: by the dense symmetric solver (LAPACK, O(N^3) time and O(N^2)
memory) for few coordinates, else by Lanczos in shift-invert mode about 0 (ARPACK ``eigsh`` with
``OPinv = K^-1`` from the banded Cholesky factor of ``K``, O(N) per iteration and O(N k) memory for
k modes; the number of modes below ``fmax`` is counted first by Sylvester's law of inertia, the
negative pivots of ``K - (2 pi fmax)^2 M = L D L^T``). Requests whose
eigenvectors would not fit in :data:`MODES_MEMORY_BUDGET` are refused with a :class:`ModesError`. Each is classified by how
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
import scipy.sparse.linalg as spla

from .banded import Band
from .errors import ConedeaError
from .model import ConeDEA
from .statics import Equilibrium, equilibrium

PUMPING, TRANSVERSE, RADIAL = "pumping", "transverse", "radial"

#: the largest memory [B] a modal solve may take for its eigenvectors (dense: N^2 matrices)
MODES_MEMORY_BUDGET = 2.0e9
#: below this many coordinates the dense solver is used (it is exact and fast there)
DENSE_MODES_LIMIT = 600
MODE_METHODS = ("auto", "dense", "sparse")


class ModesError(ConedeaError, ValueError):
    """An eigenmode request that cannot be met (unstable plant, or too large for memory)."""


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


def modes(lin: LinearModel, count: int | None = None, fmax: float | None = None, method: str = "auto") -> Modes:
    """Solve ``K phi = omega^2 M phi`` (Eq. 19) and classify the shapes.

    All modes by default; the ``count`` lowest if given; those below ``fmax`` [Hz] if given (at most
    ``count`` of them if both). ``method``: ``"dense"``, ``"sparse"`` (shift-invert Lanczos) or
    ``"auto"`` (dense below :data:`DENSE_MODES_LIMIT` coordinates or for all modes, else sparse).
    """
    model = lin.model
    N = model.N
    if method not in MODE_METHODS:
        raise ModesError(f"unknown modes method '{method}' (choose {', '.join(MODE_METHODS)})")
    if count is not None and int(count) < 1:
        raise ModesError(f"mode count = {count} must be >= 1")
    if fmax is not None and not (np.isfinite(fmax) and fmax > 0):
        raise ModesError(f"fmax = {fmax} Hz must be positive and finite")
    wanted = N if count is None else min(int(count), N)
    if method == "auto":
        method = "dense" if (N <= DENSE_MODES_LIMIT or (fmax is None and wanted == N)) else "sparse"
    if method == "dense":
        _check_memory(N, 3 * N, f"the dense eigensolve of N = {N} coordinates")
        w2, phi = _dense_modes(lin, wanted, fmax)
    else:
        w2, phi = _sparse_modes(lin, wanted, fmax)
    if not (np.all(np.isfinite(w2)) and np.all(np.isfinite(phi))) or (fmax is None and w2.size < wanted):
        p = model.params
        raise ModesError(f"the eigensolver returned {w2.size} finite modes of the {wanted} asked for: the mass "
                         f"matrix is numerically singular (membrane mass {p.membrane_mass:.3g} kg beside the "
                         f"disc's {p.M_e:.3g} kg; check rho_e and t0)")
    return _classified(lin, w2, phi)


def _check_memory(N: int, columns: int, what: str) -> None:
    need = 8.0 * N * columns
    if need > MODES_MEMORY_BUDGET:
        raise ModesError(f"{what} needs {need / 1e9:.3g} GB, more than the bound of {MODES_MEMORY_BUDGET / 1e9:.3g} GB: "
                         "ask for fewer modes (a count, or a lower fmax)")


def _dense_modes(lin: LinearModel, wanted: int, fmax: float | None) -> tuple[np.ndarray, np.ndarray]:
    K = lin.stiffness.toarray()
    M = lin.mass.toarray()
    if fmax is not None and wanted == K.shape[0]:  # every mode below fmax (and any unstable one)
        w2, phi = sla.eigh(K, M, subset_by_value=[-np.inf, (2 * np.pi * fmax) ** 2])
    else:
        w2, phi = sla.eigh(K, M, subset_by_index=[0, wanted - 1])
    if w2.size and w2[0] <= 0.0:
        raise ModesError(f"the linearised plant is unstable (omega^2 = {w2[0]:.3g} rad^2/s^2)")
    if fmax is not None:
        keep = np.sqrt(w2) / (2 * np.pi) < fmax
        w2, phi = w2[keep], phi[:, keep]
    return w2, phi


def modes_below(lin: LinearModel, fmax: float) -> int:
    """How many modes lie below ``fmax`` [Hz], without solving for them: the negative eigenvalues of
    ``K - (2 pi fmax)^2 M`` (Sylvester's law of inertia, one banded ``L D L^T``, O(N))."""
    return (lin.stiffness - lin.mass * (2 * np.pi * fmax) ** 2).negative_eigenvalues()


def _sparse_modes(lin: LinearModel, wanted: int, fmax: float | None) -> tuple[np.ndarray, np.ndarray]:
    """The lowest modes by ARPACK in shift-invert mode about 0 (``OPinv = K^-1``, banded Cholesky);
    with ``fmax`` their number comes from the Sturm count :func:`modes_below`."""
    N = lin.model.N
    try:
        factor = lin.stiffness.cholesky()
    except np.linalg.LinAlgError:
        raise ModesError("the linearised plant is unstable (its stiffness K is not positive definite)") from None
    k = wanted if fmax is None else min(wanted, modes_below(lin, fmax))
    if k == 0:
        return np.empty(0), np.empty((N, 0))
    if 4 * k > N:  # Lanczos needs k < N and is slow for many; the dense solver is the tool here
        _check_memory(N, 3 * N, f"the {k} lowest modes of N = {N} coordinates (a dense eigensolve)")
        return _dense_modes(lin, k, fmax)
    _check_memory(N, 3 * k + 2, f"the {k} lowest modes of N = {N} coordinates")
    K, M = lin.stiffness.tosparse(), lin.mass.tosparse()
    op = spla.LinearOperator((N, N), matvec=factor.solve, dtype=float)
    w2, phi = spla.eigsh(K, k=k, M=M, sigma=0.0, which="LM", OPinv=op, tol=0.0)
    order = np.argsort(w2)
    w2, phi = w2[order], phi[:, order]
    phi /= np.sqrt(np.einsum("ij,ij->j", phi, M @ phi))  # M-normalised (ARPACK's are, to round-off)
    if fmax is not None:
        keep = np.sqrt(w2) / (2 * np.pi) < fmax
        w2, phi = w2[keep], phi[:, keep]
    return w2, phi


def _classified(lin: LinearModel, w2: np.ndarray, phi: np.ndarray) -> Modes:
    """Modes with signs fixed (largest component positive) and kinds from the kinetic energy split."""
    model = lin.model
    M = lin.mass.tosparse()
    cols = np.arange(phi.shape[1])
    if cols.size:
        phi = phi * np.sign(phi[np.argmax(np.abs(phi), axis=0), cols])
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
