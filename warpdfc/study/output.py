"""Results on disk: one netCDF file per case, one sweep table, a manifest; all written atomically.

Layout of a results directory ``DIR`` (see CONTRACT.md)::

    DIR/cases/<id>.nc    one case: snapshots and time series
    DIR/sweep.nc         one row per case along dimension ``case``
    DIR/manifest.yaml    resolved config, case table with statuses, versions, device, times

Every file is first written to ``.<name>.tmp-<pid>`` in the same directory, fsynced, then renamed
over its final name (`os.replace`), so a killed run never leaves a half-written file under a final
name; `remove_stale_temporaries` clears what a killed run left behind. A case run by
``warpdfc run`` streams its snapshots into that temporary file as they are taken
(`CaseFileWriter`), so its ``time`` dimension is unlimited there; the file is otherwise the one
`write_netcdf` makes of `case_dataset`.

``cases/<id>.nc``
    Dimensions ``time``, ``particle``, ``xyz`` (coordinates: ``time`` in s, ``particle`` index,
    ``xyz`` = ["x", "y", "z"]) and a scalar coordinate ``case`` holding the case id; a scene
    with walls also has dimension ``wall`` (coordinate: index in the scene's wall list) with
    ``wall_origin`` and ``wall_velocity`` (time, wall, xyz; m, m s-1: where each wall was at each
    snapshot) and the static ``wall_kind`` (strings), ``wall_axis``, ``wall_half`` (wall, xyz),
    ``wall_radius0``, ``wall_radius1``, ``wall_length``, ``wall_padding`` (m), ``wall_inside``,
    ``wall_open_top`` (0/1) (`WALL_DESCRIPTION`). Each
    `CaseResult` field is a variable (time, particle, xyz) (one of other than 3 components, a
    quaternion say, has dimension ``<name>_component`` last); per-particle constants are
    (particle,) (the print scene's ``layer`` and ``deposit_time`` among them); time series are
    (time,); final metrics, labels (strings) and ``error`` are scalar variables.
    Global attributes: ``config`` (the resolved case config as YAML), ``case_id``, ``status``,
    ``device``, ``seed``, ``steps``, ``dt``, ``wall_time``, ``n_particles``, the versions and
    ``git_commit``. A case that failed still gets a file (attributes and ``error`` = NaN only) whose
    ``status`` holds the reason, and ``traceback`` for an unexpected exception.

``sweep.nc``
    Dimension ``case``; coordinate ``case`` holds the case ids (row k's file is
    ``cases/<case[k]>.nc``). Each swept parameter is a coordinate along ``case`` with attributes
    ``config_key`` (dotted key), ``units`` and ``long_name``. It is named by the last component of
    its dotted key (``material.tau0`` -> ``tau0``) when that is a valid name used by no other swept
    key and no variable of the file; otherwise by the dotted key with dots replaced by ``__``
    (``solver.dt`` -> ``solver__dt``, since ``dt`` is a data variable). Find a parameter by its key
    with ``[c for c in ds.coords if ds[c].attrs.get("config_key") == "material.tau0"]``.
    Data variables: ``status`` (``ok``, ``pending`` or the failure reason), ``wall_time`` (s),
    ``steps``, ``dt`` (s), ``n_particles``, ``error`` and the union of all cases' metrics (NaN
    where a case failed or has not run) and labels (strings such as the print scene's
    ``failure_mode``; ``""`` where a case failed or has not run); a convergence study (a sweep over ``solver.dt`` or
    ``material.aggregate_radius`` of a scene with a convergence metric) also has
    ``error_vs_finest`` and ``observed_order`` (`warpdfc.study.convergence`, added by the runner).
    ``steps`` and ``n_particles`` are integers on disk with ``_FillValue`` -1, so xarray reads
    them as float with NaN where unknown.

Reading::

    import xarray as xr
    ds = xr.open_dataset("results/NAME/sweep.nc")
    # a pure grid sweep, one dimension per swept key (coordinate names as above):
    grid = ds.set_index(case=["tau0", "n"]).unstack("case")
    # all case files of equal particle count along a new `case` dimension (needs dask):
    cases = xr.open_mfdataset("results/NAME/cases/*.nc", combine="nested", concat_dim="case")
    # the same without dask:
    cases = xr.combine_nested([xr.open_dataset(f) for f in sorted(files)], concat_dim="case")

Every variable, string ones included, has ``units`` (``1`` where dimensionless or not a number)
and ``long_name``. Data variables are zlib-compressed (level 4), except strings, which netCDF
cannot compress.
"""
from __future__ import annotations

