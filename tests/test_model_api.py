"""The model object: named Function, names, units, vector builders, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import casice
from casice.model.icing import IcingDataError


def test_function_signature(citation):
    f = citation.f
    assert f.name() == "casice_dynamics"
    assert [f.name_in(i) for i in range(3)] == ["x", "u", "p"]
    assert f.name_out(0) == "xdot"
    assert f.size1_in(0) == 12 and f.size1_in(1) == 7 and f.size1_in(2) == 5
    assert len(citation.state_names) == len(citation.state_units) == 12
    assert citation.input_names == ("de_L", "de_R", "da_L", "da_R", "dr", "thr_L", "thr_R")
    assert citation.param_names[0] == "t_ice_min" and citation.param_units[0] == "min"


def test_vector_builders(citation):
    x = citation.x(V=130, alpha=0.05, h=4000)
    assert x[0] == 130 and x[1] == 0.05 and x[11] == 4000
    u = citation.u(de=-0.02, da=0.01, thr=0.5)
    assert list(u) == [-0.02, -0.02, 0.01, -0.01, 0.0, 0.5, 0.5]
    p = citation.p(t_ice_min=3)
    assert p[0] == 3 and p[1] == pytest.approx(60500 / 9.80665)
    assert list(p[2:]) == [200.0, 5000.0, 1.0]
    with pytest.raises(casice.ModelInputError, match="unknown state name 'speed'"):
        citation.x(speed=3)
    with pytest.raises(casice.ModelInputError, match="input 'dr' must be a number"):
        citation.u(dr="left")


def test_icing_changes_the_dynamics_only_when_iced(citation):
    x = citation.x(V=125, alpha=0.06, theta=0.06, q=0.01, beta=0.02)
    u = citation.u(de=-0.01, thr=0.4)
    clean = np.asarray(citation.f(x, u, citation.p(t_ice_min=0))).ravel()
    iced = np.asarray(citation.f(x, u, citation.p(t_ice_min=5))).ravel()
    nominal = casice.build_model("citation2", icing="nominal")
    nom = np.asarray(nominal.f(x, u, nominal.p(t_ice_min=5))).ravel()
    assert np.allclose(nom, clean, rtol=0, atol=1e-15)
    assert iced[0] < clean[0]  # more drag decelerates
    assert abs(iced[1] - clean[1]) > 1e-4


def test_bad_options():
    with pytest.raises(IcingDataError, match="unknown icing preset 'everything'"):
        casice.build_model("citation2", icing="everything")
    with pytest.raises(IcingDataError, match="unknown icing model 'nasa'"):
        casice.build_model("citation2", icing_model="nasa")
    with pytest.raises(casice.AircraftDataError, match="unknown aircraft"):
        casice.build_model("a380")


def test_other_shipped_aircraft_build():
    for name in ("ce500", "learjet24"):
        m = casice.build_model(name)
        x = m.x(V=m.aircraft.reference["V_m_s"], alpha=0.03, theta=0.03,
                h=m.aircraft.reference.get("h_m", 3000.0))
        assert np.all(np.isfinite(np.asarray(m.f(x, m.u(thr=0.5), m.p(t_ice_min=4)))))


def test_bragg_model_builds():
    m = casice.build_model("citation2", icing_model="bragg2000")
    assert m.icing_model == "bragg2000"
