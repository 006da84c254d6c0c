"""casice.linearize: exact A, B against finite differences, the Ce500 eigenvalues, modes vs ice."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from oracles import CE500_ASYMMETRIC_QUOTED, CE500_SYMMETRIC_QUOTED, richardson

from casice.analysis.modes_study import modes_vs_ice, relative_changes
from casice.hq.grading import lateral_modes, longitudinal_modes
from casice.linear.linearize import LAT_STATES, LON_STATES, Linearizer, linearize
from casice.model.atmosphere import altitude_for_density
from casice.trimming.api import TrimError, Trimmer

# Ce500 reference eigenvalues: TU Delft lecture notes as quoted in
# shared/reference/aircraft/cessna_ce500_citation_i.toml (symmetric in units of V/c, asymmetric
# in units of V/b); the same numbers as tests/test_equations_ce500.py.
CE500_SYMMETRIC, CE500_ASYMMETRIC = CE500_SYMMETRIC_QUOTED, CE500_ASYMMETRIC_QUOTED


def _equilibrium(model, trimmer, t, maneuver):
    """A trim at the thesis condition; beyond the throttle limit (4 min) the limit-free
    equilibrium of the trim's diagnosis (throttle > 1), which is still a root of f."""
    kw = {"bank_deg": 30.0} if maneuver == "turn" else {}
    try:
        r = trimmer.solve(4450.0, 125.0, t, maneuver, **kw)
        return r.x, r.u, r.p
    except TrimError as exc:
        assert exc.z_relaxed is not None
        z = exc.z_relaxed
        p = model.p(t_ice_min=t)
        assert np.abs(np.asarray(model.f(z[:12], z[12:19], p)).ravel()[:8]).max() < 1e-10
        return z[:12], z[12:19], p


_richardson = richardson


def _compare(J, J_fd, what, rtol=1e-7):
    # "Tiny" as in tests/test_model_jacobian.py: below 1e-6 of its row's largest entry (or 1e-9
    # absolute) an entry is at the finite differences' rounding level; it is then checked in
    # absolute terms against the row scale.
    for i in range(J.shape[0]):
        row = max(np.abs(J[i]).max(), 1e-300)
        for j in range(J.shape[1]):
            a, f = J[i, j], J_fd[i, j]
            if abs(a) > max(1e-6 * row, 1e-9):
                assert abs(f - a) <= rtol * abs(a), f"{what}[{i},{j}]: AD {a:.12g} FD {f:.12g}"
            else:
                assert abs(f - a) <= 1e-9 * row + 1e-11, f"{what}[{i},{j}] tiny: {a:g} vs {f:g}"


@pytest.fixture(scope="module")
def trimmer(citation):
    return Trimmer(citation)


@pytest.mark.parametrize("maneuver", ["level", "turn"])
@pytest.mark.parametrize("t_ice", [0.0, 2.0, 4.0])
def test_exact_A_B_equal_richardson_central_differences(citation, trimmer, maneuver, t_ice):
    m = citation
    x, u, p = _equilibrium(m, trimmer, t_ice, maneuver)
    lm = linearize(m, (x, u, p))
    A_fd = _richardson(lambda z: m.f(z, u, p), x, 1e-3 * np.maximum(np.abs(x), 0.1))
    B_fd = _richardson(lambda z: m.f(x, z, p), u, np.full(7, 1e-3))
    _compare(lm.A, A_fd, "A")
    _compare(lm.B, B_fd, "B")


def test_fast_path_equals_named_function(citation, trimmer):
    x, u, p = _equilibrium(citation, trimmer, 2.0, "turn")
    lin = Linearizer(citation)
    A, B = lin.jacobians(x, u, p)
    A2, B2 = (v.full() for v in lin.function(x, u, p))
    assert np.array_equal(A, A2) and np.array_equal(B, B2)
    assert lin.function.name() == "casice_linearization"
    assert lin.function.name_in() == ["x", "u", "p"]


