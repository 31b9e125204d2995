#!/usr/bin/python3
"""Read a cellspread result: the results.h5 that `cellspread run STUDY --out DIR` writes.

Needs h5py and numpy only. The layout it reads is described in reference/results.md.

Worked example (a short 2D droplet run: a fraction of a second):

    $ cellspread run studies/droplet2d.toml --out /tmp/drop --set time.t_end=5e-7 \\
          --set output.snapshot_interval=1e-7 --set interface.theta_young_deg=75 -q
    $ /usr/bin/python3
    >>> import sys; sys.path.insert(0, "tools")
    >>> import cellspread_results as cr
    >>> r = cr.load("/tmp/drop")              # the folder, or /tmp/drop/results.h5
    >>> r
    <cellspread result /tmp/drop/results.h5: 2D, complete, 26 series rows to t = 5e-07 s, 6 snapshots, ...>
    >>> r.dim, r.status, r.bodies
    (2, 'complete', ['cell', 'substrate'])
    >>> t, width = r.series["time"], r.series["spreading_area_m2"]
    >>> r.unit("time"), r.unit("spreading_area_m2")
    ('s', 'm^2 (m in plane strain: the contact width)')
    >>> r.parameter("interface.theta_young_deg"), r.parameter_unit("interface.theta_young_deg")
    (75.0, 'deg')
    >>> r.parameter_origin("interface.theta_young_deg")
    '--set interface.theta_young_deg=75'
    >>> r.parameters["time"]["t_end"]           # the same values as a nested dict
    5e-07
    >>> cell = r.mesh("cell")
    >>> cell.coordinates.shape, cell.topology.shape, cell.cell_type   # reference mesh
    ((321, 2), (300, 4), 'Quadrilateral')
    >>> last = r.snapshots[-1]
    >>> last.time, last.step, last.fields("cell")
    (5e-07, ..., ['coordinates', 'mcl_nodes', 'velocity'])
    >>> x = last.coordinates("cell")           # read from the file now (lazily)
    >>> displacement = x - cell.coordinates
    >>> r.code_version
    '0.1.0 (git be7035708ee0)'
    >>> r.close()                              # or: with cr.load(...) as r: ...

Errors are ResultsError exceptions with a one-line message: MissingResults (no such file, or a
folder without results.h5), NotAResult (not HDF5, not a cellspread result, a checkpoint),
StillBeingWritten (a run still going: load(path, allow_running=True) reads what it has
published so far).

From the shell, a summary of one result (exit code 2 and one line on stderr when it cannot be
read):

    /usr/bin/python3 tools/cellspread_results.py DIR [--parameters] [--allow-running]
"""

import json
import os
import sys

import numpy as np

try:
    import h5py
except ImportError:  # pragma: no cover - reported by load()
    h5py = None

__all__ = ["load", "Results", "Mesh", "Snapshot", "ResultsError", "MissingResults", "NotAResult",
           "StillBeingWritten", "RESULTS_FILE", "CHECKPOINT_FILE"]

RESULTS_FILE = "results.h5"
CHECKPOINT_FILE = "checkpoint.h5"
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"

# Units the file does not store as an attribute, from the layout the run writes
# (core/io/run_output.cpp): snapshot coordinates and velocities, the contact-line node indices, and
# the binding-mechanism series (an index into Results.binding_mechanisms).
LAYOUT_UNITS = {"coordinates": "m", "velocity": "m/s", "mcl_nodes": "- (node indices)"}
SERIES_LAYOUT_UNITS = {"dt_binding_mechanism": "- (index into binding_mechanisms)"}


class ResultsError(Exception):
    """A result that cannot be read; str(error) is one line naming the file."""


class MissingResults(ResultsError):
    """No such file or folder, or a folder without results.h5."""


class NotAResult(ResultsError):
    """A file that is not HDF5, not a cellspread result, or a checkpoint."""


class StillBeingWritten(ResultsError):
    """A result whose run is still going (status "running") or has not published yet."""


