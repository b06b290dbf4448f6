r"""A compiled stiff integrator of ``M qddot = f(q, qdot, V, F)`` (Eq. 10) with step-size control.

Method
------
Singly diagonally implicit Runge-Kutta methods with an explicit first stage (ESDIRK), stiffly
accurate and L-stable, applied to the first-order form ``y = (q, v)``, ``y' = (v, M^-1 f)``. A stage
``Y_i = Z_i + h g k_i`` (``g`` = the diagonal coefficient, ``Z_i = y_n + h sum_{j<i} a_ij k_j``) has
the slope ``k_i = (Yv_i, A_i)``; writing it with the stage acceleration ``A_i`` as the unknown,

    Yv_i = Zv_i + h g A_i,     Yq_i = Zq_i + h g Zv_i + (h g)^2 A_i
    R(A_i) = M A_i - f(Yq_i, Yv_i, V, F) = 0,   dR/dA = M - h g df/dv - (h g)^2 df/dq

(the banded Newton matrix of :meth:`conedea_plant.model.FirstOrderJacobian.solve_shifted`). The
Newton matrix is formed from the analytic Jacobians of the existing kernels (``assemble_energy``
with its Hessian and ``assemble_viscous``) at a step's start, factored by a banded LU with partial
pivoting (bandwidth 3 below, 6 above after pivoting) and used by every stage and iteration
(simplified Newton; every ESDIRK stage has the same diagonal ``g``). The factor is kept for the
next steps while the step size is the same and Newton contracts faster than ``REUSE_THETA`` (the
usual case at a fixed audio-rate communication step); it is refreshed otherwise, and at once when
Newton fails with an old factor. The stage residuals use :func:`force`, an allocation-free fusion of
the sums of ``ConeDEA.generalized_force`` (tested equal to round-off).

Tableaux (``METHODS``):
- ``"trbdf2"``: TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996), 3 stages, order 2, with the
  order-3 companion for the error estimate; ``g = 1 - sqrt(2)/2``.
- ``"esdirk3"``: ESDIRK3(2)4L[2]SA (the implicit part of Kennedy & Carpenter's ARK3(2)4L[2]SA,
  2003), 4 stages, order 3 with an embedded order-2 estimate; ``g = 0.4358665215``.

Error control: the local error estimate ``e = h sum (b_i - bhat_i) k_i`` is filtered by
``(I - h g J)^-1`` (Hosea & Shampine) so that stiff components, which an L-stable method damps, do
not force tiny steps; its weighted RMS norm with the weights ``atol_i + rtol max(|y_n|, |y_n+1|)``
must be <= 1. ``atol`` is ``rtol`` times a vibration scale, ``1e-3 (r_o - r_i)`` for positions (20 um
for Table 1) and that times ``2 pi * 1 kHz`` for velocities, so that ``rtol`` alone sets the accuracy
(positions themselves are about 1000 times larger, so ``rtol |q|`` dominates there).
New step ``h * min(2, max(0.2, 0.9 err^(-1/3)))`` (the estimate is O(h^3) for both tableaux),
never larger than ``h_max`` nor past the end of the interval; a step within 1 % of the rest of the
interval is stretched to land on it, one above half the rest shortened to half of it (two equal steps
sharing a Newton factor, not a step and a sliver that restarts the next interval small). Newton stops
when the estimated distance to the solution, ``theta/(1 - theta)`` times the last correction, is below
``NEWTON_KAPPA`` of the tolerance; the contraction ``theta`` is carried from stage to stage, so a
converged-looking first correction is accepted without a second residual (Hairer & Wanner IV.8).
A stage's iteration starts from the previous stage's acceleration or, in a step over a whole interval
after three such steps of its size, from the same stage extrapolated over them (:func:`predict_stage`).

A trial step is rejected (and halved) when Newton does not converge (rate >= 1 or more than
``NEWTON_MAX`` iterations), a value is not finite, or an element folds over (``r_k >= r_{k-1}``) or a
node reaches the axis. Below ``h_min`` the interval fails with a status naming the cause. An interval
whose end state has a membrane stress <= 0 fails with ``LOST_TENSION`` (the membrane carries no
compression, as on the static branch; checked at the end of every interval, i.e. at the
communication points, by :func:`least_stress`).

The inputs ``V`` and ``F`` are held constant over an interval (zero-order hold).

The driver of all this (step control, the factor's reuse, rejections, the predictor's bookkeeping) is
:func:`conedea_plant.esdirk.advance`, which the electrodes' RC line (:mod:`conedea_plant.rc_line`)
runs too; this module's stage problem (``line = None``, its hooks below) solves for the accelerations.
"""

