"""Modes over the whole exposure: the fallback trim past the loss of level trim, graded online
modes along a simulation, and the window sentences that say which part covers what."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
from dataclasses import replace
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

import casice
from casice.analysis.modes_study import ModalStudy, exposure_windows, modes_vs_ice, window_sentence
from casice.cli import main
from casice.linear.modal import ModalPoint, modal_point
from casice.simulation.scenarios import parse_scenario
from casice.simulation.simulate import modal_history, simulate
from casice.trimming.api import TrimError, Trimmer, max_exposure, trim, trim_fallback

H, V = 4450.0, 125.0


@pytest.fixture(scope="module")
def trimmer(citation):
    return Trimmer(citation)


@pytest.fixture(scope="module")
def loss(trimmer):
    """The loss of level trim, bisected to 1e-6 min."""
    return max_exposure(trimmer, tol_min=1e-6)


def _equilibrium_residual(model, r):
    """Independent check: the 8 dynamic rows of f, psi_dot, and h_dot = V sin(gamma) with
    gamma = theta - alpha (wings level, no sideslip)."""
    xd = np.asarray(model.f(r.x, r.u, r.p)).ravel()
    gamma = r.x[7] - r.x[1]
    return np.r_[xd[:8], xd[8], xd[11] - r.x[0] * math.sin(gamma)]


@pytest.mark.parametrize("t_ice", [3.5, 6.0, 10.0])
def test_fallback_is_an_exact_full_throttle_descent(citation, trimmer, loss, t_ice):
    assert loss.binding == "throttle" and t_ice > loss.t_max_min
    with pytest.raises(TrimError):  # level flight is lost there ...
        trimmer.solve(H, V, t_ice)
    r = trimmer.solve_fallback(H, V, t_ice)  # ... and the fallback holds
    assert np.linalg.norm(_equilibrium_residual(citation, r)) <= 1e-9
    assert r.residual <= 1e-9
    hi = citation.input_bounds()[1]
    assert r.throttle == (hi[5], hi[6]) == (1.0, 1.0)
    assert r.gamma_rad < 0 and r.kind == "fallback-descent"
    assert r.gamma_rad == pytest.approx(r.x[7] - r.x[1], abs=1e-12)
    assert r.speed_m_s == V and r.altitude_m == H and r.t_ice_min == t_ice
    # the public entry points give the same point
    r2 = trim(citation, H, V, t_ice, fallback="full-throttle-descent")
    assert r2.fallback == "full-throttle-descent" and r2.fallback_binding == "throttle"
    assert r2.gamma_rad == pytest.approx(r.gamma_rad, abs=1e-10)
    assert trim_fallback(trimmer, H, V, t_ice).gamma_rad == pytest.approx(r.gamma_rad, abs=1e-10)


def test_fallback_equals_level_trim_at_the_boundary(trimmer, loss):
    """Continuity: at the loss of level trim the full-throttle trim is level flight. Tolerance:
    the bisection stops within 1e-6 min, where the throttle lacks < 1e-5 of its limit and the
    fallback's gamma (about -2.9 deg per min of ice) is within 1e-4 deg of 0."""
    lvl = loss.last_trim
    assert lvl.throttle[0] == pytest.approx(1.0, abs=1e-5)
    fb = trimmer.solve_fallback(H, V, loss.t_max_min)
    assert abs(fb.gamma_deg) < 1e-4
    assert fb.alpha_deg == pytest.approx(lvl.alpha_deg, abs=1e-4)
    assert fb.elevator_deg == pytest.approx(lvl.elevator_deg, abs=1e-4)
    assert fb.theta_deg == pytest.approx(lvl.theta_deg, abs=2e-4)
    # and it turns from a climb to a descent across the boundary
    before = trimmer.solve_fallback(H, V, loss.t_max_min - 0.05)
    after = trimmer.solve_fallback(H, V, loss.t_max_min + 0.05)
    assert before.gamma_deg > 0 > after.gamma_deg
    assert before.kind == "fallback-climb" and after.kind == "fallback-descent"


