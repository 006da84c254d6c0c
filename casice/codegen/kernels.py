"""Specialised C kernels of the bspline stall tables.

CasADi's ``interpolant(..., "bspline")`` (the :class:`~casice.model.icing.StallTable` of
``casice/icing.py``) is a tensor-product cubic whose knots are a subset of its grid, so between
neighbouring grid points it is one bicubic polynomial. :func:`fit_table_patch` samples the
bspline at 4 x 4 Chebyshev points inside every grid cell and solves for that polynomial in the
cell's local coordinates (the 4 x 4 Vandermonde matrix of the Chebyshev points has condition
number 8), and fits CasADi's derivative bsplines (which its Jacobian code evaluates) the same
way, so the gradient does not lose the digits that differentiating the fit would; then it
checks the patches against the bspline. :func:`render_tables` writes them as C
(``templates/casice_tables.c.in``), and :func:`substitute_tables` replaces the bodies of the
functions CasADi generated for the table (``stall_lift``) and its forward derivative
(``fwd1_stall_lift``) by calls to the kernel; everything else stays CasADi's code.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.icing import StallTable
from ..model.symbolic_model import Model
from .options import CodegenError
from .templates import render

__all__ = [
    "CELL_DOUBLES",
    "PATCH_TOLERANCE",
    "TablePatch",
    "fit_table_patch",
    "model_tables",
    "render_tables",
    "substitute_tables",
]

#: Largest accepted difference between a patch and CasADi's bspline, absolute [-] (the tables
#: are factors of order 1); the fit reaches about 3e-15.
PATCH_TOLERANCE = 1e-12

_NODES = np.cos((2 * np.arange(4) + 1) * np.pi / 8)  # Chebyshev points in (-1, 1)
_VINV = np.linalg.inv(np.vander(_NODES, 4, increasing=True))
_NODES3 = np.cos((2 * np.arange(3) + 1) * np.pi / 6)  # for the quadratic of a derivative
_VINV3 = np.linalg.inv(np.vander(_NODES3, 3, increasing=True))
#: Doubles per cell: the value's 16 coefficients, then 12 of dF/dalpha and 12 of dF/dt.
CELL_DOUBLES = 40
_MAX_BUCKETS = 4096


def _c_ident(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z]", "_", name)


@dataclass(frozen=True)
class _Axis:
    brk: np.ndarray  # grid points

    @property
    def n_cell(self) -> int:
        return len(self.brk) - 1

    @property
    def mid(self) -> np.ndarray:
        return 0.5 * (self.brk[1:] + self.brk[:-1])

    @property
    def half(self) -> np.ndarray:
        return 0.5 * np.diff(self.brk)

    def buckets(self) -> tuple[int, float, np.ndarray]:
        """(n_bucket, 1/bucket width, first cell of each bucket): a bucket is never wider than
        the narrowest cell, so the C search corrects its guess by at most one step."""
        lo, hi = float(self.brk[0]), float(self.brk[-1])
        n = int(min(_MAX_BUCKETS, math.ceil((hi - lo) / float(np.min(np.diff(self.brk))) - 1e-9)))
        n = max(n, 1)
        starts = lo + (hi - lo) * np.arange(n) / n
        cells = np.clip(np.searchsorted(self.brk, starts, side="right") - 1, 0, self.n_cell - 1)
        return n, n / (hi - lo), cells

    def cell(self, x: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.brk, x, side="right") - 1, 0, self.n_cell - 1)


@dataclass(frozen=True)
class TablePatch:
    """One stall table as per-cell bicubic polynomials.

    Attributes
    ----------
    table : StallTable
        The table (its ``fn`` is the CasADi bspline the patches reproduce).
    c_name : str
        Name of the C kernel, ``casice_table_<fn name>``.
    coef : numpy.ndarray, shape (n_alpha_cells, n_t_cells, 4, 4)
        ``coef[ia, it, i, j]`` multiplies ``s**i * r**j`` (local coordinates in [-1, 1]).
    grad_alpha : numpy.ndarray, shape (n_alpha_cells, n_t_cells, 3, 4)
        The same for dF/dalpha [1/deg] (quadratic in s).
    grad_t : numpy.ndarray, shape (n_alpha_cells, n_t_cells, 4, 3)
        The same for dF/dt [1/min] (quadratic in r).
    brk_alpha_deg, brk_t_min : numpy.ndarray
        Cell boundaries [deg], [min]: the grid points where the polynomial changes.
    max_error : float
        Largest difference to CasADi's bspline found by the check [-].
    max_grad_error : float
        Largest difference of the gradient to CasADi's derivative, relative to the largest
        gradient component of the table [-].
    """

    table: StallTable
    c_name: str
    coef: np.ndarray
    grad_alpha: np.ndarray
    grad_t: np.ndarray
    brk_alpha_deg: np.ndarray
    brk_t_min: np.ndarray
    max_error: float
    max_grad_error: float

    @property
    def fn_name(self) -> str:
        """Name of the CasADi interpolant Function (``stall_lift``)."""
        return self.table.fn.name()

    @property
    def axes(self) -> tuple[_Axis, _Axis]:
        """The alpha [deg] and ice-time [min] breakpoints of the patches, as searchable axes."""
        return _Axis(self.brk_alpha_deg), _Axis(self.brk_t_min)

    def evaluate(self, alpha_deg: Iterable[float], t_min: Iterable[float]
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The patches in numpy, as the C kernel computes them: ``(value, gradient (n, 2))``.

        Both coordinates are hard-clamped to the grid (the model clamps before the table);
        the gradient is 0 along a coordinate outside the grid.
        """
        ax_a, ax_t = self.axes
        a = np.asarray(alpha_deg, float).ravel()
        t = np.asarray(t_min, float).ravel()
        ac = np.clip(a, ax_a.brk[0], ax_a.brk[-1])
        tc = np.clip(t, ax_t.brk[0], ax_t.brk[-1])
        ia, it = ax_a.cell(ac), ax_t.cell(tc)
        c = self.coef[ia, it]  # (n, 4, 4)
        s = (ac - ax_a.mid[ia]) * (1.0 / ax_a.half[ia])
        r = (tc - ax_t.mid[it]) * (1.0 / ax_t.half[it])
        q = [((c[:, 3, j] * s + c[:, 2, j]) * s + c[:, 1, j]) * s + c[:, 0, j] for j in range(4)]
        f = ((q[3] * r + q[2]) * r + q[1]) * r + q[0]
        g, h = self.grad_alpha[ia, it], self.grad_t[ia, it]
        e = [(g[:, 2, j] * s + g[:, 1, j]) * s + g[:, 0, j] for j in range(4)]
        k = [((h[:, 3, j] * s + h[:, 2, j]) * s + h[:, 1, j]) * s + h[:, 0, j] for j in range(3)]
        ga = ((e[3] * r + e[2]) * r + e[1]) * r + e[0]
        gt = (k[2] * r + k[1]) * r + k[0]
        ga = np.where((a >= ax_a.brk[0]) & (a <= ax_a.brk[-1]), ga, 0.0)
        gt = np.where((t >= ax_t.brk[0]) & (t <= ax_t.brk[-1]), gt, 0.0)
        return f, np.column_stack([ga, gt])