from __future__ import annotations


import numpy as np
from numba import njit, types
from numba.extending import overload

from . import layout as lay
from .air_time import dense_lu_solve, dense_newton_matrix, factor_solve, load_dense_mass, mass_matvec
from .banded import band_lu, band_lu_solve
from .dynamics import (charge_outputs, element_outputs, force, geometry_code,  # noqa: F401
                       least_stress, output_acceleration, output_acceleration_into,  # (least_stress, geometry_code
                       plant_outputs)  # re-exported)
from .electrodes import has_resistance
from .elements import band_matvec_into, tension_message
from .elements import least_stress as elements_least_stress
from .errors import ConedeaError, ParameterError
from .kernels import assemble_energy, assemble_viscous, nodes_into
from .layout import output_size  # noqa: F401  (re-exported: the plant_outputs array length)
from . import esdirk
from .esdirk import (ATOL_LENGTH_FRACTION, FAC_MAX, FOLDED, LOST_TENSION, MAX_STEPS_PER_INTERVAL,  # noqa: F401
                     NEWTON_FAILED, NEWTON_KAPPA, NEWTON_MAX, NOT_FINITE, OK, REUSE_THETA, TOO_MANY_STEPS,
                     VELOCITY_FREQUENCY, advance, committed, next_step, plant_constants, predict_stage,
                     retry_step)
from .esdirk import AI, EQ, EV, RES, TMP, YQ, YV, ZQ, ZV
from .layout import DeaState, state_segment, state_views, work_arrays  # noqa: F401  (re-exported)
from .model import ConeDEA
from .tableaux import METHOD_CODES, METHOD_NAMES, METHODS  # noqa: F401  (re-exported)

RTOL_RANGE = (1e-14, 0.1)  # the relative tolerances accepted: round-off below, no accuracy above


# ----------------------------------------------------------------------------- the packed state (numba)
@njit(inline="always")
def _force(c, q, v, V, F, out):
    force(q, v, V, F, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12], c[13],
          c[14], c[15], out)


@njit(inline="always")
def acceleration_into(c, q, v, V, F, mass_W, mass_piv, Md_lu, mass_pivd, a):
    """``a = M^-1 f(q, v, V, F)`` (``c``: :func:`plant_constants`; ``(M + M_a)^-1 f`` with the dense
    mass of air loading, :mod:`conedea_plant.air_time`)."""
    _force(c, q, v, V, F, a)
    factor_solve(mass_W, mass_piv, Md_lu, mass_pivd, a)


# ----------------------------------------------------------------------------- the named steps
# (plain arrays as arguments: a tuple of arrays passed to a compiled function costs a reference
# count per array and call, several times the arithmetic at n = 5)
@njit(cache=True)
def newton_matrix(c, q, v, V, hg, mass_ab, W, piv, dfdq, jac_info, stats, newton_ab, Md, Wd, pivd):
    """Form ``M - h g df/dv - (h g)^2 df/dq`` at the step's start and factor it into ``W``, ``piv``
    (keeping ``df/dq`` for the error filter); returns False if a pivot is zero. With the dense mass
    ``Md`` (air loading) the dense matrix with ``M + M_a`` goes into ``Wd``, ``pivd``."""
    n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn, dof = c
    N = q.shape[0]
    _, _, hess = assemble_energy(q, 1.0, -0.5 * V * V, True, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10,
                                 C20, C30, k_e, l_e, dof)
    _, b_ab, dq_ab = assemble_viscous(q, v, eta, n, r_o, r_i, H, Sig, Omega, lam_p, dof)
    stats[3] += 1
    for r in range(7):
        for j in range(N):
            dfdq[r, j] = -(hess[r, j] + dq_ab[r, j])
            newton_ab[r, j] = mass_ab[r, j] + hg * b_ab[r, j] - hg * hg * dfdq[r, j]
    newton_ab[3, N - 1] += hg * B_zn
    ok = band_lu(newton_ab, W, piv) if Md.shape[0] == 0 else dense_newton_matrix(Md, mass_ab, newton_ab, Wd, pivd)
    jac_info[0] = 1.0 if ok else 0.0
    jac_info[1] = hg
    return ok


