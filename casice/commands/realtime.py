"""``casice realtime``: a scenario through the compiled step at 50 Hz, optionally to FlightGear."""

from __future__ import annotations

import argparse
import math
import sys

from .common import (
    CliError,
    add_model_options,
    bounded_float,
    bounded_int,
    build_model_from_args,
    check_out_dir,
    check_out_file,
    print_json,
    range_help,
    show,
)

__all__ = ["register", "validate"]

#: The model options (attribute, option): they apply to --interactive; a SCENARIO flies the
#: model of its own [model] table, as ``casice simulate`` does.
_MODEL_OPTIONS = (("aircraft", "--aircraft"), ("icing", "--icing"),
                  ("no_control_icing", "--no-control-icing"), ("icing_model", "--icing-model"),
                  ("beyond_severe", "--beyond-severe"))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("realtime", help="run a scenario through the generated C in real time "
                                        "(50 Hz), optionally streaming to FlightGear",
                       description="Run a scenario's closed loop, or with --interactive the bare "
                                   "plant from trim driven by a scripted pilot, through the "
                                   "compiled step at 50 Hz. The model options apply to "
                                   "--interactive; a SCENARIO flies the model of its own [model] "
                                   "table (as casice simulate), and a model option with it is "
                                   "an error.")
    p.add_argument("scenario", nargs="?", default=None,
                   help="shipped scenario name or .toml file (omit with --interactive)")
    p.add_argument("--interactive", action="store_true",
                   help="bare plant from trim driven by a scripted pilot (doublets), no "
                        "keyboard needed")
    add_model_options(p)
    # None marks "not given", so that a model option given with a SCENARIO is refused rather
    # than silently ignored; validate() puts the defaults back for --interactive
    p.set_defaults(_model_defaults={k: p.get_default(k) for k, _ in _MODEL_OPTIONS},
                   **{k: None for k, _ in _MODEL_OPTIONS})
    p.add_argument("--duration", type=bounded_float("realtime --duration"), default=None,
                   metavar="S", help=f"run this long, {range_help('realtime --duration')} "
                                     "(default: the scenario's; 20 s interactive)")
    p.add_argument("--fast", action="store_true", help="no wall-clock pacing (as fast as possible)")
    p.add_argument("--fg", nargs="?", const=5550, type=bounded_int("realtime --fg"), default=None,
                   metavar="PORT",
                   help="stream net_fdm v24 over UDP to 127.0.0.1:PORT (default 5550); run "
                        "FlightGear with --fdm=null --native-fdm=socket,in,50,,5550,udp "
                        "(50 Hz, one "
                        "packet per 0.02 s frame)")
    p.add_argument("--fg-host", default="127.0.0.1", help="FlightGear host (default 127.0.0.1)")
    p.add_argument("--fg-packing", default="auto", choices=("auto", "struct", "flightgear-python"),
                   help="packet packing (default auto: flightgear-python if installed)")
    p.add_argument("--max-overrun", type=bounded_float("realtime --max-overrun"), default=None,
                   metavar="PERCENT",
                   help=f"exit 1 if more than PERCENT of the frames overran, "
                        f"{range_help('realtime --max-overrun')} (a real-time check)")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="compiled-library cache folder")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    g = p.add_argument_group("live pilot (FlightGear's stick, pedals and throttles)")
    g.add_argument("--controls", nargs="?", const=5600, type=int, default=None, metavar="PORT",
                   help="fly on FlightGear's net_ctrls v27 packets received on "
                        "--controls-host:PORT (default 5600); run FlightGear with "
                        "--native-ctrls=socket,out,50,127.0.0.1,5600,udp (see docs/realtime.md)"
                        "; without a SCENARIO flies 'piloted_icing'")
    g.add_argument("--controls-host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1)")
    g.add_argument("--timeout", type=float, default=1.0, metavar="S",
                   help="seconds without a controls packet before the controls go to trim "
                        "(fail-safe; default 1)")
    g.add_argument("--trigger", action="append", default=[], metavar="NAME@T",
                   help="trigger the scenario's failure NAME at simulated time T [s] "
                        "(repeatable)")
    g.add_argument("--commands", action="store_true",
                   help="read commands from standard input while flying (one per line): a "
                        "failure name triggers it; 'anti-ice on', 'anti-ice off' switch the "
                        "anti-ice (bleed included); 'boots' inflates the de-ice boots once")
    g.add_argument("--record", default=None, metavar="CSV",
                   help="write the inputs applied each frame, for casice simulate SCENARIO "
                        "--pilot-log CSV")
    p.set_defaults(func=_run)


