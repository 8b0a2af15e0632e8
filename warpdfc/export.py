"""``warpdfc export DIR/cases/<id>.nc --vtk OUTDIR``: a case file as files ParaView opens.

Written into OUTDIR (created if needed), every file atomically:

``<id>_<k>.vtu``
    Snapshot k (k = 000000, 000001, ...): one VTK vertex per particle inserted at that time,
    at its centre (``x``). Particles not yet inserted (NaN in ``x``) are left out of that
    snapshot; the point array ``particle`` holds each point's index in the case file, so a
    particle keeps its identity across snapshots. Point arrays: ``radius`` (outer radius
    r + h, m: the scale array of ParaView's Point Gaussian representation), ``aggregate_radius``
    (r, m), ``mortar_thickness`` (h, m), ``mass`` (kg), every other per-particle variable (a
    print's ``layer`` and ``deposit_time``: colour by ``layer``) and every stored field other than ``x``
    (``output.fields``): ``velocity`` (``v``, m/s), ``spin`` (``w``, 1/s), ``force`` (``f``, N),
    ``orientation`` (``q``, quaternion x, y, z, w), any other field under its own name.
``<id>_walls_<k>.vtu`` (``<id>_walls.vtu`` when no wall moves)
    The walls at snapshot k as surfaces of their core (unpadded) geometry: a plane as a finite
    quad around all particles the case ever had (their extent, plus a margin), a box as its 6
    faces (5 with an open top), a cylinder and a cone frustum as triangulated surfaces (a
    cylinder of infinite length is cut at the particles' extent along its axis). Cell arrays:
    ``wall`` (index in the scene's wall list) and ``padding`` (m). Walls come from the case
    file's ``wall_*`` variables (``wall_origin`` at each snapshot, ``wall_kind``, ``wall_axis``,
    ...; see `warpdfc.study.output`), so walls that a scene steers at run time (``print``, ``slump``,
    ``shear``) are drawn where they were. An older file without them: from the resolved config
    in its ``config`` attribute: for the ``particles`` scene from ``scene.walls`` (moving with
    their constant ``velocity``); for the built-in scenes from the scene's own setup, when the
    scene does not steer its walls during the run (``bed``), else no wall files, which the
    export says on stderr.
``<id>.pvd``
    The time series: every snapshot at its simulated time, particles as part 0 and walls as
    part 1. Open this one in ParaView.

The ``.vtu`` files are written by meshio (XML VTK UnstructuredGrid, zlib-compressed base64
binary); the ``.pvd`` collection, which meshio does not write, with `xml.etree.ElementTree`.

Bad input (a missing file, a file that is not a warpdfc case file, a failed case, a case that
stored no positions) raises `InputError`: ``warpdfc export`` exits 2 with one ``error:`` line.
"""
from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yaml

from warpdfc.study import output
from warpdfc.errors import InputError
from warpdfc.walls.registry import wall_type
from warpdfc.walls.shape import SEGMENTS, unit  # noqa: F401  (SEGMENTS: facets of a round wall's mesh)
from warpdfc.scenes import registry as scenes

#: Point-array names of the case file's per-particle fields; others keep their variable names.
FIELD_NAMES = {"v": "velocity", "w": "spin", "f": "force", "q": "orientation"}
CASE_FILE = "a warpdfc case file (DIR/cases/<id>.nc of a results directory)"


# ---------------------------------------------------------------------------------------------
# reading the case