@njit(cache=True)
def _newton(c, V, F, hg, mass_ab, W, piv, stats, work, eta_newton, atol_q, atol_v, rtol, Md, Wd, pivd):
    """The simplified Newton iteration of one stage (its acceleration ``work[AI]``); returns
    ``(converged, eta_newton)`` (the contraction estimate carried to the next stage)."""
    Zq, Zv, Yq, Yv, Ai, res, tmp = work[ZQ], work[ZV], work[YQ], work[YV], work[AI], work[RES], work[TMP]
    N = Yq.shape[0]
    prev = 0.0
    for it in range(NEWTON_MAX):
        stats[2] += 1
        for j in range(N):
            Yv[j] = Zv[j] + hg * Ai[j]
            Yq[j] = Zq[j] + hg * Zv[j] + hg * hg * Ai[j]
        _force(c, Yq, Yv, V, F, tmp)
        mass_matvec(mass_ab, Md, Ai, res)
        for j in range(N):
            res[j] = tmp[j] - res[j]  # -R(A)
        factor_solve(W, piv, Wd, pivd, res)
        norm = 0.0
        finite = True
        for j in range(N):
            Ai[j] += res[j]
            dq = hg * hg * res[j] / (atol_q + rtol * abs(Zq[j]))
            dv = hg * res[j] / (atol_v + rtol * abs(Zv[j]))
            norm += dq * dq + dv * dv
            if not np.isfinite(res[j]):
                finite = False
        if not finite:
            return False, eta_newton
        norm = np.sqrt(norm / (2 * N))
        if it > 0:
            rate = norm / prev
            if rate >= 1.0:
                return False, eta_newton
            eta_newton = max(rate / (1.0 - rate), 1e-2)
        if eta_newton * norm <= NEWTON_KAPPA:
            return True, eta_newton
        prev = norm
    return False, eta_newton


@njit(cache=True)
def stage_solve(c, q, v, a, V, F, h, hg, A, mass_ab, W, piv, stats, kq, ka, work, eta_newton, atol_q,
                atol_v, rtol, Md, Wd, pivd, pred, extrapolate):
    """Every implicit stage of one step of size ``h`` (explicit first stage; slopes in ``kq``,
    ``ka``); the last stage, the new state, is left in ``work[YQ]``, ``work[YV]``, ``work[AI]``.
    Newton starts each stage from the previous stage's acceleration, or with ``extrapolate`` from
    :func:`predict_stage`. Returns ``(status, element that folded, eta_newton)``."""
    Zq, Zv, Yq, Yv, Ai = work[ZQ], work[ZV], work[YQ], work[YV], work[AI]
    N, s = q.shape[0], A.shape[0]
    for j in range(N):
        kq[0, j] = v[j]
        ka[0, j] = a[j]
        Ai[j] = a[j]
    for i in range(1, s):
        for j in range(N):
            sq = 0.0
            sv = 0.0
            for m in range(i):
                sq += A[i, m] * kq[m, j]
                sv += A[i, m] * ka[m, j]
            Zq[j] = q[j] + h * sq
            Zv[j] = v[j] + h * sv
        if extrapolate:
            predict_stage(i, pred, Ai)
        converged, eta_newton = _newton(c, V, F, hg, mass_ab, W, piv, stats, work, eta_newton, atol_q, atol_v,
                                        rtol, Md, Wd, pivd)
        if not converged:
            return NEWTON_FAILED, 0, eta_newton
        for j in range(N):
            Yv[j] = Zv[j] + hg * Ai[j]
            Yq[j] = Zq[j] + hg * Zv[j] + hg * hg * Ai[j]
            kq[i, j] = Yv[j]
            ka[i, j] = Ai[j]
        fold = geometry_code(Yq, c[0], c[1], c[2])  # after the last stage: the new state
        if fold != 0:
            return (FOLDED if fold > 0 else NOT_FINITE), fold, eta_newton
    return OK, 0, eta_newton