def test_free_gamma_needs_a_fixed_throttle(trimmer):
    with pytest.raises(ValueError, match="needs a fixed throttle") as exc:
        trimmer.solve(H, V, 5.0, gamma_deg=None)
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="unknown fallback 'glide'"):
        trimmer.solve_or_fallback(H, V, 5.0, fallback="glide")


def test_fallback_holds_in_simulation(citation, trimmer):
    """30 s of the nonlinear model (cvodes) from the fallback trim at 6 min. With the atmosphere
    frozen at the trim altitude (the point the modes describe) nothing moves; flying the real
    descent, the aircraft sinks at V sin(gamma) and only drifts with the denser air."""
    r = trimmer.solve_fallback(H, V, 6.0)
    x = ca.SX.sym("x", 12)
    xd = citation.f(x, r.u, r.p)
    grid = np.linspace(0.0, 30.0, 31)
    opts = {"abstol": 1e-12, "reltol": 1e-12}
    frozen = ca.integrator("frozen", "cvodes", {"x": x, "ode": ca.vertcat(xd[:11], 0)}, 0.0,
                           grid, opts)
    X = np.asarray(frozen(x0=r.x)["xf"])
    assert np.abs(X[0] - V).max() < 0.1
    assert np.abs(X[3:6]).max() < 1e-8 and np.abs(X[1] - r.x[1]).max() < 1e-8
    real = ca.integrator("real", "cvodes", {"x": x, "ode": xd}, 0.0, grid, opts)
    X = np.asarray(real(x0=r.x)["xf"])
    sink = H - X[11, 4]  # first 4 s: the air has barely changed
    assert sink == pytest.approx(-4.0 * V * math.sin(r.gamma_rad), rel=0.01)
    assert np.abs(X[3:6]).max() < 2e-3  # rad/s: a slow drift, no departure
    assert np.abs(X[0] - V).max() < 5.0


@pytest.fixture(scope="module")
def cli_points():
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["modes", "--ice-times", "0:10:0.5", "--json"]) == 0
    return json.loads(buf.getvalue())


def test_cli_grades_every_ice_time_to_10_min(cli_points, loss):
    pts = cli_points
    assert [p["t_ice_min"] for p in pts] == pytest.approx(np.arange(0.0, 10.01, 0.5))
    assert len(pts) == 21
    for p in pts:
        assert p["trim_kind"] in ("level", "fallback-descent"), p["t_ice_min"]
        assert set(p["levels"]) == {"short_period", "phugoid", "dutch_roll", "roll", "spiral"}
        assert p["worst_level"] in (1, 2, 3)
        assert p["throttle"][0] <= 1.0
    kinds = ["level" if p["t_ice_min"] <= loss.t_max_min else "fallback-descent" for p in pts]
    assert [p["trim_kind"] for p in pts] == kinds
    fb = [p for p in pts if p["trim_kind"] == "fallback-descent"]
    assert len(fb) == 14
    for p in fb:
        assert p["gamma_deg"] < 0 and p["throttle"] == [1.0, 1.0]
        assert p["feasible"] is False and p["binding"] == "throttle"
        assert p["fallback"] == "full-throttle-descent"
    # steeper as the ice grows, until the icing data end (5 min); beyond, the effects are held
    # (the model's default), and so is the descent
    t_sev = casice.build_model("citation2").t_severe_min
    growing = [p["gamma_deg"] for p in fb if p["t_ice_min"] <= t_sev]
    held = [p["gamma_deg"] for p in fb if p["t_ice_min"] >= t_sev]
    assert len(growing) >= 4 and np.all(np.diff(growing) < 0)
    assert len(held) == 11 and np.ptp(held) < 1e-9
    assert all(p["gamma_deg"] == 0.0 and p["feasible"] for p in pts if p["trim_kind"] == "level")


