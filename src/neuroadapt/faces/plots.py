"""Figures of runs: the standard set of one run, overlays of several, and the thesis's
figures 3.1–3.2 (deadzone curves), 4.1–4.3 and 5.2–5.5 (tracking), 5.6–5.7 (norms).

A face, not part of the core: nothing in the simulation imports this module, and callers
import it lazily.  Figures are :class:`matplotlib.figure.Figure` objects made without
pyplot (no global figure registry, no interactive backend), so they render headless
and can be shown in a notebook by returning them.  Long series are decimated to at most
:data:`MAX_POINTS` samples per line before plotting.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..simulation.results import Result

#: Samples per plotted line at most (longer series are decimated by a stride).
MAX_POINTS = 2500


def __getattr__(name: str):
    # ``LABELS`` (kind → display name in legends and titles) and ``COLOURS`` (kind → its one
    # colour, Okabe & Ito's colour-blind-safe palette, the same in every figure, report and
    # sweep): read from the laws' declarations (neuroadapt.definitions.laws) when asked for
    if name in ("LABELS", "COLOURS"):
        from ..definitions.controllers import KINDS

        return {k: (c.label if name == "LABELS" else c.colour) for k, c in KINDS.items()}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Line style per variant: solid for the thesis's code (and the laws with one variant),
#: dashed for the corrected SLNN / MLNN (docs/conventions.md §5).
LINESTYLES = {None: "-", "thesis": "-", "corrected": "--"}

#: Line styles for further controllers of the same kind and variant in one figure.
_EXTRA_LINESTYLES = (":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)))


def style(kind: str, variant: str | None = None) -> dict:
    """Colour and line style of a controller: ``{"color": …, "linestyle": …}``.

    Parameters
    ----------
    kind : str
        Controller kind (``"pid"``, ``"mlnn"``, …).
    variant : str, optional
        ``"thesis"`` or ``"corrected"`` (SLNN, MLNN).
    """
    from ..definitions.controllers import KINDS

    law = KINDS.get(kind)
    return {"color": law.colour if law is not None else "#000000", "linestyle": LINESTYLES.get(variant, "-")}


def styles(controllers: Mapping[str, tuple[str, str | None]]) -> dict[str, dict]:
    """Styles of the controllers of one figure or report, keyed by their labels.

    ``controllers`` maps each label to its (kind, variant).  Labels of the same kind and
    variant (e.g. one law at two gains) keep the colour and get further line styles, in
    the mapping's order, so that every line of a report stays distinguishable and each
    label has the same style in all its figures.
    """
    out, seen = {}, {}
    for label, (kind, variant) in controllers.items():
        st = style(kind, variant)
        n = seen.get((kind, variant), 0)
        if n:
            st["linestyle"] = _EXTRA_LINESTYLES[(n - 1) % len(_EXTRA_LINESTYLES)]
        seen[(kind, variant)] = n + 1
        out[label] = st
    return out


def _controller(result: "Result") -> tuple[str, str | None]:
    c = result.scenario.controller
    return c.kind, getattr(c, "variant", None)


def _figure(figsize: tuple[float, float]) -> "Figure":
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def decimate(n: int, max_points: int = MAX_POINTS) -> slice:
    """A slice that keeps at most ``max_points`` of ``n`` samples (first and a stride).

    Parameters
    ----------
    n : int
        Number of samples.
    max_points : int
        Largest number of samples kept.
    """
    step = max(1, -(-n // max_points))
    return slice(0, n, step)


def label(result: "Result") -> str:
    """Legend name of a run: controller name plus its variant where it has one."""
    c = result.scenario.controller
    name = c.label or c.kind
    variant = getattr(c, "variant", None)
    return f"{name} ({variant})" if variant else name


def _finish(ax: "Axes", ylabel: str, title: str | None = None, legend: bool = True) -> None:
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    handles = ax.get_legend_handles_labels()[0]
    if legend and handles:
        # many joints: a compact legend in columns
        ax.legend(fontsize=7 if len(handles) <= 8 else 6, loc="best", ncol=1 + (len(handles) - 1) // 8)


#: Axis label of the norms of θ̂, Ŵ, V̂.  The entries of θ̂ have different units (kg m²,
#: N m s, …) and those of Ŵ, V̂ the units of whatever they multiply, so their Frobenius
#: norms have no single unit; they are plotted as the plain numbers of the SI values.
NORM_LABEL = "Frobenius norm [mixed units: SI values of the entries]"

_MARKERS = ("o", "s", "^", "v", "D")


def _state_norms(result: "Result") -> dict[str, np.ndarray]:
    """Frobenius norms of the estimated parameters / weights over time, and ‖θ̂ − θ‖."""
    out = {}
    names = {"theta_hat": "‖θ̂‖", "Phi_hat": "‖Φ̂‖", "W_hat": "‖Ŵ‖_F", "V_hat": "‖V̂‖_F"}
    for key, name in names.items():
        if key in result.states:
            x = result.states[key]
            out[name] = np.sqrt((x.reshape(x.shape[0], -1) ** 2).sum(axis=1))
    if "theta_error" in result.states:
        out["‖θ̂ − θ‖"] = result.states["theta_error"]
    return out


def estimation_error(result: "Result") -> np.ndarray:
    r"""‖f̂(t) − f(t)‖ of a run, the estimation error of the unknown dynamics [N m].

    .. math:: \varepsilon_f(t) = \lVert \hat f(t) - f(t) \rVert_2
    """
    return np.linalg.norm(result.f_hat - result.f_true, axis=1)


def plot_result(result: "Result", fig: "Figure | None" = None) -> "Figure":
    """The standard figure set of one run on one figure.

    Panels: joint angles q and q_d per joint; e per joint and ‖e‖; r per joint and ‖r‖
    (r = ė + α e, (5.2)); controller torque τ, command u after the inverse deadzone and
    joint torque τ_in after the deadzone (3.1)–(3.2) (more than two joints: τ and τ_in);
    deadzone widths d⁺(t), d⁻(t) (one pair per joint where the joints' widths differ);
    the estimate f̂ against the true f (estimating controllers); norms of the estimated
    parameters / weights.  Any number of joints.

    Parameters
    ----------
    result : Result
        A simulated run.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    norms = _state_norms(result)
    panels = ["tracking", "error", "filtered", "torque", "deadzone"]
    if result.has_estimate:
        panels.append("estimate")
    if norms:
        panels.append("norms")
    rows = -(-len(panels) // 2)
    if fig is None:
        fig = _figure((12.0, 3.0 * rows))
    else:
        fig.clear()
    axes = fig.subplots(rows, 2, squeeze=False).reshape(-1)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    sl = decimate(result.t.size)
    t = result.t[sl]
    n = result.q.shape[1]
    ax = dict(zip(panels, axes))
    for j in range(n):
        line, = ax["tracking"].plot(t, result.q[sl, j], label=f"q{j + 1}")
        ax["tracking"].plot(t, result.q_des[sl, j], "--", color=line.get_color(), label=f"q_d{j + 1}")
        ax["error"].plot(t, result.e[sl, j], label=f"e{j + 1}")
        ax["filtered"].plot(t, result.r[sl, j], label=f"r{j + 1}")
        c = f"C{j % 10}"
        ax["torque"].plot(t, result.tau[sl, j], color=c, label=f"τ{j + 1}")
        if n <= 2:
            ax["torque"].plot(t, result.u[sl, j], ":", color=c, label=f"u{j + 1}")
        ax["torque"].plot(t, result.tau_in[sl, j], "--", color=c, lw=0.8, alpha=0.7, label=f"τ_in{j + 1}")
    ax["error"].plot(t, result.e_norm[sl], "k", lw=1.0, label="‖e‖")
    ax["filtered"].plot(t, result.r_norm[sl], "k", lw=1.0, label="‖r‖")
    _deadzone_panel(ax["deadzone"], result, t, sl)
    _finish(ax["tracking"], "joint angle [rad]", f"Tracking — {label(result)}")
    _finish(ax["error"], "tracking error e [rad]", "Tracking error e = q − q_d")
    _finish(ax["filtered"], "filtered error r [rad/s]", "Filtered error r = ė + α e")
    _finish(ax["torque"], "torque [N m]", "Controller τ, command u, joint torque τ_in" if n <= 2
            else "Controller τ, joint torque τ_in")
    _finish(ax["deadzone"], "deadzone width [N m]", "Deadzone widths (3.1)")
    if "estimate" in ax:
        for j in range(n):
            line, = ax["estimate"].plot(t, result.f_true[sl, j], label=f"f{j + 1} (true)")
            ax["estimate"].plot(t, result.f_hat[sl, j], "--", color=line.get_color(), label=f"f̂{j + 1}")
        _finish(ax["estimate"], "unknown dynamics f [N m]", "Estimate f̂ against the true f")
    if "norms" in ax:
        for name, v in norms.items():
            ax["norms"].plot(t, v[sl], label=name)
        _finish(ax["norms"], NORM_LABEL, "Parameter / weight norms (Frobenius)")
    return fig


def _deadzone_panel(ax: "Axes", result: "Result", t: np.ndarray, sl: slice) -> None:
    """d⁺(t), d⁻(t) — once if every joint has the same widths (the thesis), else per
    joint — and the inverse's bounds d̄⁺, d̄⁻ (per joint where they differ)."""
    from ..definitions.actuators import per_joint

    n = result.q.shape[1]
    same = all(np.array_equal(result.d_plus[:, j], result.d_plus[:, 0])
               and np.array_equal(result.d_minus[:, j], result.d_minus[:, 0]) for j in range(n))
    joints = [0] if same else range(n)
    for j in joints:
        tag = "" if same else str(j + 1)
        line, = ax.plot(t, result.d_plus[sl, j], label=f"d⁺{tag}(t)")
        ax.plot(t, result.d_minus[sl, j], "--" if not same else "-", color=None if same else line.get_color(),
                label=f"d⁻{tag}(t)")
    inv = result.scenario.actuator.inverse
    if inv.enabled:
        bp = per_joint(inv.dbar_plus, n, "dbar_plus")
        bm = per_joint(inv.dbar_minus, n, "dbar_minus")
        if np.all(bp == bp[0]) and np.all(bm == bm[0]):
            ax.axhline(bp[0], color="C0", ls=":", label="d̄⁺ (inverse)")
            ax.axhline(bm[0], color="C1", ls=":", label="d̄⁻ (inverse)")
        else:
            for j in range(n):
                ax.axhline(bp[j], color=f"C{j % 10}", ls=":", lw=0.8)
                ax.axhline(bm[j], color=f"C{j % 10}", ls=":", lw=0.8)
            ax.plot([], [], "k:", lw=0.8, label="d̄⁺, d̄⁻ (inverse)")


def _overlay(results: Mapping[str, "Result"], signal, ylabel: str, title: str,
             log: bool = False) -> "Figure":
    fig = _figure((8.0, 4.2))
    ax = fig.subplots()
    st = styles({name: _controller(res) for name, res in results.items()})
    for name, res in results.items():
        y = signal(res)
        if y is None:
            continue
        sl = decimate(res.t.size)
        ax.plot(res.t[sl], y[sl], lw=1.2, label=name, **st[name])
    if log:
        ax.set_yscale("log", nonpositive="mask")
    _finish(ax, ylabel, title)
    return fig


def plot_overlay(results: Mapping[str, "Result"]) -> dict[str, "Figure"]:
    """Overlay figures of several runs of the same plant (legend: the mapping's keys).

    Parameters
    ----------
    results : mapping of str to Result
        Runs to compare, keyed by their legend names.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``"tracking"`` (q per joint, q_d dashed), ``"error_norm"`` ‖e‖ (figure 5.6),
        ``"error_norm_log"``, ``"filtered_error_norm"`` ‖r‖ (figure 5.7),
        ``"torque"`` ‖τ‖, ``"estimation_error"`` ‖f̂ − f‖ (estimating controllers only)
        and ``"weight_norm"`` (norms of θ̂, Ŵ, V̂) where any run has them.
    """
    if not results:
        raise ValueError("plot_overlay needs at least one result")
    first = next(iter(results.values()))
    n = first.q.shape[1]
    figs: dict[str, "Figure"] = {}
    st = styles({name: _controller(res) for name, res in results.items()})
    cols = 1 if n <= 2 else 2  # more joints: two columns of joint panels
    rows = -(-n // cols)
    fig = _figure((8.0 * cols, 3.0 * rows))
    grid = fig.subplots(rows, cols, squeeze=False).reshape(-1)
    for extra in grid[n:]:
        extra.set_visible(False)
    axes = grid[:n]
    sl0 = decimate(first.t.size)
    for j, ax in enumerate(axes):
        ax.plot(first.t[sl0], first.q_des[sl0, j], color="k", ls=(0, (1, 1)), lw=1.4, label="desired q_d")
        for name, res in results.items():
            sl = decimate(res.t.size)
            ax.plot(res.t[sl], res.q[sl, j], lw=1.0, label=name, **st[name])
        _finish(ax, f"joint angle q{j + 1} [rad]", f"Joint {j + 1} tracking")
    figs["tracking"] = fig
    figs["error_norm"] = _overlay(results, lambda r: r.e_norm, "tracking error ‖e‖ [rad]",
                                  "Tracking error norm ‖e(t)‖")
    figs["error_norm_log"] = _overlay(results, lambda r: r.e_norm, "tracking error ‖e‖ [rad], log scale",
                                      "Tracking error norm ‖e(t)‖, log scale", log=True)
    figs["filtered_error_norm"] = _overlay(results, lambda r: r.r_norm, "filtered error ‖r‖ [rad/s]",
                                           "Filtered tracking error norm ‖r(t)‖")
    figs["torque"] = _overlay(results, lambda r: np.linalg.norm(r.tau, axis=1), "controller torque ‖τ‖ [N m]",
                              "Control torque norm ‖τ(t)‖ (the command, before the actuator)")
    if any(r.has_estimate for r in results.values()):
        figs["estimation_error"] = _overlay(
            results, lambda r: estimation_error(r) if r.has_estimate else None, "estimation error ‖f̂ − f‖ [N m]",
            "Estimation error of the unknown dynamics ‖f̂(t) − f(t)‖")
    if any(_state_norms(r) for r in results.values()):
        fig = _figure((8.0, 4.2))
        ax = fig.subplots()
        for name, res in results.items():
            sl = decimate(res.t.size)
            for i, (key, v) in enumerate(_state_norms(res).items()):
                # the controller's colour; its estimates told apart by the marker
                ax.plot(res.t[sl], v[sl], lw=1.0, label=f"{name}: {key}", marker=_MARKERS[i % len(_MARKERS)],
                        markevery=0.1, ms=4, **st[name])
        _finish(ax, NORM_LABEL, "Parameter and weight norms (Frobenius)")
        figs["weight_norm"] = fig
    return figs


def plot_tracking(result: "Result", title: str) -> "Figure":
    """Tracking figure of one run (thesis figures 4.1–4.3, 5.2–5.5): q and q_d per
    joint above, the tracking error e per joint below.

    Parameters
    ----------
    result : Result
        A simulated run.
    title : str
        Figure title, e.g. ``"Figure 5.5: Multilayer neuroadaptive tracking control"``.
    """
    n = result.q.shape[1]
    fig = _figure((8.0, 2.6 * (n + 1)))
    axes = fig.subplots(n + 1, 1, sharex=True)
    sl = decimate(result.t.size)
    t = result.t[sl]
    st = style(*_controller(result))
    joint_colours = [st["color"], "0.3"]
    for j in range(n):
        axes[j].plot(t, result.q_des[sl, j], color="k", ls=(0, (1, 1)), lw=1.4, label=f"desired q_d{j + 1}")
        axes[j].plot(t, result.q[sl, j], lw=1.0, label=f"actual q{j + 1}", **st)
        _finish(axes[j], f"joint angle q{j + 1} [rad]")
        axes[-1].plot(t, result.e[sl, j], lw=1.0, color=joint_colours[j % 2], ls=st["linestyle"], label=f"e{j + 1}")
    _finish(axes[-1], "tracking error e [rad]")
    fig.suptitle(title, fontsize=11)
    return fig


def plot_deadzone(d_plus: Sequence[float], d_minus: Sequence[float], u_max: float = 1.5) -> "Figure":
    r"""Figure 3.1: the input deadzone (3.1), τ_in against u, for several widths.

    .. math::
        \tau_{in} = \begin{cases} u - d^+ & u > d^+ \\ 0 & d^- \le u \le d^+ \\
        u - d^- & u < d^- \end{cases}

    Parameters
    ----------
    d_plus, d_minus : sequence of float
        Pairs of widths to draw (e.g. the extremes of the time-varying profile) [N m].
    u_max : float
        Half-width of the u axis [N m].
    """
    from ..definitions.actuators import deadzone

    fig = _figure((6.0, 4.5))
    ax = fig.subplots()
    u = np.linspace(-u_max, u_max, 1201)
    ax.plot(u, u, color="0.7", lw=0.8, label="τ_in = u (no deadzone)")
    for dp, dm in zip(d_plus, d_minus):
        ax.plot(u, deadzone(u, dp, dm), lw=1.4, label=f"d⁺ = {dp:.2f}, d⁻ = {dm:.2f} N m")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("actuator command u [N m]")
    ax.set_ylabel("joint torque τ_in [N m]")
    ax.set_title("Figure 3.1: Deadzone at the input (3.1)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def plot_inverse_deadzone(dbar_plus: float, dbar_minus: float, d_plus: Sequence[float],
                          d_minus: Sequence[float], tau_max: float = 1.5) -> "Figure":
    r"""Figure 3.2: the inverse deadzone (3.2), u against τ, and the compensated chain
    τ_in = D(D̄⁻¹(τ)) for the given true widths (the residual D_z of (3.3)).

    .. math::
        u = \begin{cases} \tau + \bar d^+ & \tau > 0 \\ 0 & \tau = 0 \\
        \tau + \bar d^- & \tau < 0 \end{cases}

    Parameters
    ----------
    dbar_plus, dbar_minus : float
        Upper bounds d̄⁺, d̄⁻ the inverse is built on [N m].
    d_plus, d_minus : sequence of float
        True widths for which the compensated chain is drawn [N m].
    tau_max : float
        Half-width of the τ axis [N m].
    """
    from ..definitions.actuators import deadzone, inverse_deadzone

    fig = _figure((10.0, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    tau = np.linspace(-tau_max, tau_max, 1200)  # an even count: τ = 0 itself is not sampled
    ax1.plot(tau, inverse_deadzone(tau, dbar_plus, dbar_minus), lw=1.4,
             label=f"d̄⁺ = {dbar_plus:.2f}, d̄⁻ = {dbar_minus:.2f} N m")
    ax1.plot(tau, tau, color="0.7", lw=0.8, label="u = τ")
    ax1.set_xlabel("controller torque τ [N m]")
    ax1.set_ylabel("actuator command u [N m]")
    ax1.set_title("Figure 3.2: Inverse deadzone (3.2)", fontsize=10)
    ax2.plot(tau, tau, color="0.7", lw=0.8, label="ideal τ_in = τ")
    for dp, dm in zip(d_plus, d_minus):
        ax2.plot(tau, deadzone(inverse_deadzone(tau, dbar_plus, dbar_minus), dp, dm), lw=1.2,
                 label=f"d⁺ = {dp:.2f}, d⁻ = {dm:.2f} N m")
    ax2.set_xlabel("controller torque τ [N m]")
    ax2.set_ylabel("joint torque τ_in [N m]")
    ax2.set_title("Compensated chain: residual D_z = d − d̄ (3.3)", fontsize=10)
    for ax in (ax1, ax2):
        ax.axhline(0, color="k", lw=0.5)
        ax.axvline(0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return fig


#: The PNG text key under which every figure the project writes keeps its axes' labels and
#: its legend's styles (:func:`describe`), so that tests and tools can read them back.
METADATA_KEY = "neuroadapt:axes"


#: The gid of an axis whose ticks name things (controllers, gains) rather than values.
CATEGORICAL = "categorical"


def describe(fig: "Figure") -> list[dict]:
    """The visible axes of a figure: labels, title, whether an axis is categorical, and
    the colour and line style of every legend entry.

    Returns
    -------
    list of dict
        One dict per visible axes: ``xlabel``, ``ylabel``, ``title``, ``xcategorical``,
        ``ycategorical`` and ``legend`` (label → ``{"color": "#rrggbb", "linestyle": …}``).
    """
    from matplotlib.category import StrCategoryFormatter
    from matplotlib.colors import to_hex
    from matplotlib.container import Container
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FixedFormatter

    def categorical(axis) -> bool:
        return (isinstance(axis.get_major_formatter(), (FixedFormatter, StrCategoryFormatter))
                or axis.get_gid() == CATEGORICAL)

    def entry(h) -> dict:
        if isinstance(h, Container):  # an errorbar: its data line
            h = h[0]
        if isinstance(h, Line2D):
            return {"color": to_hex(h.get_color()), "linestyle": str(h.get_linestyle())}
        fc = np.atleast_2d(h.get_facecolor())  # a scatter or a patch
        return {"color": to_hex(fc[0]) if fc.size else "none", "linestyle": "none"}

    out = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        handles, labels = ax.get_legend_handles_labels()
        out.append({"xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(), "title": ax.get_title(),
                    "xcategorical": categorical(ax.xaxis), "ycategorical": categorical(ax.yaxis),
                    "legend": {lb: entry(h) for h, lb in zip(handles, labels)}})
    return out


def png_metadata(fig: "Figure") -> dict:
    """``savefig(..., metadata=…)`` of a PNG: no software stamp, the :func:`describe` JSON."""
    import json

    return {"Software": None, METADATA_KEY: json.dumps(describe(fig), sort_keys=True, ensure_ascii=True)}


def read_metadata(png: str | Path) -> list[dict]:
    """:func:`describe` of a figure, read back from a PNG the project wrote."""
    import json

    from PIL import Image

    with Image.open(png) as im:
        return json.loads(im.text[METADATA_KEY])


def save_figure(fig: "Figure", base: str | Path, dpi: int = 100) -> list[Path]:
    """Write ``base.png`` and ``base.svg`` (deterministic: no dates, fixed SVG ids).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Figure to write.
    base : str or Path
        Path without suffix; parent folders are created.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    list of Path
        The PNG and SVG paths.
    """
    import matplotlib

    base = Path(base)
    base.parent.mkdir(parents=True, exist_ok=True)
    png, svg = base.with_name(base.name + ".png"), base.with_name(base.name + ".svg")
    with matplotlib.rc_context({"svg.hashsalt": "neuroadapt", "svg.fonttype": "path"}):
        fig.savefig(png, dpi=dpi, metadata=png_metadata(fig))
        fig.savefig(svg, metadata={"Date": None, "Creator": None})
    return [png, svg]


__all__ = ["COLOURS", "LABELS",  # noqa: F822 (module __getattr__)
           "LINESTYLES", "MAX_POINTS", "METADATA_KEY", "NORM_LABEL", "decimate", "describe",
           "png_metadata", "read_metadata", "style", "styles", "estimation_error", "label", "plot_deadzone",
           "plot_inverse_deadzone", "plot_overlay", "plot_result", "plot_tracking", "save_figure"]
