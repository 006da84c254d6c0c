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
# # 5. How sure is the answer? Uncertainty of the icing model
#
# The icing model's numbers are single values read off a thesis and a few data sets.
# `casice.analysis.uq` draws aircraft whose icing parameters vary over ranges of ignorance around
# those
# values (`casice/data/uq/default.toml`), trims, linearizes and grades each one along the ice
# time, and asks how the answers move: when is level flight lost, how do the modes grade,
# which parameter matters. Here a small study runs serially in this process (`workers=0`, no
# cluster); `casice uq --n 2000` is the full one (docs/uq.md).

# %%
# %matplotlib inline
from casice.analysis.uq import run_uq
from casice.plots.uq import fig_levels, fig_loss_time, fig_sobol

res = run_uq(None, n=32, seed=1, workers=0, progress=False)
print(res.headline())

# %% [markdown]
# ## When is level flight lost?

# %%
fig = fig_loss_time(res)

# %% [markdown]
# ## Probability of each MIL-F-8785C level along the ice time

# %%
fig = fig_levels(res)

# %% [markdown]
# ## Which parameter matters (Sobol indices; few samples: wide intervals)

# %%
fig = fig_sobol(res)

# %% [markdown]
# The generated sentences (each regenerated from the study's numbers):

# %%
for s in res.sentences():
    print("-", s)
