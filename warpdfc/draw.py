"""``warpdfc draw DIR/cases/<id>.nc``: a picture of a printed object from its case file (PNG).

One panel per chosen snapshot, the time in its title; particles at their centres (``x``), drawn
at their outer radius ``r + h``, coloured by the layer they were deposited in (the case file's
``layer``, written by the print scene; layers numbered from 1, the first on the substrate), with
a colour bar of layers; particles not yet deposited at a snapshot (in the nozzle's bore) are
grey. The first panel at or after the case's ``failure_time`` is marked: a red frame and
``failed: layer N at t s`` (N = ``layers_at_failure``), and the figure's title gives the
``failure_mode``. Axes in mm.

Views: ``iso`` (3D, from the front left and above), ``side`` (x-z: looking along +y), ``front``
(y-z: looking along -x, across a wall along x, where it tilts) and ``top`` (x-y). In the flat
views nearer particles are drawn over farther ones, each as a disc of its true radius.

Snapshots: ``times`` (s, each within the record; the snapshot nearest to it) or ``frames``
(snapshot indices, negative from the end); by default four, evenly spread over the record, with
the failure frame in place of the nearest of them. Bad input raises `InputError` (``warpdfc
draw`` exits 2 with one ``error:`` line) before anything is written; the PNG is written to a
temporary name and renamed.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from warpdfc.errors import InputError
from warpdfc.export import _config, open_case
from warpdfc.study import output

VIEWS = ("iso", "side", "front", "top")
#: The flat views: (horizontal axis, vertical axis, depth axis, depth sign: +1 = larger is nearer).
FLAT = {"side": (0, 2, 1, -1), "front": (1, 2, 0, -1), "top": (0, 1, 2, 1)}
AXIS_NAMES = ("x", "y", "z")
DEFAULT_PANELS = 4
NOT_DEPOSITED = "#b0b0b0"
FAILED = "#d62728"
_MM = 1e3


def parse_list(text: str, key: str, kind):
    try:
        values = [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values:
        what, example = ("times in s", "0.5,1.2") if kind is float else ("snapshot indices", "0,5,-1")
        raise InputError(key, text, f"a comma-separated list of {what}, e.g. {example}")
    return values


def choose_frames(times: np.ndarray, *, at=None, frames=None, failure_frame=None) -> list[int]:
    """Snapshot indices to draw: nearest to each time of `at` (s, within the record, give or take
    half a snapshot interval), or `frames` (indices, negative from the end), or by default
    `DEFAULT_PANELS` spread evenly with `failure_frame` in place of the nearest one. Sorted, unique."""
    n = len(times)
    if at is not None and frames is not None:
        raise InputError("--frames", ",".join(map(str, frames)), "left out with --times: choose snapshots by one")
    if at is not None:
        half = 0.5 * float(np.min(np.diff(times))) if n > 1 else 0.0
        out = []
        for t in at:
            if not (times[0] - half <= t <= times[-1] + half) or not math.isfinite(t):
                raise InputError("--times", t, f"a time within the record, {times[0]:.6g} to {times[-1]:.6g} s")
            out.append(int(np.argmin(np.abs(times - t))))
        return sorted(set(out))
    if frames is not None:
        for f in frames:
            if not -n <= f < n:
                raise InputError("--frames", f, f"a snapshot index from {-n} to {n - 1} (the record has {n} snapshots)")
        return sorted({f % n for f in frames})
    out = [int(round(v)) for v in np.linspace(0, n - 1, min(DEFAULT_PANELS, n))]
    if failure_frame is not None and failure_frame not in out:
        out[int(np.argmin([abs(f - failure_frame) for f in out]))] = failure_frame
    return sorted(set(out))


def read_print(case_path):
    """(dataset, config) of a print case file that holds positions and the particles' layers."""
    ds = open_case(case_path)
    cfg = _config(ds)
    kind = (cfg.get("scene") or {}).get("kind")
    if kind != "print":
        raise InputError("case file", str(case_path), f"a print case (scene.kind: print); this one is {kind!r}")
    if "layer" not in ds.variables or ds["layer"].dims != ("particle",):
        raise InputError("case file", str(case_path),
                         "a print case file with the particles' layer (written by warpdfc since the draw command); "
                         "run the case again")
    return ds, cfg


