"""The explorer page: a Bokeh server document built on an :class:`~.session.Explorer`.

Every widget sets one schema field through :meth:`Explorer.set` (or the law selection,
the plant, the equal-effort switch); a refusal is shown in the message line under the
widget, and nothing runs.  An accepted change queues a run: one run at a time per page,
in a worker thread; changes made while it runs are coalesced into one next run (the
newest state), and the plots are redrawn from the newest run only.

What a redraw costs the browser and the server (docs/explore.md): the texts of a run
(status line, metrics, downloads, scenario) are one root of their own, placed by the page's
template, so that a new text is laid out alone and not with the plots (a Bokeh layout
recomputes its whole root when one of its children changes), and a redraw changes three
models at most (each law's lines, the texts, the desired path when it changed: each change
is one message, and each text one re-render in the browser); each line is sent reduced to the
minimum and maximum of each of :data:`BUCKETS` intervals (:func:`minmax_decimate`), in
float32; the five plots share one time axis, fixed to the run's span and labelled under the
bottom plot of each column only; the y ranges, computed by the browser, are not sent back.
"""

from __future__ import annotations

import html
import secrets
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numpy as np

from ...definitions import controllers as ctl
from ...simulation.metrics import UNITS
from .session import Explorer, execute, message, plants, weight_norm

#: The pages open now: download token → page (the download handler looks them up).
PAGES: dict[str, "Page"] = {}
_LOCK = threading.Lock()

#: The plots' size in pixels (width, height).
PLOT_SIZE = (520, 230)

#: Each line is sent as the minimum and maximum of each of this many intervals of its
#: samples (at least one interval per pixel column of a plot); the metrics use every step.
BUCKETS = PLOT_SIZE[0]

#: The page's layout: the texts of a run are a root of their own, so that a new text is
#: laid out without laying out the plots again.
TEMPLATE = """{% block contents %}
<div style="padding: 4px 8px">
<div>{{ embed(roots.head) }}</div>
<div style="display: flex; align-items: flex-start; gap: 12px">
<div>{{ embed(roots.controls) }}</div>
<div>
<div>{{ embed(roots.diverged) }}</div>
<div>{{ embed(roots.plots) }}</div>
<div>{{ embed(roots.results) }}</div>
</div>
</div>
</div>
{% endblock %}
"""

#: A run still going after this many milliseconds says so in the status line (a faster
#: one is drawn without: one message and one re-render fewer).
RUNNING_AFTER_MS = 250

#: The metrics table: the true integrals, each beside the thesis's sample sum.
METRIC_ROWS = (("ise", "ISE ∫‖e‖² dt"), ("raw_ise", "raw ISE Σ‖e_k‖² (thesis)"),
               ("iae", "IAE ∫Σ|e| dt"), ("raw_iae", "raw IAE Σ|e_k| (thesis)"),
               ("itae", "ITAE ∫tΣ|e| dt"), ("raw_itae", "raw ITAE Σt_k|e_k| (thesis)"),
               ("rms_e", "RMS e"), ("max_e", "max |e|"), ("rms_tau", "RMS τ (command)"),
               ("max_tau", "max |τ|"), ("rms_tau_in", "RMS τ_in (at the joints)"), ("rms_est_error", "RMS f̂ − f"))

#: The signals drawn from each law's run; each has its own time column ``t_NAME`` (the
#: times of its minima and maxima).
_SIGNALS = ("q", "e", "tau", "tau_in", "w")


def _empty() -> dict:
    return {c: [] for k in _SIGNALS for c in (f"t_{k}", k)}