def _grid(table: StallTable) -> tuple[np.ndarray, np.ndarray]:
    ga = table.grid_alpha_deg if table.grid_alpha_deg is not None else table.alpha_deg
    gt = table.grid_t_min if table.grid_t_min is not None else table.t_min
    return np.asarray(ga, float), np.asarray(gt, float)


def check_points(table: StallTable, n_random: int = 4000, seed: int = 0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Points on the grid of ``table`` for a check: random ones, every grid point and the
    cell boundaries along each edge (alpha [deg], t [min])."""
    ga, gt = _grid(table)
    rng = np.random.default_rng(seed)
    a = [rng.uniform(ga[0], ga[-1], n_random), np.repeat(ga, len(gt)), ga, ga,
         np.full(len(gt), ga[0]), np.full(len(gt), ga[-1])]
    t = [rng.uniform(gt[0], gt[-1], n_random), np.tile(gt, len(ga)),
         np.full(len(ga), gt[0]), np.full(len(ga), gt[-1]), gt, gt]
    return np.concatenate(a), np.concatenate(t)


def _bspline(table: StallTable, a: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.asarray(table.fn.map(len(a))(np.vstack([a, t]))).ravel()


def _gradient_function(table: StallTable) -> ca.Function:
    x = ca.MX.sym("x", 2)
    return ca.Function("table_gradient", [x], [ca.jacobian(table.fn(x), x)], ["x"], ["grad"])


def _bspline_grad(table: StallTable, a: np.ndarray, t: np.ndarray) -> np.ndarray:
    jac = _gradient_function(table)
    return np.asarray(jac.map(len(a))(np.vstack([a, t]))).reshape(len(a), 2)


def _samples(fn: ca.Function, brk_a: np.ndarray, brk_t: np.ndarray, nodes_a: np.ndarray,
             nodes_t: np.ndarray) -> np.ndarray:
    """``fn`` at the tensor nodes of every cell: shape (na, nt, len(nodes_a), len(nodes_t), m)."""
    ax_a, ax_t = _Axis(brk_a), _Axis(brk_t)
    na, nt, ka, kt = ax_a.n_cell, ax_t.n_cell, len(nodes_a), len(nodes_t)
    pa = ax_a.mid[:, None] + ax_a.half[:, None] * nodes_a[None, :]
    pt = ax_t.mid[:, None] + ax_t.half[:, None] * nodes_t[None, :]
    aa = np.broadcast_to(pa[:, None, :, None], (na, nt, ka, kt)).ravel()
    tt = np.broadcast_to(pt[None, :, None, :], (na, nt, ka, kt)).ravel()
    out = np.asarray(fn.map(len(aa))(np.vstack([aa, tt])))  # (1, m * n)
    return out.reshape(len(aa), -1).reshape(na, nt, ka, kt, -1)


def _fit(table: StallTable, brk_a: np.ndarray, brk_t: np.ndarray) -> np.ndarray:
    """Bicubic coefficients of every cell of the breakpoints (sampled at Chebyshev points)."""
    samples = _samples(table.fn, brk_a, brk_t, _NODES, _NODES)[..., 0]
    return np.einsum("ik,abkl,jl->abij", _VINV, samples, _VINV)


def _fit_grad(table: StallTable, brk_a: np.ndarray, brk_t: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of CasADi's dF/dalpha (quadratic in s) and dF/dt (quadratic in r)."""
    jac = _gradient_function(table)
    ja = _samples(jac, brk_a, brk_t, _NODES3, _NODES)[..., 0]
    jt = _samples(jac, brk_a, brk_t, _NODES, _NODES3)[..., 1]
    return (np.einsum("ik,abkl,jl->abij", _VINV3, ja, _VINV),
            np.einsum("ik,abkl,jl->abij", _VINV, jt, _VINV3))


def _poly(coef: np.ndarray, s: np.ndarray, r: np.ndarray) -> np.ndarray:
    """sum coef[i, j] s^i r^j over a grid of s (rows) and r (columns)."""
    return np.einsum("ij,ai,bj->ab", coef, np.vander(s, 4, increasing=True),
                     np.vander(r, 4, increasing=True))


def _breakpoints(brk: np.ndarray, coef: np.ndarray, axis: int, tol: float) -> np.ndarray:
    """The grid points where the bspline changes polynomial along ``axis`` (plus the ends).

    Cells whose neighbour's polynomial, continued, reproduces theirs to ``tol`` are merged:
    the bspline's knots are a subset of its grid, and flat stretches of a table are one
    polynomial even across a knot.
    """
    keep = [0]
    c = np.moveaxis(coef, axis, 0)  # (n_cell along axis, n_cell other, 4, 4)
    half = 0.5 * np.diff(brk)
    mid = 0.5 * (brk[1:] + brk[:-1])
    for k in range(1, len(brk) - 1):
        # points of cell k in the coordinates of cell k-1 and of cell k
        x = mid[k] + half[k] * _NODES
        s_left, s_own = (x - mid[k - 1]) / half[k - 1], (x - mid[k]) / half[k]
        same = True
        for m in range(c.shape[1]):
            if axis == 0:
                left, own = _poly(c[k - 1, m], s_left, _NODES), _poly(c[k, m], s_own, _NODES)
            else:
                left = _poly(c[k - 1, m].T, s_left, _NODES)
                own = _poly(c[k, m].T, s_own, _NODES)
            if np.max(np.abs(left - own)) > tol:
                same = False
                break
        if not same:
            keep.append(k)
    keep.append(len(brk) - 1)
    return brk[keep]


def fit_table_patch(table: StallTable) -> TablePatch:
    """The per-cell bicubic patches of ``table``, checked against CasADi's bspline.

    The cells are the stretches between the grid points where the bspline changes polynomial
    (a subset of the grid: its knots, fewer where the table is flat).

    Raises
    ------
    CodegenError
        The table is not 2-D, or a patch differs from the bspline by more than
        :data:`PATCH_TOLERANCE` (a bspline that is not cubic between grid points).
    """
    ga, gt = _grid(table)
    if table.fn.n_in() != 1 or table.fn.nnz_in(0) != 2 or table.fn.nnz_out(0) != 1:
        raise CodegenError(f"stall table {table.name!r}: expected a scalar 2-D interpolant")
    grid_coef = _fit(table, ga, gt)
    ba = _breakpoints(ga, grid_coef, 0, 1e-12)
    bt = _breakpoints(gt, grid_coef, 1, 1e-12)
    a, t = check_points(table)
    ref = _bspline(table, a, t)
    # the derivative check stays off the cell boundaries, where the third derivative jumps
    # and CasADi picks a side that the rounding of the coordinate decides
    ai, ti = a[:4000], t[:4000]
    gref = _bspline_grad(table, ai, ti)
    gscale = np.maximum(np.max(np.abs(gref), axis=0), 1e-300)
    name = f"casice_table_{_c_ident(table.fn.name())}"
    best = None
    candidates = [(ba, bt), (ga, gt)] if (len(ba), len(bt)) != (len(ga), len(gt)) else [(ga, gt)]
    for brk_a, brk_t in candidates:  # merged cells first, the grid cells if they fail
        coef = grid_coef if brk_a is ga and brk_t is gt else _fit(table, brk_a, brk_t)
        g_a, g_t = _fit_grad(table, brk_a, brk_t)
        patch = TablePatch(table, name, coef, g_a, g_t, brk_a, brk_t, 0.0, 0.0)
        f, _ = patch.evaluate(a, t)
        _, gi = patch.evaluate(ai, ti)
        err = float(np.max(np.abs(f - ref)))
        gerr = float(np.max(np.abs(gi - gref) / gscale))
        best = TablePatch(table, name, coef, g_a, g_t, brk_a, brk_t, err, gerr)
        if err <= PATCH_TOLERANCE and gerr <= PATCH_TOLERANCE:
            return best
    raise CodegenError(f"stall table {table.name!r}: the per-cell polynomials differ from "
                       f"CasADi's bspline by {best.max_error:.2e} (gradient "
                       f"{best.max_grad_error:.2e}); is it cubic between grid points?")


def model_tables(model: Model, funcs: Sequence[ca.Function]) -> list[StallTable]:
    """The model's stall tables whose interpolants ``funcs`` call.

    An interpolant called by ``funcs`` with a table's name but other data (an ``extra``
    Function built from another model) is not returned, so its CasADi code is kept.
    """
    called: dict[str, list[ca.Function]] = {}
    for f in funcs:
        for g in f.find_functions():
            called.setdefault(g.name(), []).append(g)
    out = []
    for table in model.icing.tables.values():
        found = called.get(table.fn.name(), [])
        ser = table.fn.serialize()
        if found and all(g.serialize() == ser for g in found):
            out.append(table)
    return out


def _c_list(values: Iterable[float], per_line: int = 0) -> str:
    items = [repr(float(v)) for v in values]
    if not per_line:
        return ", ".join(items)
    return ",\n".join("  " + ", ".join(items[i:i + per_line])
                      for i in range(0, len(items), per_line))


def render_tables(patches: Sequence[TablePatch]) -> tuple[str, str]:
    """``(casice_tables.c, casice_tables.h)`` for the patches (no tables: empty kernels)."""
    blocks, decls = [], []
    for p in patches:
        ax_a, ax_t = p.axes
        nba, iba, bka = ax_a.buckets()
        nbt, ibt, bkt = ax_t.buckets()
        # per cell: value[4 j + i], then dF/dalpha[3 j + i], dF/dt[4 j + i] (s^i r^j)
        na, nt = p.coef.shape[:2]
        flat = np.concatenate([np.transpose(p.coef, (0, 1, 3, 2)).reshape(na, nt, 16),
                               np.transpose(p.grad_alpha, (0, 1, 3, 2)).reshape(na, nt, 12),
                               np.transpose(p.grad_t, (0, 1, 3, 2)).reshape(na, nt, 12)],
                              axis=2).reshape(-1)
        t = p.table
        blocks.append(render(
            "table.c.in", NAME=p.c_name,
            DESCRIPTION=f"CasADi interpolant {p.fn_name} (stall table {t.name!r}), "
                        f"{ax_a.n_cell} x {ax_t.n_cell} cells, checked to {p.max_error:.1e}",
            NA=ax_a.n_cell, NA1=ax_a.n_cell + 1, NT=ax_t.n_cell, NT1=ax_t.n_cell + 1,
            NBA=nba, NBT=nbt, NCOEF=flat.size,
            BRK_A=_c_list(ax_a.brk), MID_A=_c_list(ax_a.mid), IH_A=_c_list(1.0 / ax_a.half),
            BK_A=", ".join(str(int(c)) for c in bka), X0_A=repr(float(ax_a.brk[0])),
            IB_A=repr(float(iba)),
            BRK_T=_c_list(ax_t.brk), MID_T=_c_list(ax_t.mid), IH_T=_c_list(1.0 / ax_t.half),
            BK_T=", ".join(str(int(c)) for c in bkt), X0_T=repr(float(ax_t.brk[0])),
            IB_T=repr(float(ibt)),
            COEF=_c_list(flat, per_line=4)))
        decls.append(f"double {p.c_name}(double alpha_deg, double t_min);")
        decls.append(f"double {p.c_name}_grad(double alpha_deg, double t_min, double *grad);")
    c = render("casice_tables.c.in", CELL=CELL_DOUBLES, TABLES="".join(blocks) if blocks else
               "\n/* no stall tables in this model */\n")
    h = render("casice_tables.h.in", DECLARATIONS="\n".join(decls) if decls else
               "/* (none: this model has no stall tables) */")
    return c, h


#: CasADi's own body stays after the kernel's return: unreached, it keeps its bspline data and
#: helpers referenced, so a build with -Wall has no unused-variable warnings.
_KEPT = "  {  /* CasADi's generic code, not reached (its data stay referenced) */\n"

_SIG = (r"static int (?P<cname>\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
        r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n")


def substitute_tables(src: str, patches: Sequence[TablePatch]) -> tuple[str, list[str]]:
    """Route CasADi's generated table functions through the kernels.

    Puts the kernel call at the start of the body of ``NAME:(x[2])->(f)`` (value) and
    ``fwd1_NAME:(x[2],out_f[1x1,0nz],fwd_x[2])->(fwd_f)`` (forward derivative, used by the
    Jacobian) for every patched table; other generated functions (and any other derivative
    form) stay CasADi's. Returns the source and the names of the replaced functions.
    """
    done: list[str] = []
    for p in patches:
        n = re.escape(p.fn_name)
        forms = ((rf"{n}:\(x\[2\]\)->\(f\)", "table_value.c.in", p.fn_name),
                 (rf"fwd1_{n}:\(x\[2\],out_f\[1x1,0nz\],fwd_x\[2\]\)->\(fwd_f\)",
                  "table_fwd.c.in", f"fwd1_{p.fn_name}"))
        for comment, template, label in forms:
            pat = re.compile(rf"^(/\* {comment} \*/\n{_SIG})(?P<body>.*?)^\}}\n",
                             re.MULTILINE | re.DOTALL)
            hits = pat.findall(src)
            if len(hits) != 1:
                continue
            proto = (f"double {p.c_name}(double alpha_deg, double t_min);\n" if
                     template == "table_value.c.in" else
                     f"double {p.c_name}_grad(double alpha_deg, double t_min, double *grad);\n")
            body = render(template, NAME=p.c_name)
            src = pat.sub(lambda m, body=body, proto=proto:
                          proto + m.group(1) + body + _KEPT + m.group("body") + "  }\n}\n", src)
            done.append(label)
    return src, done