def validate(args: argparse.Namespace) -> None:
    """Check the arguments before anything is compiled or run.

    With ``--interactive`` the model options not given get their defaults (in ``args``). A
    SCENARIO is loaded (so that a bad one fails at once) and flies the model of its
    ``[model]`` table: a model option with it is refused, not ignored.

    Raises
    ------
    CliError
        Neither or both of SCENARIO and ``--interactive``, a model option with a SCENARIO, or
        a ``--cache-dir`` that cannot be written.
    casice.simulation.scenarios.ScenarioError
        A scenario that cannot be loaded.
    """
    from ..simulation.scenarios import load_scenario

    live = bool(getattr(args, "controls", None) is not None or getattr(args, "trigger", None)
                or getattr(args, "commands", False) or getattr(args, "record", None) is not None)
    if getattr(args, "record", None) is not None:  # "" or /dev/null: refused, not ignored
        check_out_file(args.record, "--record")
    if live and args.interactive:
        raise CliError("--controls, --trigger, --commands and --record fly a scenario "
                       "(default piloted_icing), not --interactive")
    if not live and args.interactive == (args.scenario is not None):
        raise CliError("give a SCENARIO or --interactive (not both)")
    given = [(k, opt) for k, opt in _MODEL_OPTIONS if getattr(args, k, None) is not None]
    if args.scenario is not None:
        sc = load_scenario(args.scenario)
        if given:
            k, opt = given[0]
            val = "" if k == "no_control_icing" else f" {show(getattr(args, k))}"
            raise CliError(f"{opt}{val} applies to --interactive only: scenario {sc.name} flies "
                           f"the model of its [model] table (aircraft "
                           f"{sc.model.get('aircraft', 'citation2')}); change it there")
    for k, _ in _MODEL_OPTIONS:
        if getattr(args, k, None) is None:
            setattr(args, k, args._model_defaults[k])
    if args.cache_dir is not None:
        check_out_dir(args.cache_dir, "--cache-dir")