def _scalar(ds, name) -> float:
    return float(ds[name].values) if name in ds.variables and ds[name].ndim == 0 else math.nan


def _slack(times) -> float:
    """How far apart a time of the run's clock (a sum of steps) and a snapshot's (k * interval)
    may be and still be the same moment: a thousandth of the interval."""
    return 1e-3 * float(np.min(np.diff(times))) if len(times) > 1 else 1e-9


def failure_frame(ds) -> int | None:
    """The first snapshot at or after the case's failure time (None: it stood)."""
    t_fail = _scalar(ds, "failure_time")
    if not math.isfinite(t_fail):
        return None
    times = np.asarray(ds["time"].values, dtype=np.float64)
    slack = _slack(times)
    later = np.flatnonzero(times >= t_fail - slack)
    return int(later[0]) if len(later) else len(times) - 1


def draw_case(case_path, out=None, *, times=None, frames=None, view: str = "iso", dpi: int = 120) -> Path:
    """Draw the case file at `case_path` (module docstring) into the PNG `out` (default
    ``<case id>.png`` in the working directory); return its path."""
    out = Path(out) if out is not None else None
    if out is not None and out.suffix.lower() != ".png":
        raise InputError("--out", str(out), "a .png file name")
    if out is not None and not out.parent.is_dir():
        raise InputError("--out", str(out), "a file in an existing directory")
    fig, case_id = case_figure(case_path, times=times, frames=frames, view=view)
    out = out if out is not None else Path(f"{case_id}.png")
    with output.atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return out


def case_figure(case_path, *, times=None, frames=None, view: str = "iso"):
    """(the matplotlib `Figure` of the case file at `case_path`, its case id); InputError for bad input."""
    if view not in VIEWS:
        raise InputError("--view", view, f"one of {', '.join(VIEWS)}")
    ds, cfg = read_print(case_path)
    t = np.asarray(ds["time"].values, dtype=np.float64)
    fail = failure_frame(ds)
    chosen = choose_frames(t, at=times, frames=frames, failure_frame=fail)
    x = np.asarray(ds["x"].values, dtype=np.float64) * _MM
    layer = np.asarray(ds["layer"].values).astype(np.int64)
    deposited_at = (np.asarray(ds["deposit_time"].values, dtype=np.float64) if "deposit_time" in ds.variables
                    else np.where(layer >= 0, -math.inf, math.nan))
    radius = (np.asarray(ds["aggregate_radius"].values) + np.asarray(ds["mortar_thickness"].values)) * _MM
    return _figure(ds, cfg, x, layer, deposited_at, radius, t, chosen, fail, view), str(ds.attrs["case_id"])


