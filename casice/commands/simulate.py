"""``casice simulate``: run shipped or user scenarios, write CSV, figures and a summary."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .common import CliError, atomic_write_text, check_out_dir, print_json

if TYPE_CHECKING:
    from ..simulation.simulate import SimSummary

__all__ = ["check_pilot_log", "register", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    from ..hq.grading import CATEGORIES, CLASSES

    p = sub.add_parser("simulate", help="nonlinear simulation of flight scenarios under icing")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="shipped scenario name or scenario .toml file (several: also a "
                        "comparison figure)")
    p.add_argument("--out", default="casice-sim", help="output folder (default casice-sim)")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    p.add_argument("--jit", action="store_true", help="compile the loop with a C compiler")
    p.add_argument("--no-plots", action="store_true", help="CSV and summary only")
    p.add_argument("--class", dest="aircraft_class", default="II-L", choices=CLASSES,
                   help="MIL-F-8785C aircraft class for grading the online modes (default II-L)")
    p.add_argument("--category", default="B", choices=CATEGORIES,
                   help="MIL-F-8785C flight-phase category for the online modes (default B)")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
    p.add_argument("--pilot-log", default=None, metavar="CSV",
                   help="replay a live pilot's inputs (the --record file of casice realtime "
                        "--controls) on one SCENARIO")
    p.set_defaults(func=_run)


def _summary_text(s: SimSummary) -> str:
    def f(v, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    lines = [
        f"scenario: {s['scenario']}",
        f"  stop: {s['stop_reason']} (simulated {s['duration_s']:.1f} s)",
        f"  throttle first saturated: t = {f(s['throttle_saturated_t_s'], '.1f')} s, "
        f"t_ice = {f(s['throttle_saturated_t_ice_min'], '.3f')} min",
        f"  minimum speed: {s['V_min_m_s']:.1f} m/s at {s['V_min_t_s']:.1f} s "
        f"(from {s['V_initial_m_s']:.1f})",
        f"  altitude lost: {s['altitude_lost_m']:.1f} m (lowest at {s['h_min_t_s']:.1f} s)",
        f"  peak alpha: {s['alpha_max_deg']:.2f} deg at {s['alpha_max_t_s']:.1f} s; stall angle "
        f"then {s['alpha_stall_at_alpha_max_deg']:.2f} deg",
        f"  ice time: max {s['t_ice_max_min']:.3f} min, final {s['t_ice_final_min']:.3f} min",
    ]
    if s.margins:
        ttl = s["time_to_level_loss_initial_s"]
        lines += [
            f"  margins: level flight at the flown speed predicted lost in "
            f"{f(ttl, '.1f')} s at the start (t_ice {f(s['t_ice_level_loss_initial_min'], '.3f')}"
            f" min), lost at t = {f(s['level_flight_lost_t_s'], '.1f')} s",
            f"  margins: speed above the slowest level flight min {s['speed_margin_min_m_s']:.1f}"
            f" m/s at {s['speed_margin_min_t_s']:.1f} s; level-turn bank min "
            f"{s['bank_max_min_deg']:.1f} deg; 1-g stall speed at the end "
            f"{s['V_stall_1g_final_m_s']:.1f} m/s",
        ]
    lines += [f"  note: {n}" for n in s["notes"]]
    return "\n".join(lines)


def validate(args: argparse.Namespace) -> list:
    """Load every scenario and check the output folder, before anything is simulated.

    Returns
    -------
    list of casice.simulation.scenarios.Scenario
        The scenarios (none with ``--list``).

    Raises
    ------
    CliError
        No SCENARIO, SCENARIO with ``--list``, or an output folder that cannot be written.
    casice.simulation.scenarios.ScenarioError
        A scenario that cannot be loaded (one line naming the file and key).
    """
    from ..simulation.scenarios import load_scenario

    if args.list:
        if args.scenarios:
            raise CliError("--list takes no SCENARIO")
        return []
    if not args.scenarios:
        raise CliError("give a SCENARIO (see --list)")
    scs = [load_scenario(s) for s in args.scenarios]  # validate all before running any
    check_out_dir(args.out)
    return scs


def check_pilot_log(args: argparse.Namespace, scs: list) -> tuple[Any, float | None]:
    """The --pilot-log inputs and the step to replay them at, checked against the scenario
    before any model is built.

    The log is replayed at its own times: its step (the live run's) and its number of rows.
    A step other than the scenario's is said in one line; a log longer than the scenario, a
    step beyond the scenario limit (:data:`casice.simulation.scenarios.DT_MAX_S`) or times that are
    not
    ``k * dt`` (:func:`casice.codegen.realtime.read_pilot_log`) are refused.

    Returns
    -------
    (inputs, dt)
        The rows and the step [s]; ``(None, None)`` without --pilot-log.

    Raises
    ------
    CliError
        One line naming the file and what disagrees.
    """
    if args.pilot_log is None:
        return None, None
    from ..codegen.realtime import read_pilot_log
    from ..simulation.scenarios import DT_MAX_S

    if len(scs) != 1:
        raise CliError("--pilot-log replays on exactly one SCENARIO")
    try:
        rows, _names, dt = read_pilot_log(args.pilot_log)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    sc = scs[0]
    n = rows.shape[0]
    if n == 1:
        dt = sc.dt_s  # one row has no step of its own: the scenario's
    log = f"--pilot-log {args.pilot_log}"
    if not 0 < dt <= DT_MAX_S:
        raise CliError(f"{log}: its step is {dt:g} s; a replay step must be between 0 "
                       f"(exclusive) and {DT_MAX_S:g} s")
    dur = n * dt
    if dur > sc.duration_s + 0.5 * dt:
        raise CliError(f"{log}: the log lasts {dur:g} s ({n} steps of {dt:g} s), longer than "
                       f"scenario {sc.name} ({sc.duration_s:g} s): replay it on the scenario "
                       "it was flown in")
    if abs(dt - sc.dt_s) > 1e-12 * max(dt, sc.dt_s) or abs(dur - sc.duration_s) > 0.5 * dt:
        print(f"casice simulate: replaying {log} at its own times: {n} steps of {dt:g} s "
              f"({dur:g} s; scenario {sc.name}: steps of {sc.dt_s:g} s for "
              f"{sc.duration_s:g} s)", file=sys.stderr)
    return rows, float(dt)


def _run(args: argparse.Namespace) -> int:
    from ..simulation.scenarios import available_scenarios, load_scenario
    from ..simulation.simulate import modal_history_csv, model_for_scenario, simulate
    from ..trimming.api import TrimError

    scs = validate(args)
    if args.list:
        for name in available_scenarios():
            print(f"{name:24s} {load_scenario(name).title}")
        return 0
    pilot, pilot_dt = check_pilot_log(args, scs)
    out = Path(args.out)
    results = {}
    summaries = []
    for sc in scs:
        print(f"simulating {sc.name}: {sc.title} ...", file=sys.stderr)
        model = model_for_scenario(sc)
        try:
            res = simulate(model, sc, dt=pilot_dt, jit=args.jit,
                           aircraft_class=args.aircraft_class, category=args.category,
                           pilot=pilot, margins_every_s=0.5)
        except ValueError as exc:
            if pilot is None:
                raise
            raise CliError(f"--pilot-log {args.pilot_log}: {exc}") from None
        except TrimError as exc:
            raise CliError(f"scenario {sc.name}: initial trim failed: {exc}") from None
        results[sc.name] = res
        d = out / sc.name
        atomic_write_text(d / "time_history.csv", res.to_csv())
        atomic_write_text(d / "summary.json", json.dumps(res.summary.to_dict(), indent=2) + "\n")
        if res.modal:
            atomic_write_text(d / "modes.csv", modal_history_csv(res.modal))
        if not args.no_plots:
            from ..plots import save_figure
            from ..plots.simulate import fig_modal_history, fig_time_history

            save_figure(fig_time_history(res), d / "time_history.png")
            if res.margins:
                from ..plots.protection import fig_margins

                save_figure(fig_margins(res), d / "margins.png")
            if len(res.modal) > 1:
                save_figure(fig_modal_history(res.modal, f"{sc.title}: online modes"),
                            d / "modes.png")
        summaries.append(res.summary.to_dict())
        if not args.json:
            print(_summary_text(res.summary))
            print(f"  wrote {d}/")
    if len(results) > 1 and not args.no_plots:
        from ..plots import save_figure
        from ..plots.simulate import fig_compare_responses

        save_figure(fig_compare_responses({r.scenario.title.split(" (")[0]: r
                                           for r in results.values()}),
                    out / "comparison.png")
    if args.json:
        print_json(summaries)
    return 0
