"""Dryden turbulence (MIL-F-8785C 3.7.2): parameters, exact filters, the seeded generator, and the
spectra and RMS of long simulated runs against the specification."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import get_window

from casice.simulation import disturbances as d

FT, KT = 0.3048, 0.514444
B_CIT = 15.911  # Citation II span [m]


def test_generator_in_the_graph_equals_the_integer_reference():
    r = ca.SX.sym("r", d.N_RNG)
    nrm, r_next = d.rng_normals(r)
    f = ca.Function("g", [r], [ca.vertcat(*r_next), ca.vertcat(*nrm)])
    run = f.mapaccum("run", 300)
    R, N = run(np.array(d.rng_seed_states(42)))
    ref = d.noise_reference(42, 300)
    np.testing.assert_array_equal(np.asarray(N).T, ref)  # bit for bit
    states = np.asarray(R)
    assert np.all(states == np.round(states)) and states.min() >= 0  # exact integers
    assert states[:3].max() < d.RNG_M1 and states[3:].max() < d.RNG_M2
    assert abs(ref.mean()) < 0.05 and abs(ref.std() - 1) < 0.05
    assert not np.array_equal(d.noise_reference(43, 5), ref[:5])
    with pytest.raises(ValueError, match="seed must be a whole number"):
        d.rng_seed_states(-1)


# MIL-F-8785C figure 7's straight lines LIGHT / MODERATE / SEVERE (3.7.2.2; the intensities 3.8.2
# names), read off the printed figure (shared reference hq/turbulence.md, about +-0.3 ft/s):
# LIGHT 5 ft/s to 8,700 ft then linear to 0 at 30,000 ft; MODERATE 10 ft/s to 11,200 ft then
# linear to 0 at 58,600 ft; SEVERE 21 ft/s from 5,000 to 20,600 ft then to 2.7 ft/s at 80,000 ft.
# The values below are worked by hand from those readings (14,600 ft: the reference's own table).
PRINTED_LINES_FT_S = {
    5000.0: (5.0, 10.0, 21.0),
    14600.0: (3.5, 9.1, 21.0),                 # the reference's table at the thesis condition
    25000.0: (5.0 * 5000 / 21300,              # 1.17
              10.0 * 33600 / 47400,            # 7.09
              21.0 - 18.3 * 4400 / 59400),     # 19.64
}


@pytest.mark.parametrize("h_ft", sorted(PRINTED_LINES_FT_S))
def test_named_intensities_are_the_printed_lines_of_figure_7(h_ft):
    # 0.3 ft/s: the reading accuracy of the scanned figure (the reference's stated spread)
    for name, printed in zip(("light", "moderate", "severe"), PRINTED_LINES_FT_S[h_ft],
                             strict=True):
        p = d.dryden_parameters(h_ft * FT, 125.0, B_CIT, name)
        assert p.sigma_u == p.sigma_v == p.sigma_w
        assert p.sigma_w / FT == pytest.approx(printed, abs=0.3), (h_ft, name)


def test_probability_curves_stay_selectable():
    # the 10^-2 / 10^-3 / 10^-5 exceedance curves at 14,600 ft: 4.71, 8.11, 22.18 ft/s (the
    # reference's table, from JSBSim's FGWinds.cpp tabulation, linear between 7,500 and 15,000 ft)
    for prob, sig in (("1e-2", 4.71), ("1e-3", 8.11), ("1e-5", 22.18)):
        p = d.dryden_parameters(14600 * FT, 125.0, B_CIT, "moderate", probability=prob)
        assert p.sigma_w / FT == pytest.approx(sig, abs=0.01)  # the table's rounding
        assert p.intensity == f"exceedance probability {prob}"
    with pytest.raises(ValueError, match="unknown turbulence probability"):
        d.dryden_parameters(4450.0, 125.0, B_CIT, "moderate", probability="1e-7")


def test_scale_lengths_and_intensities_follow_mil_f_8785c():
    # medium/high altitude: L = 1750 ft (3.7.2.1), sigma from figure 7's MODERATE line (3.7.2.2):
    # 10 ft/s to 11,200 ft, then linear to 0 at 58,600 ft
    p = d.dryden_parameters(4450.0, 125.0, B_CIT, "moderate")
    h_ft = 4450.0 / FT
    sig = 10.0 * (58600 - h_ft) / (58600 - 11200) * FT
    assert p.regime == "medium/high altitude"
    assert p.L_u == p.L_v == p.L_w == pytest.approx(1750 * FT)
    assert p.sigma_u == p.sigma_v == p.sigma_w == pytest.approx(sig)
    assert d.dryden_parameters(4450.0, 125.0, B_CIT, "severe").sigma_w == pytest.approx(21 * FT)
    # low altitude: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20
    p = d.dryden_parameters(250.0, 100.0, B_CIT, "severe")
    h = 250.0 / FT
    f = 0.177 + 0.000823 * h
    assert p.regime == "low altitude"
    assert p.L_w == pytest.approx(250.0)
    assert p.L_u == p.L_v == pytest.approx(h / f**1.2 * FT)
    assert p.sigma_w == pytest.approx(0.1 * 45 * KT)
    assert p.sigma_u == p.sigma_v == pytest.approx(0.1 * 45 * KT / f**0.4)
    # transition: linear in altitude between the 1000 ft and 2000 ft values (the MATLAB/JSBSim
    # convention, not the standard's)
    lo = d.dryden_parameters(1000 * FT, 100.0, B_CIT, "light")
    hi = d.dryden_parameters(2000 * FT, 100.0, B_CIT, "light")
    mid = d.dryden_parameters(1500 * FT, 100.0, B_CIT, "light")
    assert mid.regime == "transition"
    assert mid.L_w == pytest.approx(0.5 * (lo.L_w + hi.L_w))
    assert mid.sigma_u == pytest.approx(0.5 * (lo.sigma_u + hi.sigma_u))
    with pytest.raises(ValueError, match="unknown turbulence intensity"):
        d.dryden_parameters(1000.0, 100.0, B_CIT, "extreme")


@pytest.mark.parametrize("h, V", [(4450.0, 125.0), (250.0, 100.0)])
def test_filters_have_the_dryden_spectra_and_variances_exactly(h, V):
    par = d.dryden_parameters(h, V, B_CIT, "moderate")
    f = d.dryden_filter(par, 0.02)
    w = np.geomspace(1e-3, 100, 40)
    th = d.dryden_psd(par, w)
    for i, n in enumerate(d.GUST_NAMES):
        H = np.array([f.C[i] @ np.linalg.solve(1j * wi * np.eye(8) - f.A, f.B) for wi in w])
        np.testing.assert_allclose(np.sum(np.abs(H) ** 2, axis=1), th[n], rtol=1e-9)
    sd = np.sqrt(np.diag(f.stationary_covariance()))
    for i, n in enumerate(d.GUST_NAMES):
        var = quad(lambda x, n=n: d.dryden_psd(par, x)[n], 0, np.inf, limit=500)[0]
        assert sd[i] == pytest.approx(math.sqrt(var), rel=1e-6), n
    assert sd[:3] == pytest.approx([par.sigma_u, par.sigma_v, par.sigma_w], rel=1e-12)
    assert sd[3] == pytest.approx(par.sigma_p, rel=1e-12)


def _welch(g: np.ndarray, dt: float, nseg: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment one-sided periodograms [unit^2/(rad/s)], Hann window, no overlap."""
    K = g.shape[0] // nseg
    win = get_window("hann", nseg)
    seg = g[:K * nseg].reshape(K, nseg, -1)
    seg = seg - seg.mean(axis=1, keepdims=True)
    P = np.abs(np.fft.rfft(seg * win[None, :, None], axis=1)) ** 2 * dt / (win**2).sum()
    P[:, 1:-1] *= 2
    return 2 * math.pi * np.fft.rfftfreq(nseg, dt), P / (2 * math.pi)


