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
# # 3. Which icing channel moves which mode
#
# Ice changes the lift, drag and moment coefficients, the lateral derivatives and the control
# derivatives at once. `casice.analysis.attribution` splits the clean-to-iced change of every
# eigenvalue and modal parameter over those channels: to first order from exact derivatives
# of the blended model (evaluated at the midpoint of the clean-to-iced path), and one channel
# at a time (each channel alone on the clean aircraft).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import casice
from casice.analysis.attribution import attribute
from casice.plots.attribution import fig_attribution

model = casice.build_model("citation2", icing="all", control_icing=True)
study = attribute(model, ice_times_min=(1.0, 3.0))
print(study.results[-1].to_markdown()[:1500])

# %% [markdown]
# ## The split, channel by channel

# %%
fig = fig_attribution(study)

# %% [markdown]
# ## One channel at a time against the first-order split
# The Dutch roll's damping ratio at 3 min: the first-order shares (midpoint) and the change
# each channel makes alone.

# %%
res = study.results[-1]
key = "dutch_roll.zeta"
fo = res.first_order(key, "midpoint")
oat = res.one_at_a_time(key)
channels = list(fo)
x = np.arange(len(channels))
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.bar(x - 0.2, [fo[c] for c in channels], 0.4, label="first order (midpoint)")
ax.bar(x + 0.2, [oat.get(c, np.nan) for c in channels], 0.4, label="one channel alone")
ax.set_xticks(x, channels)
ax.axhline(0, color="k", lw=0.6)
ax.set(ylabel="change of Dutch-roll zeta [-]",
       title=f"{res.t_ice_min:g} min of ice: actual change {res.actual(key):+.4f}")
ax.legend()
fig.tight_layout()
