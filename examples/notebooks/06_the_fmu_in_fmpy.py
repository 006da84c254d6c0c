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
# # 6. The iced aircraft as an FMU, in FMPy
#
# `casice fmu` (or `casice.codegen.export_fmu`) packs the generated C as an FMI 2.0
# co-simulation FMU: what Simulink, OpenModelica, Dymola and co-simulation masters import.
# Here FMPy, a Python FMI importer, validates and flies it. The FMU needs neither casice nor
# CasADi: only its own binary (docs/fmu.md).

# %%
# %matplotlib inline
import tempfile

import matplotlib.pyplot as plt
import numpy as np
from fmpy import dump, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

import casice
from casice.codegen.fmu import export_fmu

model = casice.build_model("citation2", icing="all", control_icing=True)
out = tempfile.mkdtemp(prefix="casice-fmu-")
# margins=False: without the envelope margins the C compiles in seconds
fmu = export_fmu(model, out, altitude_m=4450.0, speed_m_s=125.0, t_ice_min=0.0,
                 margins=False)
print(fmu.path)
print("FMPy validate_fmu problems:", validate_fmu(str(fmu.path)))

# %%
dump(str(fmu.path))

# %% [markdown]
# ## An elevator doublet, clean and after 3 minutes of ice
# The inputs are a table; the parameters `t_ice_start_min` and `freeze_ice` choose the ice
# time (the FMU trims level flight in C at initialization).

# %%
md = read_model_description(str(fmu.path))
u0 = {v.name: float(v.start) for v in md.modelVariables if v.causality == "input"}
a = np.radians(2.0)
times = [0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 10.0]
de = [0.0, 0.0, -a, -a, a, a, 0.0, 0.0]
results = {}
for t_ice in (0.0, 3.0):
    start = {"t_ice_start_min": t_ice, "freeze_ice": True}
    # the trim inputs of this ice time: a zero-length run reads them
    trim = simulate_fmu(str(fmu.path), stop_time=0.02, start_values=start,
                        output=list(u0))
    base = {n: float(trim[n][0]) for n in u0}
    sig = np.zeros(len(times), dtype=[("time", float)] + [(n, float) for n in u0])
    sig["time"] = times
    for n in u0:
        sig[n] = base[n] + (np.array(de) if n in ("de_L", "de_R") else 0.0)
    results[t_ice] = simulate_fmu(str(fmu.path), stop_time=10.0, input=sig,
                                  start_values=start,
                                  output=["q", "alpha", "n_z", "V", "stall_margin"])

fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
for t_ice, r in results.items():
    lab = f"{t_ice:g} min of ice"
    ax[0].plot(r["time"], np.degrees(r["q"]), label=lab)
    ax[1].plot(r["time"], r["n_z"], label=lab)
    ax[2].plot(r["time"], np.degrees(r["stall_margin"]), label=lab)
ax[0].set(xlabel="time [s]", ylabel="pitch rate [deg/s]")
ax[1].set(xlabel="time [s]", ylabel="load factor [g]")
ax[2].set(xlabel="time [s]", ylabel="stall margin [deg]")
ax[0].legend()
fig.suptitle("The FMU in FMPy: elevator doublet")
fig.tight_layout()