@njit(cache=True)
def error_norm(q, v, h, hg, b, bhat, mass_ab, dfdq, W, piv, kq, ka, work, atol_q, atol_v, rtol, Md, Wd, pivd):
    """The weighted RMS norm of the local error estimate ``h sum (b_i - bhat_i) k_i`` filtered by
    ``(I - h g J)^-1`` (Hosea & Shampine): ``ev' = LU^-1 (M ev + h g df/dq eq)``, ``eq' = eq + h g ev'``."""
    eq, ev, tmp, res, Yq, Yv = work[EQ], work[EV], work[TMP], work[RES], work[YQ], work[YV]
    N, s = q.shape[0], b.shape[0]
    for j in range(N):
        sq = 0.0
        sv = 0.0
        for m in range(s):
            sq += (b[m] - bhat[m]) * kq[m, j]
            sv += (b[m] - bhat[m]) * ka[m, j]
        eq[j] = h * sq
        ev[j] = h * sv
    mass_matvec(mass_ab, Md, ev, tmp)
    band_matvec_into(dfdq, eq, res)
    for j in range(N):
        tmp[j] += hg * res[j]
    factor_solve(W, piv, Wd, pivd, tmp)
    err = 0.0
    for j in range(N):
        e_v = tmp[j]
        e_q = eq[j] + hg * e_v
        wq = atol_q + rtol * max(abs(q[j]), abs(Yq[j]))
        wv = atol_v + rtol * max(abs(v[j]), abs(Yv[j]))
        err += (e_q / wq) ** 2 + (e_v / wv) ** 2
    return np.sqrt(err / (2 * N))


# ----------------------------------------------------------------------------- the paper's stage problem
# (conedea_plant.esdirk's hooks for line = None: the stage unknowns are the accelerations)
def _paper(line):
    return isinstance(line, types.NoneType)


@overload(esdirk.start, jit_options={"cache": True})
def _start(line, st, c, V, F):
    if _paper(line):
        return lambda line, st, c, V, F: acceleration_into(c, st.q, st.v, V, F, st.mass_W, st.mass_piv, st.Md_lu,
                                                           st.mass_pivd, st.a)


@overload(esdirk.factor, jit_options={"cache": True})
def _factor(line, st, c, V, hg, newton_ab):
    if _paper(line):
        return lambda line, st, c, V, hg, newton_ab: newton_matrix(c, st.q, st.v, V, hg, st.mass_ab, st.W, st.piv,
                                                                   st.dfdq, st.jac_info, st.stats, newton_ab, st.Md,
                                                                   st.Wd, st.pivd)


@overload(esdirk.stages, jit_options={"cache": True})
def _stages(line, st, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate):
    if _paper(line):
        def impl(line, st, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate):
            return stage_solve(c, st.q, st.v, st.a, V, F, h, hg, st.A, st.mass_ab, st.W, st.piv, st.stats, kq, ka,
                               work, eta, atol_q, atol_v, rtol, st.Md, st.Wd, st.pivd, st.pred, extrapolate)
        return impl


@overload(esdirk.error, jit_options={"cache": True})
def _error(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol):
    if _paper(line):
        def impl(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol):
            return error_norm(st.q, st.v, h, hg, st.b, st.bhat, st.mass_ab, st.dfdq, st.W, st.piv, kq, ka, work,
                              atol_q, atol_v, rtol, st.Md, st.Wd, st.pivd)
        return impl


@overload(esdirk.accept, jit_options={"cache": True})
def _accept(line, st, h, whole):
    if _paper(line):
        return lambda line, st, h, whole: None  # q, v, a and the stage accelerations are the driver's


