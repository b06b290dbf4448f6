r"""The layout of the DEA's outputs: one table from which the offsets, ``output_size`` and the FMU
variable declarations are generated.

:data:`OUTPUTS` lists the fields of the DEA's flat output array ``y`` in array order, each with its
length as a function of the number of elements ``n`` (``per``: an element field has ``n`` entries,
named ``name[1]`` .. ``name[n]``; an edge field ``n + 1``, named ``name[0]`` .. ``name[n]``; a scalar
one), its unit and its description. The fields marked ``plant`` are those of
:func:`conedea_plant.integrator.plant_outputs` (the state's kinematics, Eqs. 6, 11-14, and the
capacitance, Eq. 6); the charge ``Q = C V`` and the mean current follow them in the FMU's array
(:data:`CHARGE_FIELDS`). :data:`ALIASES` are FMU outputs that repeat one entry of a field (the disc's
position and velocity are the last edge's).

Compiled code reads the offsets from :func:`y_offset` with the field constants below (``A_N``, ``S``,
...), checked against the table at import; Python code uses :func:`offsets`.

The FMU declares, in this order (value references follow it and stay as published): the aliases,
the edge fields interleaved by edge (``r[0], z[0], vr[0], vz[0], r[1], ...``), the element fields
interleaved by element, then the scalars (:func:`fmu_outputs`).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array


@dataclass(frozen=True)
class Field:
    """One field of a flat array: ``per`` is ``"element"`` (n), ``"edge"`` (n + 1) or ``"scalar"`` (1);
    ``description`` may name the entry as ``{i}``."""

    name: str
    per: str
    unit: str
    description: str
    plant: bool = True

    def length(self, n: int) -> int:
        return _PER[self.per][0] * n + _PER[self.per][1]

    def entry_name(self, i: int) -> str:
        return self.name if self.per == "scalar" else f"{self.name}[{i}]"

    def entries(self, n: int) -> range:
        """The entry numbers of the names (1-based for elements, 0-based for edges)."""
        return range(1, n + 1) if self.per == "element" else range(self.length(n))


#: per -> (a, b) of the length a n + b; first entry number
_PER = {"element": (1, 0), "edge": (1, 1), "scalar": (0, 1)}

OUTPUTS = (
    Field("a_n", "element", "m/s2", "normal acceleration of element {i}, towards the listener "
          "(its mean over the last communication step)"),
    Field("S", "element", "m2", "lateral area of element {i}"),
    Field("r_mid", "element", "m", "mid-point radius of element {i}"),
    Field("z_mid", "element", "m", "mid-point axial position of element {i}"),
    Field("r", "edge", "m", "radius of edge {i}"),
    Field("z", "edge", "m", "axial position of edge {i}"),
    Field("vr", "edge", "m/s", "radial velocity of edge {i}"),
    Field("vz", "edge", "m/s", "axial velocity of edge {i}"),
    Field("C", "scalar", "F", "capacitance"),
    Field("Q", "scalar", "C", "charge C V", plant=False),
    Field("i", "scalar", "A", "current d(CV)/dt drawn from the driver, mean over the last communication step",
          plant=False),
)

#: field constants of compiled code (indices into OUTPUTS)
A_N, S, R_MID, Z_MID, R, Z, VR, VZ, C, Q, I = range(11)
if tuple(f.name for f in OUTPUTS) != ("a_n", "S", "r_mid", "z_mid", "r", "z", "vr", "vz", "C", "Q", "i"):
    raise ImportError("layout.OUTPUTS and its field constants disagree")

#: the fields after the plant's, filled by the charge and the current
CHARGE_FIELDS = tuple(f.name for f in OUTPUTS if not f.plant)

#: FMU outputs repeating one entry: name -> (field, entry as a function of n, unit, description)
ALIASES = {
    "z_disc": ("z", lambda n: n, "m", "disc position z_n, > 0 away from the listener"),
    "v_disc": ("vz", lambda n: n, "m/s", "disc velocity dz_n/dt"),
}

#: what the radiator needs from the DEA (its inputs, in the order of its input array)
RADIATOR_INPUTS = ("a_n", "S", "r_mid", "z_mid", "z_disc", "v_disc")

_COEF = np.array([_PER[f.per] for f in OUTPUTS], dtype=np.int64)


@njit(inline="always")
def y_offset(field, n):
    """Offset of ``field`` (a constant of this module) in the output array of ``n`` elements."""
    o = 0
    for k in range(field):
        o += _COEF[k, 0] * n + _COEF[k, 1]
    return o


def offsets(n: int) -> dict[str, slice]:
    """name -> slice of every field of the output array."""
    out, o = {}, 0
    for f in OUTPUTS:
        out[f.name] = slice(o, o + f.length(n))
        o += f.length(n)
    return out


def output_size(n: int, charge: bool = False) -> int:
    """Length of the array of :func:`conedea_plant.integrator.plant_outputs` (with ``charge``: of
    the FMU's array, which adds ``Q`` and ``i``)."""
    return sum(f.length(n) for f in OUTPUTS if f.plant or charge)


def _described(text: str, unit: str) -> str:
    return f"{text} [{unit}]"


def fmu_outputs(n: int) -> list[tuple[str, int, str]]:
    """``(name, index into the FMU's output array, description with unit)`` of every DEA output, in
    declaration order (see the module docstring)."""
    off = offsets(n)
    rows = []
    for alias, (field, entry, unit, text) in ALIASES.items():
        rows.append((alias, off[field].start + entry(n), _described(text, unit)))
    for per in ("edge", "element", "scalar"):
        fields = [f for f in OUTPUTS if f.per == per]
        for pos, i in enumerate(fields[0].entries(n) if fields else ()):
            for f in fields:
                rows.append((f.entry_name(i), off[f.name].start + pos,
                             _described(f.description.format(i=i), f.unit)))
    return rows


def radiator_inputs(n: int) -> list[tuple[str, str]]:
    """``(name, description with unit)`` of the radiator's inputs in the order of its input array
    (the element fields of :data:`RADIATOR_INPUTS` entry by entry, then the aliases)."""
    by_name = {f.name: f for f in OUTPUTS}
    rows = []
    for name in RADIATOR_INPUTS:
        if name in ALIASES:
            _, _, unit, text = ALIASES[name]
            rows.append((name, _described(text, unit)))
            continue
        f = by_name[name]
        rows += [(f.entry_name(i), _described(f.description.format(i=i), f.unit)) for i in f.entries(n)]
    return rows


# ============================================================================= the integrator's state
#: The integrator's whole state in one float array and one integer array (one compiled call per
#: communication step unboxes two arguments, not 37): segments in array order with their length as
#: a function of the number of elements ``n`` and of the tableau's stages ``s`` (``N = 2n - 1``
#: coordinates). The offsets are written once into the integer array's header
#: (:func:`state_header`); compiled code reads the segments by the constants below
#: (:func:`conedea_plant.integrator.state_views`).


@dataclass(frozen=True)
class Segment:
    """One segment of a packed array: ``size(n, s)`` entries."""

    name: str
    size: object  # (n, s) -> int
    unit: str
    description: str
    #: present only in a state with a dense mass (air loading, :mod:`conedea_plant.air_time`): its
    #: size is ``size(n, s)`` then, else 0
    dense: bool = False
    #: present only in a state with the electrodes' RC line (:mod:`conedea_plant.rc_line`), else 0
    rc: bool = False

    def length(self, n: int, s: int, dense: bool = False, rc: bool = False) -> int:
        return self.size(n, s) if (dense or not self.dense) and (rc or not self.rc) else 0


#: the Newton predictor (conedea_plant.integrator.predict_stage) keeps the stages of this many steps
PREDICTOR_DEPTH = 3


def _n_coords(n: int, s: int) -> int:
    return 2 * n - 1


#: the scalars of the state (one float each, in the segment ``scalars``)
SCALARS = (("t", "s", "time of the state"), ("h", "s", "the internal step to try next"),
           ("rtol", "1", "relative tolerance"), ("h_max", "s", "largest internal step"),
           ("err_exp", "1", "exponent of the step-size rule, 1/(min(p, phat) + 1)"),
           ("r_o", "m", "frame radius"), ("r_i", "m", "disc radius"), ("lambda_p", "1", "pre-stretch"),
           ("C10", "Pa", "Yeoh"), ("C20", "Pa", "Yeoh"), ("C30", "Pa", "Yeoh"),
           ("k_e", "N/m", "spring"), ("l_e", "m", "spring's free position"), ("eta", "s", "viscosity"),
           ("B_zn", "N s/m", "disc damping"), ("eps_over_t0_sq", "F/m^3", "epsilon / t0^2"),
           ("check_tension", "1", "1: refuse an interval ending with a stress <= 0"),
           ("rc", "1", "1: the electrodes' RC line (R_sq or R_s > 0, conedea_plant.rc_line)"))
(T, H_NEXT, RTOL, H_MAX, ERR_EXP, R_O, R_I, LAMBDA_P, C10, C20, C30, K_E, L_E, ETA, B_ZN, EPS_T0, CHECK_TENSION,
 RC) = range(len(SCALARS))

STATE = (
    Segment("q", _n_coords, "m", "generalised coordinates, interleaved (conedea_plant.kernels)"),
    Segment("v", _n_coords, "m/s", "their rates"),
    Segment("a", _n_coords, "m/s2", "the acceleration M^-1 f(q, v, V, F) (after an interval: its last stage's, "
            "to Newton's tolerance)"),
    Segment("stats", lambda n, s: 5, "1",
            "accepted steps, rejected steps, Newton iterations, Jacobians, the last Newton contraction"),
    Segment("W", lambda n, s: 10 * (2 * n - 1), "1", "the factored Newton matrix (band LU, kept between steps)"),
    Segment("dfdq", lambda n, s: 7 * (2 * n - 1), "N/m", "df/dq band of the factor (for the error filter)"),
    Segment("jac_info", lambda n, s: 2, "1", "(valid, h g) of the factor"),
    Segment("mass_ab", lambda n, s: 7 * (2 * n - 1), "kg", "the mass matrix band"),
    Segment("mass_W", lambda n, s: 10 * (2 * n - 1), "kg", "its band LU"),
    Segment("A", lambda n, s: s * s, "1", "the tableau's matrix"),
    Segment("b", lambda n, s: s, "1", "the tableau's weights"),
    Segment("bhat", lambda n, s: s, "1", "the embedded weights"),
    Segment("H", lambda n, s: n, "m", "R_a - R_b per element"),
    Segment("Sig", lambda n, s: n, "m", "R_a + R_b per element"),
    Segment("Omega", lambda n, s: n, "m3", "element volumes (Eq. 5)"),
    Segment("cap", lambda n, s: n, "F", "capacitance coefficients (Eq. 6)"),
    Segment("y", lambda n, s: output_size(n, charge=True), "-", "the outputs (OUTPUTS)"),
    Segment("scalars", lambda n, s: len(SCALARS), "-", "SCALARS"),
    Segment("saved", lambda n, s: 3 * (2 * n - 1) + 5, "-", "q, v, a, stats before the interval (roll-back)"),
    Segment("pred", lambda n, s: PREDICTOR_DEPTH * (1 + s * (2 * n - 1)), "-", "the Newton predictor's "
            "samples: for each of the last PREDICTOR_DEPTH accepted steps, newest first, its size [s] (0: none, "
            "or not a whole interval) and its stage accelerations (s x N) [m/s2]"),
    Segment("work", lambda n, s: (2 * s + 16) * (2 * n - 1), "-", "the step's work arrays, rewritten at every "
            "interval: the stage slopes kq, ka (s x N each), the stage rows (9 x N), the Newton matrix band (7 x N)"),
    Segment("stress", lambda n, s: 3, "-", "the least stress at the end of the interval: Pa, element, direction"),
    Segment("mass_dense", lambda n, s: (2 * n - 1) ** 2, "kg", "M + M_a, the mass with the air's added mass "
            "(row-major; conedea_plant.air_time)", dense=True),
    Segment("mass_dense_lu", lambda n, s: (2 * n - 1) ** 2, "kg", "its LU (dense, partial pivoting)", dense=True),
    Segment("W_dense", lambda n, s: (2 * n - 1) ** 2, "1", "the factored dense Newton matrix", dense=True),
    # the electrodes' RC line (conedea_plant.rc_line; present with R_sq > 0 only)
    Segment("Q_el", lambda n, s: n, "C", "element charges, the RC line's states", rc=True),
    Segment("V_el", lambda n, s: n, "V", "element voltages Q_k / C_k(q)", rc=True),
    Segment("g_el", lambda n, s: n, "S", "the ladder's conductances g_1 .. g_n (g_1 includes R_s)", rc=True),
    Segment("W_rc", lambda n, s: 13 * (3 * n - 1), "1", "the coupled Newton matrix (mechanics and line), band LU",
            rc=True),
    Segment("saved_rc", lambda n, s: 2 * n, "-", "Q_el, V_el before the interval (roll-back)", rc=True),
    Segment("pred_rc", lambda n, s: PREDICTOR_DEPTH * (1 + s * n), "-", "the predictor's samples of the stage "
            "voltages, as pred's: per slot the step's size [s] and its stage voltages (s x n) [V]", rc=True),
    Segment("work_rc", lambda n, s: (2 * s + 11) * n + 3, "-", "the line's work arrays (rc_work_arrays)", rc=True),
)
#: the integer array: the header (n, s and the offsets of both arrays), then these segments
INT_STATE = (
    Segment("piv", _n_coords, "1", "pivots of W"),
    Segment("mass_piv", _n_coords, "1", "pivots of mass_W"),
    Segment("dof", lambda n, s: 4 * n, "1", "element-local coordinates -> q (-1: fixed)"),
    Segment("piv_dense", _n_coords, "1", "pivots of W_dense", dense=True),
    Segment("mass_piv_dense", _n_coords, "1", "pivots of mass_dense_lu", dense=True),
    Segment("piv_rc", lambda n, s: 3 * n - 1, "1", "pivots of W_rc", rc=True),
)
(SQ, SV, SA, SSTATS, SW, SDFDQ, SJAC, SMASS_AB, SMASS_W, SA_TAB, SB, SBHAT, SH, SSIG, SOMEGA, SCAP, SY,
 SSCALARS, SSAVED, SPRED, SWORK, SSTRESS, SMASS_DENSE, SMASS_DENSE_LU, SW_DENSE, SQ_EL, SV_EL, SG_EL, SW_RC, SSAVED_RC,
 SPRED_RC, SWORK_RC) = range(len(STATE))
IPIV, IMASS_PIV, IDOF, IPIV_DENSE, IMASS_PIV_DENSE, IPIV_RC = range(len(INT_STATE))
#: the header: n, s, then len(STATE) + 1 float offsets, then len(INT_STATE) + 1 integer offsets
FLOAT_OFFSETS = 2
INT_OFFSETS = FLOAT_OFFSETS + len(STATE) + 1
HEADER = INT_OFFSETS + len(INT_STATE) + 1
if ([seg.name for seg in STATE][SPRED:] != ["pred", "work", "stress", "mass_dense", "mass_dense_lu", "W_dense",
                                           "Q_el", "V_el", "g_el", "W_rc", "saved_rc", "pred_rc", "work_rc"]
        or [seg.name for seg in INT_STATE] != ["piv", "mass_piv", "dof", "piv_dense", "mass_piv_dense", "piv_rc"]):
    raise ImportError("layout.STATE and its segment constants disagree")


def borrowed(a):
    """``a`` itself (in Python); compiled, a view of ``a`` that holds no reference to its memory: its
    views and the arrays passed on from it cost no reference counting. Numba counts references
    with atomic instructions, at every compiled call per array argument and per view it cannot
    prove short-lived; for the packed state these were most of a step's time (~2 atomic operations
    per array and call, ~100 ns a call of a kernel with several arrays). Valid only while ``a``
    itself is alive: for views used within the compiled call that made them."""
    return a


def matrix_view(seg, rows, cols):
    """The contiguous segment ``seg`` (``rows * cols`` entries) as a C-ordered ``(rows, cols)`` view
    (in Python ``seg.reshape``). Compiled, the view is made without ``reshape``'s checks, which call
    a C helper (~70 ns a view); it holds the reference that ``seg`` holds (none if ``seg`` is
    :func:`borrowed`)."""
    return seg.reshape((rows, cols))


def _view_codegen(borrow):
    def codegen(context, builder, sig, args):
        ary = make_array(sig.args[0])(context, builder, args[0])
        out = make_array(sig.return_type)(context, builder)
        itemsize = ary.itemsize
        if borrow:  # the same array without its reference
            shape, strides = cgutils.unpack_tuple(builder, ary.shape), cgutils.unpack_tuple(builder, ary.strides)
            meminfo = cgutils.get_null_value(ary.meminfo.type)
        else:
            r = context.cast(builder, args[1], sig.args[1], types.intp)
            c = context.cast(builder, args[2], sig.args[2], types.intp)
            shape, strides, meminfo = [r, c], [builder.mul(c, itemsize), itemsize], ary.meminfo
        populate_array(out, data=ary.data, shape=cgutils.pack_array(builder, shape),
                       strides=cgutils.pack_array(builder, strides), itemsize=itemsize, meminfo=meminfo)
        return impl_ret_borrowed(context, builder, sig.return_type, out._getvalue())

    return codegen


@intrinsic
def _borrowed(typingctx, a):
    return a(a), _view_codegen(True)


@intrinsic
def _matrix_view(typingctx, seg, rows, cols):
    return types.Array(seg.dtype, 2, "C")(seg, rows, cols), _view_codegen(False)


def _contiguous_vector(a):
    return isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C"


@overload(borrowed, jit_options={"cache": True})
def _borrowed_compiled(a):
    if isinstance(a, types.Array):
        return lambda a: _borrowed(a)


@overload(matrix_view, jit_options={"cache": True})
def _matrix_view_compiled(seg, rows, cols):
    if _contiguous_vector(seg):
        return lambda seg, rows, cols: _matrix_view(seg, rows, cols)


def state_header(n: int, s: int, dense: bool = False, rc: bool = False) -> np.ndarray:
    """The integer array's header for ``n`` elements and ``s`` stages (offsets of every segment; the
    ``dense`` segments are empty unless ``dense``, the ``rc`` ones unless ``rc``)."""
    fo = np.concatenate([[0], np.cumsum([seg.length(n, s, dense, rc) for seg in STATE])])
    io = HEADER + np.concatenate([[0], np.cumsum([seg.length(n, s, dense, rc) for seg in INT_STATE])])
    return np.concatenate([[n, s], fo, io]).astype(np.int64)


def state_arrays(n: int, s: int, dense: bool = False, rc: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A zero float array and an integer array with its header, of the sizes of :data:`STATE`
    (with ``dense``: the segments of a dense mass, air loading, too; with ``rc``: the RC line's)."""
    header = state_header(n, s, dense, rc)
    ib = np.zeros(int(header[-1]), dtype=np.int64)
    ib[:HEADER] = header
    return np.zeros(int(header[INT_OFFSETS - 1])), ib


def state_slices(ib: np.ndarray) -> dict[str, slice]:
    """name -> slice of every float segment (Python side)."""
    o = ib[FLOAT_OFFSETS:INT_OFFSETS]
    return {seg.name: slice(int(o[k]), int(o[k + 1])) for k, seg in enumerate(STATE)}


# ----------------------------------------------------------------------------- the state's views (numba)
#: views of the packed state (:data:`STATE`), what every step below takes
DeaState = namedtuple("DeaState", ["q", "v", "a", "stats", "W", "dfdq", "jac_info", "mass_ab", "mass_W",
                                   "A", "b", "bhat", "H", "Sig", "Omega", "cap", "y", "sc", "saved",
                                   "stress", "piv", "mass_piv", "dof", "n", "Md", "Md_lu", "Wd", "pivd",
                                   "mass_pivd", "Q_el", "V_el", "g_el", "W_rc", "saved_rc", "piv_rc", "work",
                                   "pred", "pred_rc", "work_rc"])


@njit(inline="always")
def state_views(fb, ib):
    """:class:`DeaState`: views of the float array ``fb`` and the integer array ``ib`` of
    :func:`state_arrays` (offsets read from its header; no copy). Compiled, the
    views hold no reference (:func:`borrowed`): valid while ``fb``, ``ib`` are,
    i.e. within the compiled call that made them (a step's kernels then count no references)."""
    fb, ib = borrowed(fb), borrowed(ib)
    n, s = ib[0], ib[1]
    N = 2 * n - 1
    o = ib[FLOAT_OFFSETS:INT_OFFSETS]
    p = ib[INT_OFFSETS:HEADER]
    f = lambda k: fb[o[k]:o[k + 1]]  # noqa: E731
    d = N if o[SMASS_DENSE + 1] > o[SMASS_DENSE] else 0  # the dense mass (air loading) or none
    m = 3 * n - 1 if o[SW_RC + 1] > o[SW_RC] else 0  # the RC line's Newton matrix or none
    return DeaState(f(SQ), f(SV), f(SA), f(SSTATS), matrix_view(f(SW), N, 10),
                    matrix_view(f(SDFDQ), 7, N), f(SJAC), matrix_view(f(SMASS_AB), 7, N),
                    matrix_view(f(SMASS_W), N, 10), matrix_view(f(SA_TAB), s, s), f(SB), f(SBHAT),
                    f(SH), f(SSIG), f(SOMEGA), f(SCAP), f(SY), f(SSCALARS),
                    f(SSAVED), f(SSTRESS), ib[p[IPIV]:p[IPIV + 1]],
                    ib[p[IMASS_PIV]:p[IMASS_PIV + 1]], matrix_view(ib[p[IDOF]:p[IDOF + 1]], n, 4), n,
                    matrix_view(f(SMASS_DENSE), d, d), matrix_view(f(SMASS_DENSE_LU), d, d),
                    matrix_view(f(SW_DENSE), d, d), ib[p[IPIV_DENSE]:p[IPIV_DENSE + 1]],
                    ib[p[IMASS_PIV_DENSE]:p[IMASS_PIV_DENSE + 1]],
                    f(SQ_EL), f(SV_EL), f(SG_EL), matrix_view(f(SW_RC), m, 13), f(SSAVED_RC),
                    ib[p[IPIV_RC]:p[IPIV_RC + 1]], f(SWORK), f(SPRED), f(SPRED_RC), f(SWORK_RC))


@njit(inline="always")
def state_segment(fb, ib, k):
    """The float segment ``k`` of :data:`STATE` alone (a view holding no
    reference, as :func:`state_views`' are)."""
    return borrowed(fb)[ib[FLOAT_OFFSETS + k]:ib[FLOAT_OFFSETS + k + 1]]


@njit(inline="always")
def work_arrays(st):
    """``(kq, ka, work, newton_ab)``: the step's work arrays in the state's ``work`` segment (no
    allocation per interval), the stage slopes (s, N) each, the stage rows (9, N) and the Newton
    matrix's band (7, N); between intervals ``newton_ab`` is free scratch."""
    N, s, wk = st.q.shape[0], st.A.shape[0], st.work
    return (matrix_view(wk[:s * N], s, N), matrix_view(wk[s * N:2 * s * N], s, N),
            matrix_view(wk[2 * s * N:(2 * s + 9) * N], 9, N),
            matrix_view(wk[(2 * s + 9) * N:(2 * s + 16) * N], 7, N))


@njit(inline="always")
def predictor_ready(pred, h, N, s):
    """True if the last :data:`PREDICTOR_DEPTH` intervals were each one accepted step of size ``h``
    (their stages in ``pred``, :func:`keep_stages`): then
    :func:`conedea_plant.integrator.predict_stage` extrapolates."""
    for k in range(PREDICTOR_DEPTH):
        if pred[k * (1 + s * N)] != h:
            return False
    return True


@njit(inline="always")
def keep_stages(pred, h, ka, whole):
    """Keep an accepted step's stage accelerations for :func:`conedea_plant.integrator.predict_stage`
    (the newest of :data:`PREDICTOR_DEPTH` slots, each ``[h, ka]``): its size ``h`` if it covered its
    interval (``whole``), else 0 (not a sample of the sequence the predictor extrapolates)."""
    s, N = ka.shape[0], ka.shape[1]
    L = 1 + s * N
    for k in range((PREDICTOR_DEPTH - 1) * L - 1, -1, -1):
        pred[L + k] = pred[k]
    pred[0] = h if whole else 0.0
    for i in range(s):
        for j in range(N):
            pred[1 + i * N + j] = ka[i, j]
