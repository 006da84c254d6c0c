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
# # 2. Modes and MIL-F-8785C levels vs ice time
#
# At each ice time the aircraft is trimmed, linearized exactly (CasADi's automatic
# differentiation of the one model graph), its modes identified and graded against
# MIL-F-8785C (Class II-L, Category B). Past the loss of level flight the study continues on
# the full-throttle descent.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import casice
from casice.analysis.modes_study import modes_vs_ice
from casice.plots.modes import fig_cap_chart, fig_modal_vs_ice

model = casice.build_model("citation2", icing="all", control_icing=True)
study = modes_vs_ice(model, 4450, 125, ice_times_min=np.arange(0.0, 6.01, 0.5))
print(f"{len(study.points)} points; level trim lost at {study.t_max_min:.2f} min "
      f"({study.binding} limit)")

# %% [markdown]
# ## Damping of the oscillatory modes, with the level boundaries

# %%
fig = fig_modal_vs_ice(study, "dutch_roll_damping", "Dutch roll damping")

# %%
fig = fig_modal_vs_ice(study, "phugoid_damping", "Phugoid damping")

# %%
fig = fig_modal_vs_ice(study, "short_period_frequency", "Short-period frequency")

# %% [markdown]
# ## The Control Anticipation Parameter chart

# %%
fig = fig_cap_chart(study, "CAP vs n/alpha")

# %% [markdown]
# ## The worst level of each mode along the ice time

# %%
pts = [p for p in study.points if p.grading is not None]
modes = sorted({m for p in pts for m in p.grading.levels})
table = np.array([[p.grading.levels.get(m, np.nan) for m in modes] for p in pts], float)
fig, ax = plt.subplots(figsize=(8, 3.2))
im = ax.imshow(table.T, aspect="auto", cmap="RdYlGn_r", vmin=1, vmax=4,
               extent=[pts[0].t_ice_min, pts[-1].t_ice_min, len(modes) - 0.5, -0.5])
ax.set_yticks(range(len(modes)), modes)
ax.set_xlabel("ice time [min]")
fig.colorbar(im, ax=ax, label="MIL-F-8785C level")
fig.tight_layout()
