"""The print strand at the print scene's default resolution (docs/stability.md, "Particle size":
every metric within 5 % of the finest size from ``layer_height`` = 8 aggregate radii down)
against the stadium estimate and the nominal layer, with the error bar: a GPU-sized case, so it
runs in the device suite (``pytest -m cuda``) and skips elsewhere."""
from __future__ import annotations

import pytest
import xarray as xr
import yaml

from warpdfc import cli

#: The converged resolution's distance from the finest size (docs/stability.md): the strand
#: is checked to lie within it of the stadium estimate and the layer height, plus its error bar.
RESOLUTION_ERROR = 0.05


@pytest.mark.cuda
def test_strand_width_and_height_match_the_stadium_at_the_default_resolution(tmp_path):
    import warp as wp

    if not wp.is_cuda_available():
        pytest.skip("no CUDA device")
    config = {
        "name": "strand-converged", "seed": 1,
        "material": {"density": 2300, "aggregate_radius": 0.001, "mortar_thickness": 0.0006667, "E_Nm": 5.0e5,
                     "tau0": 300, "eta_inf": 5},
        "scene": {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": 0.1, "extrusion_speed": 0.1,
                  "layer_height": 0.008, "layers": 1, "path_length": 0.08, "stations": 4},
        "solver": {"duration": 0.8},
        "output": {"interval": 0.04, "fields": []},
    }
    path = tmp_path / "strand.yaml"
    path.write_text(yaml.safe_dump(config))
    assert cli.main(["run", str(path), "--device", "cuda", "--out", str(tmp_path / "out"), "--quiet"]) == 0
    with xr.open_dataset(tmp_path / "out" / "sweep.nc") as ds:
        width, width_error = float(ds["strand_width"][0]), float(ds["strand_width_error"][0])
        height, height_error = float(ds["strand_height"][0]), float(ds["strand_height_error"][0])
        stadium = float(ds["stadium_width"][0])
    layer = config["scene"]["layer_height"]
    assert abs(width - stadium) <= RESOLUTION_ERROR * stadium + width_error, (width, stadium, width_error)
    assert abs(height - layer) <= RESOLUTION_ERROR * layer + height_error, (height, layer, height_error)
