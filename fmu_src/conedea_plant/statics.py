r"""Static equilibria, continuation and the force-displacement curve (Sect. 4.1, Figs. 2a-b).

A static equilibrium at voltage ``V`` and disc force ``F`` is a stationary point of the potential
``Pi(q) = U_m(q) - V^2 C(q)/2 - F z_n`` (Eq. 10 with ``qdot = 0``):

    g(q) = grad U_m - (V^2/2) grad C - F e_n = 0,      stable iff  K = Hess Pi  is positive definite
    (K is the stiffness of Eq. 18).

It is found by Newton's method with a backtracking line search on ``|g|`` (steps that leave the
model's domain are shortened too), converged to ``|g|_inf <= tol * F_ref`` with the reference force
``F_ref`` = the largest pre-stretch tension force of an element, ``Omega Psi_1(lambda_p, lambda_p)
lambda_p / H`` (about the membrane tension times the circumference).

Path from the unloaded flat state (an exact equilibrium when ``V = F = 0`` and the spring is slack):
1. load continuation ``s: 0 -> 1`` on the spring pre-load and the disc force. Since
   ``k_e (l_e - z_n)`` splits into ``k_e l_e`` and ``-k_e z_n``, the loaded potential at ``s`` is
   ``Pi`` with the force ``F_s = s F - (1 - s) k_e l_e``: the spring pre-load grows as a load;
2. voltage continuation ``0 -> V`` at full load.
Each continuation step predicts by the secant through the last two solutions and corrects by
Newton; a failed step is halved. The stiffness is checked positive definite (banded Cholesky) and
every element checked to stay in tension at every accepted step. A voltage step that cannot be taken
however small marks a limit point (the electromechanical instability); the error names the voltage
reached and the reason.

Breakdown (beyond the paper, Sect. 5): the field through element k is ``E_k = V lambda_1k lambda_2k
/ t0`` (the thickness of an incompressible membrane is ``t0 / (lambda_1 lambda_2)``); the breakdown
voltage of the static branch is where ``max_k E_k(q(V)) = E_b``, bracketed by 0 V and the limit point
and pinned by bisection.

Force-displacement (Fig. 2b): the disc held at ``z_n`` (displacement control), the other
coordinates in equilibrium; the force that holds it is ``F = d(U_m - V^2 C/2)/dz_n``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .banded import Band
from .errors import EquilibriumError
from .kernels import yeoh_terms
from .model import ConeDEA

RELATIVE_TOLERANCE = 1e-10
MAX_NEWTON_ITERATIONS = 40


@dataclass(frozen=True)
class Equilibrium:
    """A stable static equilibrium of the cone DEA."""

    model: ConeDEA
    q: np.ndarray  # interleaved coordinates [m]
    voltage: float  # [V]
    force: float  # external disc force [N]
    relative_residual: float  # |g|_inf / F_ref
    iterations: int  # Newton iterations of the last solve

    @property
    def z_disc(self) -> float:
        """Disc position ``z_n`` [m]."""
        return float(self.q[self.model.disc])

    @property
    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Edge coordinates ``r[0..n]``, ``z[0..n]`` [m]."""
        return self.model.nodes(self.q)

    @property
    def stretches(self) -> tuple[np.ndarray, np.ndarray]:
        return self.model.stretches(self.q)

    @property
    def capacitance(self) -> float:
        """``C`` [F]."""
        return self.model.capacitance(self.q)

    def stiffness(self) -> Band:
        """``K = Hess U_m - V^2/2 Hess C`` (Eq. 18) at this equilibrium."""
        return self.model.potential(self.q, self.voltage, self.force)[2]


def reference_force(model: ConeDEA) -> float:
    """The largest pre-stretch tension force of an element [N] (the residual's scale)."""
    p = model.params
    lam = np.full(1, p.lambda_p)
    _, dpsi, _ = yeoh_terms(lam, lam, p.C10, p.C20, p.C30)
    return float(np.max(model.Omega * dpsi[0, 0] * p.lambda_p / model.H))


def newton(model: ConeDEA, q0: np.ndarray, V: float, F: float, fix_disc: bool = False,
           tol: float = RELATIVE_TOLERANCE, max_iter: int = MAX_NEWTON_ITERATIONS):
    """Newton with a backtracking line search on ``|g|``.

    With ``fix_disc`` the disc coordinate stays at ``q0``'s value (displacement control).
    Returns ``(q, relative_residual, iterations)`` or None if it does not converge.
    """
    free = model.N - 1 if fix_disc else model.N
    scale = reference_force(model)
    q = np.array(q0, dtype=float)
    if model.geometry_problem(q) is not None:
        return None
    _, g, K = model.potential(q, V, F)
    res = np.max(np.abs(g[:free])) / scale
    for it in range(max_iter + 1):
        if res <= tol:
            return q, res, it
        if it == max_iter or free == 0:
            break
        Kf = K.submatrix(free) if fix_disc else K
        try:
            step = -Kf.solve(g[:free])
        except (np.linalg.LinAlgError, ValueError):
            return None
        if not np.all(np.isfinite(step)):
            return None
        norm0 = np.linalg.norm(g[:free])
        alpha = 1.0
        while alpha > 1e-6:
            trial = q.copy()
            trial[:free] += alpha * step
            if model.geometry_problem(trial) is None:
                g_trial = model.potential(trial, V, F, want_hessian=False)[1]
                if np.linalg.norm(g_trial[:free]) <= (1.0 - 1e-4 * alpha) * norm0:
                    break
            alpha *= 0.5
        else:
            # No decrease along the Newton direction: at round-off level we are done, else failure.
            return (q, res, it) if res <= 100 * tol else None
        q = trial
        _, g, K = model.potential(q, V, F)
        res = np.max(np.abs(g[:free])) / scale
    return None


