"""Every explorer callback checks its inputs' types and sizes on the server (issue 22,
item 7): requests as a hostile client would post them, to the real Dash app through Flask's
test client. A 400-digit integer gave HTTP 500 (an OverflowError in update_config); a list
for n_clicks showed "internal error: TypeError" in the page. Now no posted value gives a
500 or an internal error: each is a one-line message naming the input.

The property-based test (hypothesis, fixed budget) posts random JSON values - huge
integers, lists, nested objects, long text - for every input of every server callback whose
work starts only after its inputs are accepted.
"""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("dash", reason="needs the explore extra: pip install 'casice[explore]'")

from casice.explore.app import create_app  # noqa: E402

HUGE = int("9" * 400)


@pytest.fixture(scope="module")
def client():
    app = create_app()
    return app, app.server.test_client()


def _post(client, output: str, values: dict[str, object],
          state: dict[str, object] | None = None):
    state = state or {}
    app, c = client
    spec = app.callback_map[output]
    inputs = [{"id": i["id"], "property": i["property"],
               "value": values.get(f"{i['id']}.{i['property']}")} for i in spec["inputs"]]
    states = [{"id": i["id"], "property": i["property"],
               "value": state.get(f"{i['id']}.{i['property']}")} for i in spec["state"]]
    outs = [{"id": o.split(".")[0], "property": o.split(".")[1]}
            for o in output.strip(".").split("...")]
    body = {"output": output, "outputs": outs if output.startswith("..") else outs[0],
            "inputs": inputs, "state": states,
            "changedPropIds": [f"{inputs[0]['id']}.{inputs[0]['property']}"]}
    r = c.post("/_dash-update-component", data=json.dumps(body),
               content_type="application/json")
    return r.status_code, r.get_data(as_text=True)


CONFIG = "..config.data...setup-error.children...control-icing.options.."
FLY = "..fly-graph.figure...fly-message.children...fly-scenario.data.."
EXPORT = "..download.data...export-message.children.."
PANELS = ("..status.children...trim-message.children...trim-table.children...throttle-graph."
          "figure...poles-graph.figure...modes-table.children...modes-note.children...cap-graph."
          "figure...aero-graph.figure..")

VALID = {"aircraft.value": "citation2", "altitude.value": 4450, "speed.value": 125,
         "maneuver.value": "level", "gamma.value": -2.0, "bank.value": 30.0,
         "failed-engine.value": "left", "icing-model.value": "cunningham2012",
         "channels.value": ["lift", "drag"], "control-icing.value": ["on"],
         "hq-class.value": "II-L", "hq-category.value": "B", "fallback.value": "none"}


def test_a_400_digit_integer_is_a_message_not_a_500(client):
    code, text = _post(client, CONFIG, {**VALID, "altitude.value": HUGE})
    assert code == 200, text
    assert "Not applied: altitude must be a number in its range, got an integer of 400 " \
           "digits" in text
    assert "9" * 100 not in text  # the value is not echoed back


def test_a_list_for_n_clicks_is_a_message_not_an_internal_error(client):
    code, text = _post(client, FLY, {"fly-run.n_clicks": [1, 2]})
    assert code == 200 and "internal error" not in text, text
    assert "Not run: fly run n_clicks must be a whole number of clicks, got a list of 2" in text


def test_a_valid_configuration_is_applied(client):
    code, text = _post(client, CONFIG, VALID)
    assert code == 200, text
    data = json.loads(text)["response"]
    assert data["config"]["data"]["altitude_m"] == 4450.0
    assert data["setup-error"]["children"] == ""


JSON = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-(10**420), 10**420),
                              st.floats(allow_nan=False), st.text(max_size=300)),
                    lambda inner: st.one_of(st.lists(inner, max_size=5),
                                            st.dictionaries(st.text(max_size=8), inner,
                                                            max_size=5)),
                    max_leaves=12)


@settings(max_examples=200, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_no_posted_value_gives_a_500_or_an_internal_error(client, data):
    output = data.draw(st.sampled_from([CONFIG, FLY, EXPORT, PANELS]))
    app, _ = client
    spec = app.callback_map[output]
    names = [f"{i['id']}.{i['property']}" for i in spec["inputs"] + spec["state"]]
    values = dict(VALID)
    # at least one value damaged, so that the callback's work (a trim sweep, a flight) is
    # refused before it starts: the test is of the checks, not of the solvers
    bad = data.draw(st.lists(st.sampled_from(names), min_size=1, max_size=3, unique=True))
    for n in bad:
        values[n] = data.draw(JSON)
    cfg = values.get("config.data")
    if "config.data" in names and (cfg is None or isinstance(cfg, dict)):
        # an object (even {}: the defaults) would be a valid configuration: damage a field
        values["config.data"] = {**(cfg or {}), "altitude_m": data.draw(
            st.sampled_from([HUGE, [1], "x" * 200, -(10**30), {"a": 1}]))}
    code, text = _post(client, output, values, values)
    assert code in (200, 204), (code, text[:300])
    assert "internal error" not in text, text[:300]
