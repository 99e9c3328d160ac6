"""The four thesis two-link controllers on hardware-like conditions, beside the ideal case.

Controllers: PID, classical adaptive, SLNN and MLNN (thesis variants, thesis gains).
Conditions (each on top of the thesis-2link preset: deadzone and inverse deadzone,
path (5.50), 10 s at dt = 1e-4):

* ideal      — continuous control, exact measurements, unlimited torque (the thesis);
* saturation — |u| ≤ 15 N m on both drives (just above the PID's peak, 14.4 N m: the
  thesis tuned its PID "within the saturation limit");
* 1 kHz      — digital control at T_s = 1 ms, zero-order hold;
* encoder    — 1 kHz, 4096-count encoders, velocity by backward difference of the
  readings, low-pass filtered at 100 Hz;
* all        — saturation + 1 kHz + encoder together.

Usage::

    python examples/hardware_study.py [OUT_DIR]

writes ``OUT_DIR/hardware_table.md`` (two tables, markdown: tracking error, then the
commanded torque τ beside the applied torque τ_in and the fraction of time each drive
saturates), ``OUT_DIR/hardware.png``
(‖e(t)‖ per condition), ``OUT_DIR/hardware_torque.png`` (joint 1's commanded and applied
torque under "all") and ``OUT_DIR/hardware_velocity.md`` (the encoder's velocity
estimate: tachometer, raw backward difference, filtered at 100 Hz and 30 Hz), default
``OUT_DIR = docs/figures``; prints both tables.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import neuroadapt as na
from neuroadapt.errors import SimulationDiverged
from neuroadapt.faces.plots import style
from neuroadapt.studies.reproduce import fmt_number

CONTROLLERS = [("pid", None, "PID"), ("adaptive", None, "Adaptive"), ("slnn", "thesis", "SLNN"),
               ("mlnn", "thesis", "MLNN")]
SATURATION = {"actuator.chain": ["saturation"], "actuator.saturation.u_max": 15.0}
SAMPLED = {"controller.period": 1e-3}
ENCODER = {**SAMPLED, "sensors.counts_per_rev": 4096, "sensors.velocity": "difference",
           "sensors.velocity_cutoff": 100.0}
CONDITIONS = [("ideal", {}), ("saturation", SATURATION), ("1 kHz", SAMPLED), ("encoder", ENCODER),
              ("all", {**SATURATION, **ENCODER})]
# the encoder's velocity estimate, at 1 kHz with 4096 counts and no torque limit
ENC = {**SAMPLED, "sensors.counts_per_rev": 4096}
VELOCITY = [("tachometer", ENC), ("difference", {**ENC, "sensors.velocity": "difference"}),
            ("difference, 100 Hz", ENCODER),
            ("difference, 30 Hz", {**ENCODER, "sensors.velocity_cutoff": 30.0})]
ERROR = [("raw_ise", "raw ISE, Σe² (rad²)"), ("ise", "ISE (rad² s)"), ("max_e", "max |e| (rad)")]
TORQUE = [("rms_tau", "RMS τ, commanded (N m)"), ("max_tau", "max |τ|, commanded (N m)"),
          ("rms_tau_in", "RMS τ_in, applied (N m)"), ("sat_fraction_joint", "saturated, joint 1 / 2 (% of time)"),
          ("tv_u", "TV(u) (N m)")]


def _cell(m: dict, key: str) -> str:
    if key == "sat_fraction_joint":
        return " / ".join(f"{100 * f:.3g}" for f in m[key]) if key in m else "— (no limit)"
    return fmt_number(m[key], 4 if key in ("raw_ise", "ise", "tv_u") else 3)


def study():
    """Simulate every controller under every condition; returns {(label, cond): result}."""
    out = {}
    for kind, variant, label in CONTROLLERS:
        for cond, over in CONDITIONS:
            s = na.preset("thesis-2link", controller=kind, variant=variant, overrides=over)
            try:
                out[label, cond] = na.simulate(s)
            except SimulationDiverged as err:
                out[label, cond] = err
    return out


def velocity_study() -> str:
    """Raw ISE / RMS τ / TV(u) of each controller for each velocity estimate (markdown)."""
    rows = ["| controller | " + " | ".join(v for v, _ in VELOCITY) + " |", "|" + "---|" * (1 + len(VELOCITY))]
    for kind, variant, label in CONTROLLERS:
        cells = []
        for _, over in VELOCITY:
            try:
                m = na.simulate(na.preset("thesis-2link", controller=kind, variant=variant, overrides=over)).metrics
                cells.append(f"{m['raw_ise']:.4g} / {m['rms_tau']:.3g} / {m['tv_u']:.3g}")
            except SimulationDiverged as err:
                cells.append(f"diverged at t = {err.t:.3g} s")
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def table(results, columns) -> str:
    head = "| controller | condition | " + " | ".join(h.replace("|", "\\|") for _, h in columns) + " |"
    rows = [head, "|---|---|" + "---:|" * len(columns)]
    for _, _, label in CONTROLLERS:
        for cond, _ in CONDITIONS:
            r = results[label, cond]
            if isinstance(r, SimulationDiverged):
                cells = [f"diverged at t = {r.t:.3g} s"] + [""] * (len(columns) - 1)
            else:
                cells = [_cell(r.metrics, k) for k, _ in columns]
            rows.append(f"| {label} | {cond} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def tables(results) -> str:
    """The tracking-error table, then the torque table (commanded beside applied)."""
    return ("**Tracking error**\n\n" + table(results, ERROR) + "\n\n**Torque: commanded τ, applied τ_in, "
            "saturation**\n\n" + table(results, TORQUE))


def figure(results, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(CONDITIONS), 1, figsize=(8, 2.0 * len(CONDITIONS)), sharex=True, sharey=True)
    for ax, (cond, _) in zip(axes, CONDITIONS):
        for kind, variant, label in CONTROLLERS:
            r = results[label, cond]
            if not isinstance(r, SimulationDiverged):
                step = max(1, r.t.size // 4000)
                ax.semilogy(r.t[::step], np.maximum(r.e_norm[::step], 1e-5), label=label, lw=0.9,
                            **style(kind, variant))
        ax.set_ylim(1e-4, 1.0)
        ax.set_title(cond, fontsize=9, loc="left")
        ax.set_ylabel("‖e‖ [rad]")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].legend(ncol=4, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def torque_figure(results, path: Path, cond: str = "all", horizon: float = 2.0) -> None:
    """Joint 1's commanded torque τ beside the applied τ_in, per controller, under ``cond``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neuroadapt.faces.plots import png_metadata

    u_max = SATURATION["actuator.saturation.u_max"]
    fig, axes = plt.subplots(len(CONTROLLERS), 1, figsize=(8, 1.9 * len(CONTROLLERS)), sharex=True)
    for ax, (kind, variant, label) in zip(axes, CONTROLLERS):
        r = results[label, cond]
        if isinstance(r, SimulationDiverged):
            continue
        k = r.t <= horizon
        st = style(kind, variant)
        ax.plot(r.t[k], r.tau[k, 0], lw=0.6, color=st["color"], alpha=0.5, label="τ₁, commanded")
        ax.plot(r.t[k], r.tau_in[k, 0], lw=1.0, color="k", label="τ_in,1, applied")
        for y in (u_max, -u_max):
            ax.axhline(y, color="0.4", ls=":", lw=0.8)
        ax.set_ylim(-3 * u_max, 3 * u_max)
        frac = r.metrics["sat_fraction_joint"][0]
        ax.set_title(f"{label}: command beyond ±{u_max:g} N m {100 * frac:.1f} % of the time (joint 1, 10 s)",
                     fontsize=9, loc="left")
        ax.set_ylabel("torque [N m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=2, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata=png_metadata(fig))
    plt.close(fig)


def main(argv: list[str]) -> None:
    out = Path(argv[1]) if len(argv) > 1 else Path("docs/figures")
    out.mkdir(parents=True, exist_ok=True)
    results = study()
    text = tables(results)
    (out / "hardware_table.md").write_text(text + "\n")
    figure(results, out / "hardware.png")
    torque_figure(results, out / "hardware_torque.png")
    vel = velocity_study()
    (out / "hardware_velocity.md").write_text(vel + "\n")
    print(text)
    print()
    print(vel)


if __name__ == "__main__":
    main(sys.argv)