def test_names_units_and_decoupled_blocks(citation, trimmer):
    r = trimmer.solve(4450.0, 125.0, 1.0)
    lm = linearize(citation, r)
    assert lm.state_names[:3] == ("V", "alpha", "beta") and lm.state_units[0] == "m/s"
    assert lm.input_names == ("de_L", "de_R", "da_L", "da_R", "dr", "thr_L", "thr_R")
    assert lm.ss.nstates == 12 and lm.ss.ninputs == 7
    assert lm.ss.state_labels == list(lm.state_names)
    assert lm.lon.state_labels == list(LON_STATES) and lm.lat.state_labels == list(LAT_STATES)
    assert lm.lon.input_labels == ["de_L", "de_R", "thr_L", "thr_R"]
    i = [0, 1, 4, 7]
    np.testing.assert_array_equal(lm.lon.A, lm.A[np.ix_(i, i)])
    j = [2, 3, 5, 6]
    np.testing.assert_array_equal(lm.lat.A, lm.A[np.ix_(j, j)])
    np.testing.assert_array_equal(lm.lat.B, lm.B[np.ix_(j, [2, 3, 4])])
    assert lm.coupling < 1e-12  # wings-level symmetric flight decouples exactly
    # symmetric surfaces: left and right columns are equal (ailerons antisymmetric)
    np.testing.assert_allclose(lm.B[:, 0], lm.B[:, 1], rtol=0, atol=1e-14)
    assert lm.B[3, 2] * lm.B[3, 3] < 0
    with pytest.raises(ValueError):
        lm.A[0, 0] = 1.0


def test_turn_couples_the_blocks(citation, trimmer):
    r = trimmer.solve(4450.0, 125.0, 0.0, "turn", bank_deg=30.0)
    assert linearize(citation, r).coupling > 1e-3


def test_bad_point_raises(citation):
    with pytest.raises(ValueError, match="12 entries"):
        linearize(citation, (np.zeros(11), np.zeros(7), np.zeros(5)))
    with pytest.raises(ValueError, match="trim result"):
        linearize(citation, "level")


@pytest.mark.parametrize("t_ice", [12.0, -3.0, float("nan")])
def test_linearize_rejects_ice_times_outside_the_model_range(citation, t_ice):
    from casice.model.symbolic_model import ModelInputError

    x, u, p = citation.x(alpha=0.05), citation.u(thr=0.5), citation.p(t_ice_min=t_ice)
    with pytest.raises(ModelInputError) as exc:
        linearize(citation, (x, u, p))
    msg = str(exc.value)
    assert "\n" not in msg and "t_ice_min" in msg


def test_ce500_eigenvalues_via_trim_linearize_and_hq(ce500):
    from casice.trimming.api import trim

    ac = ce500.aircraft
    V = ac.reference["V_m_s"]
    assert V == pytest.approx(59.9)
    h = float(altitude_for_density(ac.reference["rho_kg_m3"]))
    lm = linearize(ce500, trim(ce500, h, V, 0.0))
    modes = {**longitudinal_modes(lm.A_lon, V), **lateral_modes(lm.A_lat)}
    for name, ref in {**CE500_SYMMETRIC, **CE500_ASYMMETRIC}.items():
        m = modes[name]
        assert m.identified, name
        unit = (ac.c_m if name in CE500_SYMMETRIC else ac.b_m) / V
        got = m.eigenvalues[0] * unit
        assert abs(got - ref) <= 0.02 * abs(ref), (name, got, ref)
    assert modes["short_period"].kind == modes["dutch_roll"].kind == "oscillatory"
    assert modes["spiral"].t_double_s is not None  # divergent spiral for this data set


