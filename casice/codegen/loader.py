"""Loading a generated library back: ``casadi.external`` or plain ``ctypes``."""

from __future__ import annotations

import ctypes
from typing import Any

import casadi as ca
import numpy as np

from .build import CodegenResult
from .options import CodegenError

__all__ = ["ERROR_CODES", "CompiledModel", "load_external"]


def load_external(result: CodegenResult, name: str = "casice_step") -> ca.Function:
    """A generated Function loaded back with ``casadi.external`` from the shared library."""
    if name not in result.functions:
        raise CodegenError(f"{name!r} is not in the library; available: "
                           f"{', '.join(result.functions)}")
    return ca.external(result.symbol(name), str(result.library))


#: Return codes of ``casice_step_checked`` / ``casice_trim_level`` (``CASICE_OK`` ...).
ERROR_CODES: dict[int, str] = {0: "OK", 1: "ERR_NONFINITE", 2: "ERR_U_LIMIT", 3: "ERR_DOMAIN",
                               4: "ERR_RESULT", 5: "ERR_EVAL", 6: "ERR_NO_CONVERGENCE",
                               7: "ERR_SINGULAR"}


class CompiledModel:
    """The shared library through plain ``ctypes`` (no CasADi at call time).

    Each generated Function ``name`` is callable as ``cm.call(name, *inputs) -> tuple of
    arrays``; shortcuts :meth:`step`, :meth:`dynamics`, :meth:`outputs`, :meth:`jacobian`,
    :meth:`step_n` cover the plant, :meth:`step_batch` many aircraft at once (see
    :func:`~casice.codegen.simulate_batch`) and :meth:`table` the specialised stall-table
    kernels. Matrices come back as (nrows, ncols) numpy arrays.

    Parameters
    ----------
    result : CodegenResult
        A build from :func:`~casice.codegen.generate` or :func:`~casice.codegen.build_cached`.

    Raises
    ------
    CodegenError
        The library carries another build key than ``result`` (rebuild it).
    """

    def __init__(self, result: CodegenResult):
        self.result = result
        self._lib = ctypes.CDLL(str(result.library))
        sym = self._sym
        for n in ("model_hash", "build_key", "model_describe", "strerror"):
            getattr(self._lib, sym(f"casice_{n}")).restype = ctypes.c_char_p
        getattr(self._lib, sym("casice_strerror")).argtypes = [ctypes.c_int]
        #: The build key (how it was built; :attr:`CodegenResult.key`).
        self.hash: str = getattr(self._lib, sym("casice_build_key"))().decode()
        if self.hash != result.key:
            raise CodegenError(f"{result.library} carries build key {self.hash[:12]}, "
                               f"expected {result.key[:12]}: rebuild it")
        #: The model hash (what was built; :attr:`CodegenResult.model_hash`).
        self.model_hash: str = getattr(self._lib, sym("casice_model_hash"))().decode()
        self.describe: str = getattr(self._lib, sym("casice_model_describe"))().decode()
        getattr(self._lib, sym("casice_dt")).restype = ctypes.c_double
        #: ``casice_abi_version()`` and ``casice_dt()`` [s] of the library.
        self.abi_version: int = int(getattr(self._lib, sym("casice_abi_version"))())
        self.dt: float = float(getattr(self._lib, sym("casice_dt"))())
        self._shapes: dict[str, tuple[list[tuple[int, int]], list[tuple[int, int]]]] = {}
        dp = ctypes.POINTER(ctypes.c_double)
        for name in result.functions:
            ext = ca.external(sym(name), str(result.library))
            ins = [ext.size_in(i) for i in range(ext.n_in())]
            outs = [ext.size_out(i) for i in range(ext.n_out())]
            self._shapes[name] = (ins, outs)
            fn = getattr(self._lib, sym(f"{name}_eval"))
            fn.argtypes = [dp] * (len(ins) + len(outs))
            fn.restype = ctypes.c_int
        ip = ctypes.POINTER(ctypes.c_int)
        self._c = {}
        for name, args in (("step_n", [ctypes.c_long, dp, dp, dp]),
                           ("closed_loop_run", [ctypes.c_long, dp, dp, dp]),
                           ("step_batch", [ctypes.c_long, ctypes.c_long, dp, dp, dp,
                                           ctypes.c_int]),
                           ("batch_max_threads", []),
                           ("step_checked", [dp, dp, dp, dp, ip]),
                           ("check", [dp, dp, dp, ip]),
                           ("trim_level", [ctypes.c_double, ctypes.c_double, dp, dp, dp,
                                           ctypes.c_double, ctypes.c_int, dp])):
            if name == "closed_loop_run" and "casice_closed_loop_step" not in result.functions:
                continue
            fn = getattr(self._lib, sym(f"casice_{name}"))
            fn.argtypes = args
            fn.restype = ctypes.c_int
            self._c[name] = fn
        #: Threads ``step_batch`` can use (1 without OpenMP).
        self.max_threads: int = int(self._c["batch_max_threads"]())
        self._tables: dict[str, Any] = {}
        for label in result.tables:
            if label.startswith("fwd1_"):
                continue
            fn = getattr(self._lib, sym(f"casice_table_{label}_grad"))
            fn.argtypes = [ctypes.c_double, ctypes.c_double, dp]
            fn.restype = ctypes.c_double
            self._tables[label] = fn

    def _sym(self, name: str) -> str:
        return self.result.symbol(name)

    @staticmethod
    def _ptr(a: np.ndarray) -> Any:
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def call(self, name: str, *inputs: Any) -> tuple[np.ndarray, ...]:
        """Evaluate the generated ``name`` on numeric inputs; outputs as arrays."""
        if name not in self._shapes:
            raise CodegenError(f"{name!r} is not in the library")
        ins, outs = self._shapes[name]
        if len(inputs) != len(ins):
            raise CodegenError(f"{name} takes {len(ins)} inputs, got {len(inputs)}")
        args = []
        for v, (r, c) in zip(inputs, ins, strict=True):
            a = np.asarray(v, dtype=float)
            if a.size != r * c:
                raise CodegenError(f"{name}: input of size {a.size}, expected {r * c}")
            args.append(np.ascontiguousarray(a.reshape(r, c).ravel(order="F")))
        res = [np.zeros(r * c) for r, c in outs]
        rc = getattr(self._lib, self._sym(f"{name}_eval"))(*[self._ptr(a) for a in (*args, *res)])
        if rc != 0:
            raise CodegenError(f"{name} returned error code {rc}")
        return tuple(a.reshape((c, r)).T if c > 1 else a for a, (r, c) in zip(res, outs,
                                                                             strict=True))

    def step(self, xs: Any, u: Any, p: Any) -> np.ndarray:
        """One RK4 step ``xs[13] -> xs_next[13]``."""
        return self.call("casice_step", xs, u, p)[0]

    def dynamics(self, x: Any, u: Any, p: Any) -> np.ndarray:
        """``xdot[12]`` of the model."""
        return self.call("casice_dynamics", x, u, p)[0]

    def outputs(self, xs: Any, u: Any, p: Any) -> np.ndarray:
        """Outputs ``y`` (OUTPUT_NAMES) with the ice counter ``xs[12]`` as ice time."""
        return self.call("casice_sim_outputs", xs, u, p)[0]

    def jacobian(self, x: Any, u: Any, p: Any) -> tuple[np.ndarray, np.ndarray]:
        """Exact ``A`` (12x12) and ``B`` (12x7) of the dynamics."""
        A, B = self.call("casice_jacobian", x, u, p)
        return A, B

    def step_n(self, n: int, xs: Any, u: Any, p: Any) -> np.ndarray:
        """``n`` steps in a C loop with inputs held; returns the final ``xs``."""
        z = np.array(xs, dtype=float).ravel().copy()
        uu = np.ascontiguousarray(np.asarray(u, dtype=float).ravel())
        pp = np.ascontiguousarray(np.asarray(p, dtype=float).ravel())
        if z.size != 13 or uu.size != 7 or pp.size != 5:
            raise CodegenError("step_n needs xs[13], u[7], p[5]")
        if self._c["step_n"](int(n), self._ptr(z), self._ptr(uu), self._ptr(pp)):
            raise CodegenError("casice_step failed")
        return z

    def step_batch(self, n_steps: int, xs: np.ndarray, u: np.ndarray, p: np.ndarray,
                   threads: int = 1) -> None:
        """``n_steps`` RK4 steps of N aircraft at once, in place (``casice_step_batch``).

        Parameters
        ----------
        n_steps : int
            Steps [-], >= 0; inputs and parameters are held.
        xs : numpy.ndarray, shape (13, N), float64, C-contiguous
            States (structure of arrays: row i is state i of every aircraft), updated in place.
        u : numpy.ndarray, shape (7, N)
            Inputs, same layout.
        p : numpy.ndarray, shape (5, N)
            Parameters, same layout.
        threads : int
            Threads (<= 0: all OpenMP offers; 1 without OpenMP).
        """
        n = xs.shape[1] if xs.ndim == 2 else -1
        for name, a, rows in (("xs", xs, 13), ("u", u, 7), ("p", p, 5)):
            if a.shape != (rows, n) or a.dtype != np.float64 or not a.flags.c_contiguous:
                raise CodegenError(f"step_batch: {name} must be a C-contiguous float64 array "
                                   f"of shape ({rows}, N), got {a.shape} {a.dtype}")
        if n_steps < 0:
            raise CodegenError(f"step_batch: n_steps must be >= 0, got {n_steps}")
        if not xs.flags.writeable:
            raise CodegenError("step_batch: xs must be writeable (updated in place)")
        failed = self._c["step_batch"](int(n), int(n_steps), self._ptr(xs), self._ptr(u),
                                       self._ptr(p), int(threads))
        if failed:
            raise CodegenError(f"casice_step failed for {failed} of {n} aircraft")

    def table(self, name: str, alpha_deg: float, t_min: float) -> tuple[float, np.ndarray]:
        """A specialised stall-table kernel (``casice_table_<name>_grad``): value, gradient.

        ``name`` is the CasADi interpolant's name (``stall_lift``); alpha [deg], t [min].
        """
        if name not in self._tables:
            raise CodegenError(f"no specialised kernel for {name!r}; have "
                               f"{', '.join(self._tables) or 'none'}")
        g = np.zeros(2)
        v = self._tables[name](float(alpha_deg), float(t_min), self._ptr(g))
        return float(v), g

    def closed_loop_run(self, z0: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` closed-loop steps in C: ``(z (n+1, nz), u (n, nu))``."""
        if "casice_closed_loop_step" not in self._shapes:
            raise CodegenError("the library has no casice_closed_loop_step")
        ins, outs = self._shapes["casice_closed_loop_step"]
        nz, nu = ins[0][0] * ins[0][1], outs[1][0] * outs[1][1]
        z0 = np.ascontiguousarray(np.asarray(z0, dtype=float).ravel())
        if z0.size != nz:
            raise CodegenError(f"z0 has size {z0.size}, expected {nz}")
        zt = np.zeros((n + 1) * nz)
        ut = np.zeros(max(n, 1) * nu)
        if self._c["closed_loop_run"](int(n), self._ptr(z0), self._ptr(zt), self._ptr(ut)):
            raise CodegenError("casice_closed_loop_step failed")
        return zt.reshape(n + 1, nz), ut[: n * nu].reshape(n, nu)



    def strerror(self, code: int) -> str:
        """``casice_strerror(code)``: one line describing a return code."""
        return getattr(self._lib, self._sym("casice_strerror"))(int(code)).decode()

    def step_checked(self, xs: Any, u: Any, p: Any) -> tuple[int, np.ndarray, int]:
        """``casice_step_checked``: ``(code, xs_next, index)``; code 0 is ``CASICE_OK``
        (:data:`ERROR_CODES`), ``index`` the offending entry (0-12 xs, 100-106 u, 200-204 p,
        -1 none); on an error ``xs_next`` is the input state."""
        xs_ = np.ascontiguousarray(np.asarray(xs, dtype=float).ravel())
        uu = np.ascontiguousarray(np.asarray(u, dtype=float).ravel())
        pp = np.ascontiguousarray(np.asarray(p, dtype=float).ravel())
        if xs_.size != 13 or uu.size != 7 or pp.size != 5:
            raise CodegenError("step_checked needs xs[13], u[7], p[5]")
        out = xs_.copy()
        idx = ctypes.c_int(-1)
        code = self._c["step_checked"](self._ptr(xs_), self._ptr(uu), self._ptr(pp),
                                       self._ptr(out), ctypes.byref(idx))
        return int(code), out, int(idx.value)

    def trim_level(self, h_m: float, V_m_s: float, p: Any, *, tol: float = 1e-12,
                   max_iter: int = 50, x0: Any = None, u0: Any = None
                   ) -> tuple[int, np.ndarray, np.ndarray, float]:
        """``casice_trim_level``: the C Newton level trim, ``(code, x[12], u[7], residual)``.

        ``p[0]`` is the ice time [min]; ``x0``/``u0`` a start (default: the built-in guess).
        """
        pp = np.ascontiguousarray(np.asarray(p, dtype=float).ravel())
        if pp.size != 5:
            raise CodegenError("trim_level needs p[5]")
        x = np.zeros(12) if x0 is None else np.array(x0, dtype=float).ravel().copy()
        u = np.zeros(7) if u0 is None else np.array(u0, dtype=float).ravel().copy()
        res = np.zeros(1)
        code = self._c["trim_level"](float(h_m), float(V_m_s), self._ptr(pp), self._ptr(x),
                                     self._ptr(u), float(tol), int(max_iter), self._ptr(res))
        return int(code), x, u, float(res[0])

    def sim_dynamics(self, xs: Any, u: Any, p: Any) -> np.ndarray:
        """``xsdot[13]``: the simulation dynamics with the ice counter's rate."""
        return self.call("casice_sim_dynamics", xs, u, p)[0]
