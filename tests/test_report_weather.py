"""Report stage 14, "Ice from the weather": the map's minutes against the encounter command's
route, its boundaries against the raw balance, and its sentences against their numbers."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from casice.model import accretion as acc
from casice.model.atmosphere import isa
from casice.model.symbolic_model import build_model
from casice.report import prose, verify
from casice.report.context import ReportContext
from casice.report.document import Section
from casice.report.stages import weather as stage


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    out = tmp_path_factory.mktemp("weather_stage")
    ctx = ReportContext(build_model(), out, quick=True)
    r = stage.compute(ctx)
    sec = Section("weather", "14. Ice from the weather")
    stage.write(ctx, r, sec)
    return ctx, r, sec


def test_minutes_are_the_encounter_commands(done):
    """At a grid point the map's minutes equal ``casice encounter``'s time to the loss of level
    flight, whose loss ice time comes from a different solve (the margins' exact Newton in the
    model's graph, not the stage's bisection of IPOPT trims): they agree to the bisection's
    1e-3 min tolerance on an ice time of about 3 min."""
    from casice.analysis.icing_encounter import point_weather, weather_encounter

    ctx, r, _ = done
    h, V = ctx.condition
    i, j = 5, 30  # MVD 20 um, LWC 0.305 g/m^3 on the quick grid
    sat = -10.0
    e = weather_encounter(point_weather(r.lwc_g_m3[j], r.mvd_um[i], sat), V, h)
    assert r.rate[sat][i, j] == pytest.approx(e.accretion["ice_rate_min_per_min"], rel=1e-12)
    assert r.numbers["t_ice_loss_min"] == pytest.approx(e.t_ice_level_loss_min, abs=1.1e-3)
    assert r.numbers["t_ice_loss_bleed_min"] == pytest.approx(e.t_ice_level_loss_bleed_min,
                                                              abs=1.1e-3)
    assert r.minutes(sat)[i, j] == pytest.approx(e.t_level_flight_lost_min, rel=1e-3)
    # anti-ice's bleed costs ice the aircraft can carry: the latest switch-on is earlier
    assert np.all(r.minutes(sat, bleed=True) < r.minutes(sat))


def test_severe_reference_is_the_edge_at_minus_20(done):
    """docs/weather.md: the continuous maximum at -20 C, 15 um (0.30 g/m^3 at 17.4 nmi) is rime
    at 1.005 min of ice per minute, the thesis's severe encounter."""
    _, r, _ = done
    s = next(s for s in r.numbers["sats"] if s["sat_C"] == -20.0)
    assert s["edge"]["lwc_g_m3"][0] == pytest.approx(0.30)  # Appendix C Figure 1
    assert s["edge"]["rate_min_per_min"][0] == pytest.approx(1.005, abs=5e-4)
    assert s["edge"]["freezing_fraction"][0] == 1.0
    assert s["fastest"]["mvd_um"] == 15.0
    # the thesis band's rate lies just inside the edge at 15 um
    assert s["thesis_lwc_g_m3"][0] < 0.30
    assert s["edge_mvd_at_thesis_rate_um"][0] == 15.0


def test_boundaries_are_where_the_raw_balance_says(done):
    """The rime/glaze line is where Messinger's unclipped balance (accretion.freezing_fraction
    with clip=False, from the impingement and h_c written out here) crosses 1; the thesis line is
    where the rate is 1 min/min. Both to the bisection's 0.7/2^30 g/m^3 (a 1e-6 relative
    residual protects it)."""
    ctx, r, _ = done
    h, V = ctx.condition
    ac = ctx.model.aircraft
    p = float(isa(h).p_Pa)
    D = acc.leading_edge_diameter(ac.accretion_chord_m, ac.thickness_ratio)
    f = acc.accretion_function(ac.accretion_chord_m, ac.thickness_ratio)
    for s in r.numbers["sats"]:
        T = s["sat_C"] + 273.15
        for d, lwc_r, lwc_t in zip(s["edge"]["mvd_um"], s["rime_lwc_g_m3"],
                                   s["thesis_lwc_g_m3"], strict=True):
            assert lwc_r is not None  # both temperatures turn glaze within the map
            imp = acc.impingement(V, T, p, lwc_r * 1e-3, d * 1e-6, ac.accretion_chord_m,
                                  ac.thickness_ratio)
            n_raw = float(acc.freezing_fraction(T, p, V, float(imp["local_catch_kg_s_m2"]),
                                                float(acc.heat_transfer_coefficient(V, T, p, D)),
                                                clip=False))
            assert n_raw == pytest.approx(1.0, abs=1e-6)
            if lwc_t is not None:
                rate = float(f(V_m_s=V, T_K=T, p_Pa=p, lwc_kg_m3=lwc_t * 1e-3,
                               mvd_m=d * 1e-6)["ice_rate_min_per_min"])
                assert rate == pytest.approx(1.0, abs=1e-6)
    # at -10 C the glaze accretion never reaches 1 min/min on the map (its largest LWC 0.7)
    s10 = next(s for s in r.numbers["sats"] if s["sat_C"] == -10.0)
    assert all(v is None for v in s10["thesis_lwc_g_m3"])
    assert r.rate[-10.0].max() < 1.0


def test_sentences_match_their_numbers_and_a_changed_number_fails(done):
    _, r, sec = done
    said = [s for b in sec.blocks for s in getattr(b, "sentences", ())]
    assert len(said) == prose.weather_map_count(r.numbers) >= 6
    for s in said:
        assert verify(s.to_dict()), s.text
    text = " ".join(s.text for s in said)
    n = r.numbers
    assert f"{n['t_ice_loss_min']:.3f} min" in text
    assert "never lost anywhere on the map" in text  # anti-ice on from the start
    s20 = next(s for s in n["sats"] if s["sat_C"] == -20.0)
    shortest = n["t_ice_loss_min"] / s20["fastest"]["rate_min_per_min"]
    assert f"lost after {shortest:.2f} min at the shortest" in text
    # a sentence made from other numbers no longer verifies
    rec = said[1].to_dict()
    rec["data"]["numbers"]["t_ice_loss_min"] *= 1.5
    assert not verify(rec)


def test_files_and_figure(done):
    ctx, r, sec = done
    with open(ctx.data_dir / "weather_map.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(stage.SAT_C) * r.lwc_g_m3.size * r.mvd_um.size
    assert (ctx.figures_dir / "weather_map.png").stat().st_size > 20000
    summ = stage.summary(ctx, r)["weather"]
    json.dumps(summ)  # JSON-ready
    lo = summ["minutes_inside_envelope"]["-20"]["min_on_map"]
    assert lo == pytest.approx(summ["t_ice_loss_min"] / summ["edge"]["-20"]["fastest"][
        "rate_min_per_min"], rel=0.02)  # the quick grid's edge cell vs the exact edge