def open_case(path):
    """The case dataset at `path`, loaded; InputError unless it is a finished warpdfc case file
    that stores positions."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise InputError("case file", str(path), f"no such file; {CASE_FILE}")
    try:
        with xr.open_dataset(path) as ds:
            ds = ds.load()
    except Exception as exc:
        raise InputError("case file", str(path), f"{CASE_FILE}; it does not open as netCDF "
                                                 f"({type(exc).__name__})") from None
    if ds.attrs.get("title") != output.TITLE_CASE or "case_id" not in ds.attrs or "config" not in ds.attrs:
        raise InputError("case file", str(path), f"{CASE_FILE}; this netCDF file is not one")
    if ds.attrs.get("status") != "ok":
        raise InputError("case file", str(path), f"a finished case; this one's status is {ds.attrs.get('status')!r}")
    if "x" not in ds.variables or ds["x"].dims != ("time", "particle", "xyz"):
        raise InputError("case file", str(path),
                         "a case that stored positions (x in output.fields); this one "
                         f"stored {sorted(v for v in ds.data_vars if 'particle' in ds[v].dims)}")
    return ds


def _config(ds) -> dict:
    try:
        cfg = yaml.safe_load(ds.attrs["config"])
    except yaml.YAMLError:
        cfg = None
    return cfg if isinstance(cfg, dict) else {}


def particle_arrays(ds, cfg: dict) -> dict:
    """Per-particle constants as point arrays: name -> (N,) array."""
    n = ds.sizes["particle"]
    arrays = {}
    for name, var in ds.data_vars.items():
        if var.dims == ("particle",) and var.dtype.kind in "fiub":
            arrays[name] = np.asarray(var.values, dtype=np.float64)
    material = cfg.get("material") or {}
    for name in ("aggregate_radius", "mortar_thickness"):
        if name not in arrays and isinstance(material.get(name), (int, float)):
            arrays[name] = np.full(n, float(material[name]))
    if "aggregate_radius" in arrays and "mortar_thickness" in arrays:
        arrays = {"radius": arrays["aggregate_radius"] + arrays["mortar_thickness"], **arrays}
    return arrays


def snapshot_fields(ds) -> dict:
    """Per-particle fields over time (other than ``x``): point-array name -> (T, N, C) array."""
    fields = {}
    for name, var in ds.data_vars.items():
        if name != "x" and var.dims[:2] == ("time", "particle") and var.dtype.kind == "f":
            fields[FIELD_NAMES.get(name, name)] = np.asarray(var.values, dtype=np.float64)
    return fields


# ---------------------------------------------------------------------------------------------
# walls as surfaces


def recorded_walls(ds) -> list[list[dict]] | None:
    """The walls at each snapshot, from the case file's ``wall_*`` variables (where the engine
    recorded them): one list of wall dicts (`wall_mesh`, origin at that snapshot, velocity zero)
    per snapshot; None for a file without them (an older one)."""
    if "wall_origin" not in ds.variables:
        return None
    origin = np.asarray(ds["wall_origin"].values, dtype=np.float64)  # (T, W, 3)
    n = origin.shape[1]

    def col(name, default, shape=()):
        if f"wall_{name}" in ds.variables:
            return np.asarray(ds[f"wall_{name}"].values)
        return np.full((n, *shape), default)

    kind, axis, half = col("kind", "plane"), col("axis", 0.0, (3,)), col("half", 0.0, (3,))
    r0, r1, length = col("radius0", 0.0), col("radius1", 0.0), col("length", 0.0)
    open_top, padding = col("open_top", 0), col("padding", math.nan)
    static = []
    for i in range(n):
        a = np.asarray(axis[i], float)
        static.append({"type": str(kind[i]), "axis": a / np.linalg.norm(a) if np.any(a) else np.array([0, 0, 1.0]),
                       "velocity": np.zeros(3), "padding": None if np.isnan(padding[i]) else float(padding[i]),
                       "radius0": float(r0[i]), "radius1": float(r1[i]), "length": float(length[i]),
                       "half": np.asarray(half[i], float), "open_top": bool(open_top[i])})
    return [[dict(w, origin=origin[k, i]) for i, w in enumerate(static)] for k in range(origin.shape[0])]


def walls_of(cfg: dict) -> tuple[list, str | None]:
    """The walls to draw, as plain dicts (`wall_mesh`), and a note when there are walls that
    cannot be drawn: the walls the config lists (`Scene.config_walls`, the ``particles`` scene's
    ``scene.walls``), else the rebuilt setup's walls if the scene does not steer them during the run."""
    kind = (cfg.get("scene") or {}).get("kind")
    h = (cfg.get("material") or {}).get("mortar_thickness")
    h = float(h) if isinstance(h, (int, float)) else None  # padding null: the mortar thickness, if known
    try:
        listed = scenes.scene_class(kind).config_walls(cfg, h)
        if listed is not None:  # walls listed in the config: drawn from it (a particle file may be gone)
            return [_wall_from_spec(w) for w in listed], None
        setup = scenes.build(cfg)
    except Exception as exc:  # e.g. a particle file that is no longer there
        return [], f"walls not exported: the {kind!r} scene could not be rebuilt ({type(exc).__name__}: {exc})"
    walls = [_wall_from_spec(w) for w in setup.walls_list()]
    if walls and setup.events:
        return [], (f"walls not exported: the {kind!r} scene moves its walls during the run, and the case file "
                    "does not record where they were")
    return walls, None


def _wall_from_spec(spec) -> dict:
    kind = spec.kind.name.lower()
    return {"type": kind, "origin": np.asarray(spec.origin, float), "axis": unit(spec.axis),
            "velocity": np.asarray(spec.velocity, float), "padding": spec.padding, "radius0": float(spec.radius0),
            "radius1": float(spec.radius1), "length": float(spec.length), "half": np.asarray(spec.half, float),
            "open_top": bool(spec.open_top)}


