"""``warpdfc draw CASE.nc``: pictures of a printed object from its case file. A made-up print case
file (no simulation: three 8 mm layers of the test wall, the top one laid at 0.6 s, a failure at
0.7 s) drawn in every view: one panel per chosen snapshot with its time, the failure panel
marked, particles coloured by their layer (grey before they are deposited), axes in mm; bad
input exits 2 with one ``error:`` line and writes nothing. The real print case, its ``layer`` in
the VTK export and its ``failure_mode`` in sweep.nc: ``tests/test_print.py``."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from test_buildability import _synthetic_wall
from test_export import one_error_line, run_case_file
from warpdfc import cli, draw
from warpdfc.result import CaseResult, Quantity
from warpdfc.study import output

TIMES = np.round(np.arange(0.0, 0.81, 0.1), 10)  # snapshots every 0.1 s; layers laid at 0, 0.3, 0.6 s
FAILURE_TIME = 0.7


def print_case_file(tmp_path: Path, failure_time=FAILURE_TIME) -> Path:
    """A case file of a three-layer block print, written as `warpdfc run` writes one."""
    scene, x0 = _synthetic_wall(3)
    laid = np.array([0.0, 0.3, 0.6])[scene.layer]
    x = np.repeat(x0[None], len(TIMES), axis=0)
    x[TIMES[:, None] < laid[None, :] - 1e-9] = np.nan  # a layer's particles appear when it is laid
    result = CaseResult(
        times=TIMES, fields={"x": x}, field_units={"x": ("m", "particle centre")},
        particle_data={"aggregate_radius": Quantity(scene.b.r, "m", "r"),
                       "mortar_thickness": Quantity(np.full(scene.n, scene.g.h), "m", "h"),
                       "layer": Quantity(scene.layer.astype(np.int32), "1", "layer"),
                       "deposit_time": Quantity(laid, "s", "deposited")},
        metrics={"failure_time": Quantity(failure_time, "s", "failure"),
                 "layers_at_failure": Quantity(3.0 if math.isfinite(failure_time) else math.nan, "1", "layers")},
        labels={"failure_mode": Quantity("tilting" if math.isfinite(failure_time) else "none", "1", "mode")},
        n_particles=scene.n)
    ds = output.case_dataset(result, "c0", scene.cfg, {})
    path = tmp_path / "c0.nc"
    output.write_netcdf(ds, path)
    return path


def titles(fig):
    return [(ax.get_title(), ax.title.get_color()) for ax in fig.axes if ax.get_title()]


@pytest.mark.parametrize("view", draw.VIEWS)
def test_panels_titles_colours_and_the_failure_frame(tmp_path, view):
    case = print_case_file(tmp_path)
    fig, _ = draw.case_figure(case, times=[0.0, 0.32, 0.7, 0.8], view=view)
    got = titles(fig)
    assert [t.split("\n")[0] for t, _ in got] == ["t = 0 s", "t = 0.3 s", "t = 0.7 s", "t = 0.8 s"]
    assert got[2] == ("t = 0.7 s\nfailed: layer 3 at 0.7 s", draw.FAILED)  # the failure frame, in red
    assert all(c == "black" for i, (_, c) in enumerate(got) if i != 2)
    panels = [ax for ax in fig.axes if ax.get_title()]
    labels = (panels[0].get_xlabel(), panels[0].get_ylabel())
    assert all(label.endswith("(mm)") for label in labels)
    if view != "iso":  # every particle shown is a disc of its outer radius, in mm
        discs = panels[1].collections[0]
        assert len(discs.get_offsets()) == np.sum(TIMES[3] >= np.array([0.0, 0.3, 0.6])[_layers()]) \
            and np.allclose(discs.get_widths(), 2 * (0.0015 + 0.001) * 1e3)
    colour_bar = fig.axes[-1]
    assert colour_bar.get_ylabel().startswith("layer")


def _layers():
    scene, _ = _synthetic_wall(3)
    return scene.layer


def test_layer_colours_and_not_yet_deposited(tmp_path):
    """Particles of different layers get different colours; particles in the record before their
    deposit time (the column in a nozzle's bore) are grey."""
    case = print_case_file(tmp_path)
    import xarray as xr

    with xr.open_dataset(case) as ds:
        ds = ds.load()
    ds["deposit_time"].values[:] = np.where(ds["layer"].values == 2, 0.75, ds["deposit_time"].values)
    for var in ds.variables.values():
        var.encoding.clear()  # as read; write_netcdf sets its own
    output.write_netcdf(ds, tmp_path / "c1.nc")
    fig, _ = draw.case_figure(tmp_path / "c1.nc", frames=[-2], view="side")
    faces = fig.axes[0].collections[0].get_facecolors()[:, :3]
    grey = np.isclose(faces / faces.max(axis=1, keepdims=True), 1.0, atol=1e-6).all(axis=1)  # r = g = b
    layer = _layers()
    assert grey.sum() == np.sum(layer == 2)  # at 0.7 s the top layer is not deposited yet
    hues = {tuple(np.round(f / f.max(), 3)) for f in faces[~grey]}
    assert len(hues) == 2  # layers 1 and 2, each its own colour (shaded by depth)


def test_default_frames_include_the_failure():
    times = np.arange(0.0, 2.01, 0.05)
    assert draw.choose_frames(times) == [0, 13, 27, 40]
    assert draw.choose_frames(times, failure_frame=19) == [0, 19, 27, 40]
    assert draw.choose_frames(times, frames=[-1, 0, 3]) == [0, 3, 40]
    assert draw.choose_frames(times, at=[0.52, 2.0]) == [10, 40]


def test_cli_draw_and_bad_input(tmp_path, capsys):
    case = print_case_file(tmp_path, failure_time=math.nan)
    out = tmp_path / "a.png"
    assert cli.main(["draw", str(case), "--out", str(out), "--view", "top", "--frames", "0,-1", "--dpi", "40"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not list(tmp_path.glob(".*tmp*"))
    (tmp_path / "p").mkdir()
    bad = [
        (["draw", str(tmp_path / "none.nc")], ("case file", "no such file")),
        (["draw", str(case), "--times", "0.1,9"], ("--times", "9", "within the record", "0 to 0.8 s")),
        (["draw", str(case), "--times", "a"], ("--times", "comma-separated")),
        (["draw", str(case), "--frames", "12"], ("--frames", "12", "-9 to 8")),
        (["draw", str(case), "--frames", "1", "--times", "0.1"], ("--frames", "left out with --times")),
        (["draw", str(case), "--view", "bottom"], ("--view", "bottom", "iso, side, front, top")),
        (["draw", str(case), "--out", str(tmp_path / "b.jpg")], ("--out", "b.jpg", ".png")),
        (["draw", str(case), "--dpi", "5"], ("--dpi", "5", "20 to 600")),
        (["draw", str(case), "--out", str(tmp_path / "no" / "b.png")], ("--out", "existing directory")),
        (["draw", str(run_case_file(tmp_path / "p"))], ("case file", "a print case", "'particles'")),
    ]
    for argv, words in bad:
        before = sorted(tmp_path.rglob("*.png"))
        assert cli.main(argv) == 2, argv
        one_error_line(capsys.readouterr().err, *words)
        assert sorted(tmp_path.rglob("*.png")) == before