@pytest.mark.parametrize("h, V, intensity, seed", [
    (4450.0, 125.0, "moderate", 11), (4450.0, 125.0, "severe", 12),
    (250.0, 100.0, "moderate", 13), (250.0, 100.0, "severe", 14)])
def test_long_run_spectra_and_rms_match_the_specification(h, V, intensity, seed):
    """2^20 steps of 0.02 s (5.8 h): every gust's spectrum, averaged over 12 log-spaced bands
    between 0.06 and 20 rad/s, is within 4 standard errors of MIL-F-8785C's (the standard error
    from the spread of 64 independent 328 s segments), the bands' mean squared z-score is
    below 2.75 (chi-square with 12 degrees of freedom, p = 0.001), and each RMS is within 5 % of
    the specified sigma."""
    dt, N, nseg = 0.02, 2**20, 2**14
    par = d.dryden_parameters(h, V, B_CIT, intensity)
    g = d.turbulence_run(d.dryden_filter(par, dt), seed, N)
    om, P = _welch(g, dt, nseg)
    K = P.shape[0]
    # the spectrum of the sampled process: MIL-F-8785C's folded at the sampling frequency
    # (aliasing adds about 1 % at 20 rad/s; at 0.06 rad/s it adds 2.5-4.5 % to the small
    # rotary-gust spectra, which rise as omega^2 there)
    ws = 2 * math.pi / dt
    th = {n: sum(d.dryden_psd(par, np.abs(om + j * ws))[n] for j in range(-200, 201))
          for n in d.GUST_NAMES}
    edges = np.geomspace(0.06, 20.0, 13)
    sigma = {"u_g": par.sigma_u, "v_g": par.sigma_v, "w_g": par.sigma_w, "p_g": par.sigma_p}
    for n in ("q_g", "r_g"):
        sigma[n] = math.sqrt(quad(lambda x, n=n: d.dryden_psd(par, x)[n], 0, np.inf,
                                  limit=500)[0])
    for i, n in enumerate(d.GUST_NAMES):
        z = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            m = (om >= a) & (om < b)
            band = P[:, m, i].mean(axis=1)
            z.append((band.mean() - th[n][m].mean()) / (band.std(ddof=1) / math.sqrt(K)))
        z = np.array(z)
        assert np.max(np.abs(z)) < 4.0, (n, np.round(z, 2))
        assert np.mean(z**2) < 2.75, (n, np.round(z, 2))  # chi-square, 12 dof: p = 0.001
        assert g[:, i].std() == pytest.approx(sigma[n], rel=0.05), n


def test_same_seed_same_gusts():
    par = d.dryden_parameters(4450.0, 125.0, B_CIT, "light")
    f = d.dryden_filter(par, 0.02)
    a, b = d.turbulence_run(f, 5, 500), d.turbulence_run(f, 5, 500)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, d.turbulence_run(f, 6, 500))


def test_discrete_gust_shape():
    x = ca.SX.sym("x")
    f = ca.Function("g", [x], [d.gust_profile(x, 100.0, 50.0)])
    vals = [float(f(v)) for v in (-1.0, 0.0, 50.0, 100.0, 120.0, 150.0, 200.0, 250.0, 300.0)]
    assert vals == pytest.approx([0, 0, 0.5, 1, 1, 1, 0.5, 0, 0], abs=1e-15)
    ramp = ca.Function("r", [x], [d.gust_profile(x, 100.0, returns=False)])
    assert float(ramp(1e4)) == 1.0