def test_cli_table_names_the_trim_kind_and_the_window(capsys, loss):
    assert main(["modes", "--ice-times", "3:5:1"]) == 0
    out = capsys.readouterr().out
    assert "trim: level" in out
    assert out.count("trim: fallback-descent (full-throttle-descent), gamma -") == 2
    assert "window: level flight 3-3.14 min; full-throttle descent to 5 min" in out
    assert main(["modes", "--ice-times", "3:5:1", "--fallback", "none"]) == 0
    out = capsys.readouterr().out
    assert "fallback-descent" not in out
    assert "window: level flight 3-3.14 min; no trim (throttle) to 5 min" in out


def test_modes_csv_has_the_trim_kind(citation):
    from casice.analysis.modes_study import modes_csv

    st = modes_vs_ice(citation, ice_times_min=[0.0, 6.0])
    rows = list(csv.DictReader(io.StringIO(modes_csv(st))))
    assert [r["trim_kind"] for r in rows] == ["level", "fallback-descent"]
    assert float(rows[0]["gamma_deg"]) == 0.0
    assert float(rows[1]["gamma_deg"]) == pytest.approx(st.points[1].gamma_deg)
    assert rows[1]["feasible"] == "False" and rows[1]["binding"] == "throttle"
    assert rows[1]["level.dutch_roll"] in ("1", "2", "3")


def test_extrapolated_effects_keep_steepening_the_descent():
    m = casice.build_model("citation2", icing="all", control_icing=True,
                           beyond_severe="extrapolate")
    st = modes_vs_ice(m, ice_times_min=[5.0, 7.5, 10.0])
    g = [p.gamma_deg for p in st.points]
    assert [p.trim_kind for p in st.points] == ["fallback-descent"] * 3
    assert g[0] > g[1] > g[2]


def test_default_study_runs_to_the_end_of_the_model_range(citation, loss):
    st = modes_vs_ice(citation, step_s=60.0)
    times = [p.t_ice_min for p in st.points]
    assert times[0] == 0.0 and times[-1] == citation.t_model_max_min == 10.0
    assert st.t_max_min == pytest.approx(loss.t_max_min, abs=2e-3)
    assert any(abs(t - st.t_max_min) < 1e-12 for t in times)  # the boundary itself
    assert all(p.graded for p in st.points)
    assert [p.trim_kind for p in st.feasible] == ["level"] * len(st.feasible)
    assert st.feasible[-1].t_ice_min == st.t_max_min
    assert all(p.trim_kind == "fallback-descent" for p in st.fallback_points)
    # "none" keeps the study of the requested trim only
    st0 = modes_vs_ice(citation, step_s=60.0, fallback="none")
    assert st0.points[-1].t_ice_min == pytest.approx(st.t_max_min)


# --------------------------------------------------------------------------- online grading
def test_online_modes_are_graded(citation):
    sc = parse_scenario({"duration_s": 20.0, "linearize_every_s": 10.0}, name="t")
    res = simulate(citation, sc)
    assert len(res.modal) == 3
    for rec in res.modal:
        assert rec.grading is not None and rec.grading.aircraft_class == "II-L"
        assert set(rec.levels) == {"short_period", "phugoid", "dutch_roll", "roll", "spiral"}
        row = rec.row()
        assert row["short_period_level"] == rec.levels["short_period"]
        assert row["worst_level"] == max(rec.levels.values())
    # at the trim point the online grading is the modal study's
    pt = modal_point(citation, trim(citation, H, V, 0.0))
    r0 = res.modal[0]
    assert r0.levels == pt.levels
    assert r0.cap == pytest.approx(pt.cap, rel=1e-9)
    assert r0.n_alpha_g_per_rad == pytest.approx(pt.n_alpha_g_per_rad, rel=1e-9)
    other = modal_history(citation, res, 10.0, aircraft_class="I", category="C")
    assert other[0].grading.aircraft_class == "I" and other[0].grading.category == "C"
    with pytest.raises(ValueError, match="unknown category 'Z'"):
        modal_history(citation, res, 10.0, category="Z")