import json
import math
import os
import re
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from warpdfc.config.loading import dump_config
from warpdfc.result import CaseResult
from warpdfc.scenes.registry import kinds, scene_class

COMPRESSION = {"zlib": True, "complevel": 4}
INT_FILL = -1
TITLE_CASE = "warpdfc case: DEM simulation of fresh concrete (Discrete Fresh Concrete law)"
TITLE_SWEEP = "warpdfc sweep: one row per case"
#: The long_name of ``error`` where no companion ran.
NO_ESTIMATE = "no error estimate: no companion runs (error.estimates: [])"
_TMP = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>\d+)$")


# ---------------------------------------------------------------------------------------------
# atomic files


def temporary_path(path) -> Path:
    """The temporary name beside `path` that this process writes it under."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def _commit(tmp: Path, path: Path) -> None:
    """fsync `tmp` and rename it over `path`."""
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success fsync it and rename it to `path`.

    On any exception the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    tmp = temporary_path(path)
    try:
        yield tmp
        _commit(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    _fsync_dir(path.parent)


def _fsync_dir(directory):
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_text(path, text: str):
    """Write `text` to `path` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)


def _encoding(ds: xr.Dataset) -> dict:
    """The netCDF encoding of a results dataset: numeric data variables compressed, float
    coordinates without a fill value."""
    encoding = {}
    for name, var in ds.data_vars.items():
        encoding[name] = dict(var.encoding, **(COMPRESSION if var.dtype.kind in "fiub" else {}))
    for name, var in ds.coords.items():
        if var.dtype.kind == "f":
            encoding[name] = {"_FillValue": None}  # coordinates have no missing values
    return encoding


def write_netcdf(ds: xr.Dataset, path):
    """Write `ds` to `path` atomically (netCDF4), compressing its numeric data variables."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=_encoding(ds))


def remove_stale_temporaries(directory):
    """Remove ``.<name>.tmp-<pid>`` files left in `directory` by processes no longer alive."""
    directory = Path(directory)
    if not directory.is_dir():
        return
    for p in directory.iterdir():
        m = _TMP.match(p.name)
        if m and not _alive(int(m["pid"])):
            p.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return False  # ours, but nothing of ours is being written while we clean up
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# ---------------------------------------------------------------------------------------------
# plain data and YAML


def plain(obj):
    """`obj` with NumPy scalars/arrays, tuples and paths turned into YAML-safe builtins."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def to_yaml(obj) -> str:
    """YAML text of plain data in the config files' style (`warpdfc.config.dump_config`)."""
    return dump_config(plain(obj))


def canonical(config: dict) -> str:
    """Canonical text of the part of a config that decides results: all but ``device`` (where
    it runs). Equal for equal configs, whatever their key order."""
    body = {k: v for k, v in config.items() if k != "device"}
    return yaml.safe_dump(yaml.safe_load(yaml.safe_dump(plain(body))), sort_keys=True)


# ---------------------------------------------------------------------------------------------
# one case


def _global_attrs(meta: dict) -> dict:
    """netCDF global attributes from run metadata; None values are left out."""
    return {k: v for k, v in meta.items() if v is not None}


#: The static wall variables ``wall_<name>`` of a case file: (name, dims, units, long_name).
WALL_DESCRIPTION = (
    ("kind", ("wall",), "1", "wall type: plane, cylinder, cone or box"),
    ("axis", ("wall", "xyz"), "1", "wall axis: plane normal, cylinder or cone axis (unit vector)"),
    ("radius0", ("wall",), "m", "cylinder radius or cone base radius"),
    ("radius1", ("wall",), "m", "cone top radius"),
    ("length", ("wall",), "m", "cylinder length (0: infinite) or cone height"),
    ("half", ("wall", "xyz"), "m", "box half extents"),
    ("inside", ("wall",), "1", "particles inside the cylinder, cone or box (1) or outside (0)"),
    ("open_top", ("wall",), "1", "box without its top face (1)"),
    ("padding", ("wall",), "m", "contact padding around the wall's core surface"),
)