def _run(args: argparse.Namespace) -> int:
    from ..codegen import CodegenError
    from ..codegen.fgnet import FgFdmSender
    from ..codegen.realtime import run_plant_realtime, run_scenario_realtime
    from ..simulation.scenarios import ScenarioError

    validate(args)  # before anything runs, live or not
    live = (args.controls is not None or args.trigger or args.commands
            or args.record is not None)
    if live:
        return _run_live(args)
    sender = None
    if args.fg is not None:
        sender = FgFdmSender(args.fg_host, args.fg, backend=args.fg_packing)

    def progress(t: float, xs) -> None:
        print(f"  t = {t:6.1f} s  V = {xs[0]:6.1f} m/s  h = {xs[11]:7.1f} m  "
              f"alpha = {xs[1] * 57.29578:5.2f} deg  ice = {xs[12]:4.2f} min",
              file=sys.stderr, flush=True)

    try:
        if args.interactive:
            model = build_model_from_args(args)
            rep = run_plant_realtime(model, duration_s=args.duration or 20.0,
                                     paced=not args.fast, fg=sender, cache_dir=args.cache_dir)
        else:
            rep = run_scenario_realtime(args.scenario, duration_s=args.duration,
                                        paced=not args.fast, fg=sender,
                                        cache_dir=args.cache_dir,
                                        progress=None if args.json else progress)
    except (CodegenError, ScenarioError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if sender is not None:
            sender.close()
    if args.json:
        print_json(rep.to_dict())
    else:
        print(f"casice realtime {rep.name}: {rep.stop_reason} at t = {rep.t_s:.2f} s "
              f"(library {rep.library.status})")
        print(f"  {rep.pacing.describe()}")
        if sender is not None:
            print(f"  FlightGear: {rep.packets_sent} net_fdm v24 packets to "
                  f"{args.fg_host}:{args.fg} ({rep.fg_backend}), {rep.packet_errors} send errors")
    if args.max_overrun is not None and 100 * rep.pacing.overrun_fraction > args.max_overrun:
        print(f"casice realtime: {100 * rep.pacing.overrun_fraction:.3f} % of frames overran "
              f"(limit {args.max_overrun} %)", file=sys.stderr)
        return 1
    return 0


def _parse_triggers(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for it in items:
        name, sep, t = it.rpartition("@")
        try:
            tt = float(t)
        except ValueError:
            tt = float("nan")
        if not sep or not name or not (tt >= 0 and math.isfinite(tt)):
            raise CliError(f"--trigger must be NAME@T with T >= 0 seconds, got {it!r}")
        if name in out:
            raise CliError(f"--trigger {name} is given twice (@{out[name]:g} and @{tt:g}); a "
                           "failure fires once")
        out[name] = tt
    return out


def _check_trigger_overlap(scenario: str, triggers: dict[str, float]) -> None:
    """Refuse two triggered failures acting on the same surface, engine or sensor at the same
    time (one of them would be ignored)."""
    if len(triggers) < 2:
        return
    from ..simulation.abnormal import failure_overlap
    from ..simulation.scenarios import load_scenario

    fails = {f.label: f for f in load_scenario(scenario).ext.failures}
    named = [(n, t) for n, t in triggers.items() if n in fails]  # unknown names: run's error
    for j, (n, t) in enumerate(named):
        for m, u in named[:j]:
            both = failure_overlap(fails[n], fails[m])
            if t == u and both:
                raise CliError(f"--trigger {n}@{t:g} and --trigger {m}@{u:g} both fail {both} "
                               "at the same moment: one would be ignored; give them different "
                               "times")


def _run_live(args: argparse.Namespace) -> int:
    import queue
    import threading

    from ..codegen import CodegenError
    from ..codegen.fgnet import FgCtrlsReceiver, FgFdmSender
    from ..codegen.realtime import run_piloted_realtime, write_pilot_log
    from ..simulation.scenarios import ScenarioError

    if args.interactive:
        raise CliError("--interactive flies a scripted pilot; the live-pilot options need a "
                       "SCENARIO (or none: piloted_icing)")
    if args.duration is not None and args.duration <= 0:
        raise CliError(f"--duration must be positive, got {args.duration}")
    if not args.timeout > 0:
        raise CliError(f"--timeout must be positive, got {args.timeout}")
    triggers = _parse_triggers(args.trigger)
    scenario = args.scenario or "piloted_icing"
    _check_trigger_overlap(scenario, triggers)
    sender = rx = None
    commands = None
    try:
        if args.fg is not None:
            if not 0 < args.fg < 65536:
                raise CliError(f"--fg port must be 1..65535, got {args.fg}")
            sender = FgFdmSender(args.fg_host, args.fg, backend=args.fg_packing)
        if args.controls is not None:
            if not 0 < args.controls < 65536:
                raise CliError(f"--controls port must be 1..65535, got {args.controls}")
            try:
                rx = FgCtrlsReceiver(args.controls_host, args.controls,
                                     backend=args.fg_packing)
            except ValueError as exc:
                raise CliError(str(exc)) from None
        if args.commands:
            commands = queue.SimpleQueue()

            def read() -> None:
                for line in sys.stdin:
                    if line.strip():
                        commands.put(line.strip())

            threading.Thread(target=read, daemon=True).start()

        def message(text: str) -> None:
            if not args.json:
                print(f"  {text}", file=sys.stderr, flush=True)

        rep = run_piloted_realtime(scenario, controls=rx, fg=sender, duration_s=args.duration,
                                   paced=not args.fast, timeout_s=args.timeout,
                                   triggers=triggers, commands=commands,
                                   cache_dir=args.cache_dir, message=message)
    except (CodegenError, ScenarioError, ValueError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if sender is not None:
            sender.close()
        if rx is not None:
            rx.close()
    if args.record:
        write_pilot_log(args.record, rep, rep.pacing.dt_s)
    if args.json:
        print_json(rep.to_dict())
    else:
        print(f"casice realtime {rep.name} (live pilot): {rep.stop_reason} at t = "
              f"{rep.t_s:.2f} s (library {rep.library.status})")
        print(f"  {rep.pacing.describe()}")
        if rx is not None:
            print(f"  controls: {rep.controls_received} net_ctrls v27 packets, "
                  f"{rep.controls_bad} refused, {rep.held_frames} frames held")
        if sender is not None:
            print(f"  FlightGear: {rep.packets_sent} net_fdm v24 packets to "
                  f"{args.fg_host}:{args.fg} ({rep.fg_backend}), {rep.packet_errors} send errors")
        if args.record:
            print(f"  wrote {args.record}")
    if args.max_overrun is not None and 100 * rep.pacing.overrun_fraction > args.max_overrun:
        print(f"casice realtime: {100 * rep.pacing.overrun_fraction:.3f} % of frames overran "
              f"(limit {args.max_overrun} %)", file=sys.stderr)
        return 1
    return 0