def _stability_problem(model: ConeDEA, q: np.ndarray, V: float, F: float, fix_disc: bool) -> str | None:
    """Why an equilibrium is not a valid stable one (indefinite K, lost tension), or None."""
    K = model.potential(q, V, F)[2]
    if fix_disc:
        K = K.submatrix(model.N - 1)
    if K.size and not K.is_positive_definite():
        return "the stiffness K is no longer positive definite (electromechanical instability)"
    return model.tension_problem(q, V)


def continuation(model: ConeDEA, q_start: np.ndarray, s_start: float, s_end: float,
                 load: Callable[[float], tuple[float, float, float | None]], what: str,
                 fix_disc: bool = False, first_step: float | None = None):
    """Follow the equilibrium from ``s_start`` to ``s_end``.

    ``load(s)`` gives ``(V, F, z_disc)`` at ``s`` (``z_disc`` None unless the disc is held).
    Returns ``(q, relative_residual, iterations)``; raises :class:`EquilibriumError` where the
    path ends, naming ``what`` (a formatter of ``s``).
    """
    span = s_end - s_start
    if span == 0.0:  # nothing to follow: polish the start and report its residual
        V, F, _ = load(s_start)
        result = newton(model, q_start, V, F, fix_disc=fix_disc)
        if result is None:
            raise EquilibriumError(f"the start is no equilibrium at {what(s_start)}", None)
        return result
    s, q = s_start, np.array(q_start, dtype=float)
    s_prev, q_prev = None, None
    ds = span if first_step is None else np.copysign(min(abs(first_step), abs(span)), span)
    # the smallest step relative to the path followed so far (and the first step), not to the
    # whole span: a far target (V = 1e308) must not make the steps near the limit point too coarse
    first = abs(ds)
    last = (q, 0.0, 0)
    reason = None
    while (s_end - s) * np.sign(span) > 0:
        ds = np.copysign(min(abs(ds), abs(s_end - s)), span)
        s_try = s + ds
        guess = q if s_prev is None else q + (q - q_prev) * (ds / (s - s_prev))
        V, F, z_disc = load(s_try)
        if z_disc is not None:
            guess = guess.copy()
            guess[model.disc] = z_disc
        if model.geometry_problem(guess) is not None:
            guess = q.copy()
            if z_disc is not None:
                guess[model.disc] = z_disc
        result = newton(model, guess, V, F, fix_disc=fix_disc)
        if result is not None:
            reason = _stability_problem(model, result[0], V, F, fix_disc)
            if reason is not None:
                result = None
        if result is None:
            ds *= 0.5
            # the smallest step: relative to the path, and a few doubles at s at least (a step s + ds
            # that rounds to s would repeat forever: limits --tolerance 1e-300 hung there)
            if abs(ds) < max(1e-7 * min(abs(span), max(abs(s - s_start), first)), 4.0 * np.spacing(abs(s))):
                if reason is None:
                    problem = model.geometry_problem(guess)
                    reason = (problem if problem else
                              "no equilibrium nearby (a limit point: the electromechanical instability)")
                V_reached = load(s)[0]
                raise EquilibriumError(f"no stable equilibrium beyond {what(s)}: {reason}", V_reached)
            continue
        s_prev, q_prev = s, q
        s, q = s_try, result[0]
        last = result
        if result[2] <= 4:
            ds *= 2.0
    return last


def equilibrium(model: ConeDEA, V: float = 0.0, F: float = 0.0, start: Equilibrium | None = None) -> Equilibrium:
    """The stable static equilibrium at voltage ``V`` [V] and disc force ``F`` [N].

    Reached by continuation from ``start`` (an equilibrium at the same ``F``) or from the flat
    unloaded state; raises :class:`EquilibriumError` past a limit point or on loss of tension.
    """
    if not (np.isfinite(V) and np.isfinite(F)):
        raise EquilibriumError(f"voltage V = {V} and force F = {F} must be finite", None)
    if start is None or start.force != F:
        k_e, l_e = model.params.k_e, model.params.l_e
        q, _, _ = continuation(
            model, model.flat_state(), 0.0, 1.0,
            lambda s: (0.0, s * F - (1.0 - s) * k_e * l_e, None),
            lambda s: f"{100 * s:.3g} % of the spring pre-load and disc force at V = 0 V",
            first_step=0.25)
        V_start = 0.0
    else:
        q, V_start = start.q, start.voltage
    V_step = 250.0 if abs(V - V_start) > 250.0 else None
    q, res, it = continuation(model, q, V_start, V, lambda v: (v, F, None),
                              lambda v: f"V = {v:.6g} V", first_step=V_step)
    return Equilibrium(model, q, float(V), float(F), float(res), int(it))


