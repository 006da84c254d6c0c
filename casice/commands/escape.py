"""``casice escape``: the optimal icing escape (an OCP on the model) against naive strategies."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .common import (
    CliError,
    add_model_options,
    atomic_write_text,
    bounded_float,
    build_model_from_args,
    check_out_dir,
    print_json,
)

__all__ = ["register", "table_markdown", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    from ..simulation.escape import OBJECTIVES, EscapeRequest

    d = EscapeRequest()
    p = sub.add_parser("escape", help="optimal escape from the icing band (IPOPT) compared with "
                                      "naive climb and descent")
    add_model_options(p)
    p.add_argument("--objective", default=d.objective, choices=tuple(OBJECTIVES),
                   help="min-ice (least final ice time, default), descend (leave downwards "
                        "losing the least altitude), climb (leave upwards in the least time)")
    p.add_argument("--weather", default=None, metavar="NAME|FILE",
                   help="plan in this weather (shipped name, e.g. freezing_level_2000m, or a "
                        "weather .toml file): its cloud tops and freezing level are the exits "
                        "and an anti-ice strategy (bleed paid) joins the comparison; default "
                        "the thesis band")
    p.add_argument("--scenario", default="level_flight_icing", metavar="NAME|FILE",
                   help="scenario whose run gives the start state (default level_flight_icing)")
    p.add_argument("--start-ice", default=2.5, metavar="MIN",
                   type=bounded_float("escape --start-ice", 0.0, 10.0, "min",
                                      why="the run's ice time to start from (the model's "
                                          "10 min at most)"),
                   help="start when the scenario's ice counter reaches this [min] (default 2.5)")
    p.add_argument("--horizon", default=d.horizon_s, metavar="S",
                   type=bounded_float("escape --horizon", 2.0, 3600.0, "s",
                                      why="at least two nodes; an hour of flight at most"),
                   help=f"horizon [s] (default {d.horizon_s:g})")
    p.add_argument("--node", default=d.node_s, metavar="S",
                   type=bounded_float("escape --node", 0.05, 2.0, "s", why="node spacing: one "
                                      "collocation element of at most 2 s; a whole number "
                                      "of nodes in the horizon (checked)"),
                   help=f"node spacing [s] (default {d.node_s:g})")
    p.add_argument("--stall-margin", default=d.stall_margin_deg, metavar="DEG",
                   type=bounded_float("escape --stall-margin", 0.0, 15.0, "deg",
                                      why="least iced stall margin"),
                   help=f"least iced stall margin [deg] (default {d.stall_margin_deg:g})")
    p.add_argument("--n-min", default=d.n_min_g, metavar="G",
                   type=bounded_float("escape --n-min", -3.0, 1.0, "g",
                                      why="least normal load factor; below 1 g"),
                   help=f"least load factor [g] (default {d.n_min_g:g})")
    p.add_argument("--n-max", default=d.n_max_g, metavar="G",
                   type=bounded_float("escape --n-max", 1.0, 6.0, "g",
                                      why="largest normal load factor; above 1 g"),
                   help=f"largest load factor [g] (default {d.n_max_g:g})")
    p.add_argument("--gamma-max", default=d.gamma_max_deg, metavar="DEG",
                   type=bounded_float("escape --gamma-max", 0.0, 30.0, "deg", lo_open=True,
                                      why="flight-path angle limit"),
                   help=f"flight-path angle limit [deg] (default {d.gamma_max_deg:g})")
    p.add_argument("--speed-max", default=d.V_max_m_s, metavar="M_S",
                   type=bounded_float("escape --speed-max", 60.0, 400.0, "m/s", lo_open=True,
                                      why="structural speed limit, above the 60 m/s floor"),
                   help=f"speed limit [m/s] (default {d.V_max_m_s:g})")
    p.add_argument("--out", default="casice-escape", help="output folder (default casice-escape)")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_run)


def validate(args: argparse.Namespace) -> None:
    """Check what can be checked before the model is built and the start simulated.

    Raises
    ------
    CliError
        ``--out`` cannot be written, the horizon is not a whole number of nodes, holds
        fewer than 2 or more than :data:`casice.simulation.escape.MAX_NODES` of them, or is shorter
        than
        the :data:`casice.simulation.escape.MIN_FREE_HORIZON_S` a climb or min-ice escape needs.
    casice.simulation.scenarios.ScenarioError
        ``--scenario`` cannot be loaded.
    """
    from ..simulation.escape import MAX_NODES, MIN_FREE_HORIZON_S
    from ..simulation.scenarios import load_scenario

    n = args.horizon / args.node
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise CliError(f"--horizon {args.horizon:g} s must be a whole number of --node "
                       f"{args.node:g} s (it is {n:.4g} nodes)")
    if round(n) < 2:
        raise CliError(f"--horizon {args.horizon:g} s holds {round(n)} node of --node "
                       f"{args.node:g} s; the escape needs at least 2")
    if round(n) > MAX_NODES:
        raise CliError(f"--horizon {args.horizon:g} s at --node {args.node:g} s is "
                       f"{round(n)} nodes, more than {MAX_NODES} (the size of the problem "
                       "IPOPT solves); use a longer --node or a shorter --horizon")
    if args.objective != "descend" and args.horizon < MIN_FREE_HORIZON_S:
        raise CliError(f"--horizon {args.horizon:g} s is below the {MIN_FREE_HORIZON_S:g} s "
                       f"a {args.objective} escape needs (it first finds the highest "
                       f"reachable altitude with a free final time of at least "
                       f"{MIN_FREE_HORIZON_S:g} s); only --objective descend takes less")
    load_scenario(args.scenario)
    if args.weather is not None:
        args._weather = _load_weather(args.weather)
    check_out_dir(args.out)


def _load_weather(name: str):
    from ..model.weather import WeatherDataError, load_weather

    try:
        return load_weather(name)
    except WeatherDataError as exc:
        raise CliError(f"--weather: {exc}") from None


def _fmt(v: object, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec) if isinstance(v, (int, float)) else str(v)


_COLS = (("strategy", "strategy", ""), ("exits", "leaves the band", ""),
         ("exit_t_s", "exit time [s]", ".1f"), ("t_ice_exit_min", "ice at exit [min]", ".3f"),
         ("t_ice_final_min", "final ice [min]", ".3f"),
         ("altitude_lost_m", "altitude lost [m]", ".0f"),
         ("stall_margin_min_deg", "min stall margin [deg]", ".2f"),
         ("V_min_m_s", "min speed [m/s]", ".1f"), ("n_z_max_g", "max n_z [g]", ".2f"))


def table_markdown(rows: list[dict]) -> str:
    """The comparison as a Markdown table."""
    head = "| " + " | ".join(c[1] for c in _COLS) + " |"
    sep = "|" + "|".join("---" for _ in _COLS) + "|"
    body = ["| " + " | ".join(_fmt(r[k], f) for k, _, f in _COLS) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def _jsonable(v: object) -> object:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..simulation.escape import (
            EscapeError,
            EscapeRequest,
            comparison_rows,
            constraint_violations,
            escape_start,
            icing_layer,
            solve_escape,
        )

    validate(args)
    req = EscapeRequest(objective=args.objective, horizon_s=args.horizon, node_s=args.node,
                        stall_margin_deg=args.stall_margin, n_min_g=args.n_min,
                        n_max_g=args.n_max, gamma_max_deg=args.gamma_max,
                        V_max_m_s=args.speed_max)
    wx = getattr(args, "_weather", None)
    if wx is None:
        model = build_model_from_args(args)
    else:
        from ..model.symbolic_model import build_model

        model = build_model(args.aircraft, icing=args.icing,
                            control_icing=not args.no_control_icing,
                            icing_model=args.icing_model, beyond_severe=args.beyond_severe,
                            weather=wx)
    print(f"casice escape: {model.describe()}; start from {args.scenario} at "
          f"{args.start_ice:g} min of ice"
          + (f"; weather {wx.name}" if wx is not None else ""), file=sys.stderr)
    try:
        start = escape_start(model, args.start_ice, args.scenario)
        layer = icing_layer(model, start)
        if wx is not None:
            print(f"  the escape leaves {layer[0]:.0f}-{layer[1]:.0f} m (below: the ice "
                  "goes away; above: it stops growing)", file=sys.stderr)
        res = solve_escape(model, req, start)
    except EscapeError as exc:
        raise CliError(str(exc)) from None
    rows = comparison_rows(res)
    out = Path(args.out)
    viol = constraint_violations(model, res)
    o = res.optimal
    cols = np.column_stack([o.t_s, o.V_m_s, np.degrees(o.alpha_rad),
                            np.degrees(o.alpha_stall_rad), np.degrees(o.theta_rad), o.h_m,
                            o.t_ice_min, np.degrees(o.de_rad), o.thr, o.n_z_g])
    import io

    buf = io.StringIO()
    np.savetxt(buf, cols, delimiter=",", fmt="%.8g", comments="",
               header="t_s,V_m_s,alpha_deg,alpha_stall_deg,theta_deg,h_m,t_ice_min,"
                      "elevator_deg,throttle,n_z_g")
    atomic_write_text(out / "optimal.csv", buf.getvalue())
    atomic_write_text(out / "comparison.md", table_markdown(rows))
    summary = {"objective": req.objective, "status": res.status,
               "weather": None if wx is None else wx.name,
               "layer_m": list(layer),
               "iterations": res.iterations, "solve_s": res.solve_s, "build_s": res.build_s,
               "duration_s": res.duration_s,
               "solves": [{"what": w, "status": s, "iterations": i, "solve_s": t}
                          for w, s, i, t in res.solves],
               "resim_error": res.resim_error, "constraint_violation": viol,
               "start": {"t_s": float(start["t_s"]), "h_m": float(start["xs"][11]),
                         "V_m_s": float(start["xs"][0]), "t_ice_min": float(start["xs"][12])},
               "comparison": rows}
    atomic_write_text(out / "summary.json", json.dumps(_jsonable(summary), indent=2) + "\n")
    if not args.no_plots:
        from ..plots import save_figure
        from ..plots.protection import fig_escape

        save_figure(fig_escape([o, *res.naive], o.band,
                               f"Icing escape ({req.objective}) from {start['xs'][11]:.0f} m "
                               f"and {start['xs'][12]:.2f} min of ice"),
                    out / "escape.png")
    if args.json:
        print_json(_jsonable(summary))
        return 0
    print(f"  {res.status}: {len(res.solves)} IPOPT solve(s), {res.solve_s:.1f} s "
          f"({', '.join(f'{w}: {i} it, {t:.1f} s' for w, _, i, t in res.solves)})")
    e = res.resim_error
    print(f"  re-simulated in the RK4 simulation: max difference {e['V_m_s']:.2g} m/s, "
          f"{e['alpha_deg']:.2g} deg alpha, {e['h_m']:.2g} m, {e['t_ice_min']:.2g} min of ice")
    print(table_markdown(rows), end="")
    print(f"  wrote {out}/")
    return 0