def case_dataset(result: CaseResult, case_id: str, config: dict, meta: dict, bars=None) -> xr.Dataset:
    """The ``cases/<id>.nc`` dataset of a finished case.

    Args:
        result: what the engine returned.
        case_id: the case id.
        config: the resolved case config (stored as YAML text in the ``config`` attribute).
        meta: run metadata for the global attributes (versions, ``git_commit``, ...).
        bars: its `warpdfc.study.errorbars.ErrorBars` (``M_error`` per metric, ``error``, their
            status and the companions' wall time); None: no companions ran (``error`` NaN).
    """
    times = np.asarray(result.times, dtype=np.float64)
    n = int(result.n_particles)
    data = {}

    def add(name, dims, value, units, long_name):
        if name in data or name in ("time", "particle", "xyz", "case"):
            raise ValueError(f"engine output names {name!r} twice")
        data[name] = xr.Variable(dims, np.asarray(value), {"units": units, "long_name": long_name})

    for name, value in result.fields.items():
        units, long_name = result.field_units[name]
        value = np.asarray(value)
        add(name, field_dims(name, value.shape[-1]), value, units, long_name)
    for name, q in result.particle_data.items():
        add(name, ("particle",), q.value, q.units, q.long_name)
    for name, q in result.series.items():
        add(name, ("time",), q.value, q.units, q.long_name)
    for name, q in result.metrics.items():
        add(name, (), float(q.value), q.units, q.long_name)
    for name, q in result.labels.items():
        add(name, (), np.array(str(q.value), dtype=object), q.units, q.long_name)
    walls = result.walls or {}
    if len(walls.get("kind") or ()):
        add("wall_origin", ("time", "wall", "xyz"), np.asarray(walls["origin"], np.float64), "m",
            "wall origin (plane point, cylinder or cone base centre, box centre) at the snapshot time")
        add("wall_velocity", ("time", "wall", "xyz"), np.asarray(walls["velocity"], np.float64), "m s-1",
            "wall velocity at the snapshot time")
        for name, dims, units, long_name in WALL_DESCRIPTION:
            value = walls[name]
            value = np.array(value, dtype=object) if name == "kind" else np.asarray(value)
            if value.dtype == bool:
                value = value.astype(np.int8)  # 0/1: plain netCDF, no bool encoding
            add(f"wall_{name}", dims, value, units, long_name)
    scalars = dict(bars.scalars) if bars is not None else {}
    error = scalars.pop("error", (math.nan, "1", NO_ESTIMATE))
    for name, (value, units, long_name) in scalars.items():  # M_error beside each metric M
        add(name, (), float(value), units, long_name)
    add("error", (), float(error[0]), error[1], error[2])
    attrs = _case_attrs(case_id, config, meta, status="ok", steps=result.steps, dt=result.dt,
                        wall_time=result.wall_time, n_particles=n, device=result.device)
    attrs.update(viscous_treatment=result.viscous_treatment,
                 error_status=bars.status if bars is not None else "off",
                 error_wall_time=float(bars.wall_time) if bars is not None else 0.0)
    coords = {
        "time": ("time", times, {"units": "s", "long_name": "simulated time"}),
        **({"wall": ("wall", np.arange(len(walls["kind"]), dtype=np.int64),
                     {"units": "1", "long_name": "wall index in the scene's wall list"})}
           if "wall_kind" in data else {}),
        "particle": ("particle", np.arange(n, dtype=np.int64), {"units": "1", "long_name": "particle index"}),
        "xyz": ("xyz", np.array(["x", "y", "z"], dtype=object), {"units": "1", "long_name": "Cartesian component"}),
        "case": ((), case_id, {"units": "1", "long_name": "case id"}),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def field_dims(name: str, components: int) -> tuple:
    """The dimensions of per-particle field `name` of `components` values per particle."""
    return ("time", "particle", "xyz" if components == 3 else f"{name}_component")  # e.g. a quaternion


class CaseFileWriter:
    """Streams a case's snapshots into its case file (a `warpdfc.run.writers.SnapshotWriter`).

    `open` creates the file under its temporary name with the field variables along an
    unlimited ``time`` dimension, each snapshot is appended as it comes (one snapshot per
    chunk), `finish` adds the rest of the case dataset (`case_dataset` of the result, whose
    fields are empty) and renames the file to `path`; `discard` removes it (a failed case).
    Its variables, attributes and encodings are those `write_netcdf` gives the dataset made
    from memory.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.tmp = temporary_path(self.path)
        self.snapshots = 0
        self._file = None

    def open(self, specs, n_particles: int) -> None:
        self.discard()
        variables, encoding = {}, {}
        for spec in specs:
            variables[spec.name] = xr.Variable(field_dims(spec.name, spec.components),
                                               np.empty((0, n_particles, spec.components)),
                                               {"units": spec.units, "long_name": spec.long_name})
            encoding[spec.name] = dict(COMPRESSION, chunksizes=(1, max(n_particles, 1), spec.components))
        # without fields `time` is made by `finish`, of fixed length as in `write_netcdf`'s file
        xr.Dataset(variables).to_netcdf(self.tmp, engine="netcdf4", encoding=encoding,
                                        unlimited_dims=["time"] if variables else None)
        import netCDF4  # here, not at import: a bench or a device without netCDF4 imports this module too

        self._file = netCDF4.Dataset(self.tmp, "a")
        self.snapshots = 0

    def write(self, snapshot: dict) -> None:
        for name, values in snapshot.items():
            self._file[name][self.snapshots] = values
        self.snapshots += 1

    def fields(self) -> dict:
        return {}  # they are in the file

    def finish(self, ds: xr.Dataset) -> None:
        """Add `ds` (the case dataset without its fields) and rename the file to `path`."""
        self._close()
        try:
            ds.to_netcdf(self.tmp, mode="a", engine="netcdf4", encoding=_encoding(ds))
            _commit(self.tmp, self.path)
        finally:
            self.discard()
        _fsync_dir(self.path.parent)

    def discard(self) -> None:
        """Close and remove the temporary file, if any."""
        self._close()
        if self.tmp.exists():
            self.tmp.unlink()

    def _close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def failed_case_dataset(case_id: str, config: dict, meta: dict, *, status: str, wall_time: float,
                        steps: int = INT_FILL, traceback: str | None = None) -> xr.Dataset:
    """The ``cases/<id>.nc`` dataset of a case that failed: attributes and a NaN ``error``."""
    attrs = _case_attrs(case_id, config, meta, status=status, steps=steps, dt=math.nan,
                        wall_time=wall_time, n_particles=INT_FILL, device=meta.get("device"))
    attrs.update(error_status="case failed", error_wall_time=0.0)
    if traceback:
        attrs["traceback"] = traceback
    error = xr.Variable((), math.nan, {"units": "1", "long_name": "error estimate of the case"})
    coords = {"case": ((), case_id, {"units": "1", "long_name": "case id"})}
    return xr.Dataset({"error": error}, coords=coords, attrs=attrs)


def _case_attrs(case_id, config, meta, *, status, steps, dt, wall_time, n_particles, device):
    attrs = {"title": TITLE_CASE, "case_id": case_id, "status": status}
    attrs.update(_global_attrs(meta))
    seed = config.get("seed")
    attrs.update(device=device or "unknown", seed=INT_FILL if seed is None else seed, steps=int(steps),
                 dt=float(dt), wall_time=float(wall_time), n_particles=int(n_particles),
                 config=to_yaml(config))
    return attrs


def case_summary(ds: xr.Dataset) -> dict:
    """The sweep row of a case dataset (in memory or read back from its file).

    Returns ``{"status", "wall_time", "steps", "dt", "n_particles", "scalars", "labels"}`` where
    ``scalars`` maps each numeric scalar variable (``error`` and the metrics) to (value, units,
    long_name) and ``labels`` each string one (`CaseResult.labels`) to (text, units, long_name);
    ``traceback`` is that of an unexpected exception, else None.
    """
    a = ds.attrs

    def described(name, v, value):
        return value, str(v.attrs.get("units", "1")), str(v.attrs.get("long_name", name))

    scalars = {name: described(name, v, float(v.values)) for name, v in ds.data_vars.items()
               if v.ndim == 0 and v.dtype.kind in "fiub"}
    labels = {name: described(name, v, str(v.values.item())) for name, v in ds.data_vars.items()
              if v.ndim == 0 and v.dtype.kind not in "fiub"}
    return {"status": str(a["status"]), "wall_time": float(a["wall_time"]), "steps": int(a["steps"]),
            "dt": float(a["dt"]), "n_particles": int(a["n_particles"]), "scalars": scalars, "labels": labels,
            "error_status": str(a.get("error_status", "unknown")),
            "viscous_treatment": str(a.get("viscous_treatment", "unknown")),
            "error_wall_time": float(a.get("error_wall_time", math.nan)), "traceback": a.get("traceback")}


def pending_summary(status: str = "pending") -> dict:
    """The sweep row of a case that has not run (yet)."""
    return {"status": status, "wall_time": math.nan, "steps": INT_FILL, "dt": math.nan,
            "n_particles": INT_FILL, "scalars": {}, "labels": {}, "error_status": status, "error_wall_time": math.nan,
            "viscous_treatment": status}


def read_case(path, case_id: str, config: dict | None = None):
    """The summary of a finished case file, or None unless it opens, is ``ok`` and is `case_id`.

    With `config`, the file's stored config must also equal it (canonical form).
    """
    try:
        with xr.open_dataset(path) as ds:
            a = ds.attrs
            if a.get("status") != "ok" or a.get("case_id") != case_id:
                return None
            if config is not None and canonical(yaml.safe_load(a.get("config", ""))) != canonical(config):
                return None
            return case_summary(ds)
    except Exception:  # unreadable or foreign: the case runs again
        return None


# ---------------------------------------------------------------------------------------------
# the sweep table


def param_names(keys, reserved=()) -> dict:
    """Coordinate name of each swept dotted key (see the module docstring)."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    names = {}
    for key, short in zip(keys, last):
        ok = short.isidentifier() and last.count(short) == 1 and short not in reserved
        names[key] = short if ok else key.replace(".", "__")
    return names


def _column(values):
    """A 1-D array for one swept parameter: numbers, bools, or else strings."""
    if all(isinstance(v, (bool, np.bool_)) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in values):
        return np.array(values, dtype=np.int64)
    if all(v is None or (isinstance(v, (int, float, np.number)) and not isinstance(v, (bool, np.bool_)))
           for v in values):
        return np.array([math.nan if v is None else float(v) for v in values], dtype=np.float64)
    return np.array([v if isinstance(v, str) else json.dumps(plain(v)) for v in values], dtype=object)


def sweep_dataset(case_ids, params, summaries, param_meta, attrs) -> xr.Dataset:
    """The ``sweep.nc`` dataset.

    Args:
        case_ids: ids in case-table order.
        params: dotted key -> list of that parameter's value per case.
        summaries: one `case_summary` / `pending_summary` dict per case.
        param_meta: dotted key -> (units, long_name).
        attrs: global attributes.
    """
    n = len(case_ids)
    s = summaries

    def ints(key):
        return xr.Variable("case", np.array([r[key] for r in s], dtype=np.int64))

    data = {
        "status": xr.Variable("case", np.array([r["status"] for r in s], dtype=object),
                              {"units": "1", "long_name": "case status: ok, pending or the failure reason"}),
        "wall_time": xr.Variable("case", np.array([r["wall_time"] for r in s], dtype=np.float64),
                                 {"units": "s", "long_name": "wall-clock time of the case"}),
        "steps": ints("steps"),
        "dt": xr.Variable("case", np.array([r["dt"] for r in s], dtype=np.float64),
                          {"units": "s", "long_name": "time step"}),
        "n_particles": ints("n_particles"),
        "error_wall_time": xr.Variable("case", np.array([r.get("error_wall_time", math.nan) for r in s],
                                                        dtype=np.float64),
                                       {"units": "s", "long_name": "wall-clock time of the case's error-bar "
                                                                   "companion runs (not in wall_time)"}),
        "error_status": xr.Variable("case", np.array([r.get("error_status", "unknown") for r in s], dtype=object),
                                    {"units": "1", "long_name": "error bars: ok, off (error.estimates: []) or why "
                                                                "they are NaN"}),
        "viscous_treatment": xr.Variable("case", np.array([r.get("viscous_treatment", "unknown") for r in s],
                                                          dtype=object),
                                         {"units": "1", "long_name": "time treatment of the viscous stresses the "
                                                                     "case ran with: explicit or implicit "
                                                                     "(solver.viscous, auto resolved)"}),
    }
    data["steps"].attrs.update(units="1", long_name="time steps taken")
    data["n_particles"].attrs.update(units="1", long_name="number of particles")
    for name in ("steps", "n_particles"):
        data[name].encoding["_FillValue"] = INT_FILL

    # error first, then the metrics in order of first appearance; units from the first ok case
    scalar_names = {"error": None}
    for r in s:
        scalar_names.update(dict.fromkeys(r["scalars"]))
    for name in scalar_names:
        rows = [r for r in s if name in r["scalars"]]
        source = next((r for r in rows if r["status"] == "ok"), rows[0] if rows else None)
        _, units, long_name = source["scalars"][name] if source else (None, "1", "error estimate of the case")
        values = np.array([r["scalars"].get(name, (math.nan,))[0] for r in s], dtype=np.float64)
        data[name] = xr.Variable("case", values, {"units": units, "long_name": long_name})

    # labels (strings, `CaseResult.labels`): "" where a case has none (failed, pending)
    label_names = {}
    for r in s:
        label_names.update(dict.fromkeys(r.get("labels", {})))
    for name in label_names:
        source = next(r for r in s if name in r.get("labels", {}))
        _, units, long_name = source["labels"][name]
        values = np.array([r.get("labels", {}).get(name, ("",))[0] for r in s], dtype=object)
        data[name] = xr.Variable("case", values, {"units": units, "long_name": long_name})

    names = param_names(list(params), reserved=set(data) | {"case"})
    coords = {"case": ("case", np.array(case_ids, dtype=object), {"units": "1", "long_name": "case id"})}
    for key, values in params.items():
        if len(values) != n:
            raise ValueError(f"{key}: {len(values)} values for {n} cases")
        units, long_name = param_meta.get(key, ("1", key))
        coords[names[key]] = ("case", _column(values),
                              {"config_key": key, "units": units or "1", "long_name": long_name or key})
    return xr.Dataset(data, coords=coords, attrs={"title": TITLE_SWEEP, **_global_attrs(attrs)})


#: Metrics shown in the summary table when a sweep has them (in this order: each scene's
#: `warpdfc.scenes.base.Scene.summary_metrics`, scenes in registry order), then the others.
SUMMARY_FIRST = tuple(dict.fromkeys(m for kind in kinds() for m in scene_class(kind).summary_metrics))  # once each
#: Row variables that the table leaves out (bookkeeping, not results).
SUMMARY_SKIP = ("status", "steps", "n_particles", "dt", "wall_time", "traceback", "error_wall_time",
                "viscous_treatment")
#: Shown last, when the sweep has them: a convergence study's bookkeeping (`warpdfc.study.convergence`),
#: the case's own error, its cost.
SUMMARY_LAST = ("error_vs_finest", "observed_order", "error", "wall_time")


def _is_error_bar(name: str) -> bool:
    """``M_error`` (its parts ``M_error_dt``, ``M_error_size``, observed orders ``M_order_dt``,
    ``M_order_size``): left out of the table."""
    return name.endswith(("_error", "_error_dt", "_error_size", "_order_dt", "_order_size"))


def _cell(value) -> str:
    """A table cell: numbers to 4 significant digits, anything else (an integrator's name) as text."""
    try:
        return f"{float(value):.4g}"
    except (TypeError, ValueError):
        return str(value)


def _with_bar(ds, name: str, i: int) -> str:
    """Row `i` of metric `name`, with its error bar ``M_error`` beside it where it has a finite one."""
    value = f"{float(ds[name].values[i]):.4g}"
    bar = f"{name}_error"
    if bar in ds and np.isfinite(ds[bar].values[i]):
        value += f" ± {float(ds[bar].values[i]):.2g}"
    return value


def summary_table(ds) -> str:
    """Plain-text table of a sweep: one row per case with the swept values, the scene's metrics
    (each with its error bar, ``value ± M_error``, where it has one), a convergence study's
    ``error_vs_finest`` and ``observed_order``, ``error``, ``wall_time`` and ``status`` (units in
    the header). For a print sweep this is the printability table."""
    keys = [c for c in ds.coords if ds[c].attrs.get("config_key")]
    numeric = [v for v in ds.data_vars if ds[v].dims == ("case",) and ds[v].dtype.kind in "fiu"
               and v not in SUMMARY_SKIP and v not in SUMMARY_LAST and not _is_error_bar(v)]
    metrics = [m for m in SUMMARY_FIRST if m in numeric] + [m for m in numeric if m not in SUMMARY_FIRST]
    metrics = metrics[:8] + [m for m in SUMMARY_LAST if m in ds]
    head = ["case"] + [ds[k].attrs["config_key"] for k in keys] + \
        [f"{m} [{ds[m].attrs.get('units', '')}]" for m in metrics] + ["status"]
    rows = []
    for i in range(ds.sizes["case"]):
        row = [str(ds["case"].values[i])]
        row += [_cell(ds[k].values[i]) for k in keys]
        row += [_with_bar(ds, m, i) for m in metrics]
        row.append(str(ds["status"].values[i]))
        rows.append(row)
    widths = [max(len(r[c]) for r in [head] + rows) for c in range(len(head))]
    line = lambda r: "  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(r) for r in rows]) + "\n"