def _figure(ds, cfg, x, layer, deposited_at, radius, t, chosen, fail, view):
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure  # no pyplot: the Agg canvas, no global state

    n_layers = max(int(layer.max()) + 1, 1)
    base = "tab10" if n_layers <= 10 else "tab20" if n_layers <= 20 else "viridis"
    cmap = ListedColormap(colormaps[base].resampled(n_layers)(np.arange(n_layers)) if base == "viridis"
                          else colormaps[base](np.arange(n_layers)))
    norm = BoundaryNorm(np.arange(n_layers + 1) + 0.5, n_layers)

    shown = np.isfinite(x[chosen]).all(axis=2).any(axis=0)
    finite = x[chosen][:, shown].reshape(-1, 3)
    finite = finite[np.isfinite(finite).all(axis=1)]
    pad = 2.0 * float(radius.max())
    lo, hi = (finite.min(0) - pad, finite.max(0) + pad) if len(finite) else (np.full(3, -10.0), np.full(3, 10.0))

    cols = min(len(chosen), 4)
    rows = math.ceil(len(chosen) / cols)
    # fixed margins: constrained layout took most of the drawing time
    fig = Figure(figsize=(4.2 * cols + 1.2, 3.9 * rows))
    fig.subplots_adjust(left=0.06, right=0.9, bottom=0.15, top=0.84, wspace=0.35, hspace=0.45)
    name = cfg.get("name", "")
    mode = str(ds["failure_mode"].values.item()) if "failure_mode" in ds.variables else "unknown"
    n_fail, t_fail = _scalar(ds, "layers_at_failure"), _scalar(ds, "failure_time")
    status = (f"failed with {n_fail:.0f} layers at {t_fail:.3g} s ({mode.replace('_', ' ')})"
              if math.isfinite(t_fail) else "stood")
    fig.suptitle(f"{name} case {ds.attrs['case_id']}: {status}; view {view}", fontsize=10)
    axes = []
    for i, k in enumerate(chosen):
        ax = fig.add_subplot(rows, cols, i + 1, **({"projection": "3d"} if view == "iso" else {}))
        axes.append(ax)
        here = np.isfinite(x[k]).all(axis=1)
        dep = here & (layer >= 0) & (deposited_at <= t[k] + _slack(t))
        color = np.where(dep[:, None], cmap(norm(np.clip(layer, 0, None) + 1)), _rgba(NOT_DEPOSITED))
        _particles(ax, view, x[k][here], radius[here], color[here], lo, hi)
        title = f"t = {t[k]:.3g} s"
        marked = fail is not None and k == fail
        if marked:
            title += f"\nfailed: layer {n_fail:.0f} at {t_fail:.3g} s"
        ax.set_title(title, fontsize=9, color=FAILED if marked else "black")
        if marked:
            _mark(ax, view)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=fig.add_axes((0.92, 0.15, 0.015, 0.65)),
                 label="layer (1: on the substrate)", ticks=np.arange(1, n_layers + 1) if n_layers <= 20 else None)
    return fig


def _rgba(color):
    from matplotlib.colors import to_rgba

    return np.array(to_rgba(color))


def _mark(ax, view):
    """A red frame round the failure panel."""
    from matplotlib.patches import Rectangle

    if view == "iso":
        # on the figure: a 3D axes draws only 3D artists
        ax.figure.add_artist(Rectangle((0, 0), 1, 1, transform=ax.transAxes, fill=False, ec=FAILED, lw=3))
    else:
        for spine in ax.spines.values():
            spine.set_edgecolor(FAILED)
            spine.set_linewidth(3)


def _particles(ax, view, x, radius, color, lo, hi):
    if view == "iso":
        _particles_3d(ax, x, radius, color, lo, hi)
        return
    from matplotlib.collections import EllipseCollection

    h, v, d, sign = FLAT[view]
    order = np.argsort(sign * x[:, d])  # farther first: nearer discs over them
    x, radius, color = x[order], radius[order], color[order]
    shade = _depth_shade(sign * x[:, d])
    color = np.column_stack([color[:, :3] * shade[:, None], color[:, 3:]])
    ax.add_collection(EllipseCollection(2 * radius, 2 * radius, np.zeros(len(x)), units="xy",
                                        offsets=x[:, [h, v]], offset_transform=ax.transData,
                                        facecolors=color, edgecolors="#00000055", linewidths=0.3))
    ax.set_xlim(lo[h], hi[h])
    ax.set_ylim(lo[v], hi[v])
    ax.set_aspect("equal")
    ax.set_xlabel(f"{AXIS_NAMES[h]} (mm)")
    ax.set_ylabel(f"{AXIS_NAMES[v]} (mm)")


def _depth_shade(depth):
    """Brightness 0.65 (farthest) to 1 (nearest): depth the flat views would lose."""
    span = float(depth.max() - depth.min()) if len(depth) else 0.0
    return 0.65 + 0.35 * ((depth - depth.min()) / span if span > 0 else np.ones_like(depth))


def _particles_3d(ax, x, radius, color, lo, hi):
    span = hi - lo
    ax.set_box_aspect(span.copy())  # it rescales its argument in place
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.view_init(elev=25, azim=-60)
    # marker area (points^2) of a sphere of `radius`: the panel is about 3.5 in across the longest side
    points_per_mm = 3.5 * 72 / float(span.max()) * 0.8
    ax.scatter(x[:, 0], x[:, 1], x[:, 2], s=(2 * radius * points_per_mm) ** 2, c=color, edgecolors="#00000055",
               linewidths=0.2, depthshade=True)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.tick_params(labelsize=7)
