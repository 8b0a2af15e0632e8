"""Bad particle files and wall overlaps are refused before any work: exit 2, one `error:` line
naming the file or key, nothing written."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from warpdfc.cli import main


def _config(tmp_path, npz, walls=None):
    cfg = {"name": "p", "device": "cpu",
           "material": {"aggregate_radius": 0.0015, "mortar_thickness": 0.001},
           "scene": {"kind": "particles", "file": str(npz),
                     "walls": walls if walls is not None else
                     [{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "padding": 0.001}]},
           "solver": {"duration": 0.002}, "output": {"interval": 0.001}}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _good(n=4):
    return {"x": np.column_stack([np.arange(n) * 0.006, np.zeros(n), np.full(n, 0.004)]), "r": np.full(n, 0.0015)}


def _bad_files(tmp_path):
    def save(name, **arrays):
        p = tmp_path / name
        np.savez(p, **arrays)
        return p
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"this is not a zip file")
    g = _good()
    nan_x = g["x"].copy()
    nan_x[1, 2] = np.nan
    return [
        (tmp_path / "missing.npz", ["scene.file", "missing.npz", "existing .npz"]),
        (garbage, ["scene.file", "readable .npz"]),
        (save("no_r.npz", x=g["x"]), ["scene.file", "'r'"]),
        (save("flat_x.npz", x=g["x"].ravel(), r=g["r"]), ["scene.file:x", "[N, 3]"]),
        (save("short_r.npz", x=g["x"], r=g["r"][:2]), ["scene.file:r", "[4]"]),
        (save("nan.npz", x=nan_x, r=g["r"]), ["scene.file:x", "non-finite", "[1, 2]"]),
        (save("neg_r.npz", x=g["x"], r=-g["r"]), ["scene.file:r", "> 0"]),
        (save("extra.npz", x=g["x"], r=g["r"], q=g["r"]), ["scene.file", "unknown arrays", "'q'"]),
        (save("bad_v.npz", x=g["x"], r=g["r"], v=g["x"][:, :2]), ["scene.file:v", "[4, 3]"]),
    ]


@pytest.mark.parametrize("case", range(9))
def test_bad_particle_file_is_refused(tmp_path, capsys, case):
    npz, words = _bad_files(tmp_path)[case]
    out = tmp_path / "out"
    assert main(["run", str(_config(tmp_path, npz)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0], err
    for w in words:
        assert w in err[0], (w, err[0])
    assert not out.exists()


def test_particle_overlapping_a_wall_core_is_refused(tmp_path, capsys):
    g = _good()
    g["x"][2, 2] = 0.001  # aggregate radius 1.5 mm, centre 1 mm above the core surface
    np.savez(tmp_path / "low.npz", **g)
    out = tmp_path / "out"
    assert main(["run", str(_config(tmp_path, tmp_path / "low.npz")), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: scene.walls[0]") and "particle 2" in err and "overlap" in err, err
    assert not out.exists()


def test_good_particle_file_runs(tmp_path, capsys):
    np.savez(tmp_path / "ok.npz", **_good())
    out = tmp_path / "out"
    assert main(["run", str(_config(tmp_path, tmp_path / "ok.npz")), "--out", str(out), "--quiet"]) == 0
    assert (out / "sweep.nc").exists()


def test_auto_step_follows_the_radii_of_the_particles_file(tmp_path):
    """The stable step is set by the smallest particle in the file, not by
    ``material.aggregate_radius`` (which the particles scene does not use for sizes)."""
    from warpdfc.validation.sweep import load_config
    from warpdfc.run.simulation import Simulation
    from warpdfc.physics.stability import choose_dt
    from warpdfc.scenes.registry import step_traits

    small = _good()
    small["r"][2] = 0.0005  # one small particle in the file; the config says 1.5 mm
    np.savez(tmp_path / "small.npz", **small)
    cfg = load_config(str(_config(tmp_path, tmp_path / "small.npz")))
    sim = Simulation(cfg, device="cpu")
    traits = step_traits(cfg)
    assert traits["aggregate_radius"] == 0.0005
    assert sim.dt == pytest.approx(choose_dt(cfg, **traits))
    assert sim.dt < 0.8 * choose_dt(cfg)  # the config's radius would give a longer, unsafe step
