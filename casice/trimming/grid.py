"""Trim maps: N trims over a product of ice time, speed, altitude, mass, bank and flight-path angle.

:func:`trim_grid` solves the points block by block (``block_size`` points, default 2,000), one
solve per block. As for single trims (:class:`~casice.trimming.api.Trimmer`), the square trim system
of
every point of the block is first tried with Newton's method, all points at once (the single
trim's constraints and exact Jacobian through ``Function.map``, and its start, tolerance, bound
checks and limit-free diagnosis). The points it leaves open form one sparse, block-separable
IPOPT NLP: the single trim's limit-free ("relaxed") NLP of each point, stacked, its
constraints, Jacobian and Hessian the mapped single-point functions with block-diagonal
sparsity. Every root is then classified exactly like a single trim: inside every bound it is
the trim; beyond a limit the point is infeasible, with the limit the limit-free equilibrium
exceeds most (the same names, required values and messages as
:class:`~casice.trimming.api.TrimError`).

Two kinds of point are handed to a single trim
(:meth:`~casice.trimming.api.Trimmer.solve_condition`)
so that they too get exactly its answer: a root too close to a bound to tell (IPOPT's bound
handling decides), and a point the block NLP leaves without any root (below the stall speed,
where the limit-free problem may still have far post-stall equilibria, alpha 20-35 deg and
throttle 4-9, which IPOPT reaches or not depending on its path). Both are rare inside the
flight envelope.

The result, :class:`TrimGrid`, is a labelled N-D table (numpy arrays with named dimensions and
coordinates). It is written as ``.npz`` plus a JSON sidecar (:meth:`TrimGrid.save`, read back by
:meth:`TrimGrid.load`) and as a long CSV table (:meth:`TrimGrid.to_csv`); with the optional
xarray package also as a Dataset or netCDF (:meth:`TrimGrid.to_xarray`, :meth:`to_netcdf`).
xarray is not a dependency: the table is a handful of same-shaped arrays, which numpy and a
JSON file describe completely, and ``.npz`` round-trips them bit for bit.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dgesv

from ..io.fileio import atomic_write_bytes, atomic_write_text
from ..model.symbolic_model import Model
from .api import (
    _GAMMA_MAX_RAD,
    _I_GAMMA,
    _I_OMEGA,
    _IX,
    _LIMIT_KINDS,
    _NG,
    _NPAR,
    _NZ,
    FALLBACKS,
    TrimCondition,
    TrimError,
    Trimmer,
    TrimResult,
    TrimSettings,
    _as_fallback,
    _exceedances,
    _fallback_error,
    _guess_batch,
    _TrimCore,
    detached,
)

__all__ = [
    "GRID_AXES",
    "GRID_VARIABLES",
    "TrimGrid",
    "TrimGridError",
    "trim_grid",
]

#: The axes a trim map may vary, with their units (the arguments of
# :func:`casice.trimming.api.trim`).
GRID_AXES: dict[str, str] = {
    "t_ice_min": "min", "speed_m_s": "m/s", "altitude_m": "m", "mass_kg": "kg",
    "bank_deg": "deg", "gamma_deg": "deg",
}

#: Variables of a :class:`TrimGrid` (each of the grid's shape): name -> (unit, description).
GRID_VARIABLES: dict[str, tuple[str, str]] = {
    "feasible": ("-", "the requested trim exists"),
    "trimmed": ("-", "a trim exists: the requested one or its fallback"),
    "fallback": ("-", "the trim is the fallback (the requested one is lost)"),
    "binding": ("-", "limit that prevents the requested trim ('' where it exists; 'none' for "
                     "a solver failure)"),
    "required": ("-|deg", "what the limit-free equilibrium needs of the binding quantity "
                          "(throttle [-], angles [deg]); NaN where the trim exists or no "
                          "equilibrium exists"),
    "limit": ("-|deg", "the binding limit, in the unit of 'required'"),
    "exceedance": ("-|deg", "how far beyond it: |required - limit|"),
    "fallback_binding": ("-", "limit that prevents the fallback too ('' where it exists)"),
    "alpha_deg": ("deg", "angle of attack of the trim"),
    "beta_deg": ("deg", "sideslip"),
    "theta_deg": ("deg", "pitch angle"),
    "phi_deg": ("deg", "bank angle"),
    "gamma_deg": ("deg", "flight-path angle (given, or solved by a fallback)"),
    "speed_m_s": ("m/s", "true airspeed"),
    "elevator_deg": ("deg", "mean elevator, trailing edge down positive"),
    "aileron_deg": ("deg", "aileron (da_L - da_R)/2, positive rolls right"),
    "rudder_deg": ("deg", "rudder, trailing edge left positive"),
    "throttle_L": ("-", "left throttle"),
    "throttle_R": ("-", "right throttle"),
    "turn_rate_deg_s": ("deg/s", "turn rate"),
    "load_factor": ("-", "load factor |specific force| / g0"),
    "residual": ("-", "norm of the trim equations at the trim"),
    "solver": ("-", "how the point was solved: 'newton' (the block's Newton presolve), "
                    "'ipopt' (the block NLP), 'single' (a single trim)"),
}

_ST_FEASIBLE, _ST_LIMIT, _ST_NO_EQ, _ST_OPEN = 0, 1, 2, 3


# --------------------------------------------------------------------------- evaluation
class _Batch:
    """The trim constraints, their Jacobian and the load factor of many points through mapped
    Functions (chunks of 128 points keep the Jacobians in cache; a remainder uses the smaller
    maps of 32, 8 and 1 points, so few points cost few evaluations). ``jacobian=False``
    evaluates the constraints and the load factor only (a quarter of the cost)."""

    SIZES: tuple[int, ...] = (128, 32, 8, 1)

    def __init__(self, core: _TrimCore):
        self._core = core
        self._maps: dict[tuple[int, bool], tuple[Any, ...]] = {}
        z, par = ca.SX.sym("z", _NZ), ca.SX.sym("par", _NPAR)
        g, _, n = core.newton(z, par)
        self._gn = ca.Function("casice_trim_g_n", [z, par], [g, n], ["z", "par"], ["g", "n"],
                               {"cse": True})

    def _map(self, size: int, jac: bool) -> tuple[Any, ...]:
        mp = self._maps.get((size, jac))
        if mp is None:
            Z, P = np.zeros((size, _NZ)), np.zeros((size, _NPAR))
            G, N = np.zeros((size, _NG)), np.zeros(size)
            J = np.zeros((size, _NZ, _NG))  # per point J^T (CasADi is column-major)
            base = self._core.newton if jac else self._gn
            fn = base.map(size) if size > 1 else base
            buf, trigger = fn.buffer()
            buf.set_arg(0, memoryview(Z))
            buf.set_arg(1, memoryview(P))
            for i, a in enumerate((G, J, N) if jac else (G, N)):
                buf.set_res(i, memoryview(a))
            mp = self._maps[size, jac] = (Z, P, G, J, N, trigger, buf, fn)
        return mp

    def __call__(self, Z: np.ndarray, P: np.ndarray, jacobian: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = Z.shape[0]
        G, N = np.empty((n, _NG)), np.empty(n)
        J = np.empty((n, _NZ, _NG) if jacobian else (0, _NZ, _NG))
        a = 0
        while a < n:
            size = next(s for s in self.SIZES if s <= n - a)
            zb, pb, gb, jb, nb, trigger = self._map(size, jacobian)[:6]
            b = a + size
            zb[:], pb[:] = Z[a:b], P[a:b]
            trigger()
            G[a:b], N[a:b] = gb, nb
            if jacobian:
                J[a:b] = jb
            a = b
        return G, J, N


def _batch(core: _TrimCore) -> _Batch:
    b = getattr(core, "_grid_batch", None)
    if b is None:
        b = core._grid_batch = _Batch(core)  # type: ignore[attr-defined]
    return b


def _solve_many(A: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``A[i] x[i] = r[i]``; returns the solutions and a mask of singular systems."""
    try:
        return np.linalg.solve(A, r[..., None])[..., 0], np.zeros(len(A), bool)
    except np.linalg.LinAlgError:
        x = np.zeros_like(r)
        sing = np.zeros(len(A), bool)
        for i in range(len(A)):
            xi, info = dgesv(A[i], r[i])[2:]
            sing[i] = info != 0
            x[i] = xi
        return x, sing