def test_simulate_cli_writes_graded_online_modes(tmp_path, capsys):
    assert main(["simulate", "level_flight_icing", "--no-plots", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    with open(tmp_path / "level_flight_icing" / "modes.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 25  # every 10 s until the stall (about 5 min)
    for r in rows:
        for m in ("short_period", "phugoid", "dutch_roll", "roll", "spiral"):
            assert r[f"{m}_level"] in ("1", "2", "3"), (r["t_s"], m)
        assert r["worst_level"] == str(max(int(r[f"{m}_level"]) for m in
                                           ("short_period", "phugoid", "dutch_roll", "roll",
                                            "spiral")))
    assert float(rows[-1]["t_ice_min"]) > 4.5  # graded into the stall approach


# --------------------------------------------------------------------------- windows
def test_window_sentence_follows_the_data(citation, loss):
    st = modes_vs_ice(citation, step_s=30.0)
    t_loss = f"{st.t_max_min:.2f}".rstrip("0").rstrip(".")
    assert window_sentence(exposure_windows(st)) == (
        f"level flight 0-{t_loss} min; full-throttle descent to 10 min")
    w = exposure_windows(st)
    assert [x.part for x in w] == ["requested", "fallback"]
    assert w[0].end_reason == "throttle" and w[0].t_end_min == st.t_max_min
    assert w[1].gamma_deg_range[0] < 0 and w[1].gamma_deg_range[1] < w[1].gamma_deg_range[0]
    # lower, the engines give more thrust: the loss of level trim comes later, and says so
    low = modes_vs_ice(citation, 2000.0, V, step_s=30.0, t_end_min=8.0)
    assert low.t_max_min > st.t_max_min + 0.3
    t_low = f"{low.t_max_min:.2f}".rstrip("0").rstrip(".")
    assert window_sentence(exposure_windows(low)) == (
        f"level flight 0-{t_low} min; full-throttle descent to 8 min")
    # the online window: from the run's records, stop reason and final ice time
    recs = [SimpleNamespace(t_ice_min=t) for t in (0.0, 1.0, 2.0)]
    xs = np.zeros((3, 13))
    xs[:, 12] = [0.0, 1.0, 2.345]
    run = SimpleNamespace(modal=recs, xs=xs, stop_reason="stall: alpha 11 deg at t = 140 s")
    assert window_sentence(exposure_windows(st, run)).endswith(
        "; online to the stall at 2.35 min")
    run.stop_reason = "completed"
    assert window_sentence(exposure_windows(None, run)) == "online 0-2.35 min"
    # a fallback lost too (a synthetic study: the last points without any trim)
    pts = list(st.points[:-2]) + [ModalPoint(p.t_ice_min, False, "throttle", "lost",
                                             fallback_binding="stall") for p in st.points[-2:]]
    cut = ModalStudy(tuple(pts), st.t_max_min, st.binding, st.condition)
    t_fb = f"{pts[-3].t_ice_min:.2f}".rstrip("0").rstrip(".")
    assert window_sentence(exposure_windows(cut)) == (
        f"level flight 0-{t_loss} min; full-throttle descent to {t_fb} min; "
        f"no trim (stall) to 10 min")
    assert exposure_windows(cut)[1].end_reason == "stall"


def test_online_window_of_a_real_run(citation):
    sc = parse_scenario({"duration_s": 30.0, "linearize_every_s": 10.0,
                         "initial": {"t_ice_min": 1.0}}, name="t")
    res = simulate(citation, sc)
    (w,) = exposure_windows(None, res)
    assert w.part == "online" and w.t_start_min == 1.0 and w.n_points == 4
    assert w.t_end_min == pytest.approx(1.5) and w.end_reason == "end of run"
    assert window_sentence([w]) == "online 1-1.5 min"
    assert window_sentence([replace(w, end_reason="stall")]) == (
        "online from 1 to the stall at 1.5 min")
