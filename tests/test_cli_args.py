"""The command-line arguments: ranges, ice-time ranges, output folders, exit codes.

The property-based tests (hypothesis, fixed budget) build random argument lists from each
command's own parser (its options, with numbers including NaN, infinities, huge, tiny and
negative values, random text, paths that cannot be written and missing values) and run them
through the parser and the command's ``validate`` function, which checks everything that can be
checked before a model is built. Nothing is computed: an argument list that passes is not run.
Any exception other than the documented error classes fails, and so does any exit status other
than the documented ones.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import math
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from casice.cli import COMMAND_EXIT_STATUS, EXIT_STATUS, _parser, exit_status_text, main
from casice.commands.common import (
    MAX_ICE_TIMES,
    OPTION_RANGES,
    CliError,
    bounded_float,
    check_out_dir,
    ice_time_range,
    option_ranges_markdown,
)
from casice.io.tomlio import DataFileError

DOCS = Path(__file__).resolve().parents[1] / "docs" / "cli.md"
#: Examples per command. The default run is derandomized (the same examples in CI every time);
#: a longer hunt with fresh examples: CASICE_CLI_EXAMPLES=3000.
N_EXAMPLES = int(os.environ.get("CASICE_CLI_EXAMPLES", "300"))
SETTINGS = settings(max_examples=N_EXAMPLES, deadline=None, database=None,
                    derandomize="CASICE_CLI_EXAMPLES" not in os.environ,
                    suppress_health_check=[HealthCheck.too_slow])

PARSER = _parser()
SUB = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction))
COMMANDS = sorted(SUB.choices)
#: What validate() may raise: printed by casice.cli.main as one line with exit status 2.
DOCUMENTED = (CliError, DataFileError)
PARSE_CODES = (0, 2)  # argparse: --help / its one-line error


@pytest.fixture(scope="module", autouse=True)
def _scratch(tmp_path_factory):
    """Run in a scratch folder: relative --out values are probed (never created) there."""
    d = tmp_path_factory.mktemp("cliargs")
    (d / "a_file").write_text("")
    old = os.getcwd()
    os.chdir(d)
    yield d
    os.chdir(old)


def _validator(command: str):
    mod = importlib.import_module(f"casice.commands.{command}")
    v = getattr(mod, "validate", None)
    if v is not None:
        return v
    if command == "report":
        # casice.report.run_report checks (and creates) its folder before building the model;
        # "" is the working folder there
        return lambda args: check_out_dir(args.out) if args.out else None
    return lambda args: None


# --------------------------------------------------------------------------- strategies
SPECIAL = ["nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e308", "-1e308", "1e309",
           "1e-300", "-1e-300", "5e-324", "0", "-0", "-1", "1", "0.02", "60", "60.0001", "1e9",
           "10000", "65535", "65536", "0x10", "1_0", " 5 ", "", "--", "-", "1e", "e5", ".",
           "\u00a0", "１２"]
PATHS = ["a_file", "a_file/sub", "/proc/casice-test", "/proc", "/sys/casice-test", "", ".",
         "new/deep/folder", "x" * 300, "/dev/null", "/"]
TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
               max_size=12)


def _number_text() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(SPECIAL),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.floats(min_value=-500, max_value=500).map(lambda v: f"{v:g}"),
        st.integers(min_value=-10**12, max_value=10**12).map(str),
    )


def _range_text() -> st.SearchStrategy[str]:
    part = st.one_of(_number_text(), TEXT)
    return st.one_of(st.tuples(part, part, part).map(":".join),
                     st.lists(part, min_size=0, max_size=5).map(":".join))


def _value(action: argparse.Action) -> st.SearchStrategy[str]:
    """A value for one option: half the time one of its kind, else anything."""
    anything = [TEXT, _number_text()]
    fitting = []
    rng = getattr(action.type, "range", None)
    if rng is not None:  # in range, on and just beyond the bounds
        lo, hi = max(rng.lo, -1e6), min(rng.hi, 1e6)
        edges = [lo, hi, math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)]
        fitting += [st.floats(lo, hi, exclude_min=rng.lo_open, exclude_max=rng.hi_open).map(repr),
                    st.sampled_from([repr(float(v)) for v in edges])]
    if action.choices:
        fitting.append(st.sampled_from([str(c) for c in action.choices]))
    if action.dest in ("out", "cache_dir", "attribution_out"):
        fitting.append(st.sampled_from(PATHS + ["ok_out", "ok/deeper"]))
    if action.type is ice_time_range:
        anything.append(_range_text())
        fitting.append(st.tuples(st.integers(0, 10), st.integers(0, 10),
                                 st.sampled_from(["0.5", "1", "2.5", "1e-3"]))
                       .map(lambda t: f"{min(t[:2])}:{max(t[:2])}:{t[2]}"))
    if action.dest in ("scenario", "scenarios"):
        fitting.append(st.sampled_from(["level_flight_icing", "doublets_clean", "no_such",
                                        "a_file", "/proc/self/status", ".", "/"]))
    if action.dest in ("aircraft", "icing", "icing_model"):
        fitting.append(st.sampled_from(["citation2", "ce500", "all", "nominal", "bragg2000"]))
    if not fitting:
        return st.one_of(*anything)
    return st.one_of(st.one_of(*fitting), st.one_of(*anything))


def _takes_value(action: argparse.Action) -> bool:
    return action.nargs != 0


@st.composite
def argv_for(draw, command: str) -> list[str]:
    p = SUB.choices[command]
    opts = [a for a in p._actions if a.option_strings and not isinstance(a, argparse._HelpAction)]
    pos = [a for a in p._actions if not a.option_strings]
    argv = [command]
    chosen = draw(st.lists(st.sampled_from(opts), max_size=5)) if opts else []
    chosen += [a for a in opts if a.required and draw(st.integers(0, 9))]
    for a in chosen:
        argv.append(draw(st.sampled_from(a.option_strings)))
        if _takes_value(a) and draw(st.integers(0, 9)):  # now and then the value is missing
            argv.append(draw(_value(a)))
    for a in pos:
        if draw(st.integers(0, 3)):
            argv.append(draw(_value(a)))
    if draw(st.integers(0, 20)) == 0:
        argv.append(draw(TEXT))  # an unexpected argument
    return argv


# --------------------------------------------------------------------------- invariants
def _parse(argv: list[str]) -> argparse.Namespace | int:
    """The namespace, or argparse's exit status (stderr and stdout swallowed)."""
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        try:
            return PARSER.parse_args(argv)
        except SystemExit as exc:
            return exc.code