@overload(esdirk.keep, jit_options={"cache": True})
def _keep(line, st):
    if _paper(line):
        return lambda line, st: None  # q, v, a, stats are the driver's


@overload(esdirk.restore, jit_options={"cache": True})
def _restore(line, st):
    if _paper(line):
        return lambda line, st: None


@overload(esdirk.least_stress, jit_options={"cache": True})
def _least_stress(line, st, V):
    if _paper(line):
        def impl(line, st, V):
            sc, stress, scratch = st.sc, st.stress, work_arrays(st)[3]
            r, z = scratch[0, :st.n + 1], scratch[1, :st.n + 1]
            nodes_into(st.q, st.n, sc[lay.R_O], sc[lay.R_I], r, z)
            stress[0], stress[1], stress[2] = elements_least_stress(
                r, z, V, st.H, st.Sig, sc[lay.LAMBDA_P], sc[lay.C10], sc[lay.C20], sc[lay.C30], sc[lay.EPS_T0])
        return impl


@njit(cache=True)
def step(fb, ib, dt, V, F):
    """One communication interval of the packed state, committed only if it succeeds
    (:func:`conedea_plant.esdirk.committed` with the paper's stage problem): advance ``dt`` [s], then
    (with ``check_tension``) refuse an end state with a stress <= 0 (the least stress is left in the
    ``stress`` segment). On failure the state (``q``, ``v``, ``a``, ``stats``, ``t``, ``h``) is as
    before the call (the Newton factor may have changed: a stale one is only slower). Returns
    ``(status, info)``."""
    return committed(state_views(fb, ib), None, dt, V, F)


@njit(cache=True)
def update_outputs(fb, ib, V, dt):
    """The output segment ``y`` of the packed state at its current state (``plant_outputs``), the
    charge at ``V``, the mean acceleration and current over the last ``dt`` (:func:`charge_outputs`)."""
    st = state_views(fb, ib)
    sc, n = st.sc, st.n
    a = work_arrays(st)[3][0]  # scratch
    output_acceleration_into(st.v, st.saved, st.a, dt, a)
    plant_outputs(st.q, st.v, a, n, sc[lay.R_O], sc[lay.R_I], st.H, st.Sig, st.Omega, st.cap, sc[lay.LAMBDA_P], st.y)
    charge_outputs(st.y, n, V, dt)


# ----------------------------------------------------------------------------- Python wrapper
STATUS_TEXT = {
    NEWTON_FAILED: "the Newton iteration of the implicit step did not converge however small the step",
    FOLDED: "element {info} folded over or reached the axis",
    NOT_FINITE: "the state became non-finite",
    TOO_MANY_STEPS: f"more than {MAX_STEPS_PER_INTERVAL} internal steps in one interval",
    LOST_TENSION: "loss of tension in element {info} (a membrane needs a stress > 0)",  # step(): the full one
}


class IntegrationError(ConedeaError, RuntimeError):
    """An interval could not be integrated; ``status`` is one of the codes of this module."""

    def __init__(self, message: str, status: int, element: int = 0):
        self.status = status
        self.element = element
        super().__init__(message)


def status_text(status: int, info: int, stress: np.ndarray) -> str:
    """What went wrong in an interval (``stress``: the packed state's least stress, for LOST_TENSION)."""
    if status == LOST_TENSION:
        return tension_message(stress[2], info, stress[0])
    return STATUS_TEXT[status].format(info=int(info))


