# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 4. Fly the iced jet: doublets, protection and the escape
#
# The nonlinear simulation advances the model with the ice counter as a 13th state (RK4,
# 50 Hz): the aircraft accumulates ice inside the icing band and sheds it outside. Scenarios
# are TOML files (`casice simulate --list`).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import casice
from casice.plots.protection import fig_escape, fig_protection_compare
from casice.plots.simulate import fig_compare_responses
from casice.simulation.escape import escape_start, naive_strategies
from casice.simulation.scenarios import load_scenario
from casice.simulation.simulate import model_for_scenario, simulate

# %% [markdown]
# ## Doublets, clean and iced
# The elevator doublet of the C example, on the clean aircraft and after 3 min of ice (the
# ice counter frozen, so each run is one aircraft).

# %%
runs = {}
for name in ("elevator_doublet_clean", "elevator_doublet_ice_3min"):
    sc = load_scenario(name)
    runs[sc.title] = simulate(model_for_scenario(sc), sc)
fig = fig_compare_responses(runs, "Elevator doublet at 4450 m, 125 m/s")

# %%
fig, ax = plt.subplots(figsize=(7, 3.2))
for label, r in runs.items():
    ax.plot(r.t, np.degrees(r.xs[:, 4]), label=label)
ax.set(xlabel="time [s]", ylabel="pitch rate q [deg/s]")
ax.legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# ## Stall protection
# Level flight into icing on the altitude hold: without protection the autopilot pulls the
# nose up as the ice builds until the wing stalls; the alpha limiter holds the angle of attack
# below the iced stall angle and gives up altitude instead.

# %%
prot = {}
for name in ("level_flight_icing", "level_flight_icing_protected"):
    sc = load_scenario(name)
    prot[name] = simulate(model_for_scenario(sc), sc)
    print(f"{name}: {prot[name].stop_reason}")
fig = fig_protection_compare(prot, title="Level flight into icing")

# %% [markdown]
# ## Escaping the icing band
# From the moment the counter reaches 2.5 min: a full-throttle climb and an idle descent, each
# holding the speed on the elevator (the optimal escape of `casice escape` is an IPOPT
# problem of a few minutes; see docs/protection.md).

# %%
model = casice.build_model("citation2", icing="all", control_icing=True)
start = escape_start(model, t_ice_min=2.5)
climb, descent = naive_strategies(model, start, duration_s=240.0)
sc = load_scenario("level_flight_icing")
band = (float(sc.params.get("h_ice_min_m", model.default_params[2])),
        float(sc.params.get("h_ice_max_m", model.default_params[3])))
fig = fig_escape([climb, descent], band, "Naive escapes from 2.5 min of ice")
