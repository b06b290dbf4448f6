r"""Linear analysis of the cone DEA about a bias (Sect. 4.2, Eqs. 11-15 and 17-19, Fig. 4).

The linearised plant of Eq. 18 (forcing ``d_V = V0 dC/dq``, misprint 3 of docs/model.md) is
taken from :func:`conedea_plant.linear.linearize`,

    M dq'' + B dq' + K dq = d_V dV + e_n dF,

and turned into python-control objects a control engineer can keep working with:

State space (:meth:`LinearPlant.state_space`), ``x = [dq, dv]`` (``dv = dq'``), ``u = [dV, dF]``:

    A = [[0, I], [-M^-1 K, -M^-1 B]],   B_u = [[0], [M^-1 [d_V, e_n]]]

    outputs  dz_disc = dq_n                          disc displacement [m]
             v_r[j], v_z[j] = dv                     node velocities [m/s]
             v_n[k] = (A_n dv)_k                     element normal velocities [m/s] (towards the listener)
             Q = sum_k S_k v_n[k] (- pi r_i^2 v_z[n]) volume velocity [m^3/s] (disc term with ``disc``)
             i_mot = V0 (dC/dq) . dv = d_V . dv      motional current [A]

The current ``i = d(CV)/dt`` linearises to ``i = C0 dV' + V0 (dC/dq) . dq'``. Its first term is the
derivative of the input, which no proper state space has; the state space therefore outputs the
*motional* current ``i_mot`` only, and the admittance the amplifier sees is built explicitly as
``Y(s) = C0 s + G_{i_mot,dV}(s)`` (:meth:`LinearPlant.admittance`, :meth:`LinearPlant.admittance_response`).
(The coefficient ``V0 dC/dq`` of the motional current is the forcing vector ``d_V``: the
electromechanical coupling is reciprocal.)

Transfer functions: :func:`transfer_function` (``control.ss2tf``, only for small state counts, where
the characteristic polynomial is well conditioned) and :func:`modal_form` (real block-diagonal
modal coordinates from the first-order eigendecomposition; its per-pole second-order transfer
functions add up to the whole, for any n). The damping ``B`` of the Kelvin-Voigt model is far from
proportional (the undamped modes couple through it), so the modal forms use the complex modes of the
first-order system, not the undamped modes of Eq. 19.

Pressure (Eqs. 11-14 about the equilibrium geometry, exact retarded times): with the core's kernel
``P(w)`` of :func:`conedea_plant.radiator.pressure_kernel`, ``p_hat(w) = P(w) dq_hat(w)``, returned as a
``control.FrequencyResponseData`` (:meth:`LinearPlant.pressure_response`). SPL of an amplitude ``Va``
(Eq. 15): ``spl(|p_hat/dV| Va)``.

Modal parts of the pressure (Fig. 4a, dashed line): with the mass-normalised undamped shapes
``phi_i`` of Eq. 19 (``Phi Phi^T M = I``), the motion splits as ``dq = sum_i phi_i (phi_i^T M dq)``;
the part of mode ``i`` is ``p_i = P(w) phi_i (phi_i^T M dq_hat)``, and ``sum_i p_i = p``. The
pumping-mode part is ``p_1``.

Rational pressure model (:meth:`LinearPlant.rational_pressure`, :mod:`conedea.analysis.rational`):
a state space from ``[dV, dF]`` to the pressure advanced by the common delay, residual delays by Pade
approximants; its derivation and measured errors are in that module.

Electrode resistance and the amplifier (``R_sq``, ``R_s`` > 0, :mod:`conedea_plant.electrodes`): the
element voltages of the RC line join the unknowns; :meth:`LinearPlant.node_response`, the pressure,
SPL and the admittance ``Y = g_1 (1 - dV_1/dV_a)`` then include it (the input is the amplifier's
open-circuit voltage), solved per frequency. The state-space and rational models keep the ideal
source and refuse a line. With both 0 no line is built: the paper's equations, unchanged.

Frequency inside: rad/s. Hz only for display and for the ``*_hz`` arguments.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import control
import numpy as np
import scipy.linalg as sla

from conedea_plant import ConeDEA, ConedeaWarning
from conedea_plant.air_loading import AirLoad, air_load, modes_in_air
from conedea_plant.drives.base import AMPLITUDE
from conedea_plant.electrodes import ElectrodeLine, has_resistance
from conedea_plant.linear import LinearModel, Modes, linearize, modes
from conedea_plant.parameters import MAX_ELEMENTS
from conedea_plant.radiator import normal_projection, pressure_kernel, radiator_geometry, spl

from conedea.analysis.transfer import (MAX_SS2TF_STATES, AnalysisInputError, ModalForm,  # noqa: F401  (re-exported)
                                       modal_form, transfer_function)

#: The band of the paper's Fig. 4 [Hz], over which rational models are checked.
AUDIO_BAND_HZ = (20.0, 3000.0)
#: The first-order eigenvector basis is trusted for the modal solver up to this condition number
#: (errors grow as cond * machine epsilon, so 1e10 still leaves ~1e-6).
MAX_MODAL_CONDITION = 1e10
#: ``method="auto"``: the modal solver below this many coordinates, banded solves above
#: (measured crossover of the first curve at a bias, eigendecomposition included: modal is faster up
#: to n = 15-20, banded from n = 25; see tests/benchmarks/bench_linear.py).
AUTO_MODAL_MAX_COORDINATES = 40


class UnresolvedFrequencyWarning(ConedeaWarning):
    """Frequencies above the highest eigenfrequency of the n-element model: the discretisation has
    no mode there, so the response beyond it is not the membrane's (refine with more elements)."""


