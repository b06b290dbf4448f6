"""Groundwork for a rational (frequency-dependent) time-domain air load (issue 15 item 1, not done):
how low an order realises the radiation impedance beyond its added mass, and whether it stays passive.

    python tests/benchmarks/air_rational_study.py

The time domain has the added mass ``M_a = rho0 A^T D0 A`` (conedea_plant.air_time). What it leaves
out is ``Z_r(s) = rho0 s D1(s)`` on the surfaces' normal velocities (conedea_plant.air_loading). The
candidate realisation studied here:

1. a subspace: ``D1(jw) ~ U (U^T D1 U) U^T`` with ``U`` (M x r) the leading left singular vectors of
   the samples ``[Re D1, Im D1]`` over the audio band (0-4 kHz); the truncation sets the accuracy;
2. ``g(s) = U^T D1(s) U / s`` (r x r; analytic at 0, ``-> 0`` as ``s -> oo`` since ``D1(oo) = -D0``),
   vector-fitted (Gustavsen & Semlyen 1999, common poles, strictly proper) over a wider band;
3. then ``Z_r u = rho0 sum_i R_i (s + a_i + a_i^2/(s - a_i)) u``: a mass ``rho0 sum R_i`` (which cancels
   ``M_a`` in the subspace at high frequency), a damping ``rho0 sum R_i a_i`` and ``p r`` auxiliary
   states ``w_i' = a_i w_i + U^T u`` (linear: a stage of the integrator can eliminate them exactly).

Printed per case: the in-band relative error (Frobenius) of ``A^T Z A`` with ``Z = j w rho0 D0 + Z_r``
fitted, against the full quadrature, and the least eigenvalue of ``Re Z_r`` on 1 Hz - 500 kHz
(passivity: it must be >= 0, else the air would feed energy into the membrane's high modes).
"""

from __future__ import annotations

import argparse
import numpy as np

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.air_loading import air_load
from conedea_plant.linear import linearize


def _basis(s, poles):
    """Real basis functions of the poles (complex pairs with Im > 0, or real ones): (K, P)."""
    cols = []
    for a in poles:
        if a.imag > 0:
            cols += [1 / (s - a) + 1 / (s - np.conj(a)), 1j / (s - a) - 1j / (s - np.conj(a))]
        elif a.imag == 0:
            cols.append(1 / (s - a))
    return np.column_stack(cols)


def _relocate(s, F, poles):
    """One vector-fitting pole relocation: fit sigma(s) F(s) and sigma(s) (sigma = 1 + sum c_i phi_i),
    the new poles are the zeros of sigma (eig(Lambda - b c^T)), unstable ones flipped."""
    Phi = _basis(s, poles)
    P = Phi.shape[1]
    rows, rhs = [], []
    for j in range(F.shape[1]):
        Aj = np.hstack([Phi, -F[:, j:j + 1] * Phi])
        Aj, bj = np.vstack([Aj.real, Aj.imag]), np.concatenate([F[:, j].real, F[:, j].imag])
        Q, R = np.linalg.qr(Aj)
        rows.append(R[P:, P:])
        rhs.append((Q.T @ bj)[P:])
    c = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    Lam, b, k = np.zeros((P, P)), np.zeros(P), 0
    for a in poles:
        if a.imag > 0:
            Lam[k:k + 2, k:k + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b[k], k = 2.0, k + 2
        elif a.imag == 0:
            Lam[k, k], b[k], k = a.real, 1.0, k + 1
    new = np.linalg.eigvals(Lam - np.outer(b, c))
    return np.where(new.real > 0, -new.real + 1j * new.imag, new)


def vector_fit(s, F, pairs, iterations=15):
    """Common poles and real residues (P, m) of a strictly proper fit of the columns of ``F`` (K, m)."""
    top = float(np.max(np.abs(s)))
    beta = np.linspace(top / pairs, top, pairs)
    poles = np.concatenate([-beta / 100 + 1j * beta, -beta / 100 - 1j * beta])
    for _ in range(iterations):
        poles = _relocate(s, F, poles)
    Phi = _basis(s, poles)
    C = np.linalg.lstsq(np.vstack([Phi.real, Phi.imag]), np.vstack([F.real, F.imag]), rcond=None)[0]
    return poles, C


def study(n: int, rank: int, pairs: int, f_fit: float, f_band: float = 4000.0) -> tuple[float, float]:
    """(largest in-band error of A^T Z A, least eigenvalue of Re Z_r on 1 Hz - 500 kHz [N s/m])."""
    model = ConeDEA(default_parameters().replace(n=n))
    air = air_load(model, linearize(model, 1500.0).equilibrium.q)
    w = np.linspace(2 * np.pi * 5.0, 2 * np.pi * f_fit, 300)
    D1 = air.dynamic(w)
    band = w <= 2 * np.pi * f_band
    stack = np.concatenate([np.concatenate([d.real, d.imag], axis=1) for d in D1[band]], axis=1)
    U = np.linalg.svd(stack, full_matrices=False)[0][:, :rank]
    iu = np.triu_indices(rank)
    g = np.einsum("mi,kmn,nj->kij", U, D1, U) / (1j * w)[:, None, None]
    poles, C = vector_fit(1j * w, g[:, iu[0], iu[1]], pairs)

    def g_fit(omega):
        out = np.zeros((omega.size, rank, rank), complex)
        vals = _basis(1j * omega, poles) @ C
        out[:, iu[0], iu[1]], out[:, iu[1], iu[0]] = vals, vals
        return out

    A, s = air.projection, 1j * w[band]
    exact = s[:, None, None] * air.rho0 * (air.static[None] + D1[band])
    fitted = s[:, None, None] * air.rho0 * (air.static[None] + s[:, None, None] * np.einsum(
        "mi,kij,nj->kmn", U, g_fit(w[band]), U))
    proj = lambda Z: np.einsum("mi,kmn,nj->kij", A, Z, A)  # noqa: E731
    err = np.linalg.norm(proj(fitted) - proj(exact), axis=(1, 2)) / np.linalg.norm(proj(exact), axis=(1, 2))
    wide = np.geomspace(2 * np.pi, 2 * np.pi * 5e5, 4000)
    Zr = air.rho0 * (1j * wide)[:, None, None] ** 2 * g_fit(wide)
    least = min(np.linalg.eigvalsh(0.5 * (Z + Z.conj().T)).min() for Z in Zr)
    return float(err.max()), float(least)


def main() -> None:
    print("| n | rank r | pole pairs | fit band [kHz] | states p r | max error of A^T Z A, 0-4 kHz | least eig Re Z_r [N s/m] |")
    print("|---|---|---|---|---|---|---|")
    for n, r, pairs, f_fit in ((5, 3, 4, 4000.0), (5, 3, 8, 20000.0), (5, 4, 8, 20000.0), (40, 4, 6, 6000.0),
                               (40, 4, 8, 20000.0)):
        err, least = study(n, r, pairs, f_fit)
        print(f"| {n} | {r} | {pairs} | {f_fit / 1e3:g} | {2 * pairs * r} | {err:.2e} | {least:.3g} |")


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