def test_modes_vs_ice_explicit_times_keep_infeasible_points(citation):
    # without a fallback (the default continues on a full-throttle descent:
    # tests/test_modes_exposure.py)
    st = modes_vs_ice(citation, ice_times_min=[0.0, 1.0, 4.0], fallback="none")
    assert [p.feasible for p in st.points] == [True, True, False]
    bad = st.points[2]
    assert bad.binding == "throttle" and "throttle" in bad.message
    good = st.points[0]
    assert set(good.modes) >= {"short_period", "phugoid", "dutch_roll", "roll", "spiral"}
    # CAP is wn_sp^2 / (n/alpha) and n/alpha = qbar S CL_alpha / W
    sp = good.modes["short_period"]
    assert good.cap == pytest.approx(sp.wn_rad_s**2 / good.n_alpha_g_per_rad, rel=1e-12)
    qbar = citation.outputs(good.trim.x, good.trim.u, good.trim.p)["qbar_Pa"]
    cla = citation.aircraft.CLa  # clean, alpha well below the stall: F_L = 1
    assert good.n_alpha_g_per_rad == pytest.approx(
        qbar * citation.aircraft.S_m2 * cla / (citation.aircraft.mass_kg * 9.80665), rel=1e-6)
    d = json.loads(json.dumps([p.to_dict() for p in st.points]))
    assert d[2] == {"t_ice_min": 4.0, "feasible": False, "binding": "throttle",
                    "message": bad.message, "trim_kind": "infeasible", "fallback_binding": None}
    assert d[0]["modes"]["short_period"]["level"] == good.levels["short_period"]


def test_modes_vs_ice_runs_to_the_trim_limit(citation):
    st = modes_vs_ice(citation, fallback="none")
    assert st.binding == "throttle"
    assert 2.0 < st.t_max_min < 5.0  # the thesis loses trim at about 3 min
    times = [p.t_ice_min for p in st.points]
    assert times[0] == 0.0 and times[-1] == pytest.approx(st.t_max_min)
    assert np.allclose(np.diff(times[:-1]), 10.0 / 60.0)
    assert all(p.feasible for p in st.points)
    rows = {(r["mode"], r["parameter"]): r for r in relative_changes(st)}
    r = rows[("dutch_roll", "zeta")]
    a, b = st.points[0].modes["dutch_roll"].zeta, st.points[-1].modes["dutch_roll"].zeta
    assert r["relative_change"] == pytest.approx((b - a) / a)
    assert math.isfinite(rows[("short_period", "wn_rad_s")]["relative_change"])


def test_modes_vs_ice_bad_step(citation):
    with pytest.raises(ValueError, match="step_s"):
        modes_vs_ice(citation, step_s=0.0)


def test_mode_figures_have_labelled_axes_and_level_lines(citation):
    from casice.plots.modes import MODE_FIGURES, fig_cap_chart, fig_modal_vs_ice

    st = modes_vs_ice(citation, ice_times_min=[0.0, 1.0, 2.0])
    for key in MODE_FIGURES:
        fig = fig_modal_vs_ice(st, key)
        ax = fig.axes[0]
        assert "[" in ax.get_ylabel() and "[min]" in ax.get_xlabel()
        # the legend sits below the axes, on the figure (issue 25: never over a curve)
        legend = ax.get_legend() or (fig.legends[0] if fig.legends else None)
        assert legend is not None, key
        labels = [t.get_text() for t in legend.get_texts()]
        if key != "phugoid_frequency":  # the only parameter without a requirement
            assert any(lab.startswith("Level 1") for lab in labels), key
    fig = fig_cap_chart(st)
    assert fig.axes[0].get_xscale() == "log" and fig.axes[0].get_yscale() == "log"
    with pytest.raises(ValueError, match="unknown figure"):
        fig_modal_vs_ice(st, "nope")


@pytest.mark.slow
def test_modal_study_script_writes_its_files(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "studies" / "modes_vs_ice.py"
    spec = importlib.util.spec_from_file_location("modes_vs_ice_study", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"cap_chart.png", "short_period_damping.png", "relative_change.md",
            "relative_change.csv", "modes_vs_ice.csv", "derivatives_t0.000min.md"} <= names
