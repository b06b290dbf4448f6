r"""Air loading in the time domain: the added-mass limit of the radiation impedance in the compiled
integrator (issue 15 item 1; the frequency domain is :mod:`conedea_plant.air_loading`).

**The equation.** The air on the front face exerts the generalised force ``-A^T Z(w) A qdot``
(:mod:`conedea_plant.air_loading`: ``A`` the normal map of the n elements and the disc, ``Z(w) = j w
rho0 D(w)``, ``D = D0 + D1(w)``, ``D1(0) = 0``). Its limit ``w -> 0`` is ``-j w rho0 A^T D0 A qdot``,
in the time domain ``-M_a qddot`` with the added mass ``M_a = rho0 A^T D0 A``
(:meth:`~conedea_plant.air_loading.AirLoad.added_mass`, symmetric positive definite on the range of
``A^T``: ``D0`` is the static single-layer operator of the baffled half-space). Eq. 10 becomes

    (M + M_a) qddot = f(q, qdot, V, F),

the air's kinetic energy ``T_a = v^T M_a v / 2`` (the incompressible flow's ``rho0 int |grad phi|^2
/ 2``) added to Eq. 3's. What this leaves out is ``Z(w) - j w rho0 D0``: the radiation resistance
``R_a(w) = -w rho0 A^T Im D1 A`` (the power the far field carries away; a damping that grows as
``w^2`` at low frequency) and the fall of the mass reactance with ``w``. Both are ``O((k a)^2)``
relative to the added mass (the baffled piston of radius ``a``: ``Im Z / (w M_a) = 1 - 4 (k a)^2 / 15
+ ...``, ``Re Z / (w M_a) = 3 pi k a / 16 + ...``), so the limit holds where ``k a << 1``. For the
frame's radius ``a = r_o = 36 mm`` (exact piston values, ``piston_impedance``): the mass reactance is
99.5 % of the limit at 200 Hz (``ka = 0.13``), 98 % at 410 Hz (mode 2 in air, ``ka = 0.27``), 89 % at
1 kHz and 76 % at 1.5 kHz (``ka = 1``); the missing resistance is 8 %, 16 %, 36 % and 50 % of ``w M_a``
there. On the plant: mode 2 in air is 408.6 Hz in the limit against 410.5 Hz with ``M_a(w)`` at its
own frequency (n = 5; docs/accuracy.md: the band of validity).

**Where M_a is taken.** ``A`` (the normals) and ``D0`` (the geometry of the surfaces) depend on
the configuration. ``M_a`` is frozen at one configuration, the linearisation point: by default the
integrator's initial state, which the FMUs set to the static equilibrium at the inputs of
initialisation (the bias). Reasons: (1) the impedance is a linear-acoustics object (small motion
about a mean surface, as Eqs. 11-14's radiator is); a configuration-dependent ``M_a(q)`` would bring
into Lagrange's equations the velocity-quadratic terms ``(dM_a/dq) qdot qdot`` whose size, relative
to ``M_a qddot``, is the displacement over the membrane's length: the order of the convective
terms that linear acoustics drops, so keeping them is no more accurate; (2) the small-signal
response is then exactly the linear analysis with ``M + M_a(0)`` (what the tests check); (3) cost:
``D0`` is a singular quadrature of ``(n + 1)^2`` ring pairs (measured 8 ms at n = 5, 34 ms at n = 40), not something to
redo per Newton matrix. ``M`` stays constant, so with ``eta = B_zn = 0`` at constant ``V``, ``F``
the energy ``(v^T (M + M_a) v) / 2 + U_m - V^2 C / 2 - F z_n`` is conserved (tested).

**The solve.** ``M_a`` couples every coordinate with every other (all elements through the air):
the mass and the Newton matrix ``M + M_a - h g df/dv - (h g)^2 df/dq`` are dense. Options: (a) a dense
LU with partial pivoting, ``N^3/3`` flops per factor (``N = 2n - 1``: 164 kflop at n = 40), ``2 N^2``
per solve; (b) Woodbury on the band factor, ``M_a = A^T (rho0 D0) A`` of rank ``n + 1 ~ N / 2``:
per factor ``n + 1`` band solves and an ``(n + 1)``-square LU (about 85 kflop at n = 40), per solve
a band solve, an ``(n + 1)`` solve and two products with the ``N x (n + 1)`` block (about ``1.5 N^2``).
The rank is half the dimension, so (b) gains less than a factor 2 on the factor, which the
integrator reuses over many steps (``REUSE_THETA``), and nothing material per solve: (a), the dense
LU (:func:`dense_lu`), is used. The band path is untouched when air loading is off (bit-identical
results; the dense segments of the packed state are empty, :data:`conedea_plant.layout.STATE`).
Cost measured by ``tests/benchmarks/bench_air_time.py`` (docs/accuracy.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .banded import band_lu_solve
from .elements import band_matvec_into


# ----------------------------------------------------------------------------- dense LU (numba)
@njit(cache=True)
def dense_lu(A, piv):
    """LU with partial pivoting of the square ``A`` in place (``L`` unit lower, ``U`` upper; row
    ``k`` swapped with ``piv[k]``). Returns False if a pivot is zero or not finite."""
    N = A.shape[0]
    for k in range(N):
        p = k
        best = abs(A[k, k])
        for i in range(k + 1, N):
            if abs(A[i, k]) > best:
                best = abs(A[i, k])
                p = i
        piv[k] = p
        if best == 0.0 or not np.isfinite(best):
            return False
        if p != k:
            for j in range(N):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, N):
            m = A[i, k] * inv
            A[i, k] = m
            if m != 0.0:
                for j in range(k + 1, N):
                    A[i, j] -= m * A[k, j]
    return True


@njit(cache=True)
def dense_lu_solve(LU, piv, b):
    """Solve in place with the factors of :func:`dense_lu`."""
    N = b.shape[0]
    for k in range(N):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
    for i in range(N):
        s = b[i]
        for j in range(i):
            s -= LU[i, j] * b[j]
        b[i] = s
    for i in range(N - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, N):
            s -= LU[i, j] * b[j]
        b[i] = s / LU[i, i]


# ----------------------------------------------------------------------------- the integrator's dispatch
# ``Md`` (M + M_a), ``Wd`` and ``pivd`` are the packed state's dense segments, empty (0 x 0) without
# air loading: then the band kernels run exactly as before.
@njit(inline="always")
def mass_matvec(mass_ab, Md, x, out):
    """``out = (M + M_a) x`` (dense ``Md``), or ``M x`` from the band when ``Md`` is empty."""
    N = x.shape[0]
    if Md.shape[0] == 0:
        band_matvec_into(mass_ab, x, out)
        return
    for i in range(N):
        s = 0.0
        for j in range(N):
            s += Md[i, j] * x[j]
        out[i] = s


@njit(inline="always")
def factor_solve(W, piv, Wd, pivd, b):
    """Solve in place with the dense factor ``Wd`` if it is there, else with the band factor ``W``."""
    if Wd.shape[0] == 0:
        band_lu_solve(W, piv, b)
    else:
        dense_lu_solve(Wd, pivd, b)


@njit(cache=True)
def dense_newton_matrix(Md, mass_ab, newton_ab, Wd, pivd):
    """``Wd = Md + (newton_ab - mass_ab)``: the dense Newton matrix ``M + M_a - h g df/dv - (h g)^2
    df/dq`` from the band one (whose mass part is the band ``M``), factored; False if singular."""
    N = Md.shape[0]
    for i in range(N):
        for j in range(N):
            Wd[i, j] = Md[i, j]
    for j in range(N):
        for i in range(max(0, j - 3), min(N, j + 4)):
            r = 3 + i - j
            Wd[i, j] += newton_ab[r, j] - mass_ab[r, j]
    return dense_lu(Wd, pivd)


# ----------------------------------------------------------------------------- set-up (Python)
def added_mass_at(model, q: np.ndarray) -> np.ndarray:
    """``M_a = rho0 A^T D0 A`` (N x N) [kg] about the configuration ``q``
    (:func:`conedea_plant.air_loading.air_load`; see the module docstring for why one configuration)."""
    from .air_loading import air_load

    return air_load(model, np.asarray(q, dtype=float)).added_mass()


def load_dense_mass(views, model, q_air: np.ndarray) -> np.ndarray:
    """Fill the packed state's dense segments (``views``: :class:`conedea_plant.integrator.DeaState`):
    ``Md = M + M_a(q_air)`` and its LU ``Md_lu``, ``mass_pivd``; returns
    ``M_a``. Raises ValueError if ``M + M_a`` is singular (it is positive definite for any real plant)."""
    Ma = added_mass_at(model, q_air)
    Md = model.mass.toarray() + Ma
    views.Md[:] = 0.5 * (Md + Md.T)
    views.Md_lu[:] = views.Md
    if not dense_lu(views.Md_lu, views.mass_pivd):
        raise ValueError("the mass with the air's added mass M + M_a is singular")
    return Ma