# ---------------------------------------------------------------------------- frequency grids
def frequency_grid(fmin_hz: float, fmax_hz: float, points: int) -> np.ndarray:
    """``points`` log-spaced frequencies [Hz] from ``fmin_hz`` to ``fmax_hz`` (inclusive)."""
    if not (np.isfinite(fmin_hz) and fmin_hz > 0.0):
        raise AnalysisInputError(f"the lowest frequency fmin = {fmin_hz} Hz must be > 0")
    if not (np.isfinite(fmax_hz) and fmax_hz > fmin_hz):
        raise AnalysisInputError(f"the highest frequency fmax = {fmax_hz} Hz must be > fmin = {fmin_hz} Hz")
    if int(points) != points or points < 1:
        raise AnalysisInputError(f"the number of frequencies points = {points} must be an integer >= 1")
    if points == 1:
        return np.array([float(fmin_hz)])
    return np.geomspace(fmin_hz, fmax_hz, int(points))


def parse_frequencies(text: str) -> np.ndarray:
    """Frequencies [Hz] from a comma-separated list such as ``"100,400,2000"`` (each > 0, finite)."""
    items = [s.strip() for s in text.split(",")]
    if not text.strip() or any(not s for s in items):
        raise AnalysisInputError(f"the frequency list '{text}' must be comma-separated numbers, e.g. 100,400,2000")
    values = []
    for s in items:
        try:
            f = float(s)
        except ValueError:
            raise AnalysisInputError(f"the frequency '{s}' in '{text}' is not a number") from None
        if not (np.isfinite(f) and f > 0.0):
            raise AnalysisInputError(f"the frequency {s} Hz in '{text}' must be finite and > 0")
        values.append(f)
    return np.array(values)


def _omega(frequency_hz) -> np.ndarray:
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0.0):
        raise AnalysisInputError("frequencies must be a non-empty list of finite values > 0 Hz")
    return 2.0 * np.pi * f


# ---------------------------------------------------------------------------- node response solvers
# Each solver returns dq_hat (len(omega), N, 2): the coordinate amplitudes per unit dV and per unit dF,
# i.e. the solution of (K - w^2 M + j w B) x = [d_V, e_n].
def _solve_dense(plant: "LinearPlant", omega: np.ndarray) -> np.ndarray:
    K, M, B = (m.toarray() for m in (plant.lin.stiffness, plant.lin.mass, plant.lin.damping))
    rhs = plant.lin.input_vectors()
    return np.stack([np.linalg.solve(K - w * w * M + 1j * w * B, rhs) for w in omega])