def force_displacement(model: ConeDEA, V: float, z_disc: np.ndarray, start: Equilibrium | None = None) -> np.ndarray:
    """Disc force [N] that holds the disc at each ``z_disc`` [m] at voltage ``V`` (Fig. 2b).

    From the free equilibrium at ``V`` the disc position is stepped outwards to each requested
    value in turn (continuation in ``z_n``), the membrane in equilibrium at every point.
    """
    z_disc = np.asarray(z_disc, dtype=float)
    if not np.all(np.isfinite(z_disc)):
        raise EquilibriumError("the disc positions z_disc must be finite", None)
    eq = start if (start is not None and start.voltage == V and start.force == 0.0) else equilibrium(model, V)
    z0 = eq.z_disc
    forces = np.empty_like(z_disc)
    order = np.argsort(z_disc)
    above = [i for i in order if z_disc[i] >= z0]
    below = [i for i in order[::-1] if z_disc[i] < z0]
    for branch in (above, below):
        q, z_here = eq.q, z0
        for i in branch:
            target = z_disc[i]
            q, _, _ = continuation(
                model, q, z_here, target, lambda z: (V, 0.0, z),
                lambda z: f"z_disc = {z * 1e3:.6g} mm at V = {V:.6g} V", fix_disc=True)
            z_here = target
            g = model.potential(q, V, 0.0, want_hessian=False)[1]
            forces[i] = g[model.disc]
    return forces


@dataclass(frozen=True)
class LimitPoint:
    """The largest voltage with a stable static equilibrium, and what ends the path there."""

    voltage: float  # [V], to within ``tolerance``
    tolerance: float  # [V]
    reason: str
    last: Equilibrium  # the stable equilibrium at ``voltage``


def limit_point(model: ConeDEA, F: float = 0.0, v_max: float = 1e6, tolerance: float = 0.5) -> LimitPoint:
    """Find the end of the stable branch of static equilibria in the voltage (Sect. 4.1).

    The continuation in V (:func:`equilibrium`) stops where the branch ends and names the voltage it
    reached; bisection between that voltage and the first one refused then pins the limit to
    ``tolerance`` [V], or to adjacent doubles for a finer one (the result's ``tolerance`` says which).
    """
    try:
        eq = equilibrium(model, v_max, F)
        raise EquilibriumError(f"no limit point below {v_max:g} V (the equilibrium at {v_max:g} V is stable)",
                               eq.voltage)
    except EquilibriumError as exc:
        if exc.voltage_reached is None or exc.voltage_reached >= v_max:
            raise
        reason = str(exc).split(": ", 1)[-1]
        lo = equilibrium(model, exc.voltage_reached, F)
    hi = lo.voltage + max(1.0, 0.02 * lo.voltage)
    while True:  # a first refused voltage above the last stable one
        try:
            lo = equilibrium(model, hi, F, start=lo)
            hi = lo.voltage + max(1.0, 0.02 * lo.voltage)
        except EquilibriumError as exc:
            reason = str(exc).split(": ", 1)[-1]
            break
    while hi - lo.voltage > tolerance:
        mid = 0.5 * (lo.voltage + hi)
        if not lo.voltage < mid < hi:  # adjacent doubles: a tolerance finer than the voltage's resolution
            break
        try:
            lo = equilibrium(model, mid, F, start=lo)
        except EquilibriumError as exc:
            reason = str(exc).split(": ", 1)[-1]
            hi = mid
    return LimitPoint(lo.voltage, hi - lo.voltage, reason, lo)


def breakdown_voltage(model: ConeDEA, limit: LimitPoint, F: float = 0.0, tolerance: float = 0.5) -> float | None:
    """The voltage [V] where the largest field of the static profile reaches ``E_b``, to within
    ``tolerance``, or None when ``E_b = 0`` (no check) or the field stays below it up to the limit."""
    E_b = model.params.breakdown_field
    def field(eq: Equilibrium) -> float:
        return float(np.max(model.element_fields(eq.q, eq.voltage)))
    if not np.isfinite(E_b) or field(limit.last) < E_b:
        return None
    lo, hi = equilibrium(model, 0.0, F), limit.last.voltage
    while hi - lo.voltage > tolerance and lo.voltage < 0.5 * (lo.voltage + hi) < hi:  # (as limit_point)
        mid = equilibrium(model, 0.5 * (lo.voltage + hi), F, start=lo)
        if field(mid) < E_b:
            lo = mid
        else:
            hi = mid.voltage
    return 0.5 * (lo.voltage + hi)