def _newton_batch(batch: _Batch, Z0: np.ndarray, P: np.ndarray, free: np.ndarray,
                  rows: np.ndarray, tol: float, max_iter: int) -> dict[str, np.ndarray]:
    """Newton on the square systems of many points: the single trim's fast path, vectorized
    (same start, steps, stopping test and safeguards)."""
    n = Z0.shape[0]
    Z = Z0.copy()
    conv = np.zeros(n, bool)
    iters = np.zeros(n, int)
    G = np.full((n, _NG), np.nan)
    Nl = np.full(n, np.nan)
    act = np.arange(n)
    last = np.full(n, np.inf)  # each point's previous residual
    it = 0
    while act.size:
        # points whose last residual was tiny have most likely converged with the step just
        # taken: check them with the constraints alone before paying for their Jacobian
        cheap = last[act] < 1e-7
        g = np.empty((act.size, _NG))
        nl = np.empty(act.size)
        J = np.empty((act.size, _NZ, _NG))
        if cheap.any():
            g[cheap], _, nl[cheap] = batch(Z[act[cheap]], P[act[cheap]], jacobian=False)
            rc = np.abs(g[cheap][:, rows]).max(axis=1)
            cheap[np.flatnonzero(cheap)[~(rc <= tol)]] = False  # not yet: full evaluation
        full = ~cheap
        if full.any():
            g[full], J[full], nl[full] = batch(Z[act[full]], P[act[full]])
        r = g[:, rows]
        rmax = np.abs(r).max(axis=1)
        ok = rmax <= tol
        bad = ~(rmax <= 1e10)
        done = act[ok]
        conv[done], G[done], Nl[done], iters[done] = True, g[ok], nl[ok], it
        keep = ~(ok | bad)
        if it == max_iter or not keep.any():
            break
        last[act] = rmax
        act, r, J = act[keep], r[keep], J[keep]
        A = J[:, free][:, :, rows].transpose(0, 2, 1)
        step, sing = _solve_many(A, r)
        act, step = act[~sing], step[~sing]
        Zf = Z[act][:, free] - step
        Z[act[:, None], free[None, :]] = Zf
        it += 1
        phys = (Z[act, 0] > 0.0) & (np.abs(Z[act, 1]) < 1.5)
        act = act[phys]
    return {"z": Z, "conv": conv, "iterations": iters, "g": G, "n": Nl}