def _solve_banded(plant: "LinearPlant", omega: np.ndarray) -> np.ndarray:
    K, M, B = plant.lin.stiffness.ab, plant.lin.mass.ab, plant.lin.damping.ab
    rhs = plant.lin.input_vectors().astype(complex)
    gbsv, = sla.get_lapack_funcs(("gbsv",), (rhs,))
    out = np.empty((omega.size,) + rhs.shape, dtype=complex)
    kl = 3  # every matrix of the model has three sub- and super-diagonals (conedea_plant.banded)
    lu = np.zeros((3 * kl + 1, K.shape[1]), dtype=complex)  # gbsv wants kl extra rows for the fill-in
    for i, w in enumerate(omega):
        lu[kl:] = K - (w * w) * M + (1j * w) * B
        _, _, x, info = gbsv(kl, kl, lu, rhs, overwrite_ab=True, overwrite_b=False)
        if info != 0:
            raise np.linalg.LinAlgError(f"K - w^2 M + j w B is singular at w = {w:.6g} rad/s")
        out[i] = x
    return out


def _solve_air(plant: "LinearPlant", omega: np.ndarray) -> np.ndarray:
    """With the air load: ``(K - w^2 M + j w B + j w A^T Z(w) A) x = [d_V, e_n]`` (dense; Z couples all)."""
    K, M, B = (m.toarray() for m in (plant.lin.stiffness, plant.lin.mass, plant.lin.damping))
    lhs = K[None] - (omega ** 2)[:, None, None] * M + (1j * omega)[:, None, None] * B
    return np.linalg.solve(lhs + plant.air.dynamic_stiffness(omega), plant.lin.input_vectors()[None].astype(complex))


def _solve_modal(plant: "LinearPlant", omega: np.ndarray) -> np.ndarray:
    lam, Vq, W = plant.first_order_modes
    # dq_hat(w) = V_q diag(1 / (j w - lambda)) W: O(N^2) per frequency after one eigendecomposition.
    H = 1.0 / (1j * omega[:, None] - lam[None, :])
    return np.matmul(Vq, H[:, :, None] * W[None, :, :])


SOLVERS: dict[str, Callable[["LinearPlant", np.ndarray], np.ndarray]] = {
    "dense": _solve_dense, "banded": _solve_banded, "modal": _solve_modal}


class _DenseSolve:
    def __init__(self, M: np.ndarray):
        self._lu = sla.lu_factor(M)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return sla.lu_solve(self._lu, b)


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class SplCurve:
    """SPL at the receptor against frequency for ``V = V0 + Va sin(w t)`` (Fig. 4a)."""

    frequency_hz: np.ndarray
    spl_db: np.ndarray  # dB re 20 uPa
    spl_pumping_db: np.ndarray  # the pumping-mode (mode 1) part alone
    pressure_per_volt: np.ndarray  # complex p_hat / dV [Pa/V]
    pumping_per_volt: np.ndarray  # complex pumping-mode part [Pa/V]
    bias_voltage: float  # V0 [V]
    amplitude: float  # Va [V]
    disc_radiation: bool
    pumping_mode_hz: float


@dataclass(frozen=True)
class ModalPressure:
    """The pressure split over the undamped modes of Eq. 19: ``parts.sum(axis=1) == total``."""

    frequency_hz: np.ndarray
    total: np.ndarray  # (F,) p_hat / dV [Pa/V]
    parts: np.ndarray  # (F, modes) part of each mode [Pa/V]
    modes: Modes