def wall_mesh(wall: dict, t: float, lo: np.ndarray, hi: np.ndarray):
    """Surface of `wall` at time `t`: (points (P, 3), [(cell type, connectivity)]). `lo`, `hi`:
    the box that planes and infinite cylinders are cut to."""
    return wall_type(wall["type"]).mesh(wall, wall["origin"] + wall["velocity"] * t, lo, hi)


# ---------------------------------------------------------------------------------------------
# writing


def _write_mesh(path: Path, mesh):
    import meshio

    # an empty piece (no particle inserted yet) uncompressed: meshio's zlib blocks need data
    compression = "zlib" if len(mesh.points) else None
    with output.atomic_path(path) as tmp:
        meshio.write(tmp, mesh, file_format="vtu", compression=compression)


def _pvd(entries) -> bytes:
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    for t, part, name in entries:
        ET.SubElement(collection, "DataSet", timestep=repr(float(t)), group="", part=str(part), file=name)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def export_vtk(case_path, out_dir, *, stream=None) -> Path:
    """Write the ParaView files of one case (module docstring) into `out_dir`; return the
    ``.pvd`` path. Raises InputError for bad input, before writing anything."""
    import meshio

    ds = open_case(case_path)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError("--vtk", str(out_dir), "a directory (or a path that does not exist yet)")
    cfg = _config(ds)
    case_id = str(ds.attrs["case_id"])
    stream = stream if stream is not None else sys.stderr

    times = np.asarray(ds["time"].values, dtype=np.float64)
    x = np.asarray(ds["x"].values, dtype=np.float64)
    constants = particle_arrays(ds, cfg)
    fields = snapshot_fields(ds)
    index = np.arange(ds.sizes["particle"])

    frames = recorded_walls(ds)  # walls per snapshot, origins as recorded
    if frames is None:  # an older file: walls from the config
        walls, note = walls_of(cfg)
        if note:
            print(f"{case_path}: {note}", file=stream)
        frames = [[dict(w, origin=w["origin"] + w["velocity"] * float(t), velocity=np.zeros(3)) for w in walls]
                  for t in times]
    walls = frames[0] if frames else []
    inserted = np.isfinite(x).all(axis=2)  # (T, N)
    if inserted.any():
        finite = x[inserted]
        margin = 2 * float(np.nanmax(constants.get("radius", np.zeros(1)), initial=0.0))
        extent = finite.max(0) - finite.min(0)
        margin = max(margin, 0.1 * float(extent.max()), 1e-3)
        lo, hi = finite.min(0) - margin, finite.max(0) + margin
    else:
        lo, hi = np.full(3, -0.05), np.full(3, 0.05)

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--vtk", str(out_dir), f"a directory that can be written ({exc.strerror})") from None
    moving = any(not np.array_equal(w["origin"], w0["origin"]) for frame in frames for w, w0 in zip(frame, walls))
    entries, wall_file = [], None
    for k, t in enumerate(times):
        keep = inserted[k]
        point_data = {"particle": index[keep].astype(np.int64)}
        point_data.update({name: a[keep] for name, a in constants.items()})
        point_data.update({name: a[k][keep] for name, a in fields.items()})
        points = x[k][keep]
        mesh = meshio.Mesh(points, [("vertex", np.arange(len(points)).reshape(-1, 1))], point_data=point_data)
        name = f"{case_id}_{k:06d}.vtu"
        _write_mesh(out_dir / name, mesh)
        entries.append((t, 0, name))
        if walls and (moving or k == 0):
            pts, blocks, wall_ids, pads = [], [], [], []
            offset = 0
            for i, wall in enumerate(frames[k]):
                p, cells = wall_mesh(wall, 0.0, lo, hi)  # origin already at time t
                for cell_type, conn in cells:
                    blocks.append((cell_type, conn + offset))
                    wall_ids.append(np.full(len(conn), i, dtype=np.int64))
                    pad = wall.get("padding")
                    pads.append(np.full(len(conn), math.nan if pad is None else float(pad)))
                pts.append(p)
                offset += len(p)
            mesh = meshio.Mesh(np.concatenate(pts), blocks, cell_data={"wall": wall_ids, "padding": pads})
            wall_file = f"{case_id}_walls_{k:06d}.vtu" if moving else f"{case_id}_walls.vtu"
            _write_mesh(out_dir / wall_file, mesh)
        if walls:
            entries.append((t, 1, wall_file))
    pvd = out_dir / f"{case_id}.pvd"
    with output.atomic_path(pvd) as tmp:
        tmp.write_bytes(_pvd(entries))
    return pvd


def read_pvd(pvd) -> list[tuple[float, int, Path]]:
    """What a ``.pvd`` lists: (time, part, path) per data set, in order."""
    root = ET.parse(pvd).getroot()
    return [(float(d.get("timestep")), int(d.get("part", 0)), Path(pvd).parent / d.get("file"))
            for d in root.iter("DataSet")]