class IntegratorState:
    """Everything :class:`DeaIntegrator` needs to continue, the packed arrays ``fb``, ``ib`` of
    :data:`conedea_plant.layout.STATE` (the attributes are views): a copy can be restored exactly."""

    def __init__(self, fb: np.ndarray, ib: np.ndarray):
        self.fb, self.ib = fb, ib
        self._views = {name: fb[sl] for name, sl in lay.state_slices(ib).items()}  # once: read per step

    def segment(self, name: str) -> np.ndarray:
        return self._views[name]

    q = property(lambda self: self._views["q"])
    v = property(lambda self: self._views["v"])
    a = property(lambda self: self._views["a"])
    stats = property(lambda self: self._views["stats"])
    jac_info = property(lambda self: self._views["jac_info"])
    def _scalar(index: int, doc: str):
        def get(self):
            return float(self.segment("scalars")[index])

        def put(self, value):
            self.segment("scalars")[index] = value

        return property(get, put, doc=doc)

    Q_el = property(lambda self: self._views["Q_el"], doc="element charges [C] (the RC line's states)")
    V_el = property(lambda self: self._views["V_el"], doc="element voltages [V] (the RC line)")
    t = _scalar(lay.T, "time of the state [s]")
    h = _scalar(lay.H_NEXT, "the internal step to try next [s]")
    del _scalar

    def copy(self) -> "IntegratorState":
        return IntegratorState(self.fb.copy(), self.ib.copy())


