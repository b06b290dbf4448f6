r"""Periodic steady state of the nonlinear plant by harmonic balance, and its radiated pressure.

Under a T-periodic voltage ``V(t)`` (``T = 1/f``) the steady state of Eq. 10,

    M qddot = f(q, qdot, V(t), F),

is sought as a truncated Fourier series with ``H`` harmonics, ``q(t) = E(t) C`` with the basis
``E = [1, cos(w t), sin(w t), ..., cos(H w t), sin(H w t)]`` and coefficients ``C`` ((2H+1) x N).
Rates and accelerations are ``E D C`` and ``E D^2 C`` with the derivative matrix ``D``
(``a_h' = h w b_h``, ``b_h' = -h w a_h``). The residual is collocated at ``m >= 4H`` uniform times
and projected back onto the basis (``P = (E^T E)^-1 E^T``, the discrete Fourier projection):

    R(C) = P [ E D^2 C M^T - f(E C, E D C, V) ] = 0                          ((2H+1) N equations)
    dR/dC = M (x) D^2 - sum_m P_am (df/dq_m E_mb + df/dv_m (E D)_mb)           (Newton's matrix)

The voltage enters Eq. 10 only through ``V^2``, so the path from a static state is a homotopy in
``V^2``: ``V_s^2(t) = (1 - s) mean(V^2) + s V(t)^2``, ``s: 0 -> 1``, starting from the static
equilibrium at ``sqrt(mean V^2)`` (a constant series), with halved steps where Newton fails.
A converged series is checked for membrane tension over the period (the membrane carries no
compression; the static branch ends where a stress vanishes, :mod:`conedea_plant.statics`) and
refused with the element, time and voltage where a stress is not positive. The peak field over the
period, ``max V lambda_1 lambda_2 / t0``, is reported for the breakdown margin (``E_b``).

The pressure of the steady state uses the same radiator as the time-domain co-simulation (Eqs.
11-14 with the geometry of each instant and exact retarded times, :func:`radiator.retarded_pressure`),
evaluated from the Fourier series on a fine grid of samples; its harmonics then give the THD (Eq. 20).

With the electrodes' RC line (``R_sq > 0``) the element voltages' harmonics are unknowns too and
the voltage is the amplifier's open-circuit one (:mod:`conedea_plant.periodic_rc`; the homotopy then
runs linearly in the voltage, the line being linear in it; banded Newton matrix of block bandwidth 4, or
dense).

Cost: a Newton step costs ``m`` compiled force-Jacobian evaluations and a banded LU of size
``(2H+1) N`` with ``4(2H+1) - 1`` diagonals either side (the harmonics of one coordinate side by side,
:mod:`conedea_plant.periodic_newton`): O(n H^3) time and O(n H^2) memory per Newton step, so that
n = 800 runs in seconds (``linear_solver="dense"`` keeps the O(n^3 H^3) dense solve as the
reference). Accuracy is set by ``H`` (the THD uses harmonics up to 10; the default 16 carries the
series well beyond) and is checked by doubling it; the discretisation error of the THD falls as
``n^-2`` (tests/test_periodic_banded.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .distortion import Harmonics, harmonics
from .electrodes import has_resistance
from .elements import electric_field, longest_sound_delay, tension_message
from .errors import ConedeaError
from .model import ConeDEA
from .periodic_newton import LINEAR_SOLVERS, Collocation
from .radiator import element_histories, retarded_pressure
from .statics import equilibrium, reference_force

VoltageFunction = Callable[[np.ndarray], np.ndarray]


class PeriodicError(ConedeaError, RuntimeError):
    """No periodic steady state was found (the drive is too strong, or the series too short)."""


#: the most memory [bytes] a steady state may take (as the modes' bound): the Newton system grows as
#: ``m K^2`` in the harmonics (``K = 2H + 1``; 300 harmonics took 13.8 GB) and as ``K^2 N`` in the
#: elements, the pressure's history with the frequency (it covers the sound's longest delay,
#: ``h_r / c0`` = 2.9 ms, in samples of the period: 1e8 Hz asked for 40 GB); beyond this bound the
#: request is refused before the work
MEMORY_BUDGET = 2.0e9
#: samples per period of the pressure (:meth:`PeriodicSolution.pressure`)
PRESSURE_SAMPLES = 512


def pressure_history(model: ConeDEA, frequency: float, samples_per_period: int = PRESSURE_SAMPLES) -> tuple[int, int]:
    """The periods before ``t = 0`` and the samples of the motion's history the retarded pressure at
    ``frequency`` [Hz] needs."""
    p = model.params
    periods_before = int(np.ceil(longest_sound_delay(p.r_o, p.h_r, p.l_e, p.c0) / (1.0 / frequency))) + 1
    return periods_before, (periods_before + 2) * samples_per_period


def check_pressure_memory(model: ConeDEA, frequency: float, harmonics_count: int,
                          samples_per_period: int = PRESSURE_SAMPLES) -> None:
    """Refuse a pressure whose history would not fit :data:`MEMORY_BUDGET` (one line)."""
    periods, samples = pressure_history(model, frequency, samples_per_period)
    # the basis of the series (2H + 1 columns), the coordinates and accelerations (N each) and four
    # element histories (n each), in doubles, at every sample
    need = 8.0 * samples * (2 * harmonics_count + 1 + 2 * model.N + 4 * model.n)
    if need > MEMORY_BUDGET:
        top = frequency * MEMORY_BUDGET / need
        raise PeriodicError(f"frequency = {frequency:g} Hz: the pressure needs the motion over the sound's delay of "
                            f"{periods} periods ({samples:.3g} samples, {need / 1e9:.3g} GB), more than the bound of "
                            f"{MEMORY_BUDGET / 1e9:g} GB: ask for at most about {top:.3g} Hz")


def check_newton_memory(model: ConeDEA, harmonics_count: int, time_points: int, dense: bool) -> None:
    """Refuse a balance whose Newton system would not fit :data:`MEMORY_BUDGET` (one line naming
    the harmonics and the elements): the projected products ``G`` (``2 m K^2`` doubles, twice while
    built), the summed force terms and the band of the matrix (``19 K^2 N``, banded) or the whole
    matrix (``(K N)^2``, dense), the force derivatives (``14 m N``)."""
    K, N, m = 2 * harmonics_count + 1, model.N, time_points
    need = 8.0 * (4.0 * m * K * K + (float(K * N) ** 2 if dense else 19.0 * K * K * N) + 14.0 * m * N)
    if need > MEMORY_BUDGET:
        raise PeriodicError(f"harmonics = {harmonics_count} with n = {model.n} elements: the Newton system of the "
                            f"periodic steady state needs {need / 1e9:.3g} GB, more than the bound of "
                            f"{MEMORY_BUDGET / 1e9:g} GB: ask for fewer harmonics or elements")


@dataclass(frozen=True)
class PeriodicSolution:
    """A periodic steady state ``q(t) = E(t) C``."""

    model: ConeDEA
    frequency: float  # [Hz]
    coefficients: np.ndarray  # (2H+1, N): [mean, a_1, b_1, ..., a_H, b_H]
    voltage: VoltageFunction
    relative_residual: float
    newton_iterations: int
    #: (2H+1, n): the element voltages' series with the electrodes' RC line (R_sq > 0), else None
    element_voltages: np.ndarray | None = None

    @property
    def harmonics_count(self) -> int:
        return (self.coefficients.shape[0] - 1) // 2

    def _basis(self, t: np.ndarray, order: int) -> np.ndarray:
        return basis(np.asarray(t, dtype=float), self.harmonics_count, 2 * np.pi * self.frequency, order)

    def coordinates(self, t: np.ndarray) -> np.ndarray:
        """q(t) (len(t), N) [m]."""
        return self._basis(t, 0) @ self.coefficients

    def rates(self, t: np.ndarray) -> np.ndarray:
        return self._basis(t, 1) @ self.coefficients

    def accelerations(self, t: np.ndarray) -> np.ndarray:
        return self._basis(t, 2) @ self.coefficients

    def peak_field(self, samples_per_period: int = 512) -> tuple[float, int, float]:
        """The largest field ``V lambda_1 lambda_2 / t0`` [V/m] over one period and all elements,
        with the element (1-based) and the time [s] where it occurs (compare with ``E_b``)."""
        t = np.arange(samples_per_period) / (samples_per_period * self.frequency)
        Q, V = self.coordinates(t), np.asarray(self.voltage(t), dtype=float)[:, None]
        if self.element_voltages is not None:  # each element's own voltage (the RC line)
            V = self._basis(t, 0) @ self.element_voltages
        model, p = self.model, self.model.params
        r, z = model.nodes_many(Q)
        lam1 = p.lambda_p * np.hypot(np.diff(r, axis=1), np.diff(z, axis=1)) / model.H
        lam2 = p.lambda_p * (r[:, :-1] + r[:, 1:]) / model.Sig
        E = electric_field.py_func(V, lam1, lam2, p.t0)  # (samples, n); NumPy (inline only: it has no cache)
        j, k = np.unravel_index(int(np.argmax(E)), E.shape)
        return float(E[j, k]), int(k) + 1, float(t[j])

    def pressure(self, samples_per_period: int = PRESSURE_SAMPLES, disc: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """On-axis pressure [Pa] over one period ``t in [0, T)``, exact retarded times."""
        p = self.model.params
        T = 1.0 / self.frequency
        check_pressure_memory(self.model, self.frequency, self.harmonics_count, samples_per_period)
        periods_before = pressure_history(self.model, self.frequency, samples_per_period)[0]
        dt = T / samples_per_period
        k = np.arange(-periods_before * samples_per_period, 2 * samples_per_period)
        t_hist = k * dt
        Q, Qdd = self.coordinates(t_hist), self.accelerations(t_hist)
        hist = element_histories(self.model, Q, Qdd)
        t_eval = np.arange(samples_per_period) * dt
        kwargs = {}
        if disc:
            kwargs = dict(disc_velocity=-self.rates(t_hist)[:, self.model.disc], z_disc=hist.z_disc,
                          disc_radius=p.r_i)
        pressure = retarded_pressure(t_hist, hist.normal_acceleration, hist.area, hist.r_mid, hist.z_mid,
                                     t_eval, p.h_r, p.rho0, p.c0, cubic=True, **kwargs)
        return t_eval, pressure

    def pressure_harmonics(self, count: int = 10, samples_per_period: int = 512, disc: bool = False) -> Harmonics:
        t, pressure = self.pressure(samples_per_period, disc)
        return harmonics(t, pressure, self.frequency, count)


def basis(t: np.ndarray, H: int, omega: float, order: int = 0) -> np.ndarray:
    """The Fourier basis (len(t), 2H+1) or its ``order``-th time derivative."""
    h = np.arange(1, H + 1)
    phase = np.outer(t, h * omega)
    out = np.empty((t.size, 2 * H + 1))
    out[:, 0] = 1.0 if order == 0 else 0.0
    c, s = np.cos(phase), np.sin(phase)
    w = (h * omega) ** order
    # d^k/dt^k cos = w^k cos(phase + k pi/2), likewise for sin
    shift = order * np.pi / 2
    out[:, 1::2] = w * (c * np.cos(shift) - s * np.sin(shift))
    out[:, 2::2] = w * (s * np.cos(shift) + c * np.sin(shift))
    return out


def _derivative_matrix(H: int, omega: float) -> np.ndarray:
    D = np.zeros((2 * H + 1, 2 * H + 1))
    for h in range(1, H + 1):
        D[2 * h - 1, 2 * h] = h * omega  # (a_h)' = h w b_h
        D[2 * h, 2 * h - 1] = -h * omega  # (b_h)' = -h w a_h
    return D


def periodic_steady_state(model: ConeDEA, voltage: VoltageFunction, frequency: float, harmonics_count: int = 16,
                          time_points: int | None = None, force: float = 0.0, tol: float = 1e-9,
                          max_iter: int = 30, linear_solver: str = "banded",
                          air_loading: bool = False) -> PeriodicSolution:
    """The periodic steady state under the T-periodic ``voltage(t)`` [V] at ``frequency`` [Hz].

    ``linear_solver``: ``"banded"`` (O(n) per Newton step, :mod:`conedea_plant.periodic_newton`) or
    ``"dense"`` (the O(n^3) reference). ``air_loading``: the air's radiation impedance on every
    harmonic, ``S_h = j h w A^T Z(h w) A`` about the static equilibrium at ``sqrt(mean V^2)``
    (:mod:`conedea_plant.air_loading`; acoustics is linear, its geometry fixed), with the dense solve.
    """
    if not (np.isfinite(frequency) and frequency > 0):
        raise PeriodicError(f"frequency = {frequency} Hz must be positive and finite")
    H = int(harmonics_count)
    if H < 1:
        raise PeriodicError(f"harmonics_count = {H} must be >= 1")
    m = int(time_points or 4 * H)
    if m < 2 * H + 1:
        raise PeriodicError(f"time_points = {m} must be >= 2 H + 1 = {2 * H + 1}")
    if linear_solver not in LINEAR_SOLVERS:
        raise PeriodicError(f"unknown linear solver '{linear_solver}' (choose {', '.join(LINEAR_SOLVERS)})")
    # before the work: the Newton system, and the pressure that follows every solve
    check_newton_memory(model, H, m, air_loading and not has_resistance(model.params))
    check_pressure_memory(model, frequency, H)
    t = np.arange(m) / (m * frequency)
    V = np.asarray(voltage(t), dtype=float)
    if V.shape != t.shape or not np.all(np.isfinite(V)):
        raise PeriodicError("the voltage function must return finite values, one per time")
    v2 = V**2
    v2_mean = float(np.mean(v2))
    scale = reference_force(model)
    C = np.zeros((2 * H + 1, model.N))
    C[0] = equilibrium(model, np.sqrt(v2_mean), force).q
    if has_resistance(model.params):
        if air_loading:
            raise PeriodicError("air_loading with R_sq, R_s > 0: the periodic solver has the air load or the "
                                "electrodes' RC line, not both together (the linear analysis has both)")
        return _line_steady_state(model, voltage, frequency, H, m, force, tol, max_iter, C[0], V, scale,
                                  linear_solver)
    air = None
    if air_loading:
        from .air_loading import air_load

        air = air_load(model, C[0]).dynamic_stiffness(2 * np.pi * frequency * np.arange(1, H + 1))
        linear_solver = "dense"
    colloc, t = collocation(model, frequency, H, m, force, linear_solver, air)

    C, res, it = _continuation(colloc, C, lambda s: np.sqrt(np.maximum((1 - s) * v2_mean + s * v2, 0.0)),
                               scale, tol, max_iter, H, frequency)
    problem = _tension_problem(colloc, C, voltage, frequency, 4 * m)
    if problem is not None:
        raise PeriodicError(f"the periodic steady state at {frequency:g} Hz leaves the model's domain: {problem}")
    return PeriodicSolution(model, float(frequency), C, voltage, float(res), int(it))


def _continuation(colloc, C, volts_at, scale: float, tol: float, max_iter: int, H: int, frequency: float):
    """Newton along the homotopy ``volts_at(s)``, ``s: 0 -> 1``, with halved steps where it fails:
    ``(C, residual, iterations)``."""
    s, ds = 0.0, 1.0
    result = (C, 0.0, 0)
    while s < 1.0:
        s_try = min(1.0, s + ds)
        volts = volts_at(s_try)
        attempt = _newton(colloc, result[0], volts, scale, tol, max_iter)
        if attempt is None:
            ds *= 0.5
            if ds < 1e-3:
                raise PeriodicError(
                    f"no periodic steady state with {H} harmonics beyond {100 * s:.3g} % of the drive at "
                    f"{frequency:g} Hz (an element leaves the model's domain, or the series is too short)")
            continue
        s, result = s_try, attempt
        if attempt[2] <= 3:
            ds *= 2.0
    return result


def _line_steady_state(model, voltage, frequency, H, m, force, tol, max_iter, q0, V, scale, linear_solver):
    """The balance with the electrodes' RC line (:mod:`conedea_plant.periodic_rc`): the element
    voltages' harmonics solved with the motion's, along the homotopy ``(1 - s) V_c + s V_a(t)`` from
    the static state at the constant ``V_c = sqrt(mean V_a^2)``."""
    from .electrodes import element_capacitance_gradients, line_problem
    from .periodic_rc import LineCollocation

    if line_problem(model.params) is not None:
        raise PeriodicError(line_problem(model.params))

    omega = 2 * np.pi * frequency
    t = np.arange(m) / (m * frequency)
    E0 = basis(t, H, omega, 0)
    D = _derivative_matrix(H, omega)
    P = np.linalg.solve(E0.T @ E0, E0.T)
    Vc = float(np.sqrt(np.mean(V**2)))
    colloc = LineCollocation(model, E0, E0 @ D, P, D, force, omega, Vc, scale,
                             float(element_capacitance_gradients(model, q0)[0].sum()), linear_solver)
    X = np.zeros((2 * H + 1, model.N + model.n))
    X[0, :model.N], X[0, model.N:] = q0, Vc
    X, res, it = _continuation(colloc, X, lambda s: (1 - s) * Vc + s * V, scale, tol, max_iter, H, frequency)
    C, CU = X[:, :model.N], X[:, model.N:]
    ts = np.arange(4 * m) / (4 * m * frequency)
    Eh = basis(ts, H, omega)
    stress, k, direction, j = colloc.least_stress(Eh @ C, Eh @ CU)
    if not stress > 0.0:
        raise PeriodicError(f"the periodic steady state at {frequency:g} Hz leaves the model's domain: "
                            + tension_message(direction, k, stress) + f" at t = {ts[j]:.4g} s: the drive is too strong")
    return PeriodicSolution(model, float(frequency), C, voltage, float(res), int(it), CU)


def collocation(model: ConeDEA, frequency: float, harmonics_count: int, time_points: int, force: float = 0.0,
                linear_solver: str = "banded", air: np.ndarray | None = None) -> tuple[Collocation, np.ndarray]:
    """The residual and Newton steps of the balance with ``harmonics_count`` harmonics collocated at
    ``time_points`` uniform times over one period (returned too) [s]."""
    omega = 2 * np.pi * frequency
    t = np.arange(time_points) / (time_points * frequency)
    E0 = basis(t, harmonics_count, omega, 0)
    D = _derivative_matrix(harmonics_count, omega)
    P = np.linalg.solve(E0.T @ E0, E0.T)
    return Collocation(model, E0, E0 @ D, P, D @ D, force, linear_solver, air), t


def _newton(colloc: Collocation, C: np.ndarray, volts: np.ndarray, scale: float, tol: float, max_iter: int):
    """Newton's method with a backtracking line search on ``|R|``: (C, |R|_inf / F_ref, iterations),
    or None if it fails (a state leaves the domain, no descent, or ``max_iter`` reached)."""
    R = colloc.residual(C, volts)
    if R is None:
        return None
    for it in range(max_iter + 1):
        res = np.max(np.abs(R)) / scale
        if res <= tol:
            return C, res, it
        if it == max_iter:
            return None
        step = colloc.newton_step(C, volts, R)
        if step is None:
            return None
        norm0 = np.linalg.norm(R)
        alpha = 1.0
        while alpha > 1e-4:
            trial = C - alpha * step
            R_trial = colloc.residual(trial, volts)
            if R_trial is not None and np.linalg.norm(R_trial) < (1 - 1e-4 * alpha) * norm0:
                break
            alpha *= 0.5
        else:
            return None
        C, R = trial, R_trial
    return None


def _tension_problem(colloc: Collocation, C: np.ndarray, voltage: VoltageFunction, frequency: float,
                     samples: int) -> str | None:
    """Where the steady state ``E(t) C`` loses membrane tension over one period, or None.

    The membrane model carries no compression (like the static branch, which ends where a stress
    vanishes): a series that solves Eq. 10 through compressed states is no valid steady state.
    Checked on ``samples`` uniform times (finer than the collocation grid).
    """
    H = (C.shape[0] - 1) // 2
    t = np.arange(samples) / (samples * frequency)
    Q = basis(t, H, 2 * np.pi * frequency) @ C
    V = np.asarray(voltage(t), dtype=float)
    s, k, direction, j = colloc.least_stress(Q, V)
    if s > 0.0:
        return None
    return tension_message(direction, k, s) + f" at t = {t[j]:.4g} s (V = {V[j]:.6g} V): the drive is too strong"
