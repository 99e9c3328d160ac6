"""Every control law on the Panda-class arm with a deadzone on all seven joints.

    python examples/compare_panda.py            # table of ISE, max |e|, RMS torque per law
    python examples/compare_panda.py --plot     # and the tracking error of each law

The scenario is ``examples/scenarios/panda-deadzone.toml`` (the bundled 7-joint model
``panda``, gravity on, the thesis's time-varying deadzone scaled to each joint's effort
limit, saturation at the limits).  A law's defaults are written for the thesis arm; on a
7-joint arm under gravity each law gets the gains below (chosen by hand, documented
here, not tuned): the same α = 5 and feedback K = 20 on r for the adaptive and network
laws, and a 10 rad/s bandwidth for the model-based ones and the PID.
"""

from __future__ import annotations

import sys
from pathlib import Path

import neuroadapt as na

HERE = Path(__file__).resolve().parent
SCENARIO = HERE / "scenarios" / "panda-deadzone.toml"

#: Per law: (kind, variant, overrides).  PID gains per joint: K_p = ω² m_jj, K_d = 2 ω m_jj with
#: ω = 10 rad/s and m_jj a rough diagonal of the Panda's mass matrix at the home pose.
M_JJ = [0.6, 2.0, 0.6, 1.0, 0.05, 0.05, 0.01]
LAWS = {
    "pid": ("pid", None, {"controller.kp": [100 * m for m in M_JJ], "controller.ki": [10 * m for m in M_JJ],
                          "controller.kd": [20 * m for m in M_JJ]}),
    "pd_gravity": ("pd_gravity", None, {"controller.omega_n": 10.0}),
    "computed_torque": ("computed_torque", None, {"controller.omega_n": 10.0}),
    "adaptive": ("adaptive", None, {"controller.alpha": 5.0, "controller.K": 20.0, "controller.Gamma": 10.0,
                                    "controller.leakage": "sigma", "controller.sigma": 0.01}),
    "slnn": ("slnn", "corrected", {"controller.alpha": 5.0, "controller.K": 20.0, "controller.Gamma_w": 100.0}),
    "mlnn": ("mlnn", "corrected", {}),  # the scenario file's own gains
}


def main(plot: bool = False) -> None:
    base = na.Scenario.from_toml(SCENARIO)
    results = {}
    for label, (kind, variant, over) in LAWS.items():
        # one step: a PID's default gains are the thesis arm's two, so its seven come with the switch
        switch = {"controller.kind": kind, **({"controller.variant": variant} if variant else {})}
        s = base.with_overrides({**switch, **over})
        results[label] = res = na.simulate(s)
        m = res.metrics
        print(f"{label:16s} ISE {m['ise']:.3e} rad² s   max|e| {m['max_e']:.3e} rad   RMS τ {m['rms_tau']:.3g} N m")
    if plot:
        import matplotlib.pyplot as plt

        from neuroadapt.faces.plots import style

        fig, ax = plt.subplots(figsize=(8, 4))
        for label, res in results.items():
            ax.semilogy(res.t, res.e_norm, label=label, **style(res.scenario.controller.kind,
                                                                        getattr(res.scenario.controller, "variant", None)))
        ax.set_xlabel("t [s]")
        ax.set_ylabel("‖e‖ [rad]")
        ax.legend()
        fig.savefig("compare_panda.png", dpi=120, bbox_inches="tight")
        print("wrote compare_panda.png")


if __name__ == "__main__":
    main(plot="--plot" in sys.argv)