def _check_accepted(command: str, args: argparse.Namespace) -> None:
    """What passed the parser and validate() is finite and within its option's range."""
    p = SUB.choices[command]
    for a in p._actions:
        v = getattr(args, a.dest, None)
        rng = getattr(a.type, "range", None)
        if isinstance(v, float):
            assert math.isfinite(v), f"{command} {a.option_strings}: accepted {v!r}"
        if rng is not None and v is not None and v != a.default:
            assert rng.contains(v), f"{command} {a.option_strings}: {v!r} outside {rng.text()}"
        if a.type is ice_time_range and v is not None:
            assert 1 <= len(v) <= MAX_ICE_TIMES
            assert all(0.0 <= t <= 60.0 for t in v)


def _run_case(command: str, argv: list[str]) -> None:
    got = _parse(argv)
    if not isinstance(got, argparse.Namespace):
        assert got in PARSE_CODES, f"{argv}: argparse exit status {got!r}"
        return
    assert got.command == command
    try:
        _validator(command)(got)
    except DOCUMENTED as exc:
        msg = str(exc)
        assert msg and "\n" not in msg, f"{argv}: message {msg!r}"
        return
    _check_accepted(command, got)


@pytest.mark.parametrize("command", COMMANDS)
def test_random_arguments_fail_cleanly_or_pass_in_range(command):
    @SETTINGS
    @given(argv=argv_for(command))
    def check(argv):
        _run_case(command, argv)

    check()


@SETTINGS
@given(data=st.data())
def test_main_refuses_bad_arguments_with_one_line_and_status_2(data):
    """Argument lists that fail in the parser or in validate() go through main unchanged."""
    command = data.draw(st.sampled_from(COMMANDS))
    argv = data.draw(argv_for(command))
    got = _parse(argv)
    if isinstance(got, argparse.Namespace):
        try:
            _validator(command)(got)
        except DOCUMENTED:
            pass  # a refusal with a documented one-line error is a correct outcome too
        else:
            return  # would compute: not run here
    elif got == 0:
        return  # --help
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(argv)
    assert code == 2, argv
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0], (argv, lines)


# --------------------------------------------------------------------------- numbers
NUMERIC = [("trim", "--speed"), ("trim", "--altitude"), ("trim", "--ice-time"),
           ("trim", "--gamma-deg"), ("trim", "--bank-deg"), ("trim", "--load-factor"),
           ("trim", "--sideslip-deg"), ("trim", "--throttle"), ("modes", "--speed"),
           ("codegen", "--dt"), ("codegen", "--speed"), ("realtime", "--duration"),
           ("realtime", "--max-overrun"), ("realtime", "--fg"), ("envelope", "--block-size"),
           ("envelope", "--throttle"), ("uq", "--n"), ("uq", "--seed"), ("sweep", "--workers"),
           ("sweep", "--connect-timeout"), ("explore", "--port"), ("explore", "--workers")]