def minmax_decimate(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    r"""The samples ``(t, y)`` reduced to what a plot ``buckets`` pixels wide can show.

    The samples are cut into :math:`B` consecutive blocks of :math:`k = \lceil n / B \rceil`
    samples (the last one shorter); of each block the sample of its minimum and the sample
    of its maximum are kept, in time order, and the first and the last sample of all:

    .. math:: \{0,\ n - 1\} \cup \bigcup_{b} \{\arg\min_{i \in I_b} y_i,\ \arg\max_{i \in I_b} y_i\},
              \qquad I_b = [bk,\ \min((b + 1)k, n)).

    So every block's extremes are drawn (a spike of one sample stays visible) with at most
    :math:`2B + 2` points; a series of at most that many samples is returned as it is.  A
    block with a NaN keeps the NaN (a gap in the line).

    Parameters
    ----------
    t, y : ndarray, shape (n,)
        The sample times and values.
    buckets : int
        The number of blocks :math:`B` (≥ 1).

    Returns
    -------
    t, y : ndarray
        The kept samples, in time order (a sample that is both extremes of its block, or
        also the first or last, appears twice).
    """
    n = t.size
    if n <= 2 * buckets + 2:
        return t, y
    k = -(-n // buckets)
    blocks = -(-n // k)
    padded = np.concatenate([y, np.repeat(y[-1:], blocks * k - n)])  # the last value: never a new extreme
    rows = padded.reshape(blocks, k)
    first = np.arange(blocks) * k
    pair = np.sort(np.stack([first + rows.argmin(axis=1), first + rows.argmax(axis=1)], axis=1), axis=1)
    idx = np.concatenate([[0], np.minimum(pair.ravel(), n - 1), [n - 1]])
    return t[idx], y[idx]


def _line(t: np.ndarray, y: np.ndarray, key: str) -> dict:
    """A signal's two columns as sent to the browser (float32: binary buffers half the size)."""
    td, yd = minmax_decimate(t, y)
    return {f"t_{key}": td.astype(np.float32), key: yd.astype(np.float32)}


#: What the plots show, as the page says it.
DRAWN = (f"Each line is drawn from the minimum and the maximum of each of {BUCKETS} intervals of its samples "
         "(spikes stay visible); the metrics and the Parquet download use every step.")


def accuracy_text(dt: float) -> str:
    """The page's statement of its accuracy (measured at 2 ms, docs/explore.md)."""
    if dt != 2e-3:
        return f"RK4, fixed step dt = {dt * 1e3:g} ms (the scenario's own step)."
    return ("RK4, fixed step dt = 2 ms: on the thesis arm q stays within 2·10⁻⁵ rad and ISE within "
            "10⁻⁵ (relative) of the thesis step 0.1 ms for every shipped law; RMS τ within 2 % "
            "(docs/explore.md). The raw (thesis) sums add up the page's samples, so they are "
            "1/20 of the thesis's at 0.1 ms.")


class Page:
    """One open page: its explorer state, widgets, and its one-at-a-time runner."""

    def __init__(self, doc, scenario):
        from bokeh.models import ColumnDataSource, Div

        self.doc = doc
        self.explorer = Explorer(scenario)
        self.token = secrets.token_urlsafe(16)
        self.runs: dict = {}
        self.busy = False
        self.pending = False
        self.seq = 0  # runs drawn
        self.started = 0.0
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="neuroadapt-explore")
        self.joint = 0
        self.sources = {k: ColumnDataSource(_empty(), name=f"source-{k}") for k in ctl.KINDS}
        self.desired = ColumnDataSource({"t_q_des": [], "q_des": []}, name="source-desired")
        # the status line, then the metrics table, the downloads and the scenario: one text
        self.results = Div(text="", name="results")
        self.status, self.body = "", ""
        self.diverged = Div(text="", name="diverged", styles={"color": "#b00020"})
        with _LOCK:
            PAGES[self.token] = self
        for root in self._layout():
            doc.add_root(root)
        doc.template = TEMPLATE
        doc.title = "neuroadapt explore"
        doc.on_session_destroyed(self._closed)
        self.request()

    # ---- widgets ----------------------------------------------------------------------
    def _layout(self) -> list:
        """The page's roots, placed by :data:`TEMPLATE`."""
        from bokeh.layouts import column
        from bokeh.models import Div

        self.controls = column(*self._controls(), width=340, name="controls")
        plots = column(*self._figures(), name="plots")
        dt = self.explorer.scenario(self.explorer.selected[0]).simulation.dt
        head = Div(text=f"<h2 style='margin:0'>neuroadapt explore</h2><small>{html.escape(accuracy_text(dt))} "
                        f"{html.escape(DRAWN)}</small>", width=1100, name="head")
        return [head, self.controls, self.diverged, plots, self.results]

    def _note(self, name: str):
        from bokeh.models import Div

        return Div(text="", name=f"error-{name}", styles={"color": "#b00020", "font-size": "smaller"}, width=320)

    def _controls(self) -> list:
        from bokeh.models import CheckboxGroup, Div, Select, Slider, TextInput

        ex = self.explorer
        out = []
        note = self._note("plant")
        sel = Select(title="plant", value=self._plant_choice(), options=list(plants().items()), name="plant")
        sel.on_change("value", lambda attr, old, new: self._guarded(note, self._plant, new, note))
        out += [sel, note]
        kinds = ex.kinds
        note = self._note("controllers")
        box = CheckboxGroup(labels=[ctl.KINDS[k].label for k in kinds],
                            active=[kinds.index(k) for k in ex.selected], name="controllers")
        box.on_change("active", lambda attr, old, new: self._guarded(
            note, self._select, [kinds[i] for i in sorted(new)], note))
        out += [Div(text="<b>controllers</b>"), box, note]
        note = self._note("equal-effort")
        eq = CheckboxGroup(labels=["equal effort (scale the gains to one RMS τ)"],
                           active=[0] if ex.equal_effort else [], name="equal-effort")
        target = TextInput(title="target RMS τ [N m] (empty: the first law's)", name="effort-target",
                           value="" if ex.effort_target is None else f"{ex.effort_target:.4g}")

        def effort(attr, old, new):
            text = target.value.strip()
            try:
                value = float(text) if text else None
                if value is not None and not (np.isfinite(value) and value > 0):
                    raise ValueError
            except ValueError:
                note.text = f"target RMS τ = {html.escape(text)!r} must be a number > 0 [N m]"
                return
            note.text = ""
            ex.equal_effort, ex.effort_target = bool(eq.active), value
            self.request()

        eq.on_change("active", effort)
        target.on_change("value", effort)
        out += [eq, target, note]
        # the deadzone's kind, the inverse and the chain's elements
        s = ex.scenario(ex.selected[0])
        note = self._note("deadzone-kind")
        dzk = Select(title="deadzone", value=s.actuator.deadzone.kind, name="deadzone-kind",
                     options=["none", "constant", "sinusoidal", "random"])
        dzk.on_change("value", lambda attr, old, new: self._guarded(
            note, self._set, "actuator.deadzone.kind", new, None, note))
        note2 = self._note("inverse")
        inv = CheckboxGroup(labels=["inverse deadzone on"], active=[0] if s.actuator.inverse.enabled else [],
                            name="inverse")
        inv.on_change("active", lambda attr, old, new: self._guarded(
            note2, self._set, "actuator.inverse.enabled", bool(new), None, note2))
        elements = ["saturation", "backlash", "delay"]
        note3 = self._note("chain")
        ch = CheckboxGroup(labels=elements, active=[i for i, e in enumerate(elements) if e in s.actuator.chain],
                           name="chain", inline=True)
        ch.on_change("active", lambda attr, old, new: self._guarded(
            note3, self._set, "actuator.chain",
            [e for e in s.actuator.chain if e not in elements] + [elements[i] for i in sorted(new)], None, note3))
        out += [dzk, note, inv, note2, Div(text="actuator chain (in this order)"), ch, note3]
        for group, items in ex.controls().items():
            out.append(Div(text=f"<b>{html.escape(group)}</b>"))
            for c in items:
                name = f"{c.law}-{c.path}" if c.law else c.path
                note = self._note(name)
                sl = Slider(title=c.label, start=c.start, end=c.end, value=c.value, step=c.step, name=f"slider-{name}",
                            width=320)
                sl.on_change("value_throttled", lambda attr, old, new, c=c, note=note: self._guarded(
                    note, self._set, c.path, c.field_value(new), c.law, note))
                out += [sl, note]
        note = self._note("field")
        field = TextInput(title="set a field: KEY.PATH = VALUE (a TOML value; controller fields: every "
                                "selected law)", placeholder="simulation.horizon = 5", name="set-field", width=320)
        field.on_change("value", lambda attr, old, new: self._guarded(note, self._set_text, new, note))
        out += [field, note]
        return out

    def _plant_choice(self) -> str:
        s = self.explorer.scenario(self.explorer.selected[0])
        if s.plant.kind != "chain":
            return "thesis-2link" if s.plant.kind == "two_link" else "thesis-1link"
        for choice in plants():
            if choice in ("panda-track", "ur5e-track") and choice.split("-")[0] == s.plant.source:
                return choice
        return f"model:{s.plant.source}" if f"model:{s.plant.source}" in plants() else "thesis-2link"

    def _figures(self) -> list:
        from bokeh.layouts import gridplot
        from bokeh.models import Range1d, Select
        from bokeh.plotting import figure

        # one time axis for all plots, the run's span (set by each draw): nothing to compute
        self.x_range = Range1d(0.0, 1.0)

        def fig(name, unit):
            # the plot's name is its y axis label: BokehJS restyles each renderer of a plot at
            # every paint, and a title is one more
            f = figure(width=PLOT_SIZE[0], height=PLOT_SIZE[1], x_axis_label="t [s]",
                       y_axis_label=f"{name} [{unit}]" if unit else name, x_range=self.x_range,
                       tools="pan,wheel_zoom,box_zoom,reset,save")
            f.toolbar.logo = None
            # the browser computes the y range from the data: nothing to send back to the server
            f.y_range.syncable = False
            return f

        figs = {"q": fig("q, q_d (dashed)", "rad"), "e": fig("e = q − q_d", "rad"),
                "tau": fig("τ (controller), τ_in (at the joint, dashed)", "N m"),
                "w": fig("‖weights / estimate‖_F", "")}
        # the time axis is drawn under the bottom row only: each axis measures its tick
        # labels at every paint; the others keep its grid lines
        for key in ("q", "e"):
            f = figs[key]
            f.xgrid.ticker = f.xaxis[0].ticker
            f.below = []
        self.desired_line = figs["q"].line("t_q_des", "q_des", source=self.desired, color="black", line_dash="dashed",
                                           legend_label="q_d")
        # one legend (in the q plot) names the lines; a law's lines are made when it is first
        # shown and kept, and a plot holds the lines of the laws shown only (BokehJS restyles
        # every renderer of a plot at each paint, drawn or not)
        self.lines: dict[str, tuple[list, object]] = {}
        legend = figs["q"].legend[0]
        legend.label_text_font_size = "8pt"
        legend.click_policy = "hide"
        legend.location = "top_right"
        legend.visible = False
        self.figs = figs
        self.joint_select = Select(title="joint", value="1", options=[str(j + 1) for j in range(self.explorer.n)],
                                   name="joint", width=100)
        self.joint_select.on_change("value", lambda attr, old, new: self._joint(int(new) - 1))
        grid = gridplot([[figs["q"], figs["e"]], [figs["tau"], figs["w"]]],
                        toolbar_location="right")
        return [self.joint_select, grid]

    # ---- changes ----------------------------------------------------------------------
    def _guarded(self, note, what, *args) -> None:
        """``what(*args)``; an unexpected error is shown under the control, and the page goes on."""
        try:
            what(*args)
        except Exception as err:  # never an error page: the message, in the note
            note.text = html.escape(f"cannot apply this change: {type(err).__name__}: {message(err)}")

    def _set(self, path, value, law, note) -> None:
        problem = self.explorer.set(path, value, law)
        note.text = "" if problem is None else html.escape(problem)
        if problem is None:
            self.request()

    def _set_text(self, text: str, note) -> None:
        from ..cli._common import parse_sets

        if not text.strip():
            note.text = ""
            return
        key, sep, value = text.partition("=")
        try:
            (path, v), = parse_sets([f"{key.strip()}={value.strip()}"] if sep else [text]).items()
        except Exception as err:  # a ScenarioError naming the expected form
            note.text = html.escape(message(err))
            return
        self._set(path, v, None, note)
        if note.text == "":
            self._rebuild_controls()

    def _select(self, kinds, note) -> None:
        problem = self.explorer.select(kinds)
        note.text = "" if problem is None else html.escape(problem)
        if problem is None:
            self._rebuild_controls()
            self.request()

    def _plant(self, choice, note) -> None:
        problem = self.explorer.set_plant(choice)
        note.text = "" if problem is None else html.escape(problem)
        if problem is None:
            self.joint = 0
            self.joint_select.options = [str(j + 1) for j in range(self.explorer.n)]
            self.joint_select.value = "1"
            self._rebuild_controls()
            self.request()

    def _rebuild_controls(self) -> None:
        self.controls.children = self._controls()

    def _joint(self, j: int) -> None:
        self.joint = j
        self.doc.hold("combine")
        try:
            self._show(body=self._draw())
        finally:
            self.doc.unhold()

    # ---- runs -------------------------------------------------------------------------
    def request(self) -> None:
        """A run of the state now: started at once, or after the run in progress (coalesced)."""
        self.pending = True
        if not self.busy:
            self._start()

    def _show(self, status: str | None = None, body: str | None = None) -> None:
        """The status line and the texts under it (sent only if they changed)."""
        self.status = self.status if status is None else status
        self.body = self.body if body is None else body
        self._text(self.results, self.status + self.body)

    def _start(self) -> None:
        self.busy, self.pending = True, False
        self.started = time.perf_counter()
        started = self.started
        # the kernel holds the GIL: a status sent now would arrive with the run's plots
        self.doc.add_timeout_callback(lambda: self.busy and self.started == started and self._show("<i>running…</i>"),
                                      RUNNING_AFTER_MS)
        try:
            plan = self.explorer.plan()
        except Exception as err:  # the state is validated on every change; a safety net
            self.busy = False
            self._show(html.escape(f"cannot run: {message(err)}"))
            return
        fut = self.pool.submit(execute, plan)
        fut.add_done_callback(lambda f: self.doc.add_next_tick_callback(partial(self._done, f)))

    def _done(self, fut) -> None:
        self.busy = False
        try:
            runs, target = fut.result()
        except Exception as err:  # a bug in a run: shown, and the server goes on
            self._show(html.escape(f"the run failed: {type(err).__name__}: {err}"))
            runs = None
        if self.pending:  # a newer state is waiting: run it, draw only the newest
            self._start()
            return
        if runs is None:
            return
        if self.explorer.equal_effort:
            self.explorer.effort_target = target
        self.runs = runs
        self.seq += 1
        self.doc.hold("combine")  # each model's changes in one message
        try:
            body = self._draw()
            ms = 1e3 * (time.perf_counter() - self.started)
            sims = ", ".join(f"{ctl.KINDS[k].label} {1e3 * r.seconds:.0f} ms, CPU {1e3 * r.cpu_seconds:.0f} ms"
                             for k, r in runs.items())
            self._show(f"run {self.seq}: {ms:.0f} ms ({html.escape(sims)})", body)
        except Exception as err:  # a bug in drawing: shown, and the page goes on
            self._show(html.escape(f"run {self.seq}: cannot draw: {type(err).__name__}: {err}"))
        finally:
            self.doc.unhold()

    def _draw(self) -> str:
        """Send the runs' lines (of joint :attr:`joint`); the texts under the status line."""
        j = self.joint
        drawn_desired = False
        div = []
        for k, src in self.sources.items():
            run = self.runs.get(k)
            if run is None or not run.ok:
                if len(src.data["t_q"]):
                    src.data = _empty()
                if run is not None and run.diverged is not None:
                    div.append(f"{ctl.KINDS[k].label}: {run.diverged}")
                elif run is not None and run.refused is not None:
                    div.append(f"{ctl.KINDS[k].label}: {run.refused}")
                continue
            r = run.result
            # the norm of the estimate of a law that has one (not a PID's integral of e)
            w = weight_norm(r) if ctl.KINDS[k].estimates is not None else None
            w = np.full(r.t.size, np.nan) if w is None else w
            jj = min(j, r.q.shape[1] - 1)
            src.data = {**_line(r.t, r.q[:, jj], "q"), **_line(r.t, r.e[:, jj], "e"), **_line(r.t, r.tau[:, jj], "tau"),
                        **_line(r.t, r.tau_in[:, jj], "tau_in"), **_line(r.t, w, "w")}
            if not drawn_desired:
                desired = _line(r.t, r.q_des[:, jj], "q_des")
                old = self.desired.data
                if any(len(old[c]) != len(v) or not np.array_equal(old[c], v) for c, v in desired.items()):
                    self.desired.data = desired  # a new path (or joint, or horizon) only
                drawn_desired = True
                span = (float(r.t[0]), float(r.t[-1]))
                if span != (self.x_range.start, self.x_range.end):  # a new horizon: the new span (and reset to it)
                    self.x_range.update(start=span[0], end=span[1], reset_start=span[0], reset_end=span[1])
        shown = list(self.runs)
        if shown != getattr(self, "_shown", None):  # the lines and the legend change with the laws shown only
            self._shown = shown
            for key, f in self.figs.items():
                f.renderers = ([self.desired_line] if key == "q" else []) + [r for k in shown for r in self._lines(k)[0][key]]
            legend = self.figs["q"].legend[0]
            legend.items = legend.items[:1] + [self._lines(k)[1] for k in shown]
            legend.visible = True
        first = next((r for r in self.runs.values()), None)
        # each text is sent (and laid out again by the browser) only where it changed
        self._text(self.diverged, "<br>".join(html.escape(t) for t in div))
        links = []
        for k, r in self.runs.items():
            label = html.escape(ctl.KINDS[k].label)
            links.append(f"<a href='explore-download/{self.token}/{k}.toml' download='{k}.toml'>scenario ({label}).toml</a>")
            if r.ok:
                links.append(f"<a href='explore-download/{self.token}/{k}.parquet' download='{k}.parquet'>"
                             f"run ({label}).parquet</a>")
        return (self._metrics_html() + "<div id='downloads'>download: " + " · ".join(links) + "</div>"
                + (("<details><summary>scenario (TOML) of " + html.escape(ctl.KINDS[first.kind].label)
                    + "</summary><pre id='scenario-toml'>" + html.escape(first.scenario.to_toml())
                    + "</pre></details>") if first else ""))

    def _lines(self, kind: str) -> tuple[dict, object]:
        """Law ``kind``'s lines in each plot (made once; by plot: τ_in dashed beside τ) and
        its legend item; hiding it in the legend hides it in every plot."""
        from bokeh.models import GlyphRenderer, LegendItem, Line

        if kind not in self.lines:
            law = ctl.KINDS[kind]

            def line(key, dash="solid"):
                return GlyphRenderer(data_source=self.sources[kind], glyph=Line(
                    x=f"t_{key}", y=key, line_color=law.colour, line_width=1.6, line_dash=dash))

            lines = {"q": [line("q")], "e": [line("e")], "tau": [line("tau"), line("tau_in", "dashed")], "w": [line("w")]}
            first, *others = [r for rs in lines.values() for r in rs]
            for other in others:
                first.js_link("visible", other, "visible")
            self.lines[kind] = (lines, LegendItem(label=law.label, renderers=[first]))
        return self.lines[kind]

    @staticmethod
    def _text(div, text: str) -> None:
        if div.text != text:
            div.text = text

    def _metrics_html(self) -> str:
        runs = self.runs
        head = "".join(f"<th style='color:{ctl.KINDS[k].colour}'>{html.escape(ctl.KINDS[k].label)}</th>" for k in runs)
        rows = []
        if any(r.scale is not None for r in runs.values()):
            rows.append("<tr><td>equal-effort gain scale ×</td><td></td>" + "".join(
                f"<td>{r.scale:.4g}</td>" if r.scale is not None else "<td>—</td>" for r in runs.values()) + "</tr>")
        for key, name in METRIC_ROWS:
            cells = []
            for r in runs.values():
                v = r.result.metrics.get(key) if r.ok else None
                cells.append(f"<td style='text-align:right'>{v:.5g}</td>" if v is not None else "<td>—</td>")
            if all(c == "<td>—</td>" for c in cells):
                continue
            rows.append(f"<tr><td>{html.escape(name)}</td><td>{html.escape(UNITS[key])}</td>{''.join(cells)}</tr>")
        return ("<div><b>metrics</b></div>"
                "<table id='metrics-table' style='border-collapse:collapse;font-size:smaller' border='1' cellpadding='3'>"
                f"<tr><th>metric</th><th>unit</th>{head}</tr>{''.join(rows)}</table>")

    def _closed(self, _ctx) -> None:
        with _LOCK:
            PAGES.pop(self.token, None)
        self.pool.shutdown(wait=False, cancel_futures=True)


def download(token: str, name: str) -> tuple[bytes, str] | None:
    """The file ``name`` (``KIND.toml`` or ``KIND.parquet``) of the page ``token``'s
    newest runs: (content, media type), or None."""
    with _LOCK:
        page = PAGES.get(token)
    kind, _, ext = name.rpartition(".")
    run = page.runs.get(kind) if page is not None else None
    if run is None:
        return None
    if ext == "toml":
        return run.scenario.to_toml().encode(), "application/toml"
    if ext == "parquet" and run.ok:
        import os
        import tempfile

        from ...simulation.results import write_timeseries

        fd, path = tempfile.mkstemp(suffix=".parquet")
        os.close(fd)
        try:
            write_timeseries(run.result, path)
            with open(path, "rb") as f:
                return f.read(), "application/vnd.apache.parquet"
        finally:
            os.unlink(path)
    return None
