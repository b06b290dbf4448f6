"""Transfer functions of the linear plant's state space (python-control objects):
:func:`transfer_function` (``control.ss2tf``, only for small state counts, where the characteristic
polynomial is well conditioned) and :func:`modal_form` (real block-diagonal modal coordinates, one
first- or second-order transfer function per pole, for any size)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from conedea_plant import ConedeaError

#: ``control.ss2tf`` forms the characteristic polynomial; beyond this many states its
#: coefficients lose every significant digit for this plant (poles from ~10^2 to ~10^6 rad/s).
MAX_SS2TF_STATES = 20


class AnalysisInputError(ConedeaError, ValueError):
    """A bad argument of the linear analysis (frequency grid, amplitude, signal name)."""


@dataclass(frozen=True)
class ModalForm:
    """A state space in real modal coordinates (block diagonal A) and its pole list.

    ``blocks[b]`` is the state slice of pole ``poles[b]``: one state for a real pole, two
    (``[[sigma, omega], [-omega, sigma]]``) for a complex pair ``sigma +- j omega`` (``omega > 0`` kept).
    """

    system: control.StateSpace
    poles: np.ndarray
    blocks: tuple[slice, ...]

    def transfer_functions(self, output: str, input: str) -> list[control.TransferFunction]:
        """One first- or second-order transfer function per pole; they add up to the whole
        (the feedthrough ``D`` is in the first one)."""
        sys = self.system
        i, j = _index(sys.output_labels, output, "output"), _index(sys.input_labels, input, "input")
        tfs = []
        for b, blk in enumerate(self.blocks):
            sub = control.ss(sys.A[blk, blk], sys.B[blk, j:j + 1], sys.C[i:i + 1, blk],
                             sys.D[i:i + 1, j:j + 1] if b == 0 else 0.0)
            tfs.append(control.ss2tf(sub, inputs=[input], outputs=[output]))
        return tfs


def _index(labels: list[str], name: str, what: str) -> int:
    try:
        return labels.index(name)
    except ValueError:
        raise AnalysisInputError(f"no {what} named '{name}' (choose from {', '.join(labels)})") from None


def transfer_function(sys: control.StateSpace, output: str, input: str) -> control.TransferFunction:
    """The SISO transfer function ``output/input`` of ``sys`` by ``control.ss2tf``.

    Refused for more than :data:`MAX_SS2TF_STATES` states: a high-order characteristic polynomial of
    this stiff plant has meaningless coefficients; use :func:`modal_form` instead.
    """
    if sys.nstates > MAX_SS2TF_STATES:
        raise AnalysisInputError(
            f"a polynomial transfer function of {sys.nstates} states is ill-conditioned (bound "
            f"{MAX_SS2TF_STATES} states, n <= {(MAX_SS2TF_STATES + 2) // 4} elements); use modal_form()")
    i, j = _index(sys.output_labels, output, "output"), _index(sys.input_labels, input, "input")
    sub = control.ss(sys.A, sys.B[:, j:j + 1], sys.C[i:i + 1], sys.D[i:i + 1, j:j + 1])
    return control.ss2tf(sub, inputs=[input], outputs=[output], name=f"{output}/{input}")


def modal_form(sys: control.StateSpace) -> ModalForm:
    """``sys`` in real modal coordinates (``x = T xi``, block-diagonal ``A``), for any size.

    From the eigendecomposition of ``A``: a real pole keeps its (real) eigenvector; a complex pair
    ``sigma +- j omega`` with eigenvector ``a +- j b`` gets the real basis ``[a, b]`` and the block
    ``[[sigma, omega], [-omega, sigma]]``. States are named ``xi[1], xi[2], ...``.
    """
    lam, V = np.linalg.eig(sys.A)
    order = np.argsort(np.abs(lam))
    lam, V = lam[order], V[:, order]
    cols, poles, blocks, used = [], [], [], np.zeros(lam.size, bool)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
    for i, li in enumerate(lam):
        if used[i]:
            continue
        used[i] = True
        if abs(li.imag) <= tol:
            cols.append(V[:, i].real / np.linalg.norm(V[:, i].real))
            blocks.append(slice(len(cols) - 1, len(cols)))
            poles.append(li.real)
            continue
        # its conjugate partner
        cand = np.flatnonzero(~used)
        j = cand[np.argmin(np.abs(lam[cand] - np.conj(li)))]
        used[j] = True
        v = V[:, i] if li.imag > 0 else V[:, j]
        cols += [v.real, v.imag]
        blocks.append(slice(len(cols) - 2, len(cols)))
        poles.append(li if li.imag > 0 else np.conj(li))
    T = np.column_stack(cols)
    Ti = np.linalg.inv(T)
    Am = Ti @ sys.A @ T
    for blk, pole in zip(blocks, poles):  # clean the exact structure
        if blk.stop - blk.start == 1:
            Am[blk, blk] = pole.real
        else:
            Am[blk, blk] = [[pole.real, pole.imag], [-pole.imag, pole.real]]
    mask = np.zeros_like(Am, bool)
    for blk in blocks:
        mask[blk, blk] = True
    Am[~mask] = 0.0
    msys = control.ss(Am, Ti @ sys.B, sys.C @ T, sys.D, states=[f"xi[{i + 1}]" for i in range(T.shape[1])],
                      inputs=sys.input_labels, outputs=sys.output_labels, name=f"{sys.name}_modal")
    return ModalForm(msys, np.array(poles, dtype=complex), tuple(blocks))