def _text(value):
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def _python(value):
    """An HDF5 attribute as a plain Python value: str, bool (the file's int8 0/1), int, float, or a
    list of floats (an empty list for HDF5's null dataspace)."""
    if isinstance(value, (bytes, str)):
        return _text(value)
    if h5py is not None and isinstance(value, h5py.Empty):
        return []
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "SUO":
            return [_text(v) for v in value.ravel()]
        return [_python(v) for v in value.ravel()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        # Booleans are stored as int8 holding 0 or 1 (core/io/hdf5.hpp); integers as int64.
        return bool(value) if value.dtype == np.int8 else int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _attributes(obj):
    return {name: _python(value) for name, value in obj.attrs.items()}


def _split_key(key):
    section, dot, name = key.partition(".")
    if not dot or not section or not name:
        raise KeyError(f"{key!r}: expected section.key, e.g. time.t_end")
    return section, name


class Mesh:
    """A body's reference mesh (/mesh/<body>): as built at t = 0, before any deformation."""

    def __init__(self, name, group):
        self.name = name
        self.coordinates = group["coordinates"][()] if "coordinates" in group else None  # N x dim, m
        self.topology = group["topology"][()] if "topology" in group else None  # E x 2^dim node indices
        attributes = _attributes(group)
        shape_dim = self.coordinates.shape[1] if self.coordinates is not None and self.coordinates.ndim == 2 else 0
        self.dim = int(attributes.get("dim", shape_dim))
        self.node_count = int(attributes.get("node_count", len(self.coordinates) if self.coordinates is not None else 0))
        self.element_count = int(attributes.get("element_count", len(self.topology) if self.topology is not None else 0))
        self.cell_type = _text(group["topology"].attrs.get("cell_type", "")) if "topology" in group else ""
        self.lumped_mass = group["lumped_mass"][()] if "lumped_mass" in group else None  # kg (kg/m in 2D)
        self.face_sets = {k: v[()] for k, v in group["face_sets"].items()} if "face_sets" in group else {}
        self.node_sets = {k: v[()] for k, v in group["node_sets"].items()} if "node_sets" in group else {}

    @property
    def reference(self):
        """The reference node positions (the same array as coordinates), m."""
        return self.coordinates

    @property
    def connectivity(self):
        """The elements' node indices (the same array as topology), VTK node order."""
        return self.topology

    def __repr__(self):
        return (f"<mesh {self.name}: {self.dim}D, {self.node_count} nodes, {self.element_count} "
                f"{self.cell_type or 'elements'}>")


class Snapshot:
    """One /snapshots/NNNNNN group: its time and step are read at load, the fields when asked."""

    def __init__(self, results, name, group):
        self._results = results
        self.name = name
        self.index = int(name)
        self.path = "/snapshots/" + name
        self.time = float(group.attrs["time"]) if "time" in group.attrs else float("nan")  # s
        self.step = int(group.attrs["step"]) if "step" in group.attrs else None
        self.bodies = sorted(k for k in group.keys() if isinstance(group[k], h5py.Group))

    def _group(self, body):
        f = self._results._handle()
        path = f"{self.path}/{body}"
        if path not in f:
            raise KeyError(f"snapshot {self.name} has no body {body!r} (bodies: {', '.join(self.bodies)})")
        return f[path]

    def fields(self, body="cell"):
        """The names of the datasets this snapshot holds for a body."""
        return sorted(self._group(body).keys())

    def field(self, body, name):
        """One field as a numpy array: nodal fields N x components, element fields E (x components)."""
        group = self._group(body)
        if name not in group:
            raise KeyError(f"snapshot {self.name} {body}: no field {name!r} (fields: {', '.join(sorted(group.keys()))})")
        return group[name][()]

    def field_unit(self, body, name):
        """The field's unit: its `units` attribute, else the layout's (coordinates m, velocity m/s)."""
        group = self._group(body)
        if name in group and "units" in group[name].attrs:
            return _text(group[name].attrs["units"])
        if name in LAYOUT_UNITS:
            return LAYOUT_UNITS[name]
        raise KeyError(f"snapshot {self.name} {body}/{name}: no unit stored")

    def coordinates(self, body="cell"):
        return self.field(body, "coordinates")

    def velocity(self, body="cell"):
        return self.field(body, "velocity")

    def __repr__(self):
        return f"<snapshot {self.name}: t = {self.time:.6g} s, step {self.step}, bodies {', '.join(self.bodies)}>"


class Results:
    """A loaded results.h5 (see load()). The file stays open for the snapshots' fields until
    close() (or the end of a `with` block)."""

    def __init__(self, path, f):
        self.path = path
        self.folder = os.path.dirname(path)
        self._file = f
        self.provenance = _attributes(f["provenance"])
        self.status = _text(self.provenance.get("status", ""))
        self.series = {name: f["series/" + name][()] for name in f["series"].keys()}
        self._series_attributes = {name: _attributes(f["series/" + name]) for name in f["series"].keys()}
        self.parameters = {s: _attributes(f["parameters/" + s]) for s in f["parameters"].keys()}
        self._units = {s: _attributes(f["units/" + s]) for s in f["units"].keys()} if "units" in f else {}
        self._origins = {s: _attributes(f["origins/" + s]) for s in f["origins"].keys()} if "origins" in f else {}
        self.derived = _attributes(f["derived"]) if "derived" in f else {}
        self._report_text = _text(f["report"].attrs["json"]) if "report" in f and "json" in f["report"].attrs else None
        self._meshes = {name: Mesh(name, f["mesh/" + name]) for name in f["mesh"].keys()} if "mesh" in f else {}
        names = sorted(f["snapshots"].keys()) if "snapshots" in f else []
        self.snapshots = [Snapshot(self, name, f["snapshots/" + name]) for name in names]
        self.dim = self._dimension()

    # --- the file -------------------------------------------------------------------------------
    def _handle(self):
        if self._file is None or not self._file.id.valid:
            raise ResultsError(f"{self.path}: closed (load it again to read snapshot fields)")
        return self._file

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _dimension(self):
        for mesh in self._meshes.values():
            if mesh.dim:
                return mesh.dim
        dim = self.parameters.get("mesh", {}).get("dim")
        if dim:
            return int(dim)
        for snapshot in self.snapshots:
            for body in snapshot.bodies:
                group = self._file[f"{snapshot.path}/{body}"]
                if "coordinates" in group and group["coordinates"].ndim == 2:
                    return int(group["coordinates"].shape[1])
        return 0

    # --- status and provenance ------------------------------------------------------------------
    @property
    def complete(self):
        return self.status == "complete"

    @property
    def code_version(self):
        """'0.1.0 (git be7035708ee0)', ' dirty' added for a build from a modified tree."""
        version = _text(self.provenance.get("version", "?"))
        git = _text(self.provenance.get("git_hash", ""))
        dirty = " dirty" if self.provenance.get("git_dirty") else ""
        return f"{version} (git {git}{dirty})" if git else version

    @property
    def code_versions(self):
        """Every code version that wrote this run, oldest first (more than one when a checkpoint was
        resumed by another version)."""
        text = self.provenance.get("code_versions")
        return [line for line in _text(text).split("\n") if line] if text else [self.code_version]

    @property
    def overrides(self):
        """The --set assignments the run was started with, in order."""
        return [s for s in _text(self.provenance.get("overrides", "")).split("\n") if s]

    @property
    def report(self):
        """The study report (`cellspread params --json`) the run stored, as a dict; {} if absent."""
        return json.loads(self._report_text) if self._report_text else {}

    # --- series ---------------------------------------------------------------------------------
    @property
    def rows(self):
        """The number of rows of /series/time."""
        return int(self.series["time"].shape[0]) if "time" in self.series else 0

    def unit(self, name):
        """A series' unit: its `units` attribute as stored ("m^2 (m in plane strain: the contact width)"
        keeps the note), or the layout's for the one series stored without (dt_binding_mechanism)."""
        if name not in self.series:
            raise KeyError(f"no series {name!r} (series: {', '.join(sorted(self.series))})")
        stored = self._series_attributes[name].get("units")
        if stored is not None:
            return _text(stored)
        if name in SERIES_LAYOUT_UNITS:
            return SERIES_LAYOUT_UNITS[name]
        raise KeyError(f"series {name!r}: no unit stored")

    def columns(self, name):
        """Column names of a 2-D series: energy_stored_by_term_J's terms, cell_extent_m's and cell_centroid_m's axes."""
        if name not in self.series:
            raise KeyError(f"no series {name!r}")
        stored = self._series_attributes[name].get("columns")
        if stored:
            return _text(stored).split(",")
        if self.series[name].ndim == 2:
            return list("xyz"[: self.series[name].shape[1]]) if name in ("cell_extent_m", "cell_centroid_m") else \
                [str(i) for i in range(self.series[name].shape[1])]
        return []

    @property
    def binding_mechanisms(self):
        """The names /series/dt_binding_mechanism indexes (written when the run ends)."""
        text = self._series_attributes.get("dt_binding_mechanism", {}).get("mechanisms", "")
        return [s for s in _text(text).split(",") if s]

    # --- parameters -----------------------------------------------------------------------------
    def parameter(self, key):
        """A resolved parameter by 'section.key' (e.g. 'time.t_end'), in the unit parameter_unit gives."""
        return self._lookup(self.parameters, key, "not in", "/parameters", text=False)

    def parameter_unit(self, key):
        return self._lookup(self._units, key, "no unit in", "/units")

    def parameter_origin(self, key):
        """Where the value came from: 'study.toml:12', '--set ...', 'default' or 'derived from ...'."""
        return self._lookup(self._origins, key, "no origin in", "/origins")

    def _lookup(self, table, key, missing, group, text=True):
        section, name = _split_key(key)
        try:
            value = table[section][name]
        except KeyError:
            raise KeyError(f"{key}: {missing} {self.path}'s {group}") from None
        return _text(value) if text else value

    # --- meshes and snapshots -------------------------------------------------------------------
    @property
    def bodies(self):
        return sorted(self._meshes)

    def mesh(self, body="cell"):
        if body not in self._meshes:
            raise KeyError(f"no mesh {body!r} in {self.path} (bodies: {', '.join(self.bodies) or 'none'})")
        return self._meshes[body]

    @property
    def snapshot_times(self):
        return np.array([s.time for s in self.snapshots])

    def snapshot_at(self, time):
        """The snapshot nearest to `time` (s)."""
        if not self.snapshots:
            raise KeyError(f"{self.path}: no snapshots")
        return min(self.snapshots, key=lambda s: abs(s.time - time))

    # --- text -----------------------------------------------------------------------------------
    def _end_text(self):
        if not self.rows:
            return "no series rows"
        return f"{self.rows} series rows to t = {self.series['time'][-1]:.6g} s"

    def __repr__(self):
        bodies = ", ".join(f"{m.name} ({m.node_count} nodes, {m.element_count} elements)" for m in self._meshes.values())
        return (f"<cellspread result {self.path}: {self.dim}D, {self.status}, {self._end_text()}, "
                f"{len(self.snapshots)} snapshots, bodies {bodies or 'none'}, cellspread {self.code_version}>")

    def summary(self, parameters=False):
        """A few lines for a person: what ran, how it ended, what the file holds."""
        p = self.provenance
        lines = [f"file        {self.path}",
                 f"study       {_text(p.get('study_source', '?'))}" + (f"  ({_text(p['study_title'])})" if p.get("study_title") else ""),
                 f"overrides   {'; '.join(self.overrides) or '(none)'}",
                 f"status      {self.status}",
                 f"code        cellspread {' -> '.join(self.code_versions)}, {_text(p.get('build_type', '?'))} build, "
                 f"{p.get('threads', '?')} threads",
                 f"created     {_text(p.get('created_utc', '?'))}"]
        if "wall_seconds" in p:
            lines.append(f"cost        {p.get('steps', '?')} steps, {float(p['wall_seconds']):.4g} s wall, "
                         f"peak {float(p.get('peak_rss_MiB', float('nan'))):.4g} MiB")
        lines.append(f"dimension   {self.dim}D")
        for mesh in self._meshes.values():
            lines.append(f"mesh        {mesh.name}: {mesh.node_count} nodes, {mesh.element_count} {mesh.cell_type or 'elements'}")
        lines.append(f"series      {self._end_text()}"
                     + (f" (binding step limits: {', '.join(self.binding_mechanisms)})" if self.binding_mechanisms else ""))
        width = max((len(n) for n in self.series), default=0)
        for name in sorted(self.series):
            values = self.series[name]
            last = values[-1] if values.shape[0] else None
            shown = "-" if last is None else (np.array2string(np.asarray(last), precision=5) if values.ndim > 1
                                              else f"{last:.6g}")
            try:
                unit = self.unit(name)
            except KeyError:
                unit = "?"
            lines.append(f"  {name:<{width}}  {str(values.shape):<10}  last {shown:<24}  {unit}")
        if self.snapshots:
            times = ", ".join(f"{s.time:.4g}" for s in self.snapshots[:12]) + (" ..." if len(self.snapshots) > 12 else "")
            lines.append(f"snapshots   {len(self.snapshots)} at t = {times} s")
            last = self.snapshots[-1]
            for body in last.bodies:
                lines.append(f"  {body}: {', '.join(last.fields(body))}")
        if parameters:
            lines.append("parameters")
            for section in sorted(self.parameters):
                for name, value in self.parameters[section].items():
                    key = f"{section}.{name}"
                    unit = self._units.get(section, {}).get(name, "?")
                    origin = self._origins.get(section, {}).get(name, "")
                    lines.append(f"  {key:<40} {str(value):<24} {unit:<8} {origin}")
        return "\n".join(lines)


def _sweep_cases(folder):
    try:
        names = sorted(os.listdir(folder))
    except OSError:
        return []
    return [n for n in names if os.path.isfile(os.path.join(folder, n, RESULTS_FILE))]


def _resolve(path):
    """The results.h5 a path names (a file, or a run folder holding one)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MissingResults(f"{path}: no such file or folder")
    if not os.path.isdir(path):
        return path
    candidate = os.path.join(path, RESULTS_FILE)
    if os.path.isfile(candidate):
        return candidate
    try:
        entries = os.listdir(path)
    except OSError as error:
        raise MissingResults(f"{path}: cannot list the folder ({error.strerror})") from None
    working = sorted(e for e in entries if e.startswith(".results.h5.work."))
    if working:
        raise StillBeingWritten(f"{path}: a run is starting here: no {RESULTS_FILE} published yet (working file {working[0]})")
    cases = _sweep_cases(path)
    if cases:
        shown = ", ".join(cases[:6]) + (", ..." if len(cases) > 6 else "")
        raise MissingResults(f"{path}: no {RESULTS_FILE} in this folder, but its sub-folders hold one each "
                             f"(a sweep's cases?): load one, e.g. {os.path.join(path, cases[0])} ({shown})")
    if CHECKPOINT_FILE in entries:
        raise MissingResults(f"{path}: no {RESULTS_FILE}, only {CHECKPOINT_FILE} (what `cellspread run --resume` continues)")
    raise MissingResults(f"{path}: no {RESULTS_FILE} in this folder")


def write_whole(path, text):
    """Writes text to path as one replacement (a temporary file renamed over it): a reader, or a
    report that includes the file, never sees half of it."""
    partial = f"{path}.tmp.{os.getpid()}"
    with open(partial, "w", encoding="utf-8") as handle:
        handle.write(text)
    os.replace(partial, path)


def load(path, allow_running=False):
    """Loads a result folder or results.h5. Raises ResultsError subclasses with a one-line message:
    MissingResults, NotAResult, StillBeingWritten (status "running"; allow_running=True reads the
    rows and snapshots the run has published so far)."""
    if h5py is None:
        raise ResultsError("h5py is not installed (apt-get install python3-h5py)")
    file_path = _resolve(path)
    try:
        with open(file_path, "rb") as handle:
            signature = handle.read(8)
    except OSError as error:
        raise MissingResults(f"{file_path}: cannot read ({error.strerror})") from None
    if signature != HDF5_SIGNATURE:
        raise NotAResult(f"{file_path}: not an HDF5 file, so not a cellspread result")
    try:
        f = h5py.File(file_path, "r")
    except OSError as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        hint = " (a process holds it open for writing: set HDF5_USE_FILE_LOCKING=FALSE to read it anyway)" \
            if "lock" in reason.lower() else ""
        raise NotAResult(f"{file_path}: cannot open it as HDF5: {reason}{hint}") from None
    try:
        if "checkpoint" in f:
            raise NotAResult(f"{file_path}: a cellspread checkpoint (what `cellspread run --resume` continues "
                             f"from), not results: load the {RESULTS_FILE} beside it")
        missing = [g for g in ("series", "parameters", "provenance") if g not in f or not isinstance(f[g], h5py.Group)]
        if not missing and "status" not in f["provenance"].attrs:
            missing.append("provenance status")
        if missing:
            raise NotAResult(f"{file_path}: not a cellspread result (no /{', /'.join(missing)})")
        status = _text(f["provenance"].attrs["status"])
        if status == "running" and not allow_running:
            rows = f["series/time"].shape[0] if "time" in f["series"] else 0
            end = f" to t = {f['series/time'][-1]:.6g} s" if rows else ""
            raise StillBeingWritten(f"{file_path}: still being written (status \"running\", {rows} series rows{end} "
                                    "published so far); load(path, allow_running=True) reads them")
        return Results(file_path, f)
    except ResultsError:
        f.close()
        raise
    except (KeyError, OSError, ValueError) as error:
        f.close()
        raise NotAResult(f"{file_path}: not a readable cellspread result ({str(error).splitlines()[0]})") from None


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(description="Print a summary of a cellspread result (results.h5).")
    parser.add_argument("path", help="a run folder or its results.h5")
    parser.add_argument("--parameters", action="store_true", help="also list every resolved parameter with unit and origin")
    parser.add_argument("--allow-running", action="store_true", help="read a run that is still going")
    args = parser.parse_args(argv)
    try:
        with load(args.path, allow_running=args.allow_running) as results:
            print(results.summary(parameters=args.parameters))
    except ResultsError as error:
        print(f"cellspread_results: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