class DeaIntegrator:
    """Step the nonlinear plant over communication intervals (see the module docstring).

    ``rtol`` is the relative tolerance, ``h_max`` [s] the largest internal step, ``method`` a key of
    :data:`METHODS`. The state lives in the packed arrays ``fb``, ``ib`` (:data:`conedea_plant.layout.STATE`);
    ``state`` views them. ``air_loading``: the air's added mass ``M_a`` about ``air_point`` (default
    ``q0``) in the mass, ``(M + M_a) qddot = f``, with dense solves (:mod:`conedea_plant.air_time`).
    """

    def __init__(self, model: ConeDEA, q0: np.ndarray, v0: np.ndarray | None = None,
                 rtol: float = 1e-6, h_max: float = 1e-3, method: str = "esdirk3", t0: float = 0.0,
                 check_tension: bool = True, air_loading: bool = False, air_point: np.ndarray | None = None,
                 V0: float = 0.0):
        if method not in METHODS:
            raise ParameterError(f"unknown integrator method '{method}' (valid: {', '.join(METHODS)})")
        if not (np.isfinite(rtol) and RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]):
            raise ParameterError(f"relative tolerance rtol = {rtol} violates {RTOL_RANGE[0]:g} <= rtol <= {RTOL_RANGE[1]:g}")
        if not (np.isfinite(h_max) and h_max > 0.0):
            raise ParameterError(f"largest internal step h_max = {h_max} s violates h_max > 0")
        self.model = model
        #: refuse an interval that ends with a membrane stress <= 0 (LOST_TENSION): the membrane
        #: carries no compression, as on the static branch (checked at communication points)
        self.check_tension = bool(check_tension)
        self.rtol, self.h_max, self.method = float(rtol), float(h_max), method
        A, b, bhat, p, phat = METHODS[method]
        n = model.n
        self.air_loading = bool(air_loading)
        pp = model.params
        self.rc = has_resistance(pp)  # the electrodes' RC line (R_sq > 0, :mod:`conedea_plant.rc_line`)
        self.fb, self.ib = lay.state_arrays(n, A.shape[0], dense=self.air_loading, rc=self.rc)
        self._consts = (n, pp.r_o, pp.r_i, model.H, model.Sig, model.Omega, model.cap,
                        pp.lambda_p, pp.C10, pp.C20, pp.C30, pp.k_e, pp.l_e, pp.eta, pp.B_zn, model.dof)
        sc = np.zeros(len(lay.SCALARS))
        sc[lay.T], sc[lay.H_NEXT], sc[lay.RTOL], sc[lay.H_MAX] = t0, min(1e-6, self.h_max), rtol, h_max
        sc[lay.ERR_EXP] = 1.0 / (min(p, phat) + 1.0)
        sc[lay.R_O:lay.EPS_T0 + 1] = (pp.r_o, pp.r_i, pp.lambda_p, pp.C10, pp.C20, pp.C30, pp.k_e, pp.l_e,
                                      pp.eta, pp.B_zn, pp.epsilon / pp.t0**2)
        sc[lay.CHECK_TENSION] = 1.0 if check_tension else 0.0
        st = state_views.py_func(self.fb, self.ib)  # plain NumPy: compiling it costs seconds a process
        st.q[:] = np.asarray(q0, dtype=float)
        st.v[:] = 0.0 if v0 is None else np.asarray(v0, dtype=float)
        st.mass_ab[:] = model.mass.ab
        band_lu(st.mass_ab, st.mass_W, st.mass_piv)
        #: the air's added mass (N x N) [kg], or None
        self.added_mass = load_dense_mass(st, model, q0 if air_point is None else air_point) if air_loading else None
        st.A[:], st.b[:], st.bhat[:] = A, b, bhat
        st.H[:], st.Sig[:], st.Omega[:], st.cap[:] = model.H, model.Sig, model.Omega, model.cap
        st.dof[:] = model.dof
        st.sc[:] = sc
        self._views = st
        self._stress = st.stress
        self._state = IntegratorState(self.fb, self.ib)
        self._step = step
        self.last_interval = np.zeros(1)  # [last_dt]: an array, which a compiled step writes too
        if self.rc:  # the element voltages start at V0 [V] (the static equilibrium's): its step
            from .rc_line import start_line

            self._step = start_line(self, V0)

    @property
    def state(self) -> IntegratorState:
        """The current state (views of the packed arrays)."""
        return self._state

    @state.setter
    def state(self, state: IntegratorState) -> None:
        self.fb[:] = state.fb
        self.ib[:] = state.ib

    def acceleration(self, q, v, V, F) -> np.ndarray:
        """``M^-1 f(q, v, V, F)`` [m/s^2]."""
        a = np.empty(self.model.N)
        force(np.asarray(q, dtype=float), np.asarray(v, dtype=float), float(V), float(F), *self._consts, a)
        st = self._views
        if self.air_loading:
            dense_lu_solve(st.Md_lu, st.mass_pivd, a)
        else:
            band_lu_solve(st.mass_W, st.mass_piv, a)
        return a

    last_dt = property(lambda self: float(self.last_interval[0]),
                       lambda self, dt: self.last_interval.__setitem__(0, dt),
                       doc="the last committed interval [s] (0: none), for the outputs' mean acceleration")

    def step(self, dt: float, V: float, F: float = 0.0) -> None:
        """Advance ``dt`` [s] at constant ``V`` [V], ``F`` [N] (:func:`step`); raises
        :class:`IntegrationError`. On failure the state is left as it was before the call."""
        status, info = self._step(self.fb, self.ib, dt, V, F)
        if status != OK:
            raise self.failure(status, info, dt, V, F)
        self.last_dt = float(dt)

    def failure(self, status: int, info: int, dt: float, V: float, F: float) -> IntegrationError:
        """The error of a failed interval of ``dt`` [s] from the current state (its ``status``,
        ``info``; the state is as before the interval)."""
        t = self._views.sc[lay.T]
        return IntegrationError(f"at t = {t + dt if status == LOST_TENSION else t:.9g} s, "
                                f"V = {V:.6g} V, F_ext = {F:.6g} N: "
                                + status_text(status, info, self._stress), status, int(info))

    def outputs(self, dt: float | None = None) -> dict[str, np.ndarray]:
        """Per-element radiator inputs and node motion at the current state (:func:`plant_outputs`)."""
        n = self.model.n
        out = {k: np.empty(n) for k in ("normal_acceleration", "area", "r_mid", "z_mid")}
        nodes = {k: np.empty(n + 1) for k in ("r", "z", "vr", "vz")}
        p, st = self.model.params, self._views
        a = output_acceleration(st.v, st.saved, st.a, float(self.last_dt if dt is None else dt))
        element_outputs(st.q, st.v, a, n, p.r_o, p.r_i, out["normal_acceleration"], out["area"],
                        out["r_mid"], out["z_mid"], nodes["r"], nodes["z"], nodes["vr"], nodes["vz"])
        out.update(nodes)
        return out

    def plant_outputs(self, y: np.ndarray, dt: float | None = None) -> None:
        """Fill ``y`` (:func:`output_size`); the mean acceleration over ``dt`` (default :attr:`last_dt`)."""
        c, st = self._consts, self._views
        a = output_acceleration(st.v, st.saved, st.a, float(self.last_dt if dt is None else dt))
        plant_outputs(st.q, st.v, a, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], y)