def _box(Z: np.ndarray, lb: np.ndarray, ub: np.ndarray, free: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """The single trim's fast-path bound tests: strictly inside (by 1e-6 relative) and clearly
    beyond (by 1e-6 relative to the bound)."""
    zf, lo, hi = Z[:, free], lb[:, free], ub[:, free]
    span = 1e-6 * np.maximum(1.0, np.abs(zf))
    inside = np.all(zf - lo > span, axis=1) & np.all(hi - zf > span, axis=1)
    with np.errstate(invalid="ignore"):
        beyond = np.any((lo - zf > 1e-6 * np.maximum(1.0, np.abs(lo)))
                        | (zf - hi > 1e-6 * np.maximum(1.0, np.abs(hi))), axis=1)
    return inside, beyond


# --------------------------------------------------------------------------- the block NLP
class _BlockNLP:
    """The limit-free trim NLP of m points as one block-separable IPOPT problem.

    The single trim's relaxed NLP (same unknowns, limit-free bounds, equations, zero objective
    and IPOPT options) for every point, stacked: ``x = vec(Z)`` with ``Z`` the 21 x m NLP
    vectors, the constraints ``Function.map`` of the single trim's. The constraint Jacobian
    and the Hessian of the Lagrangian are given to IPOPT as the mapped single-point functions
    with block-diagonal sparsity (the points do not couple), so each costs what m single-point
    evaluations cost.
    """

    def __init__(self, core: _TrimCore, settings: TrimSettings, m: int):
        single = core.solver
        jac, hess, gfun = (single.get_function(n) for n in ("nlp_jac_g", "nlp_hess_l",
                                                           "nlp_g"))
        x, p = ca.MX.sym("x", _NZ * m), ca.MX.sym("p", _NPAR * m)
        Z, P = ca.reshape(x, _NZ, m), ca.reshape(p, _NPAR, m)
        g = ca.vec(gfun.map(m)(Z, P))
        G, J = jac.map(m)(Z, P)
        jac_fn = ca.Function("casice_trim_block_jac_g", [x, p],
                             [ca.vec(G), ca.sparsity_cast(J, _blockdiag(jac.sparsity_out(1),
                                                                         m))],
                             ["x", "p"], ["g", "jac_g_x"])
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", _NG * m)
        H = hess.map(m)(Z, P, lam_f, ca.reshape(lam_g, _NG, m))
        hess_fn = ca.Function("casice_trim_block_hess_l", [x, p, lam_f, lam_g],
                              [ca.sparsity_cast(H, _blockdiag(hess.sparsity_out(0), m))],
                              ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        opts = settings.options()
        opts.update({"jac_g": jac_fn, "hess_lag": hess_fn})
        self.m = m
        self.solver = ca.nlpsol("casice_trim_block", "ipopt",
                                {"x": x, "p": p, "f": ca.MX(0), "g": g}, opts)

    def solve(self, Z0: np.ndarray, P: np.ndarray, lb: np.ndarray, ub: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, str]:
        """Solve from ``Z0`` (m, 21); returns the points' z (m, 21) and IPOPT's status."""
        m = self.m
        sol = self.solver(x0=Z0.ravel(), p=P.ravel(), lbx=lb.ravel(), ubx=ub.ravel(),
                          lbg=np.tile(lbg, m), ubg=np.tile(ubg, m))
        status = str(self.solver.stats().get("return_status"))
        return np.asarray(sol["x"]).reshape(m, _NZ), status


def _blockdiag(sp: ca.Sparsity, m: int) -> ca.Sparsity:
    """m copies of a sparsity pattern on the diagonal (nonzeros in the order of the m
    horizontally concatenated copies a mapped Function returns)."""
    return ca.diagcat(*([ca.DM(sp, 1.0)] * m)).sparsity()


def _block_nlp(core: _TrimCore, settings: TrimSettings, m: int) -> _BlockNLP:
    """The block NLP for at least m points (sizes rounded up to a power of two, so a few
    solvers serve every block; extra slots repeat a point)."""
    size = max(1, 1 << (m - 1).bit_length())
    cache = getattr(core, "_grid_nlps", None)
    if cache is None:
        cache = core._grid_nlps = {}  # type: ignore[attr-defined]
    nlp = cache.get(size)
    if nlp is None:
        nlp = cache[size] = _BlockNLP(core, settings, size)
    return nlp


# --------------------------------------------------------------------------- points
@dataclass
class _Points:
    """A flat list of conditions sharing one pattern (the template's)."""

    template: TrimCondition
    maneuver: str  # as requested ("level" becomes "climb" where gamma != 0)
    t: np.ndarray
    V: np.ndarray  # NaN: free speed
    h: np.ndarray
    mass: np.ndarray
    bank: np.ndarray  # rad; NaN: none
    gamma: np.ndarray  # rad; NaN: solved

    def __len__(self) -> int:
        return self.t.size

    def take(self, idx: np.ndarray) -> _Points:
        return _Points(self.template, self.maneuver, self.t[idx], self.V[idx], self.h[idx],
                       self.mass[idx], self.bank[idx], self.gamma[idx])

    def condition(self, i: int) -> TrimCondition:
        """The single-trim condition of point i (as :meth:`Trimmer.condition` builds it)."""
        c = self.template
        gamma = None if math.isnan(self.gamma[i]) else float(self.gamma[i])
        man = self.maneuver
        if man == "level" and gamma != 0.0:  # as Trimmer.condition: a solved gamma too
            man = "climb"
        return replace(c, t_ice_min=float(self.t[i]),
                       speed_m_s=None if math.isnan(self.V[i]) else float(self.V[i]),
                       altitude_m=float(self.h[i]), mass_kg=float(self.mass[i]),
                       bank_rad=None if math.isnan(self.bank[i]) else float(self.bank[i]),
                       gamma_rad=gamma, maneuver=man)


def _arrays(tr: Trimmer, pts: _Points, relaxed: bool
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bounds (n, 21) and the common constraint bounds (14,) of the points: the template's
    single-trim bounds with the columns that vary along the grid filled in."""
    c = pts.template
    lb0, ub0, lbg, ubg = tr.bounds_for(c, relaxed)
    n = len(pts)
    lb, ub = np.tile(lb0, (n, 1)), np.tile(ub0, (n, 1))
    if c.speed_m_s is not None:
        lb[:, 0] = ub[:, 0] = pts.V
    lb[:, _IX["h"]] = ub[:, _IX["h"]] = pts.h
    if c.alpha_rad is None and not relaxed:
        caps = {t: tr.model.alpha_cap_rad(t) for t in np.unique(pts.t)}
        ub[:, 1] = [caps[t] for t in pts.t]
    if c.gamma_rad is not None:
        lb[:, _I_GAMMA] = ub[:, _I_GAMMA] = pts.gamma
    if c.maneuver == "engine-out" and c.bank_rad is not None:
        lb[:, _IX["phi"]] = ub[:, _IX["phi"]] = pts.bank
    return lb, ub, lbg, ubg


def _params(tr: Trimmer, pts: _Points) -> np.ndarray:
    n = len(pts)
    P = np.tile(tr.parameter_vector(pts.template), (n, 1))
    P[:, 0], P[:, 1] = pts.t, pts.mass
    P[:, 5] = np.nan_to_num(pts.bank, nan=0.0)
    return P


def _guesses(tr: Trimmer, pts: _Points) -> np.ndarray:
    c = pts.template
    turn = c.maneuver == "turn"
    bank = np.nan_to_num(pts.bank, nan=0.0) if turn else np.zeros(len(pts))
    return _guess_batch(tr.model, pts.V, pts.h, pts.mass, bank, np.nan_to_num(pts.gamma),
                        c.alpha_rad, c.throttle)


@dataclass
class _Solved:
    """Per-point outcome of :func:`_solve_points`."""

    status: np.ndarray  # _ST_*
    z: np.ndarray  # the trim (status feasible) or the limit-free equilibrium (status limit)
    residual: np.ndarray
    load: np.ndarray
    iterations: np.ndarray
    solver: np.ndarray  # "newton", "ipopt", "single"
    single: dict[int, TrimResult | TrimError] = field(default_factory=dict)
    binding: np.ndarray = field(default_factory=lambda: np.zeros(0, "<U11"))
    required: np.ndarray = field(default_factory=lambda: np.zeros(0))
    limit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    exceedance: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _solve_points(tr: Trimmer, pts: _Points, presolve: bool = True) -> _Solved:
    """Solve one block, point by point as :meth:`Trimmer.solve_condition` from its default
    start: the Newton presolve on every point (the single trim's fast path, then its
    limit-free diagnosis), one block IPOPT NLP for the points it leaves open, single trims for
    roots on a bound."""
    core, st = tr._core, tr.settings
    n = len(pts)
    lb, ub, lbg, _ = _arrays(tr, pts, relaxed=False)
    rlb, rub, rlbg, rubg = _arrays(tr, pts, relaxed=True)
    free = np.flatnonzero(lb[0] < ub[0])
    rows = np.flatnonzero(lbg == 0.0)
    rfree = np.flatnonzero(rlb[0] < rub[0])
    P = _params(tr, pts)
    guess = _guesses(tr, pts)
    z0r = np.clip(guess, rlb, rub)
    out = _Solved(np.full(n, _ST_OPEN), np.full((n, _NZ), np.nan), np.full(n, np.nan),
                  np.full(n, np.nan), np.zeros(n, int), np.full(n, "", dtype="<U6"))
    batch = _batch(core)
    square = free.size == rows.size and rfree.size == rows.size
    to_single = np.zeros(n, bool)
    if presolve and square:
        nb = _newton_batch(batch, np.clip(guess, lb, ub), P, free, rows, st.tol,
                           st.newton_max_iter)
        inside, beyond = _box(nb["z"], lb, ub, free)
        rinside, _ = _box(nb["z"], rlb, rub, rfree)
        conv = nb["conv"]
        _store(out, conv & inside, nb, _ST_FEASIBLE, "newton")
        # a root beyond a bound inside the limit-free box is the limit-free equilibrium
        _store(out, conv & beyond & rinside, nb, _ST_LIMIT, "newton")
        to_single = conv & ~inside & ~beyond  # on a bound: IPOPT decides
        # no root, or one outside the limit-free box: the diagnosis's Newton from the guess
        rest = np.flatnonzero((out.status == _ST_OPEN) & ~to_single)
        if rest.size:
            nr = _newton_batch(batch, z0r[rest], P[rest], rfree, rows, st.tol,
                               st.newton_max_iter)
            _classify_roots(out, rest, nr, lb[rest], ub[rest], rlb[rest], rub[rest], free,
                            rfree, "newton", to_single)
    open_ = np.flatnonzero((out.status == _ST_OPEN) & ~to_single)
    if open_.size and square:
        _ipopt_block(tr, open_, out, lb, ub, rlb, rub, rlbg, rubg, free, rfree, rows, P,
                     z0r, batch, to_single)
    # what is left (roots on a bound, no root, a pattern that is not square): single trims
    for i in np.flatnonzero(out.status == _ST_OPEN):
        _single(tr, pts, int(i), out)
    _classify(tr, pts, out)
    return out


def _classify_roots(out: _Solved, idx: np.ndarray, res: Mapping[str, np.ndarray],
                    lb: np.ndarray, ub: np.ndarray, rlb: np.ndarray, rub: np.ndarray,
                    free: np.ndarray, rfree: np.ndarray, solver: str,
                    to_single: np.ndarray) -> np.ndarray:
    """Store the limit-free roots of points ``idx``: inside every bound the trim, beyond one
    (inside the limit-free box) the limit-free equilibrium, on a bound a single trim's
    question. Returns the mask (over idx) of the points without a usable root."""
    inside, beyond = _box(res["z"], lb, ub, free)
    rinside, _ = _box(res["z"], rlb, rub, rfree)
    root = res["conv"] & rinside
    full = {k: _scatter(v, idx, out.status.size) for k, v in res.items()}
    _store(out, _mask(idx, root & inside, out.status.size), full, _ST_FEASIBLE, solver)
    _store(out, _mask(idx, root & beyond & ~inside, out.status.size), full, _ST_LIMIT, solver)
    to_single[idx[root & ~inside & ~beyond]] = True
    return ~root


def _scatter(v: np.ndarray, idx: np.ndarray, n: int) -> np.ndarray:
    full = np.zeros((n,) + v.shape[1:], dtype=v.dtype)
    if v.dtype.kind == "f":
        full[:] = np.nan
    full[idx] = v
    return full


def _mask(idx: np.ndarray, sel: np.ndarray, n: int) -> np.ndarray:
    m = np.zeros(n, bool)
    m[idx[sel]] = True
    return m


def _ipopt_block(tr: Trimmer, idx: np.ndarray, out: _Solved, lb: np.ndarray, ub: np.ndarray,
                 rlb: np.ndarray, rub: np.ndarray, rlbg: np.ndarray, rubg: np.ndarray,
                 free: np.ndarray, rfree: np.ndarray, rows: np.ndarray, P: np.ndarray,
                 z0r: np.ndarray, batch: _Batch, to_single: np.ndarray) -> None:
    """The points the presolve left open, as one block NLP (the limit-free NLP of each point
    from the diagnosis's start), each root refined by Newton to the single trim's tolerance
    and classified; a point the block leaves without a root goes to a single trim."""
    st = tr.settings
    m = idx.size
    nlp = _block_nlp(tr._core, st, m)
    pad = np.r_[idx, np.full(nlp.m - m, idx[0])]
    Zs, _status = nlp.solve(z0r[pad], P[pad], rlb[pad], rub[pad], rlbg, rubg)
    Zs = np.clip(Zs[:m], rlb[idx], rub[idx])
    pol = _newton_batch(batch, Zs, P[idx], rfree, rows, st.tol, st.newton_max_iter)
    none = _classify_roots(out, idx, pol, lb[idx], ub[idx], rlb[idx], rub[idx], free, rfree,
                           "ipopt", to_single)
    # no root from the block's path: whether a single trim's IPOPT path finds one (a far,
    # post-stall equilibrium of the limit-free problem) is a property of that path, so
    # those points are solved as single trims (exactly their diagnosis)
    to_single[idx[none]] = True


def _classify(tr: Trimmer, pts: _Points, out: _Solved) -> None:
    """Binding limit, required value, limit and exceedance of the infeasible points: the
    vectorized :meth:`Trimmer._limit_error` (same ranking, names and values)."""
    n = out.status.size
    out.binding = np.full(n, "", dtype="<U11")
    out.required, out.limit, out.exceedance = (np.full(n, np.nan) for _ in range(3))
    noeq = (out.status == _ST_NO_EQ) & (out.solver != "single")
    if noeq.any():
        out.binding[noeq] = tr.no_equilibrium_error(pts.template).binding or "none"
    lim = np.flatnonzero((out.status == _ST_LIMIT) & (out.solver != "single"))
    if lim.size:
        z = out.z[lim]
        caps = {t: tr.model.alpha_cap_rad(t) for t in np.unique(pts.t[lim])}
        cap = np.array([caps[t] for t in pts.t[lim]])
        exc = _exceedances(z, cap, tr._core.input_bounds, pts.template.gamma_rad is None)
        k = np.argmax(exc, axis=1)
        none = ~(exc[np.arange(lim.size), k] > -np.inf)
        names = np.array(_LIMIT_KINDS + ("none",), dtype="<U11")
        out.binding[lim] = names[np.where(none, len(_LIMIT_KINDS), k)]
        ulo, uhi = tr._core.input_bounds
        ku = np.minimum(k, 6)
        val = z[np.arange(lim.size), 12 + ku]
        ulim = np.where(val > uhi[ku], uhi[ku], ulo[ku])
        thr = names[k] == "throttle"
        req = np.where(thr, val, np.degrees(val))
        lv = np.where(thr, ulim, np.degrees(ulim))
        st = k == 7
        req = np.where(st, np.degrees(z[:, 1]), req)
        lv = np.where(st, np.degrees(cap), lv)
        fp = k == 8
        g = z[:, _I_GAMMA]
        req = np.where(fp, np.degrees(g), req)
        lv = np.where(fp, np.copysign(math.degrees(_GAMMA_MAX_RAD), g), lv)
        req[none], lv[none] = np.nan, np.nan
        out.required[lim], out.limit[lim], out.exceedance[lim] = req, lv, np.abs(req - lv)
    for i, r in out.single.items():
        if isinstance(r, TrimError):
            out.binding[i] = r.binding or "none"
            if r.limit is not None and r.required:
                out.required[i] = next(iter(r.required.values()))
                out.limit[i], out.exceedance[i] = r.limit, r.exceedance


def _store(out: _Solved, mask: np.ndarray, res: Mapping[str, np.ndarray], status: int,
           solver: str) -> None:
    out.status[mask] = status
    out.z[mask] = res["z"][mask]
    g = res["g"][mask]
    out.residual[mask] = np.sqrt(np.sum(g[:, :10] ** 2, axis=1))
    out.load[mask] = res["n"][mask]
    out.iterations[mask] = res["iterations"][mask]
    out.solver[mask] = solver


def _single(tr: Trimmer, pts: _Points, i: int, out: _Solved) -> None:
    c = pts.condition(i)
    try:
        r = tr.solve_condition(c)
    except TrimError as exc:
        out.single[i] = detached(exc)
        out.status[i] = _ST_LIMIT if exc.z_relaxed is not None else _ST_NO_EQ
        if exc.z_relaxed is not None:
            out.z[i] = exc.z_relaxed
    else:
        out.single[i] = r
        out.status[i] = _ST_FEASIBLE
        out.z[i] = r.z
        out.residual[i], out.load[i], out.iterations[i] = r.residual, r.load_factor, r.iterations
    out.solver[i] = "single"


# --------------------------------------------------------------------------- the table
@dataclass
class TrimGrid:
    """A trim map: named N-D arrays over the grid's axes.

    Attributes
    ----------
    dims : tuple of str
        Axis names in array order (from :data:`GRID_AXES`).
    coords : dict of str to numpy.ndarray
        Values along each axis (units in :data:`GRID_AXES`).
    condition : dict
        The fixed part of the condition (manoeuvre, fallback, throttle, failed engine, ...) and
        the aircraft.
    data : dict of str to numpy.ndarray
        Stored variables, each of shape :attr:`shape` (``x`` and ``u`` add a trailing axis of
        12 states and 7 inputs; ``z_relaxed`` the 21 NLP unknowns of the limit-free
        equilibrium of infeasible points). Named quantities in degrees and the like
        (:data:`GRID_VARIABLES`) are computed from them by ``grid[name]``.
    complete : bool
        False when the solve was interrupted: unsolved points have ``solved`` False.
    seconds : float
        Wall time of the solve [s].
    """

    dims: tuple[str, ...]
    coords: dict[str, np.ndarray]
    condition: dict[str, Any]
    data: dict[str, np.ndarray]
    complete: bool = True
    seconds: float = 0.0
    _trimmer: Trimmer | None = field(default=None, repr=False, compare=False)
    _points: dict[str, _Points] = field(default_factory=dict, repr=False, compare=False)
    _single: dict[str, dict[int, TrimResult | TrimError]] = field(
        default_factory=dict, repr=False, compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape (one length per axis of :attr:`dims`)."""
        return tuple(len(self.coords[d]) for d in self.dims)

    @property
    def size(self) -> int:
        """Number of points."""
        return int(np.prod(self.shape))

    def __getitem__(self, name: str) -> np.ndarray:
        """A stored or derived variable (:data:`GRID_VARIABLES`) of the grid's shape."""
        if name in self.data:
            return self.data[name]
        x, u = self.data["x"], self.data["u"]
        deg = np.degrees
        derived: dict[str, Callable[[], np.ndarray]] = {
            "alpha_deg": lambda: deg(x[..., 1]), "beta_deg": lambda: deg(x[..., 2]),
            "theta_deg": lambda: deg(x[..., 7]), "phi_deg": lambda: deg(x[..., 6]),
            "speed_m_s": lambda: x[..., 0],
            "elevator_deg": lambda: deg(0.5 * (u[..., 0] + u[..., 1])),
            "aileron_deg": lambda: deg(0.5 * (u[..., 2] - u[..., 3])),
            "rudder_deg": lambda: deg(u[..., 4]), "throttle_L": lambda: u[..., 5],
            "throttle_R": lambda: u[..., 6],
            "gamma_deg": lambda: deg(self.data["gamma_rad"]),
            "turn_rate_deg_s": lambda: deg(self.data["turn_rate_rad_s"]),
        }
        if name not in derived:
            raise KeyError(f"unknown grid variable {name!r}; valid: "
                           f"{', '.join(sorted({*self.data, *derived}))}")
        return derived[name]()

    def point(self, index: int | tuple[int, ...]) -> dict[str, float]:
        """The coordinates of a point (a flat index or an N-D index)."""
        nd = np.unravel_index(index, self.shape) if isinstance(index, (int, np.integer)) \
            else index
        return {d: float(self.coords[d][i]) for d, i in zip(self.dims, nd, strict=True)}

    def result(self, index: int | tuple[int, ...]) -> TrimResult | TrimError:
        """The point as a single trim gives it: a :class:`~casice.trimming.api.TrimResult` (with the
        fallback fields set for a fallback trim) or the :class:`~casice.trimming.api.TrimError` a
        single trim raises (same binding, required value and message)."""
        if self._trimmer is None:
            raise RuntimeError("result() needs the grid's solver: a loaded grid has only its "
                               "arrays")
        flat = int(np.ravel_multi_index(index, self.shape)) if isinstance(index, tuple) \
            else int(index)
        if not self.data["solved"].flat[flat]:
            raise RuntimeError(f"point {flat} was not solved (interrupted)")
        req = self._materialize("requested", flat)
        if isinstance(req, TrimResult) or "fallback" not in self._points:
            return req
        fb_name = self.condition["fallback"]
        fb = self._materialize("fallback", flat)
        if isinstance(fb, TrimError):
            return _fallback_error(fb, fb_name, req)
        return _as_fallback(fb, fb_name, req)

    def results(self) -> list[TrimResult | TrimError]:
        """:meth:`result` of every point, in flat (C) order."""
        return [self.result(i) for i in range(self.size)]

    def _materialize(self, part: str, flat: int) -> TrimResult | TrimError:
        tr = self._trimmer
        assert tr is not None
        single = self._single.get(part, {})
        if flat in single:
            r = single[flat]
            if isinstance(r, TrimError):  # a fresh copy: callers may relabel it
                e = TrimError(str(r), r.binding, dict(r.required), dict(r.condition))
                e.limit, e.exceedance, e.z_relaxed = r.limit, r.exceedance, r.z_relaxed
                return e
            return r
        c = self._points[part].condition(flat)
        st = int(self.data[f"_{part}_status"].flat[flat])
        z = self.data[f"_{part}_z"].reshape(-1, _NZ)[flat]
        if st == _ST_NO_EQ:
            return tr.no_equilibrium_error(c)
        if st == _ST_LIMIT:
            return tr.limit_error(c, z.copy())
        lbz, ubz, _, _ = tr.bounds_for(c, False)
        solver = str(self.data[f"_{part}_solver"].flat[flat])
        info = {"par": tr.parameter_vector(c), "lbz": lbz, "ubz": ubz, "status": "Newton_Converged",
                "iterations": int(self.data[f"_{part}_iterations"].flat[flat]),
                "solver": "newton", "residual": float(self.data[f"_{part}_residual"].flat[flat]),
                "load_factor": float(self.data[f"_{part}_load"].flat[flat])}
        r = tr.result_from(c, z.copy(), info)
        return replace(r, solver=solver) if solver != "newton" else r

    # -- output --------------------------------------------------------------------------
    def variables(self) -> dict[str, np.ndarray]:
        """Every public variable of :data:`GRID_VARIABLES` (plus ``solved``) by name."""
        out = {"solved": self.data["solved"]}
        for k in GRID_VARIABLES:
            out[k] = self[k]
        return out

    def _meta(self) -> dict[str, Any]:
        d = self.data
        return {
            "format": "casice-trim-grid", "version": 1, "dims": list(self.dims),
            "coords": {k: self.coords[k].tolist() for k in self.dims},
            "units": {**{k: GRID_AXES[k] for k in self.dims},
                      **{k: v[0] for k, v in GRID_VARIABLES.items()}},
            "descriptions": {k: v[1] for k, v in GRID_VARIABLES.items()},
            "condition": self.condition, "complete": self.complete, "seconds": self.seconds,
            "shape": list(self.shape),
            "counts": {k: int(np.sum(d[k])) for k in _COUNTED},
        }

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (every variable, states ``x``, inputs ``u``, the limit-free
        equilibria ``z_relaxed``) and ``<path>.json`` (dimensions, coordinates, units,
        condition, the solved/trimmed/feasible/fallback counts), each atomically. Returns
        both paths."""
        import io

        base = Path(path)
        if base.suffix in (".npz", ".json"):
            base = base.with_suffix("")
        base.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in self.data.items() if not k.startswith("_")}
        arrays.update({f"coord_{d}": self.coords[d] for d in self.dims})
        npz, meta = base.with_suffix(".npz"), base.with_suffix(".json")
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(npz, buf.getvalue())
        atomic_write_text(meta, json.dumps(self._meta(), indent=2, default=_json_default)
                          + "\n")
        return npz, meta

    @classmethod
    def load(cls, path: str | Path) -> TrimGrid:
        """Read a grid written by :meth:`save` (arrays only: :meth:`result` needs a model),
        checked throughout.

        The sidecar's schema (format, version, dims, coords, shape, complete, seconds,
        condition, counts), every array's presence, dtype and shape against the dims, the
        coordinates (finite, distinct, those of the sidecar, in the range of their axis),
        and the arrays' consistency (trimmed is feasible or fallback, only solved points are
        trimmed, a trimmed point has finite states and inputs and an untrimmed one none, a
        complete grid has every point solved, the sidecar's counts are the arrays').

        Raises
        ------
        TrimGridError
            One line naming the file and the field of the first check that fails.
        """
        base = Path(path)
        if base.suffix in (".npz", ".json"):
            base = base.with_suffix("")
        mpath, npath = base.with_suffix(".json"), base.with_suffix(".npz")
        meta = _read_sidecar(mpath)
        dims, coords, shape = _check_sidecar(mpath, meta)
        data, ncoords = _read_arrays(npath, dims, shape)
        for d in dims:
            if not np.array_equal(ncoords[d], coords[d]):
                raise TrimGridError(npath, f"coord_{d}", "differs from the sidecar's "
                                    f"coords.{d} ({ncoords[d].tolist()} vs "
                                    f"{coords[d].tolist()})")
        _check_consistency(npath, mpath, meta, data)
        return cls(dims, coords, meta["condition"], data, meta["complete"],
                   float(meta["seconds"]))

    def to_csv(self, path: str | Path) -> Path:
        """Write the long table: one row per point, its coordinates and every variable."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        var = self.variables()
        names = list(var)
        grids = np.meshgrid(*(self.coords[d] for d in self.dims), indexing="ij")
        cols = [_csv_column(a) for a in [g.ravel() for g in grids]
                + [var[k].ravel() for k in names]]
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow([f"{d} [{GRID_AXES[d]}]" for d in self.dims] + names)
            w.writerows(zip(*cols, strict=True))
        return path

    def to_xarray(self) -> Any:
        """The grid as an ``xarray.Dataset`` (needs the optional xarray package)."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("TrimGrid.to_xarray needs the optional xarray package "
                              "(pip install xarray); save() and to_csv() need nothing") from None
        var = self.variables()
        ds = xr.Dataset(
            {k: (self.dims, v, {"units": GRID_VARIABLES.get(k, ("-", ""))[0],
                                "description": GRID_VARIABLES.get(k, ("", k))[1]})
             for k, v in var.items()},
            coords={d: (d, self.coords[d], {"units": GRID_AXES[d]}) for d in self.dims},
            attrs={"condition": json.dumps(self.condition, default=_json_default),
                   "complete": int(self.complete)})
        return ds

    def to_netcdf(self, path: str | Path) -> Path:
        """Write netCDF through xarray (optional dependency)."""
        path = Path(path)
        self.to_xarray().to_netcdf(path)
        return path

    def summary(self) -> str:
        """One line: points, feasible, fallback, binding counts, time."""
        b = self.data["binding"]
        solved = self.data["solved"]
        counts = {k: int(np.sum((b == k) & solved)) for k in np.unique(b[solved]) if k}
        txt = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        fb = int(np.sum(self.data["fallback"]))
        return (f"{int(solved.sum())} of {self.size} points solved in {self.seconds:.2f} s: "
                f"{int(np.sum(self.data['feasible']))} trimmed"
                + (f", {fb} on the fallback" if "fallback" in self._points or fb else "")
                + (f"; binding: {txt}" if txt else ""))


class TrimGridError(ValueError):
    """A saved trim map that cannot be read or does not hold together: one line naming the
    file and the field.

    Attributes
    ----------
    path : Path
        The file (the ``.json`` sidecar or the ``.npz`` arrays).
    field : str
        The sidecar key or array name (``"complete"``, ``"coords.speed_m_s"``, ``"x"``), or
        ``"file"`` for the file as a whole.
    """

    def __init__(self, path: Path, field: str, what: str):
        self.path, self.field = Path(path), field
        super().__init__(f"{path}: {field}: {what}")


#: Boolean arrays whose counts the sidecar records.
_COUNTED = ("solved", "trimmed", "feasible", "fallback")
#: Arrays of a saved grid: name -> (dtype kind, trailing shape). Kinds: b bool, f float,
#: U text.
_SAVED: dict[str, tuple[str, tuple[int, ...]]] = {
    "solved": ("b", ()), "feasible": ("b", ()), "fallback": ("b", ()), "trimmed": ("b", ()),
    "x": ("f", (12,)), "u": ("f", (7,)), "turn_rate_rad_s": ("f", ()), "gamma_rad": ("f", ()),
    "residual": ("f", ()), "load_factor": ("f", ()), "solver": ("U", ()),
    "z_relaxed": ("f", (_NZ,)), "binding": ("U", ()), "required": ("f", ()),
    "limit": ("f", ()), "exceedance": ("f", ()), "fallback_binding": ("U", ()),
}
#: Largest sidecar read [bytes] (a million-point grid's sidecar is a few MB of coordinates).
_MAX_SIDECAR_BYTES = 64 << 20
#: Largest grid loaded [points]: the CLI's own cap is 200,000; a file claiming far more is
#: not allocated.
_MAX_LOAD_POINTS = 50_000_000
#: Valid coordinate range of each axis (inclusive bounds; the physical meaning of the axis).
_AXIS_RANGES: dict[str, tuple[float, float]] = {
    "t_ice_min": (0.0, math.inf), "speed_m_s": (0.0, math.inf), "altitude_m": (-1000.0, 30000.0),
    "mass_kg": (0.0, math.inf), "bank_deg": (-90.0, 90.0), "gamma_deg": (-90.0, 90.0),
}


def _read_sidecar(mpath: Path) -> dict[str, Any]:
    try:
        size = mpath.stat().st_size
        if size > _MAX_SIDECAR_BYTES:
            raise TrimGridError(mpath, "file", f"{size} bytes, more than a trim-map sidecar")
        text = mpath.read_bytes().decode("utf-8")
    except TrimGridError:
        raise
    except FileNotFoundError:
        raise TrimGridError(mpath, "file", "not found (a trim map is a .json sidecar beside "
                            "its .npz)") from None
    except UnicodeDecodeError:
        raise TrimGridError(mpath, "file", "not UTF-8 text") from None
    except OSError as exc:
        raise TrimGridError(mpath, "file", f"cannot be read "
                            f"({exc.strerror or type(exc).__name__})") from None
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise TrimGridError(mpath, "file", f"not JSON ({exc})") from None
    except RecursionError:
        raise TrimGridError(mpath, "file", "not JSON (nested too deeply)") from None
    if not isinstance(meta, dict):
        raise TrimGridError(mpath, "file", f"must be a JSON object, got "
                            f"{type(meta).__name__}")
    return meta


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_sidecar(mpath: Path, meta: dict[str, Any]
                   ) -> tuple[tuple[str, ...], dict[str, np.ndarray], tuple[int, ...]]:
    def fail(field: str, what: str) -> TrimGridError:
        return TrimGridError(mpath, field, what)

    if meta.get("format") != "casice-trim-grid":
        raise fail("format", f"must be 'casice-trim-grid' (not a casice trim map), got "
                             f"{meta.get('format')!r}")
    if meta.get("version") != 1 or isinstance(meta.get("version"), bool):
        raise fail("version", f"must be 1 (the version this casice writes), got "
                              f"{meta.get('version')!r}")
    dims = meta.get("dims")
    if (not isinstance(dims, list) or not dims
            or not all(isinstance(d, str) and d in GRID_AXES for d in dims)):
        raise fail("dims", f"must be a non-empty list of axes from {', '.join(GRID_AXES)}, "
                           f"got {dims!r}")
    if len(set(dims)) != len(dims):
        raise fail("dims", f"names an axis twice: {dims!r}")
    craw = meta.get("coords")
    if not isinstance(craw, dict):
        raise fail("coords", f"must be an object of axis -> values, got {craw!r:.60}")
    extra = sorted(set(craw) - set(dims))
    if extra:
        raise fail("coords", f"has axes {extra} that are not in dims {dims}")
    coords: dict[str, np.ndarray] = {}
    for d in dims:
        v = craw.get(d)
        if not isinstance(v, list) or not v or not all(_is_num(x) for x in v):
            raise fail(f"coords.{d}", f"must be a non-empty list of numbers, got {v!r:.60}")
        a = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(a)):
            raise fail(f"coords.{d}", "must be finite")
        lo, hi = _AXIS_RANGES[d]
        if np.any(a < lo) or np.any(a > hi) or (d in ("speed_m_s", "mass_kg")
                                                and np.any(a <= 0)):
            raise fail(f"coords.{d}", f"values {a.tolist()!r:.80} are outside the axis's "
                                      f"range [{lo:g}, {hi:g}] {GRID_AXES[d]}")
        if np.unique(a).size != a.size:
            raise fail(f"coords.{d}", f"repeats a value ({a.tolist()!r:.80}): a point of "
                                      "the map would have two labels")
        coords[d] = a
    shape = tuple(len(coords[d]) for d in dims)
    sh = meta.get("shape")
    if not isinstance(sh, list) or [int(x) if _is_num(x) else x for x in sh] != list(shape) \
            or not all(isinstance(x, int) and not isinstance(x, bool) for x in sh):
        raise fail("shape", f"must be the coordinates' lengths {list(shape)} in dims order, "
                            f"got {sh!r:.60}")
    if math.prod(shape) > _MAX_LOAD_POINTS:
        raise fail("shape", f"{math.prod(shape)} points, more than {_MAX_LOAD_POINTS}")
    if not isinstance(meta.get("complete"), bool):
        raise fail("complete", f"must be true or false, got {meta.get('complete')!r:.40}")
    sec = meta.get("seconds")
    if not _is_num(sec) or not math.isfinite(sec) or sec < 0:
        raise fail("seconds", f"must be a non-negative number, got {sec!r:.40}")
    if not isinstance(meta.get("condition"), dict):
        raise fail("condition", f"must be an object, got {meta.get('condition')!r:.40}")
    counts = meta.get("counts")
    if counts is not None and (not isinstance(counts, dict) or set(counts) != set(_COUNTED)
                               or not all(isinstance(v, int) and not isinstance(v, bool)
                                          for v in counts.values())):
        raise fail("counts", f"must map {', '.join(_COUNTED)} to integers, got "
                             f"{counts!r:.60}")
    return tuple(dims), coords, shape


def _read_arrays(npath: Path, dims: tuple[str, ...], shape: tuple[int, ...]
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    import zipfile
    import zlib

    expected = {**_SAVED, **{f"coord_{d}": ("f", ()) for d in dims}}
    try:
        z = np.load(npath, allow_pickle=False)
    except FileNotFoundError:
        raise TrimGridError(npath, "file", "not found (the arrays beside the .json "
                            "sidecar)") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise TrimGridError(npath, "file", f"not a readable .npz archive "
                            f"({type(exc).__name__})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise TrimGridError(npath, "file", "a bare .npy array, not an .npz archive")
    data: dict[str, np.ndarray] = {}
    coords: dict[str, np.ndarray] = {}
    with z:
        names = set(z.files)
        for k in sorted(names - set(expected)):
            raise TrimGridError(npath, k, "is not an array of a trim map")
        for k, (kind, trail) in expected.items():
            if k not in names:
                raise TrimGridError(npath, k, "missing")
            coord = k.startswith("coord_")
            want = (shape[dims.index(k[6:])],) if coord else (*shape, *trail)
            member = f"{k}.npy" if f"{k}.npy" in z.zip.namelist() else k
            info = z.zip.getinfo(member)
            per = 256 if kind == "U" else 8  # a text cell is at most 64 characters
            if info.file_size > math.prod(want) * per + 4096:
                raise TrimGridError(npath, k, f"unpacks to {info.file_size} bytes, more than "
                                    f"an array of shape {want}")
            try:
                a = z[k]
            except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error,
                    KeyError) as exc:
                raise TrimGridError(npath, k, f"cannot be read ({type(exc).__name__})"
                                    ) from None
            if a.dtype.kind != kind or (kind == "f" and a.dtype != np.float64):
                raise TrimGridError(npath, k, f"dtype {a.dtype} where "
                                    f"{ {'b': 'bool', 'f': 'float64', 'U': 'text'}[kind]} "
                                    "is written")
            if a.shape != want:
                raise TrimGridError(npath, k, f"shape {a.shape}, expected {want} from dims "
                                    f"{list(dims)}")
            if coord:
                coords[k[6:]] = a
            else:
                data[k] = a
    return data, coords


def _check_consistency(npath: Path, mpath: Path, meta: dict[str, Any],
                       data: dict[str, np.ndarray]) -> None:
    solved, feas, fb, trimmed = (data[k] for k in ("solved", "feasible", "fallback",
                                                   "trimmed"))
    if not np.array_equal(trimmed, feas | fb):
        raise TrimGridError(npath, "trimmed", "is not 'feasible or fallback'")
    if np.any(feas & fb):
        raise TrimGridError(npath, "fallback", "is set where the requested trim exists")
    if np.any(trimmed & ~solved):
        raise TrimGridError(npath, "trimmed", "is set at points that were not solved")
    xu = np.concatenate([data["x"], data["u"]], axis=-1)
    finite = np.isfinite(xu).all(axis=-1)
    if np.any(trimmed & ~finite):
        k = int(np.sum(trimmed & ~finite))
        raise TrimGridError(npath, "x", f"{k} trimmed points have non-finite states or "
                                        "inputs")
    if np.any(~trimmed & np.isfinite(xu).any(axis=-1)):
        raise TrimGridError(npath, "x", "holds states at points that are not trimmed")
    if np.any(feas & (data["binding"] != "")):
        raise TrimGridError(npath, "binding", "names a limit where the requested trim "
                                              "exists")
    if meta["complete"] and not solved.all():
        raise TrimGridError(mpath, "complete", f"is true but {int(np.sum(~solved))} points "
                                               "are not solved")
    counts = meta.get("counts")
    if counts is not None:
        for k in _COUNTED:
            if counts[k] != int(np.sum(data[k])):
                raise TrimGridError(mpath, f"counts.{k}", f"says {counts[k]}, the arrays "
                                    f"hold {int(np.sum(data[k]))}")


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _csv_column(a: np.ndarray) -> list[Any]:
    """A column as Python values (floats written in full precision, NaN as empty)."""
    vals = a.tolist()
    if a.dtype.kind == "f":
        return ["" if not math.isfinite(v) else v for v in vals]
    return vals


# --------------------------------------------------------------------------- the solve
def _axes(grid: Mapping[str, Sequence[float] | float]) -> tuple[tuple[str, ...],
                                                               dict[str, np.ndarray]]:
    dims: list[str] = []
    coords: dict[str, np.ndarray] = {}
    for k, v in grid.items():
        if k not in GRID_AXES:
            raise ValueError(f"unknown grid axis {k!r}; valid: {', '.join(GRID_AXES)}")
        a = np.atleast_1d(np.asarray(v, dtype=float))
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"grid axis {k!r} must be a non-empty list of numbers")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"grid axis {k!r} must be finite, got {a.tolist()}")
        dims.append(k)
        coords[k] = a
    if not dims:
        raise ValueError("a trim grid needs at least one axis")
    return tuple(dims), coords


def trim_grid(model: Model | Trimmer, grid: Mapping[str, Sequence[float] | float], *,
              maneuver: str = "level", fallback: str = "none", block_size: int = 2000,
              presolve: bool = True, settings: TrimSettings | None = None,
              progress: Callable[[int, int], None] | None = None,
              **condition: Any) -> TrimGrid:
    """Trim every point of a product of conditions, block by block.

    Parameters
    ----------
    model
        A model or a :class:`~casice.trimming.api.Trimmer` (its settings are used).
    grid
        Axis name -> values, for any of :data:`GRID_AXES` ("t_ice_min" [min], "speed_m_s"
        [m/s], "altitude_m" [m], "mass_kg" [kg], "bank_deg" [deg], "gamma_deg" [deg]); the
        table's dimensions, in this order.
    maneuver, condition
        The rest of the condition, as for :func:`casice.trimming.api.trim` (``throttle``,
        ``failed_engine``, ``sideslip_deg``, ``gamma_deg=None`` at a fixed throttle, ...);
        the altitude, speed and ice time default to the aircraft's reference condition and 0.
    fallback
        A name in :data:`casice.trimming.api.FALLBACKS`: where the requested trim is lost, trim the
        fallback (a second block solve of those points), as ``trim(..., fallback=...)``.
    block_size
        Points per block NLP.
    presolve
        Newton on every block's points first (default); False sends every point through the
        block IPOPT NLP.
    settings
        Solver settings (with a model; default :class:`~casice.trimming.api.TrimSettings`).
    progress
        Called as ``progress(done, total)`` after each block.

    Returns
    -------
    TrimGrid
        Interrupted by Ctrl-C (KeyboardInterrupt), it returns the blocks finished so far with
        ``complete=False`` (the caller decides whether to stop).

    Raises
    ------
    ValueError
        An unknown axis or a value a single trim rejects (with its one-line message).
    """
    tr = model if isinstance(model, Trimmer) else Trimmer(model, settings)
    m = tr.model
    if fallback not in FALLBACKS:
        raise ValueError(f"unknown fallback {fallback!r}; valid: {', '.join(FALLBACKS)}")
    if not (isinstance(block_size, int) and block_size >= 1):
        raise ValueError(f"block_size must be a positive integer, got {block_size!r}")
    dims, coords = _axes(grid)
    h_ref, v_ref = m.reference_condition
    base: dict[str, Any] = {"altitude_m": h_ref, "speed_m_s": v_ref, "t_ice_min": 0.0,
                            "gamma_deg": 0.0}
    base.update(condition)
    if "maneuver" in base:
        raise ValueError("give the manoeuvre as maneuver=")
    if "bank_deg" in dims and base.get("load_factor") is not None:
        raise ValueError("bank_deg is a grid axis: do not also give load_factor")

    def cond_at(vals: Mapping[str, float], man: str, kw: Mapping[str, Any]) -> TrimCondition:
        k = {**kw, **vals}
        pos = [k.pop(a) for a in ("altitude_m", "speed_m_s", "t_ice_min")]
        return tr.condition(*pos, man, **k)

    # every axis value is validated as a single trim would (one-line ValueErrors)
    first = {d: float(coords[d][0]) for d in dims}
    for d in dims:
        for v in np.unique(coords[d]):
            cond_at({**first, d: float(v)}, maneuver, base)
    template = cond_at(first, maneuver, base)
    mesh = np.meshgrid(*(coords[d] for d in dims), indexing="ij")
    flat = {d: g.ravel() for d, g in zip(dims, mesh, strict=True)}
    n = mesh[0].size

    def column(name: str, scalar: float | None, conv: Callable[[np.ndarray], np.ndarray]
               ) -> np.ndarray:
        if name in flat:
            return conv(flat[name])
        return np.full(n, np.nan if scalar is None else scalar)

    req = _Points(
        template, maneuver, column("t_ice_min", template.t_ice_min, lambda a: a),
        column("speed_m_s", template.speed_m_s, lambda a: a),
        column("altitude_m", template.altitude_m, lambda a: a),
        column("mass_kg", template.mass_kg, lambda a: a),
        column("bank_deg", template.bank_rad, np.radians),
        column("gamma_deg", template.gamma_rad, np.radians))
    parts: dict[str, _Points] = {"requested": req}
    if fallback != "none":
        if template.speed_m_s is None:
            raise ValueError("a fallback keeps the requested speed: give speed_m_s")
        fkw = tr.fallback_condition(fallback, maneuver, **base)
        fman = fkw.pop("maneuver")
        fvals = {d: first[d] for d in dims if d != "gamma_deg"}
        parts["fallback"] = replace(req, template=cond_at(fvals, fman, fkw), maneuver=fman,
                                    gamma=np.full(n, np.nan))
    data = _empty(n)
    singles: dict[str, dict[int, TrimResult | TrimError]] = {p: {} for p in parts}
    t0 = time.perf_counter()
    complete = True
    blocks = list(range(0, n, block_size))
    try:
        for bi, a in enumerate(blocks):
            idx = np.arange(a, min(a + block_size, n))
            res = _solve_points(tr, req.take(idx), presolve)
            _fill(data, "requested", idx, res, singles["requested"])
            if "fallback" in parts:
                lost = idx[res.status != _ST_FEASIBLE]
                if lost.size:
                    fres = _solve_points(tr, parts["fallback"].take(lost), presolve)
                    _fill(data, "fallback", lost, fres, singles["fallback"])
            data["solved"][idx] = True
            if progress:
                progress(bi + 1, len(blocks))
    except KeyboardInterrupt:
        complete = False
    _finish(data, "fallback" in parts)
    shape = mesh[0].shape
    cond = {"aircraft": m.aircraft.name, "maneuver": maneuver, "fallback": fallback,
            **{k: v for k, v in base.items() if k not in dims}}
    return TrimGrid(dims, coords, cond,
                    {k: v.reshape(shape + v.shape[1:]) for k, v in data.items()},
                    complete, time.perf_counter() - t0, tr, parts, singles)


_PART_FIELDS = ("status", "z", "residual", "load", "iterations", "solver", "binding",
                "required", "limit", "exceedance")


def _empty(n: int) -> dict[str, np.ndarray]:
    d: dict[str, np.ndarray] = {"solved": np.zeros(n, bool)}
    for part in ("requested", "fallback"):
        d[f"_{part}_status"] = np.full(n, -1, np.int8)
        d[f"_{part}_z"] = np.full((n, _NZ), np.nan)
        d[f"_{part}_iterations"] = np.zeros(n, np.int32)
        d[f"_{part}_solver"] = np.full(n, "", dtype="<U6")
        d[f"_{part}_binding"] = np.full(n, "", dtype="<U11")
        for k in ("residual", "load", "required", "limit", "exceedance"):
            d[f"_{part}_{k}"] = np.full(n, np.nan)
    return d


def _fill(data: dict[str, np.ndarray], part: str, idx: np.ndarray, res: _Solved,
          singles: dict[int, TrimResult | TrimError]) -> None:
    for k in _PART_FIELDS:
        data[f"_{part}_{k}"][idx] = getattr(res, k)
    for j, r in res.single.items():
        singles[int(idx[j])] = r


def _finish(data: dict[str, np.ndarray], with_fallback: bool) -> None:
    """The public variables from the per-part outcomes."""
    rs, fs = data["_requested_status"], data["_fallback_status"]
    feas = rs == _ST_FEASIBLE
    fb = (~feas) & (fs == _ST_FEASIBLE) if with_fallback else np.zeros(rs.size, bool)
    z = np.where(feas[:, None], data["_requested_z"], np.nan)
    z[fb] = data["_fallback_z"][fb]
    data["feasible"], data["fallback"], data["trimmed"] = feas, fb, feas | fb
    data["x"], data["u"] = z[:, :12], z[:, 12:19]
    data["turn_rate_rad_s"], data["gamma_rad"] = z[:, _I_OMEGA], z[:, _I_GAMMA]
    for k, name in (("residual", "residual"), ("load", "load_factor")):
        v = np.where(feas, data[f"_requested_{k}"], np.nan)
        v[fb] = data[f"_fallback_{k}"][fb]
        data[name] = v
    data["solver"] = np.where(feas, data["_requested_solver"],
                              np.where(fb, data["_fallback_solver"], ""))
    data["z_relaxed"] = np.where((rs == _ST_LIMIT)[:, None], data["_requested_z"], np.nan)
    for k in ("binding", "required", "limit", "exceedance"):
        data[k] = data[f"_requested_{k}"].copy()
    fbind = data["_fallback_binding"].copy()
    fbind[feas | fb] = ""
    data["fallback_binding"] = fbind