# ---------------------------------------------------------------------------- the plant
class LinearPlant:
    """The linearised cone DEA at one bias, with its python-control objects and responses.

    Expensive by-products (undamped modes, first-order eigendecomposition, state space) are computed
    on first use and kept.
    """

    def __init__(self, lin: LinearModel, air_loading: bool = False):
        self.lin = lin
        #: the electrodes' RC line behind the amplifier, or None (R_sq = R_s = 0: an ideal source)
        self.electrode_line = (ElectrodeLine.at(lin.model, lin.equilibrium.q, lin.bias_voltage)
                               if has_resistance(lin.model.params) else None)
        self.model: ConeDEA = lin.model
        self.q0 = lin.equilibrium.q
        #: the air on the front face (:mod:`conedea_plant.air_loading`), or None (in vacuo, the paper)
        self.air: AirLoad | None = air_load(self.model, self.q0) if air_loading else None

    def _line_response(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``dq`` (F, N, 2) and the element voltages ``dV`` (F, n, 2) with the RC line."""
        lin = self.lin
        extra = None if self.air is None else self.air.dynamic_stiffness(omega)
        return self.electrode_line.response(lin.stiffness, lin.mass, lin.damping, self.model.disc, omega, extra)

    def _ideal_source_only(self, what: str) -> None:
        if self.electrode_line is not None:
            raise AnalysisInputError(f"{what} models an ideal voltage source; with R_sq or R_s > 0 use the "
                                     "frequency responses (spl, bode), which include the electrodes' RC line")

    @classmethod
    def at_bias(cls, model: ConeDEA, bias_voltage: float, disc_force: float = 0.0,
                air_loading: bool = False) -> "LinearPlant":
        """Linearise ``model`` about its equilibrium at ``bias_voltage`` [V] and ``disc_force`` [N]
        (with the radiation impedance of the air on the membrane and disc if ``air_loading``)."""
        return cls(linearize(model, bias_voltage, disc_force), air_loading)

    @property
    def bias_voltage(self) -> float:
        return self.lin.bias_voltage

    @property
    def capacitance(self) -> float:
        """``C0`` [F] at the equilibrium."""
        return self.lin.equilibrium.capacitance

    # ------------------------------------------------------------------ signals
    def state_labels(self) -> list[str]:
        names = self.model.state_names()
        return [f"dq.{s}" for s in names] + [f"dv.{s}" for s in names]

    def output_labels(self) -> list[str]:
        n = self.model.n
        return (["dz_disc"] + [f"v_{s}" for s in self.model.state_names()]
                + [f"v_n[{k}]" for k in range(1, n + 1)] + ["Q", "i_mot"])

    @cached_property
    def undamped_modes(self) -> Modes:
        """The undamped modes of Eq. 19 (core :func:`conedea_plant.linear.modes`), in air with the
        added mass at each mode's frequency if air loading is on."""
        return modes(self.lin) if self.air is None else modes_in_air(self.lin, self.air)

    def modes_below(self, fmax: float) -> Modes:
        """The undamped modes below ``fmax`` [Hz] (the top of an analysed band): a sparse solve at
        large n, where every mode would cost O(N^3)."""
        if "undamped_modes" in self.__dict__:
            md = self.undamped_modes
            keep = md.frequencies_hz < fmax
            return Modes(md.frequencies_hz[keep], md.shapes[:, keep], tuple(k for k, c in zip(md.kinds, keep) if c),
                         md.disc_energy_fraction[keep], md.normal_energy_fraction[keep])
        return modes(self.lin, fmax=fmax) if self.air is None else modes_in_air(self.lin, self.air, fmax=fmax)

    @cached_property
    def pumping_mode(self) -> Modes:
        """Mode 1 alone (all the SPL curve needs; far cheaper than every mode for large n)."""
        if "undamped_modes" in self.__dict__:
            return self.undamped_modes
        return modes(self.lin, count=1) if self.air is None else modes_in_air(self.lin, self.air, count=1)

    @cached_property
    def _first_order(self) -> tuple[np.ndarray, np.ndarray]:
        self._ideal_source_only("the state-space model")
        N = self.model.N
        # with air loading: its added-mass limit M + M_a(0) (a dense mass), the frequency responses
        # carry the full Z(w)
        mf = self.model.mass_factor if self.air is None else _DenseSolve(self.lin.mass.toarray() + self.air.added_mass())
        A = np.zeros((2 * N, 2 * N))
        A[:N, N:] = np.eye(N)
        A[N:, :N] = -mf.solve(self.lin.stiffness.toarray())
        A[N:, N:] = -mf.solve(self.lin.damping.toarray())
        Bu = np.zeros((2 * N, 2))
        Bu[N:] = mf.solve(self.lin.input_vectors())
        return A, Bu

    @cached_property
    def first_order_modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(lambda, V_q, W)``: eigenvalues of ``A``, the displacement rows of its eigenvectors and
        ``V^-1 B_u`` (raises if the eigenvector basis is too ill-conditioned to use)."""
        A, Bu = self._first_order
        lam, V = np.linalg.eig(A)
        cond = np.linalg.cond(V)
        if not cond < MAX_MODAL_CONDITION:
            raise np.linalg.LinAlgError(
                f"the first-order eigenvectors are too ill-conditioned for modal solves "
                f"(cond = {cond:.3g}, bound {MAX_MODAL_CONDITION:.0e}); use method='banded'")
        return lam, V[: self.model.N], np.linalg.solve(V, Bu)

    def _output_matrices(self, disc: bool) -> tuple[np.ndarray, np.ndarray]:
        """``C`` on ``[dq, dv]`` and the element normal projection ``A_n`` (n x N)."""
        model, N, n = self.model, self.model.N, self.model.n
        An = normal_projection(model, self.q0)
        area = radiator_geometry(model, self.q0).area
        C = np.zeros((1 + N + n + 2, 2 * N))
        C[0, model.disc] = 1.0
        C[1:1 + N, N:] = np.eye(N)
        C[1 + N:1 + N + n, N:] = An
        C[1 + N + n, N:] = area @ An
        if disc:  # the disc is a piston of area pi r_i^2 with normal -z
            C[1 + N + n, N + model.disc] -= np.pi * model.params.r_i ** 2
        C[2 + N + n, N:] = self.lin.d_voltage  # V0 dC/dq
        return C, An

    def state_space(self, disc: bool = False) -> control.StateSpace:
        """The linearised plant as a ``control.StateSpace`` with named states, inputs and outputs.

        States ``dq.r[1], dq.z[1], ..., dq.z[n], dv.r[1], ..., dv.z[n]`` [m, m/s]; inputs ``dV`` [V]
        and ``dF`` [N]; outputs ``dz_disc`` [m], ``v_r[j]``/``v_z[j]`` [m/s], ``v_n[k]`` [m/s],
        ``Q`` [m^3/s] (with the disc's piston area if ``disc``) and ``i_mot`` [A], the motional
        current (see the module docstring for the ``C0 dV'`` term).
        """
        A, Bu = self._first_order
        C, _ = self._output_matrices(disc)
        return control.ss(A, Bu, C, np.zeros((C.shape[0], 2)), states=self.state_labels(),
                          inputs=["dV", "dF"], outputs=self.output_labels(),
                          name=f"cone_dea_V0_{self.bias_voltage:g}V")

    # ------------------------------------------------------------------ responses
    def node_response(self, omega: np.ndarray, method: str = "auto") -> np.ndarray:
        """``dq_hat`` (len(omega), N, 2) [m/V, m/N] per unit ``dV`` and ``dF`` at ``omega`` [rad/s].

        ``method``: ``"modal"`` (first-order eigendecomposition once, then O(N^2) per frequency),
        ``"banded"`` (a banded LU of ``K - w^2 M + j w B`` per frequency, O(N)), ``"dense"`` (a dense
        solve per frequency: the reference) or ``"auto"`` (modal for small N, banded above).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if self.electrode_line is not None:
            return self._line_response(omega)[0]
        if self.air is not None:
            if method not in ("auto", "dense"):
                raise AnalysisInputError(f"method = {method} cannot carry the frequency-dependent air load "
                                         f"(use auto or dense)")
            return _solve_air(self, omega)
        if method == "auto":
            method = "modal" if self.model.N <= AUTO_MODAL_MAX_COORDINATES else "banded"
            if method == "modal":
                try:
                    self.first_order_modes
                except np.linalg.LinAlgError:
                    method = "banded"
        try:
            solver = SOLVERS[method]
        except KeyError:
            raise AnalysisInputError(f"unknown solver method '{method}' (choose from auto, {', '.join(SOLVERS)})") from None
        return solver(self, omega)

    def pressure_per_volt(self, omega: np.ndarray, disc: bool = False, method: str = "auto",
                          dq: np.ndarray | None = None, level: str = "retarded") -> np.ndarray:
        """``p_hat / dV`` [Pa/V] at ``omega`` [rad/s] (exact retarded times, Eqs. 11-14, or the
        radiator ``level`` of :func:`conedea_plant.radiator.element_transfer`)."""
        dq = self.node_response(omega, method) if dq is None else dq
        P = pressure_kernel(self.model, self.q0, omega, disc=disc, level=level)
        return np.einsum("fi,fi->f", P, dq[:, :, 0])

    def pressure_response(self, frequency_hz, disc: bool = False, method: str = "auto",
                          level: str = "retarded") -> control.FrequencyResponseData:
        """The on-axis pressure ``p`` [Pa] from ``[dV, dF]`` as a ``control.FrequencyResponseData``."""
        omega = _omega(frequency_hz)
        dq = self.node_response(omega, method)
        P = pressure_kernel(self.model, self.q0, omega, disc=disc, level=level)
        data = np.einsum("fi,fij->jf", P, dq)[None]  # (1 output, 2 inputs, F)
        return control.frd(data, omega, inputs=["dV", "dF"], outputs=["p"],
                           name=f"pressure_V0_{self.bias_voltage:g}V")

    @cached_property
    def highest_mode_hz(self) -> float:
        """The highest eigenfrequency of the n-element model [Hz]: the discretisation has no mode
        above it (and the modes just below it are coarse: the top ones of n = 5 are 20-50 % above
        their converged values)."""
        if "undamped_modes" in self.__dict__:
            return float(self.undamped_modes.frequencies_hz[-1])
        N = self.model.N
        w2 = sla.eigh(self.lin.stiffness.toarray(), self.lin.mass.toarray(), subset_by_index=[N - 1, N - 1],
                      eigvals_only=True)[0]
        return float(math.sqrt(max(w2, 0.0)) / (2.0 * math.pi))

    def resolution_problem(self, frequency_hz) -> str | None:
        """Why some of ``frequency_hz`` lie beyond what the elements resolve, or None (see
        :class:`UnresolvedFrequencyWarning`)."""
        f_max = float(np.max(frequency_hz))
        # cheap test first: the largest eigenvalue of K phi = w^2 M phi is at least the Rayleigh
        # quotient K_ii / M_ii of every unit vector, so below that no eigensolve is needed
        if (2.0 * math.pi * f_max) ** 2 <= float(np.max(self.lin.stiffness.ab[3] / self.lin.mass.ab[3])):
            return None
        f_top = self.highest_mode_hz
        if f_max <= f_top:
            return None
        n = self.model.n
        # the highest eigenfrequency grows about linearly with n (756 n Hz at n = 5, 926 n Hz at n = 200)
        n_needed = math.ceil(n * f_max / f_top)
        refine = (f"refine with --elements {n_needed} or more" if n_needed <= MAX_ELEMENTS else
                  f"no number of elements within the budget of {MAX_ELEMENTS} resolves it (at most about "
                  f"{f_top * MAX_ELEMENTS / n:.3g} Hz)")
        return (f"frequencies up to {f_max:.6g} Hz exceed the highest resolved frequency {f_top:.6g} Hz "
                f"(the highest eigenfrequency of the n = {n} element model): the response above it is not "
                f"the membrane's; {refine}")

    def warn_if_unresolved(self, frequency_hz) -> None:
        """Issue an :class:`UnresolvedFrequencyWarning` if :meth:`resolution_problem` finds one."""
        problem = self.resolution_problem(frequency_hz)
        if problem is not None:
            warnings.warn(problem, UnresolvedFrequencyWarning, stacklevel=3)

    def spl_curve(self, frequency_hz, amplitude: float, disc: bool = False, method: str = "auto",
                  level: str = "retarded") -> SplCurve:
        """SPL [dB] and its pumping-mode part for ``V = V0 + amplitude sin(w t)`` (Fig. 4a).

        Warns (:class:`UnresolvedFrequencyWarning`) where ``frequency_hz`` exceeds the highest
        eigenfrequency of the n-element model.
        """
        if not (np.isfinite(amplitude) and amplitude > 0.0):
            raise AnalysisInputError(f"the voltage amplitude Va = {amplitude} V must be finite and > 0")
        if AMPLITUDE.problem(amplitude):  # the drives' bound on a voltage
            raise AnalysisInputError(AMPLITUDE.problem(amplitude))
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        omega = _omega(f)
        self.warn_if_unresolved(f)
        dq = self.node_response(omega, method)[:, :, 0]
        P = pressure_kernel(self.model, self.q0, omega, disc=disc, level=level)
        p = np.einsum("fi,fi->f", P, dq)
        md = self.pumping_mode
        phi1 = md.shapes[:, 0]
        # velocity projected on mode 1 (phi_1^T M for mass-normalised shapes) and fed to the radiator
        p1 = (P @ phi1) * (dq @ (self.lin.mass @ phi1))
        return SplCurve(f, spl(np.abs(p) * amplitude), spl(np.abs(p1) * amplitude), p, p1,
                        self.bias_voltage, float(amplitude), bool(disc), float(md.frequencies_hz[0]))

    def modal_pressure(self, frequency_hz, disc: bool = False, method: str = "auto") -> ModalPressure:
        """The pressure per volt split into the parts of every undamped mode (they sum to the whole)."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        omega = _omega(f)
        dq = self.node_response(omega, method)[:, :, 0]
        P = pressure_kernel(self.model, self.q0, omega, disc=disc)
        md = self.undamped_modes
        Phi = md.shapes
        MPhi = np.column_stack([self.lin.mass @ Phi[:, i] for i in range(Phi.shape[1])])
        parts = (P @ Phi) * (dq @ MPhi)
        return ModalPressure(f, np.einsum("fi,fi->f", P, dq), parts, md)

    def disc_response(self, frequency_hz, method: str = "auto") -> control.FrequencyResponseData:
        """The disc displacement ``dz_disc`` [m] from ``[dV, dF]`` as a ``FrequencyResponseData``."""
        omega = _omega(frequency_hz)
        dq = self.node_response(omega, method)
        return control.frd(dq[:, self.model.disc, :].T[None], omega, inputs=["dV", "dF"],
                           outputs=["dz_disc"], name=f"disc_V0_{self.bias_voltage:g}V")

    def admittance_response(self, frequency_hz, method: str = "auto") -> control.FrequencyResponseData:
        """The electrical admittance ``Y = i/dV`` [S] (``j w C0 + j w V0 dC/dq . dq_hat``)."""
        omega = _omega(frequency_hz)
        if self.electrode_line is not None:
            Y = self.electrode_line.current(omega, *self._line_response(omega))
            return control.frd(Y[None, None], omega, inputs=["dV"], outputs=["i"],
                               name=f"admittance_V0_{self.bias_voltage:g}V")
        dq = self.node_response(omega, method)[:, :, 0]
        Y = 1j * omega * (self.capacitance + dq @ self.lin.d_voltage)
        return control.frd(Y[None, None], omega, inputs=["dV"], outputs=["i"],
                           name=f"admittance_V0_{self.bias_voltage:g}V")

    def admittance(self) -> control.TransferFunction:
        """``Y(s) = C0 s + G_{i_mot, dV}(s)`` [S] as a ``control.TransferFunction`` (small n only:
        see :func:`transfer_function`; for any n use :meth:`admittance_response` or the modal form)."""
        G = transfer_function(self.state_space(), "i_mot", "dV")
        Y = control.tf([self.capacitance, 0.0], [1.0]) + G
        return control.tf(Y.num, Y.den, inputs=["dV"], outputs=["i"], name="admittance")

    # ------------------------------------------------------------------ rational pressure model
    def rational_pressure(self, disc: bool = False, pade_order: int = 3,
                          check_band_hz: tuple[float, float] = AUDIO_BAND_HZ,
                          check_points: int = 2000):
        """A :class:`conedea.analysis.rational.RationalPressure`: see
        :func:`conedea.analysis.rational.rational_pressure`."""
        from conedea.analysis.rational import rational_pressure

        return rational_pressure(self, disc, pade_order, check_band_hz, check_points)


# ---------------------------------------------------------------------------- Bode data
@dataclass(frozen=True)
class BodeData:
    """A frequency response from ``dV`` for a Bode plot: magnitude [unit] and phase [deg].

    For the pressure the phase is taken relative to the propagation delay ``h_r/c0`` (the excess
    phase), ``delay_removed`` [s]; it is unwrapped when the frequencies increase.
    """

    output: str  # disc | pressure | current
    signal: str
    unit: str
    frequency_hz: np.ndarray
    response: np.ndarray  # complex, the exact response (delay included)
    magnitude: np.ndarray
    phase_deg: np.ndarray
    delay_removed: float
    disc_radiation: bool


#: Bode outputs: (LinearPlant method returning an FRD, signal, unit)
BODE_OUTPUTS = {
    "disc": ("disc_response", "dz_disc", "m/V"),
    "pressure": ("pressure_response", "p", "Pa/V"),
    "current": ("admittance_response", "i", "S"),
}


def bode_data(plant: LinearPlant, output: str, frequency_hz, disc: bool = False, method: str = "auto",
              level: str = "retarded") -> BodeData:
    """Voltage to disc displacement, on-axis pressure or current (admittance) at ``frequency_hz``."""
    try:
        name, signal, unit = BODE_OUTPUTS[output]
    except KeyError:
        raise AnalysisInputError(f"unknown Bode output '{output}' (choose from {', '.join(BODE_OUTPUTS)})") from None
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    kwargs = {"disc": disc, "level": level} if output == "pressure" else {}
    H = getattr(plant, name)(f, method=method, **kwargs).frdata[0, 0]
    plant.warn_if_unresolved(f)
    p = plant.model.params
    delay = p.h_r / p.c0 if output == "pressure" else 0.0
    phase = np.angle(H * np.exp(2j * np.pi * f * delay))
    if f.size > 1 and np.all(np.diff(f) > 0):
        phase = np.unwrap(phase)
    return BodeData(output, signal, unit, f, H, np.abs(H), np.degrees(phase), delay,
                    bool(disc) and output == "pressure")


# ---------------------------------------------------------------------------- fidelity options
def pressure_arguments(options) -> dict:
    """This module's pressure keywords (``disc``, ``method``, ``level``) from the options; ``none``, theta refused."""
    level = options.require("radiator", ("retarded", "far-field"), "the linear analysis's pressure")
    options.require("theta", (0.0,), "the linear analysis's pressure (on the axis; conedea directivity gives angles)")
    return {"disc": options.disc_radiation, "method": options.solver, "level": level}


# ---------------------------------------------------------------------------- families of curves
def spl_family(model: ConeDEA, frequency_hz, biases_v, amplitudes_v, disc: bool = False) -> list[SplCurve]:
    """SPL curves for every (bias, amplitude) pair (Fig. 4b); one linearisation per bias."""
    curves = []
    for V0 in biases_v:
        plant = LinearPlant.at_bias(model, float(V0))
        for Va in amplitudes_v:
            curves.append(plant.spl_curve(frequency_hz, float(Va), disc=disc))
    return curves
