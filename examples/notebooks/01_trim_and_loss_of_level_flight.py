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
# # 1. Trim and the loss of level flight
#
# The Citation II flies level at 4450 m and 125 m/s into glaze ice. Each minute of ice adds
# drag, so the throttle the level trim needs rises; when it reaches the engines' limit, level
# flight is lost. This notebook trims the iced aircraft along the ice time, finds that moment,
# and maps where level flight is still possible in speed and ice time.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import casice
from casice.trimming.api import TrimError, max_exposure, trim, trim_sweep

model = casice.build_model("citation2", icing="all", control_icing=True)
print(model.describe())

# %% [markdown]
# ## One trim
# `trim` solves the square trim system by Newton's method with the exact Jacobian (IPOPT
# takes over when a limit is active).

# %%
r = trim(model, altitude_m=4450, speed_m_s=125, t_ice_min=2.0)
print(f"throttle {r.throttle[0]:.3f}, alpha {r.alpha_deg:.2f} deg, elevator "
      f"{np.degrees(r.u[0]):.2f} deg")

# %% [markdown]
# ## Along the ice time

# %%
times = np.arange(0.0, 6.01, 0.25)
results = trim_sweep(model, "t_ice_min", times, altitude_m=4450, speed_m_s=125)
ok = [(t, res) for t, res in zip(times, results, strict=True) if not isinstance(res, TrimError)]
t_ok = np.array([t for t, _ in ok])
thr = np.array([res.throttle[0] for _, res in ok])
alpha = np.array([res.alpha_deg for _, res in ok])
exp = max_exposure(model)
print(exp.message)

fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
ax[0].plot(t_ok, thr, "o-")
ax[0].axhline(1.0, color="k", ls="--", lw=0.8, label="throttle limit")
ax[0].axvline(exp.t_max_min, color="r", lw=0.8, label=f"level flight lost, {exp.t_max_min:.2f} min")
ax[0].set(xlabel="ice time [min]", ylabel="level-trim throttle [-]")
ax[0].legend()
ax[1].plot(t_ok, alpha, "o-")
ax[1].set(xlabel="ice time [min]", ylabel="trim angle of attack [deg]")
fig.suptitle("Citation II, 4450 m, 125 m/s")
fig.tight_layout()

# %% [markdown]
# ## Past the loss: the full-throttle descent
# Beyond that time the aircraft can only hold its speed by descending with the engines at
# their limit; the fallback trim solves the flight-path angle.

# %%
descent = [trim(model, 4450, 125, t, fallback="full-throttle-descent") for t in (4.0, 5.0, 6.0)]
for t, d in zip((4.0, 5.0, 6.0), descent, strict=True):
    print(f"{t:.0f} min: {d.kind}, flight-path angle {d.gamma_deg:.2f} deg")

# %% [markdown]
# ## Where level flight is possible
# A trim map over speed and ice time: green where level flight trims, red where it does not
# (the title names the limits that bind there).

# %%
speeds = np.arange(100.0, 201.0, 10.0)
ice = np.arange(0.0, 5.01, 0.5)
g = casice.trim_grid(model, {"t_ice_min": ice, "speed_m_s": speeds})
feasible = g["binding"] == ""
limits = sorted(set(np.asarray(g["binding"])[~feasible].ravel()))
fig, ax = plt.subplots(figsize=(6, 4))
ax.contourf(speeds, ice, feasible.astype(float), levels=[-0.5, 0.5, 1.5],
            colors=["#f4c7c3", "#c8e6c9"])
ax.set(xlabel="true airspeed [m/s]", ylabel="ice time [min]",
       title=f"level flight at 4450 m: green trims; red: {', '.join(limits) or 'none'} limit")
fig.tight_layout()
