"""neuroadapt in a notebook: simulate, look at the signals as a DataFrame, plot.

Run it as a script (``python examples/notebook_example.py``, figures are written next
to the working directory) or paste the cells (``# %%``) into Jupyter, where the figure
returned by ``res.plot()`` displays itself.

1. Simulate the thesis two-link arm (path (5.50), time-varying deadzone and inverse
   deadzone, 10 s at dt = 1e-4) under the multilayer NN and the classical adaptive
   controller.  ``simulation.stride = 10`` records every 10th step (1 ms); the metrics
   are accumulated on every step all the same.
2. ``Result.to_dataframe()``: every recorded signal as a pandas DataFrame, one column
   per signal and joint (``q_1``, ``e_2``, ``tau_1``, …) plus controller states, the
   unit of each column in ``df.attrs["units"]``.
3. ``Result.plot()``: the standard figure set of a run (tracking, e and ‖e‖, r and ‖r‖,
   τ / u / τ_in, deadzone widths, f̂ against f, weight norms) on one matplotlib figure.
4. ``neuroadapt.faces.plots.plot_overlay``: several runs on common axes (‖e‖, ‖r‖, ‖τ‖, …).
"""

# %%
import neuroadapt as na
from neuroadapt.faces import plots

over = {"simulation.stride": 10}
mlnn = na.simulate(na.preset("thesis-2link", controller="mlnn", variant="thesis", overrides=over))
adaptive = na.simulate(na.preset("thesis-2link", controller="adaptive", overrides=over))
print(f"ISE = ∫‖e‖² dt: MLNN {mlnn.metrics['ise']:.4g}, adaptive {adaptive.metrics['ise']:.4g} [rad² s]")
print(f"RMS torque:     MLNN {mlnn.metrics['rms_tau']:.4g}, adaptive {adaptive.metrics['rms_tau']:.4g} [N m]")

# %% The signals as a table, with units
df = mlnn.to_dataframe()
units = df.attrs["units"]
print(df[["t", "q_1", "q_des_1", "e_1", "tau_1"]].describe())
print({c: units[c] for c in ("t", "q_1", "e_1", "r_1", "tau_1")})
# e.g. the largest tracking error of joint 1 after the first second
late = df[df["t"] > 1.0]
print(f"max |e_1| for t > 1 s: {late['e_1'].abs().max():.4g} {units['e_1']}")

# %% The standard figure set of one run
fig = mlnn.plot()
fig.savefig("mlnn_result.png", dpi=80)

# %% Several runs overlaid
figs = plots.plot_overlay({"Multilayer NN": mlnn, "Classical adaptive": adaptive})
for name in ("error_norm", "filtered_error_norm", "torque"):
    plots.save_figure(figs[name], f"overlay_{name}")
print("wrote mlnn_result.png and overlay_*.png / .svg")