def _range_of(command: str, option: str):
    p = SUB.choices[command]
    return next(a.type.range for a in p._actions if option in a.option_strings)


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e308", "-1e308", "1e9"])
@pytest.mark.parametrize("command, option", [c for c in NUMERIC if c[0] in SUB.choices])
def test_non_finite_and_huge_numbers_name_option_value_and_range(capsys, command, option,
                                                                 value):
    rng = _range_of(command, option)
    assert main([command, option, value]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"argument {option}" in err, err
    if isinstance(rng.lo, int) and not isinstance(rng.lo, bool):  # an integer option
        assert "must be a whole number" in err or f"got {value}" in err, err
        return
    if rng.lo_open or rng.hi_open:  # an excluded bound is said in words (issue 22)
        assert rng.text() in err or (f"between {rng.lo:g}" in err and "exclusive" in err), err
    else:
        assert rng.text() in err, err
    assert f"got {value.lstrip('-')}" in err or f"got {float(value):g}" in err, err


@pytest.mark.parametrize("option", ["--speed", "--dt", "--duration", "--load-factor"])
def test_tiny_numbers_below_a_positive_range_are_refused(capsys, option):
    command = {"--dt": "codegen", "--duration": "realtime"}.get(option, "trim")
    assert main([command, option, "1e-300"]) == 2
    assert "1e-300" in capsys.readouterr().err


def test_tiny_numbers_inside_a_range_are_kept():
    args = PARSER.parse_args(["trim", "--ice-time", "1e-300", "--gamma-deg", "-1e-300"])
    assert args.ice_time == 1e-300 and args.gamma_deg == -1e-300


def test_bounded_float_declares_its_range_once():
    f = bounded_float("--test-only-option", 0.0, 1.0, "s")
    assert f("0.5") == 0.5 and OPTION_RANGES.pop("--test-only-option") is f.range
    bounded_float("--speed")  # the table's entry
    with pytest.raises(ValueError, match="two ranges"):
        bounded_float("--speed", 0.0, 1.0, "m/s")


# --------------------------------------------------------------------------- ice-time ranges
@pytest.mark.parametrize("text, part", [
    ("0:1e9:1", "STOP"), ("nan:1:0.1", "START"), ("0:nan:1", "STOP"), ("0:1:nan", "STEP"),
    ("0:inf:1", "STOP"), ("-1:5:1", "START"), ("0:1e308:1e-308", "STOP"), ("0:6:0", "STEP"),
    ("0:6:-1", "STEP"), ("inf:inf:1", "START"),
])
def test_ice_time_ranges_out_of_range(text, part):
    with pytest.raises(argparse.ArgumentTypeError, match=part) as exc:
        ice_time_range(text)
    assert text in str(exc.value)


@pytest.mark.parametrize("text", ["0:1:1e-300", "0:60:0.005", "0:10:1e-9"])
def test_ice_time_ranges_are_capped(text):
    with pytest.raises(argparse.ArgumentTypeError, match="more than 10,000"):
        ice_time_range(text)


def test_ice_time_range_values():
    assert ice_time_range("0:6:0.5")[-1] == 6.0 and len(ice_time_range("0:6:0.5")) == 13
    assert ice_time_range("0.1:0.3:0.1") == (0.1, 0.2, 0.3)
    assert len(ice_time_range("0:9.999:0.001")) == MAX_ICE_TIMES
    for bad in ["0:1", "0:1:2:3", "a:b:c", "", "1:0:1"]:
        with pytest.raises(argparse.ArgumentTypeError):
            ice_time_range(bad)


def test_ice_times_through_main_one_line(capsys):
    assert main(["trim", "--ice-times", "0:1e9:1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--ice-times" in err and "[0, 60] min" in err


# --------------------------------------------------------------------------- output folders
@pytest.mark.parametrize("path, why", [
    ("a_file", "is a file"), ("a_file/sub/deeper", ": a_file is a file"),
    ("/proc/casice-test/x", "no folder can be created in /proc "),
    ("/dev/null", "is a device, not a folder"), ("", "must not be empty"),
    ("x" * 300, "too long"),
])
def test_check_out_dir_refuses(_scratch, path, why):
    with pytest.raises(CliError, match="not writable|must not be empty") as exc:
        check_out_dir(path)
    assert why in str(exc.value) and "\n" not in str(exc.value)


def test_check_out_dir_leaves_nothing_behind(_scratch, tmp_path):
    before = sorted(tmp_path.iterdir())
    assert check_out_dir(tmp_path / "new" / "deep") == tmp_path / "new" / "deep"
    assert check_out_dir(tmp_path) == tmp_path
    assert sorted(tmp_path.iterdir()) == before


@pytest.mark.parametrize("argv", [
    ["simulate", "level_flight_icing", "--out", "a_file"],
    ["simulate", "level_flight_icing", "--out", "a_file/sub"],
    ["simulate", "level_flight_icing", "--out", "/proc/casice-test"],
    ["codegen", "--out", "/proc/casice-test"],
    ["codegen", "--out", "a_file/sub"],
    ["modes", "--attribution", "--attribution-out", "/proc/casice-test"],
    ["realtime", "--interactive", "--cache-dir", "/proc/casice-test"],
])
def test_commands_check_their_folders_before_computing(_scratch, capsys, argv):
    assert main(argv) == 2  # in a second or so: a simulation, build or trim would take longer
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "not writable" in err


# --------------------------------------------------------------------------- combinations
@pytest.mark.parametrize("argv, text", [
    (["realtime", "level_flight_icing", "--aircraft", "ce500"], "--aircraft 'ce500' applies to"),
    (["realtime", "level_flight_icing", "--icing", "nominal"], "--icing 'nominal' applies to"),
    (["realtime", "level_flight_icing", "--no-control-icing"], "--no-control-icing applies"),
    (["trim", "--load-factor", "2"], "--load-factor applies to --maneuver turn only"),
    (["trim", "--bank-deg", "20"], "--bank-deg applies to"),
    (["trim", "--sideslip-deg", "2"], "--sideslip-deg applies to"),
    (["trim", "--maneuver", "turn", "--bank-deg", "20", "--load-factor", "2"], "not both"),
    (["trim", "--maneuver", "turn", "--bank-deg", "0"], "non-zero --bank-deg"),
    (["trim", "--maneuver", "turn", "--bank-deg", "20", "--gamma-deg", "3"], "level turns"),
    (["trim", "--maneuver", "climb"], "needs --gamma-deg"),
    (["trim", "--free-speed"], "--free-speed needs --throttle"),
    (["modes", "--attribution-out", "x"], "--attribution-out needs --attribution"),
    (["simulate", "--list", "level_flight_icing"], "--list takes no SCENARIO"),
])
def test_combinations_that_would_be_ignored_or_fail_late(capsys, argv, text):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert text in err and "\n" not in err, err


def test_realtime_interactive_gets_the_model_defaults():
    from casice.commands.realtime import validate

    args = PARSER.parse_args(["realtime", "--interactive"])
    assert args.aircraft is None
    validate(args)
    assert (args.aircraft, args.icing, args.icing_model, args.no_control_icing) == (
        "citation2", "all", "cunningham2012", False)
    args = PARSER.parse_args(["realtime", "--interactive", "--aircraft", "ce500"])
    validate(args)
    assert args.aircraft == "ce500"


def test_single_point_without_trim_exits_1(capsys):
    # a 25 deg climb is far beyond the thrust: no trim
    assert main(["trim", "--maneuver", "climb", "--gamma-deg", "25", "--json"]) == 1
    cap = capsys.readouterr()
    assert '"feasible": false' in cap.out
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("casice trim: no trim: ")


# --------------------------------------------------------------------------- help and docs
@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_help_lists_the_exit_status(capsys, command):
    assert main([command, "--help"] if command else ["--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "exit status:" in out
    for code in EXIT_STATUS:
        assert f" {code} " in out
    assert " ".join(exit_status_text(command).split()) in out


def test_main_returns_the_status_of_argparse(capsys):
    assert main(["modes", "--class", "V"]) == 2
    assert main(["--version"]) == 0
    assert main([]) == 2
    capsys.readouterr()


def test_docs_list_the_ranges_and_exit_codes():
    text = DOCS.read_text(encoding="utf-8")
    assert option_ranges_markdown() in text, "regenerate the table in docs/cli.md"
    for code, meaning in EXIT_STATUS.items():
        assert f"| {code} | {meaning} |" in text, "docs/cli.md: exit status table"
    for command, codes in COMMAND_EXIT_STATUS.items():
        for code, meaning in codes.items():
            if command != "casice":
                assert f"| `casice {command}` | {code} | {meaning} |" in text
