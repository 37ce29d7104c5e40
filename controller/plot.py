"""The paper's signal figure from a run log: forces, thresholds and grasp size, modes shaded.

Draws a run as the paper's figures do: mean normal force (blue), f_min (purple dashed),
f_max (yellow dashed), mean tangential force (green) and the grasp size (red), over time,
with the controller's mode shaded behind; on request (``per_finger``) each finger's own normal
force too, thin, as the sensors measured it. A bare ``Figure`` renders PNG with matplotlib's
Agg renderer: no display and no pyplot global state, so it is safe in threads and CI. Its
margins are fixed (:data:`MARGINS`) rather than laid out by matplotlib's layout engine,
which measures every label before the real drawing and costs more than the drawing.

Python's cyclic garbage collector is paused while a figure is made and written
(:func:`gc_paused`), and matplotlib, loaded only then, is imported with it paused and its
objects moved straight to the collector's oldest generation: the import makes hundreds of
thousands of objects that live as long as the process, and the collections it would
trigger walk them, and every other object, over and over for almost no garbage."""

from __future__ import annotations

import contextlib
import gc
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from controller.law import Mode
from controller.runlog import Run, read_run
from rh8d.description import FINGERS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

MODE_COLOURS = {Mode.OPEN: "#dddddd", Mode.GRASP: "#cfe8cf", Mode.RELEASE: "#cfdcf2"}
#: Each finger's normal-force line (``per_finger``), in :data:`rh8d.description.FINGERS` order.
FINGER_COLOURS = ("tab:orange", "tab:cyan", "tab:pink", "tab:olive", "tab:brown")
#: The axes' place in the figure (fractions of its 9 x 5.5 in): room for the tick labels and
#: axis labels of forces up to hundreds of newtons, and for the title when there is one.
MARGINS = {"left": 0.08, "right": 0.985, "bottom": 0.085, "hspace": 0.06}
TOP = {True: 0.93, False: 0.975}  # with and without a title


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """No automatic cyclic garbage collection inside (the garbage is collected after, as
    usual); the collector is left as it was found."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _mode_spans(t: np.ndarray, modes: tuple[Mode, ...]) -> list[tuple[float, float, Mode]]:
    """Maximal runs of one mode as (start, end, mode); each cycle lasts until the next."""
    if not modes:
        return []
    ends = np.append(t[1:], t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.02))
    spans: list[tuple[float, float, Mode]] = []
    start = 0
    for i in range(1, len(modes) + 1):
        if i == len(modes) or modes[i] is not modes[start]:
            spans.append((float(t[start]), float(ends[i - 1]), modes[start]))
            start = i
    return spans


def signal_figure(run: Run, title: str = "", *, per_finger: bool = False) -> Figure:
    """The figure for ``run`` (forces in N, grasp size in mm, time in s from the first cycle);
    ``per_finger``: also each finger's normal force, labelled ``<finger> normal force``."""
    if not run.commands:
        raise ValueError("the run has no cycles to plot")
    with gc_paused():
        return _signal_figure(run, title, per_finger)


def _import_matplotlib() -> None:
    """matplotlib's figure and patches imported (once) with the collector paused, and what
    is alive then promoted to its oldest generation, as surviving two collections would
    (``freeze`` and ``unfreeze`` move the lists, walking nothing)."""
    if "matplotlib.patches" in sys.modules and "matplotlib.figure" in sys.modules:
        return
    with gc_paused():
        import matplotlib.figure
        import matplotlib.patches  # noqa: F401
    gc.freeze()
    gc.unfreeze()


def _signal_figure(run: Run, title: str, per_finger: bool) -> Figure:
    _import_matplotlib()
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    t = run.time_s - run.time_s[0]
    fig = Figure(figsize=(9, 5.5))
    fig.subplots_adjust(top=TOP[bool(title)], **MARGINS)
    forces, size = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    for ax in (forces, size):
        for start, end, mode in _mode_spans(t, run.modes):
            ax.axvspan(start, end, color=MODE_COLOURS[mode], linewidth=0)
    if per_finger:
        normals = run.array("normal_n")
        for i, finger in enumerate(FINGERS):
            forces.plot(t, normals[:, i], color=FINGER_COLOURS[i], linewidth=1.0,
                        label=f"{finger} normal force")
    forces.plot(t, run.array("normal_hat_n"), color="tab:blue", label="mean normal force")
    forces.plot(t, run.array("f_min_n"), "--", color="tab:purple", label="f_min")
    forces.plot(t, run.array("f_max_n"), "--", color="gold", label="f_max")
    forces.plot(t, run.array("tangential_hat_n"), color="tab:green",
                label="mean tangential force")
    held = np.array([c.hold is not None for c in run.commands])
    if held.any():
        forces.plot(t[held], run.array("normal_hat_n")[held], "x", color="black",
                    label="held (bad input)")
    forces.set_ylabel("force (N)")
    handles, _ = forces.get_legend_handles_labels()
    handles += [Patch(color=c, label=m.value) for m, c in MODE_COLOURS.items()]
    forces.legend(handles=handles, loc="upper left", fontsize="small", ncols=3 if per_finger else 2)
    size.plot(t, 1000 * run.array("grasp_size_m"), color="tab:red")
    size.set_ylabel("grasp size (mm)")
    size.set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return fig


def plot_run(log: str | Path, out: str | Path | None = None, run: Run | None = None, *,
             per_finger: bool = False) -> Path:
    """Read a run log and write its signal figure as PNG (default: beside it, ``.png``).

    ``run``: the log's content already in memory (``GraspLoop.history()``), not read again;
    ``per_finger``: see :func:`signal_figure`.
    """
    log = Path(log)
    target = Path(out) if out is not None else log.with_suffix(".png")
    run = read_run(log) if run is None else run
    with gc_paused():
        fig = signal_figure(run, title=log.name, per_finger=per_finger)
        fig.savefig(target, format="png", dpi=120)
    return target
