"""casice explore in a real headless Chromium (Debian's chromium, driven by Playwright).

One app process and one page for the module; the steps run in order, as a user would: move the
ice-time slider, untick a channel, fly a doublet, export the scenario. Skipped, with the reason,
when /usr/bin/chromium, playwright or the explore extra is missing (CI installs all three).
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys

import pytest

from casice.explore.browser import browser_unavailable

_why = browser_unavailable()
if _why is not None and os.environ.get("CASICE_REQUIRE_BROWSER"):
    pytest.fail(f"CASICE_REQUIRE_BROWSER is set but the browser tests cannot run: {_why}",
                pytrace=False)
pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(_why is not None, reason=_why or "")]


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    from casice.explore.browser import chromium, running_app, wait_for_panels

    log = tmp_path_factory.mktemp("explore") / "server.log"
    with running_app(log_path=log) as url, chromium() as ctx:
        pg = ctx.new_page()
        pg.console_errors = []
        pg.on("console", lambda m: pg.console_errors.append(m.text) if m.type == "error"
              else None)
        pg.on("pageerror", lambda e: pg.console_errors.append(str(e)))
        pg.goto(url)
        wait_for_panels(pg, 0.0, timeout_ms=120000)
        yield pg


def _cli(*args: str, status: int = 0) -> subprocess.CompletedProcess:
    """Run the CLI; fail unless it exits with ``status`` (docs/cli.md: a single
    point with no trim is status 1, with its JSON still printed)."""
    res = subprocess.run([sys.executable, "-m", "casice.cli", *args], capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == status, (res.returncode, res.stderr[-2000:])
    return res


def _table(page) -> dict[str, dict[str, str]]:
    """The modes table: {mode: {column: (text, data-value)}}."""
    return page.evaluate("""() => {
        const cols = ['mode', 'wn_rad_s', 'zeta', 'period_s', 'tau_s', 't_double_s', 'cap',
                      'level'];
        const out = {};
        for (const tr of document.querySelectorAll('#modes-values tbody tr')) {
            const tds = [...tr.querySelectorAll('td')];
            const row = {};
            tds.forEach((td, i) => { row[cols[i]] = [td.innerText.trim(),
                                                     td.getAttribute('data-value')]; });
            out[tr.id.replace('mode-row-', '')] = row;
        }
        return out;
    }""")


def test_modes_table_matches_cli_at_2_min(page):
    from casice.explore.browser import move_slider, wait_for_panels

    move_slider(page, 2.0)
    wait_for_panels(page, 2.0)
    cli = json.loads(_cli("modes", "--ice-time", "2", "--json").stdout)[0]
    assert cli["feasible"]
    table = _table(page)
    assert set(table) == set(cli["modes"])
    for mode, m in cli["modes"].items():
        row = table[mode]
        for key in ("wn_rad_s", "zeta", "period_s", "tau_s", "t_double_s"):
            text, value = row[key]
            if m.get(key) is None:
                assert text == "–" and value == "", (mode, key)
            else:
                assert text == format(m[key], ".4g"), (mode, key, text, m[key])
                assert math.isclose(float(value), m[key], rel_tol=1e-7, abs_tol=1e-12)
        assert row["level"][1] == ("" if m["level"] is None else str(m["level"]))
    assert math.isclose(float(table["short_period"]["cap"][1]), cli["cap"], rel_tol=1e-7)


def test_binding_limit_at_3_5_min(page):
    from casice.explore.browser import move_slider, wait_for_panels

    move_slider(page, 3.5)
    wait_for_panels(page, 3.5)
    status = page.locator("#trim-status")
    assert status.get_attribute("data-feasible") == "false"
    assert status.get_attribute("data-binding") == "throttle"
    text = status.inner_text()
    assert "binding limit: throttle" in text
    # the loss time is computed (bisection), and the CLI's trim agrees
    assert "Level flight lost at 3.14 min" in text
    cli = json.loads(_cli("trim", "--ice-time", "3.5", "--json", status=1).stdout)[0]
    assert not cli["feasible"] and cli["binding"] == "throttle"
    assert cli["reason"] in text
    assert "No trim at this ice time" in page.locator("#modes-table").inner_text()


def test_fallback_descent_at_3_5_min(page):
    """With the fallback chosen, the lost level trim is still named and the modes are those of
    the full-throttle descent (as casice modes grades them by default)."""
    page.locator("#fallback label", has_text="full-throttle descent").click()
    page.wait_for_function("() => { const s = document.querySelector('#trim-status');"
                           " return s && s.getAttribute('data-trim-kind') === 'fallback-descent'"
                           "; }", timeout=120000)
    status = page.locator("#trim-status")
    assert status.get_attribute("data-binding") == "throttle"
    cli = json.loads(_cli("modes", "--ice-time", "3.5", "--json").stdout)[0]
    assert cli["trim_kind"] == "fallback-descent"
    assert f"γ = {cli['gamma_deg']:+.2f} deg" in status.inner_text()
    table = _table(page)
    for mode, m in cli["modes"].items():
        assert math.isclose(float(table[mode]["wn_rad_s"][1] or "nan"), m.get("wn_rad_s", 0.0),
                            rel_tol=1e-6) or m.get("wn_rad_s") is None
    page.locator("#fallback label", has_text="no trim").click()
    page.wait_for_function("() => document.querySelector('#trim-status')"
                           ".getAttribute('data-trim-kind') === 'infeasible'", timeout=120000)


def test_untick_drag_trims_at_3_5_min(page):
    from casice.explore.browser import wait_for_panels

    page.locator("#channels label", has_text="drag").click()
    page.wait_for_function("() => { const s = document.querySelector('#trim-status');"
                           " return s && s.getAttribute('data-feasible') === 'true'; }",
                           timeout=120000)
    wait_for_panels(page, 3.5)
    assert "lift+moment+lateral" in page.locator("#status").inner_text()
    assert page.locator("#modes-values tbody tr").count() >= 4
    page.locator("#channels label", has_text="drag").click()  # back to all channels
    page.wait_for_function("() => document.querySelector('#trim-status')"
                           ".getAttribute('data-feasible') === 'false'", timeout=120000)


def test_fly_doublet_matches_casice_simulate(page, tmp_path):
    from casice.explore.browser import move_slider, wait_for_panels
    from casice.explore.fly import FLY_SERIES

    move_slider(page, 2.0)
    wait_for_panels(page, 2.0)
    assert page.locator("#fly-input").inner_text().strip().startswith("elevator doublet")
    page.click("#fly-run")
    page.wait_for_selector("#fly-status", timeout=120000)
    wait_for_panels(page, 2.0, ids=("fly-graph",))
    assert "completed" in page.locator("#fly-status").inner_text()
    traces = page.evaluate("""() => document.querySelector('#fly-graph .js-plotly-plot').data
        .map(t => ({name: t.name, key: t.meta, x: Array.from(t.x), y: Array.from(t.y)}))""")
    with page.expect_download() as dl:
        page.click("#export-toml")
    path = tmp_path / "exported.toml"
    dl.value.save_as(path)
    out = tmp_path / "sim"
    _cli("simulate", str(path), "--out", str(out), "--no-plots")
    with open(out / "exported" / "time_history.csv") as f:
        rows = list(csv.DictReader(f))
    col = {"V": "V_m_s", "alpha": "alpha_deg", "q": "q_deg_s", "p": "p_deg_s", "r": "r_deg_s",
           "beta": "beta_deg", "phi": "phi_deg", "h": "h_m"}
    iced = {t["key"]: t for t in traces if t["name"].startswith("t_ice")}
    assert set(iced) == {s[0] for s in FLY_SERIES}
    for key, c in col.items():
        tr = iced[key]
        assert len(tr["x"]) == len(rows)
        for i in range(0, len(rows), 25):
            assert math.isclose(tr["x"][i], float(rows[i]["t_s"]), abs_tol=1e-9)
            assert math.isclose(tr["y"][i], float(rows[i][c]), rel_tol=1e-6, abs_tol=1e-6), \
                (key, i, tr["y"][i], rows[i][c])
    # the doublet moved the aircraft: pitch rate leaves zero
    assert max(abs(v) for v in iced["q"]["y"]) > 0.5
    clean = {t["key"]: t for t in traces if t["name"].startswith("clean")}
    assert set(clean) == set(iced)


def test_bad_input_shows_message_not_traceback(page):
    page.fill("#speed", "1e9")
    page.press("#speed", "Enter")
    page.wait_for_function("() => document.querySelector('#setup-error').innerText"
                           ".includes('speed must be within')")
    body = page.locator("body").inner_text()
    assert "Traceback" not in body
    page.fill("#speed", "125")
    page.press("#speed", "Enter")
    page.wait_for_function("() => document.querySelector('#setup-error').innerText === ''")


def test_pole_plot_marks_every_pole_outside_its_range(page):
    """The pole plot stays zoomed on the focus mode's Level regions; every current pole
    outside that range is drawn as a labelled arrow on the edge (issue 25: the roll pole
    lay outside the range while the legend listed it)."""
    from casice.explore.browser import move_slider, wait_for_panels

    move_slider(page, 2.0)
    wait_for_panels(page, 2.0)
    fig = page.evaluate("""() => { const g = document.querySelector('#poles-graph .js-plotly-plot');
        return {data: g.data.map(t => ({name: t.name, meta: t.meta || null,
                  x: t.x ? Array.from(t.x) : [], y: t.y ? Array.from(t.y) : [],
                  text: t.text ? Array.from(t.text) : [],
                  symbol: t.marker ? t.marker.symbol : null})),
                xr: g.layout.xaxis.range, yr: g.layout.yaxis.range}; }""")
    (x0, x1), (y0, y1) = fig["xr"], fig["yr"]
    outside = [(t["name"], x, y) for t in fig["data"] if t["symbol"] == "x"
               for x, y in zip(t["x"], t["y"], strict=True)
               if not (x0 <= x <= x1 and y0 <= y <= y1)]
    assert outside, "expected the roll pole outside the short-period view"
    marks = [t for t in fig["data"] if t["meta"] == "off-range"]
    assert len(marks) == 1 and len(marks[0]["x"]) == len(outside)
    for name, x, _y in outside:
        assert any(name in txt and f"{x:.3g}" in txt for txt in marks[0]["text"]), (name, x)
    for x, y in zip(marks[0]["x"], marks[0]["y"], strict=True):  # drawn inside the view
        assert x0 <= x <= x1 and y0 <= y <= y1


def test_enter_in_the_ice_time_box_applies_it(page):
    """Typing an ice time and pressing Enter updates every panel, without leaving the box."""
    from casice.explore.browser import wait_for_panels

    box = page.locator("#ice-box")
    box.fill("4")
    box.press("Enter")
    wait_for_panels(page, 4.0, timeout_ms=120000)
    assert page.evaluate("() => document.activeElement.id") == "ice-box"
    thumb = page.locator("#ice-slider [role=slider]")
    assert float(thumb.get_attribute("aria-valuenow")) == 4.0
    assert "t_ice = 4.0 min" in page.locator("#trim-status").inner_text()


def test_fly_from_the_fallback_descent_when_it_is_selected(page):
    """At 4 min level flight is lost; with the fallback selected, Fly starts from the fallback
    descent the panels show instead of failing with 'initial trim failed (throttle)'."""
    from casice.explore.browser import wait_for_panels

    page.locator("#fallback label", has_text="full-throttle descent").click()
    page.wait_for_function("() => { const s = document.querySelector('#trim-status');"
                           " return s && s.getAttribute('data-trim-kind') === 'fallback-descent'"
                           "; }", timeout=120000)
    wait_for_panels(page, 4.0)
    gamma = float(page.locator("#trim-status").inner_text().split("γ = ")[1].split(" deg")[0])
    page.click("#fly-run")
    page.wait_for_function("() => { const s = document.querySelector('#fly-status');"
                           " return s && s.innerText.includes('at the ice time'); }",
                           timeout=180000)
    text = page.locator("#fly-status").inner_text()
    assert "initial trim failed" not in text, text
    note = page.locator("#fly-fallback").inner_text()
    assert f"γ = {gamma - 0.05:+.2f} deg" in note, (note, gamma)
    page.locator("#fallback label", has_text="no trim").click()
    page.wait_for_function("() => document.querySelector('#trim-status')"
                           ".getAttribute('data-trim-kind') === 'infeasible'", timeout=120000)


def test_no_console_errors(page):
    assert page.console_errors == []
