#!/usr/bin/python3
"""tools/cellspread_results.py against a real result: a tiny 2D droplet run (a fraction of a second).

    /usr/bin/python3 tests/test_results_loader.py CELLSPREAD SCRATCH

CELLSPREAD is the cellspread binary, SCRATCH a folder for this test's runs (created; the test's
own sub-folder is removed when every check passes). Exit code 0 when every check passes, 1 when
one fails, 77 (CTest's SKIP_RETURN_CODE) when this Python has no h5py or numpy.

What it checks: the loader's values against what h5py reads from the same file (series, rows,
units, meshes, snapshots) and against known facts of the run (2D, status complete, the
parameters `cellspread params --json` resolves for the same study and overrides, the --set
override and its origin, the snapshot instants, the code version); its one-line errors for a
missing path, a non-HDF5 file, a foreign HDF5 file, a checkpoint and a run still being written;
the command-line summary; that tools/plot_spreading.py refuses a 2D result (exit 2); and that
tools/plot_traction.py draws the run's traction (U per snapshot as stored) and refuses a free drop;
that tools/plot_beyond.py tables the run as a crawl2d case (its travel as the series has it) and
refuses a folder without runs.
"""

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
except ImportError as missing:  # the CTest entry is skipped, not failed
    print(f"test_results_loader: skipped: {missing}", file=sys.stderr)
    sys.exit(77)

SOURCE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOOLS = os.path.join(SOURCE, "tools")
sys.path.insert(0, TOOLS)
import cellspread_results as cr  # noqa: E402

STUDY = os.path.join(SOURCE, "studies", "droplet2d.toml")
T_END = 5e-7
SNAPSHOT_INTERVAL = 1e-7
OVERRIDES = [f"time.t_end={T_END:g}", f"output.snapshot_interval={SNAPSHOT_INTERVAL:g}", "interface.theta_young_deg=75"]

CELLSPREAD = None
WORK = None
RUN = None


SET_ARGUMENTS = [a for assignment in OVERRIDES for a in ("--set", assignment)]


def run_study():
    """The run every test reads: droplet2d to 0.5 us, a snapshot every 0.1 us, 75 deg asked."""
    folder = os.path.join(WORK, "drop")
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="passive")
    result = subprocess.run([CELLSPREAD, "run", STUDY, "--out", folder, "-q"] + SET_ARGUMENTS,
                            capture_output=True, text=True, env=env, timeout=120)
    if result.returncode != 0:
        raise RuntimeError(f"cellspread run failed ({result.returncode}): {result.stderr.strip()}")
    return folder


def one_line(test, error):
    text = str(error)
    test.assertTrue(text, "empty message")
    test.assertNotIn("\n", text, "the message must be one line")
    return text


class Loader(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.folder = RUN
        cls.path = os.path.join(RUN, "results.h5")
        cls.r = cr.load(cls.folder)
        cls.f = h5py.File(cls.path, "r")

    @classmethod
    def tearDownClass(cls):
        cls.r.close()
        cls.f.close()

    def test_folder_and_file_load_the_same(self):
        with cr.load(self.path) as by_file:
            self.assertEqual(by_file.path, self.r.path)
            self.assertEqual(by_file.rows, self.r.rows)
        self.assertEqual(os.path.realpath(self.r.path), os.path.realpath(self.path))

    def test_dimension_bodies_and_meshes(self):
        self.assertEqual(self.r.dim, 2)
        self.assertEqual(self.r.bodies, ["cell", "substrate"])
        for body in self.r.bodies:
            mesh = self.r.mesh(body)
            group = self.f["mesh/" + body]
            np.testing.assert_array_equal(mesh.coordinates, group["coordinates"][()])
            np.testing.assert_array_equal(mesh.topology, group["topology"][()])
            self.assertEqual(mesh.coordinates.shape, (int(group.attrs["node_count"]), 2))
            self.assertEqual(mesh.topology.shape, (int(group.attrs["element_count"]), 4))  # quads in 2D
            self.assertEqual((mesh.dim, mesh.cell_type), (2, "Quadrilateral"))
            self.assertIs(mesh.reference, mesh.coordinates)
            self.assertIs(mesh.connectivity, mesh.topology)
            self.assertEqual(sorted(mesh.node_sets), sorted(group["node_sets"].keys()))
            self.assertEqual(mesh.lumped_mass.shape, (mesh.node_count,))
        self.assertIn("outer", self.r.mesh("cell").face_sets)
        with self.assertRaises(KeyError):
            self.r.mesh("nucleus")

    def test_series_are_what_the_file_holds(self):
        self.assertEqual(sorted(self.r.series), sorted(self.f["series"].keys()))
        rows = self.f["series/time"].shape[0]
        self.assertEqual(self.r.rows, rows)
        self.assertGreater(rows, 2)
        for name, values in self.r.series.items():
            stored = self.f["series/" + name][()]
            np.testing.assert_array_equal(values, stored, err_msg=name)
            self.assertEqual(values.shape[0], rows, name)  # every series one row per record
        time = self.r.series["time"]
        self.assertEqual(time[0], 0.0)
        self.assertAlmostEqual(time[-1] / T_END, 1.0, places=9)  # the loop lands on t_end
        self.assertTrue(np.all(np.diff(time) > 0))
        self.assertEqual(int(self.r.series["step"][-1]), self.r.provenance["steps"])
        self.assertEqual(self.r.series["cell_extent_m"].shape, (rows, 2))
        self.assertEqual(self.r.columns("cell_extent_m"), ["x", "y"])
        terms = self.r.columns("energy_stored_by_term_J")
        self.assertEqual(len(terms), self.r.series["energy_stored_by_term_J"].shape[1])
        self.assertIn("adhesion", terms)
        codes = self.r.series["dt_binding_mechanism"]
        self.assertTrue(self.r.binding_mechanisms)
        self.assertTrue(np.all((codes >= 0) & (codes < len(self.r.binding_mechanisms))))

    def test_every_series_has_a_unit(self):
        without = []
        for name in self.r.series:
            unit = self.r.unit(name)
            self.assertIsInstance(unit, str)
            self.assertTrue(unit, name)
            stored = self.f["series/" + name].attrs.get("units")
            if stored is None:
                without.append(name)
            else:
                self.assertEqual(unit, stored if isinstance(stored, str) else stored.decode(), name)
        # At most the binding-mechanism index is stored without a units attribute (its names are
        # in its attribute "mechanisms"); the loader gives it the layout's unit.
        self.assertLessEqual(set(without), {"dt_binding_mechanism"})
        self.assertEqual((self.r.unit("time"), self.r.unit("contact_radius_m"), self.r.unit("energy_kinetic_J")),
                         ("s", "m", "J"))
        with self.assertRaises(KeyError):
            self.r.unit("no_such_series")

    def test_parameters_are_the_studys(self):
        result = subprocess.run([CELLSPREAD, "params", STUDY, "--json"] + SET_ARGUMENTS,
                                capture_output=True, text=True, timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        report = json.loads(result.stdout)
        # Every parameter the study resolves is in the file, and the file holds no other.
        self.assertEqual(sorted(f"{s}.{k}" for s, values in self.r.parameters.items() for k in values),
                         sorted(f"{s}.{k}" for s, values in report["parameters"].items() for k in values))
        for section, values in report["parameters"].items():
            for key, expected in values.items():
                name = f"{section}.{key}"
                got = self.r.parameter(name)
                self.assertEqual(got, self.r.parameters[section][key])
                if isinstance(expected, bool) or isinstance(expected, str):
                    self.assertEqual(got, expected, name)
                    self.assertIs(type(got), type(expected), name)
                elif isinstance(expected, list):
                    np.testing.assert_allclose(got, expected, rtol=1e-9, err_msg=name)
                else:
                    self.assertAlmostEqual(got, expected, delta=1e-9 * abs(expected), msg=name)
                self.assertEqual(self.r.parameter_unit(name), report["units"][name], name)
        # The --set override, its value and where it came from.
        self.assertEqual(self.r.parameter("interface.theta_young_deg"), 75.0)
        self.assertEqual(self.r.parameter_unit("interface.theta_young_deg"), "deg")
        self.assertEqual(self.r.parameter_origin("interface.theta_young_deg"), "--set interface.theta_young_deg=75")
        self.assertEqual(self.r.parameter("time.t_end"), T_END)
        self.assertEqual(self.r.parameters["mesh"]["dim"], 2)
        self.assertIs(self.r.parameter("nematic.enabled"), False)
        self.assertEqual(self.r.parameter("output.snapshot_times"), [])
        self.assertEqual(self.r.parameter_origin("time.t_end"), "--set " + OVERRIDES[0])
        self.assertEqual(self.r.overrides, OVERRIDES)
        # The study report the run stored is the same report.
        self.assertEqual(self.r.report["parameters"]["interface"]["theta_young_deg"], 75)
        with self.assertRaises(KeyError):
            self.r.parameter("time.no_such_key")
        with self.assertRaises(KeyError):
            self.r.parameter("t_end")

    def test_status_and_provenance(self):
        self.assertEqual(self.r.status, "complete")
        self.assertTrue(self.r.complete)
        version = subprocess.run([CELLSPREAD, "--version"], capture_output=True, text=True, timeout=30).stdout.strip()
        self.assertIn(self.r.provenance["version"], version)
        self.assertTrue(self.r.code_version.startswith(self.r.provenance["version"] + " (git "))
        self.assertEqual(self.r.code_versions, [self.r.code_version])
        self.assertEqual(self.r.provenance["study_source"], STUDY)
        self.assertIsInstance(self.r.provenance["git_dirty"], bool)
        self.assertEqual(self.r.provenance["snapshots"], len(self.r.snapshots))
        text = repr(self.r)
        self.assertIn("2D", text)
        self.assertIn("complete", text)
        self.assertNotIn("\n", text)

    def test_snapshots(self):
        expected = np.arange(0.0, T_END + 0.5 * SNAPSHOT_INTERVAL, SNAPSHOT_INTERVAL)
        np.testing.assert_allclose(self.r.snapshot_times, expected, rtol=1e-9, atol=1e-18)
        self.assertEqual([s.name for s in self.r.snapshots], sorted(self.f["snapshots"].keys()))
        steps = [s.step for s in self.r.snapshots]
        self.assertEqual(steps, sorted(steps))
        self.assertEqual(steps[-1], self.r.provenance["steps"])
        first, last = self.r.snapshots[0], self.r.snapshots[-1]
        self.assertEqual(last.bodies, ["cell", "substrate"])
        self.assertEqual(last.fields("cell"), ["coordinates", "mcl_nodes", "velocity"])
        for body in last.bodies:
            np.testing.assert_array_equal(last.coordinates(body), self.f[f"snapshots/{last.name}/{body}/coordinates"][()])
            np.testing.assert_array_equal(last.velocity(body), self.f[f"snapshots/{last.name}/{body}/velocity"][()])
            self.assertEqual(last.coordinates(body).shape, self.r.mesh(body).coordinates.shape)
            # At t = 0 the bodies are their reference meshes.
            np.testing.assert_array_equal(first.coordinates(body), self.r.mesh(body).coordinates)
        self.assertEqual(last.field_unit("cell", "coordinates"), "m")
        self.assertEqual(last.field_unit("cell", "velocity"), "m/s")
        self.assertIs(self.r.snapshot_at(0.96 * T_END), last)
        with self.assertRaises(KeyError):
            last.field("cell", "director")  # the director is off in this study


class Errors(unittest.TestCase):
    def assert_refused(self, path, kind, *words, **options):
        with self.assertRaises(kind) as caught:
            cr.load(path, **options)
        text = one_line(self, caught.exception)
        self.assertIn(str(path), text)
        for word in words:
            self.assertIn(word, text)
        return text

    def test_missing_path_and_empty_folder(self):
        self.assert_refused(os.path.join(WORK, "no-such-run"), cr.MissingResults, "no such file")
        empty = os.path.join(WORK, "empty")
        os.makedirs(empty, exist_ok=True)
        self.assert_refused(empty, cr.MissingResults, "no results.h5")

    def test_not_a_result(self):
        text_file = os.path.join(WORK, "notes.h5")
        with open(text_file, "w") as handle:
            handle.write("not HDF5\n")
        self.assert_refused(text_file, cr.NotAResult, "not an HDF5 file")
        foreign = os.path.join(WORK, "foreign.h5")
        with h5py.File(foreign, "w") as f:
            f["data"] = np.arange(3)
        self.assert_refused(foreign, cr.NotAResult, "not a cellspread result")
        checkpoint = os.path.join(WORK, "checkpoint_like.h5")
        shutil.copy(os.path.join(RUN, "results.h5"), checkpoint)
        with h5py.File(checkpoint, "a") as f:
            f.create_group("checkpoint")
            f["provenance"].attrs["status"] = "checkpoint"
        self.assert_refused(checkpoint, cr.NotAResult, "checkpoint")

    def test_still_being_written(self):
        running = os.path.join(WORK, "running")
        os.makedirs(running, exist_ok=True)
        shutil.copy(os.path.join(RUN, "results.h5"), os.path.join(running, "results.h5"))
        with h5py.File(os.path.join(running, "results.h5"), "a") as f:
            f["provenance"].attrs["status"] = "running"
        self.assert_refused(running, cr.StillBeingWritten, "still being written", "allow_running=True")
        with cr.load(running, allow_running=True) as r:
            self.assertEqual(r.status, "running")
            self.assertFalse(r.complete)
            self.assertGreater(r.rows, 0)
        starting = os.path.join(WORK, "starting")
        os.makedirs(starting, exist_ok=True)
        open(os.path.join(starting, ".results.h5.work.12345"), "w").close()
        self.assert_refused(starting, cr.StillBeingWritten, "no results.h5 published yet")

    def test_closed_results_say_so(self):
        r = cr.load(RUN)
        snapshot = r.snapshots[-1]
        r.close()
        with self.assertRaises(cr.ResultsError) as caught:
            snapshot.coordinates("cell")
        self.assertIn("closed", one_line(self, caught.exception))


class CommandLine(unittest.TestCase):
    def run_tool(self, *arguments):
        return subprocess.run([sys.executable] + list(arguments), capture_output=True, text=True, timeout=120)

    def test_summary(self):
        result = self.run_tool(os.path.join(TOOLS, "cellspread_results.py"), RUN, "--parameters")
        self.assertEqual(result.returncode, 0, result.stderr)
        for text in ("status      complete", "dimension   2D", "spreading_area_m2", "interface.theta_young_deg",
                     "--set interface.theta_young_deg=75", "snapshots   6 at t = 0, 1e-07"):
            self.assertIn(text, result.stdout)

    def test_summary_of_a_missing_run_is_one_line(self):
        result = self.run_tool(os.path.join(TOOLS, "cellspread_results.py"), os.path.join(WORK, "no-such-run"))
        self.assertEqual(result.returncode, 2)
        self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)
        self.assertIn("no such file or folder", result.stderr)

    def test_plot_spreading_refuses_a_2d_result(self):
        if importlib.util.find_spec("matplotlib") is None:
            self.skipTest("no matplotlib")
        out = os.path.join(WORK, "figures")
        result = self.run_tool(os.path.join(TOOLS, "plot_spreading.py"), os.path.join(RUN, "results.h5"), out)
        self.assertEqual(result.returncode, 2, result.stdout + result.stderr)
        lines = result.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        self.assertIn("2D result", lines[0])
        self.assertEqual(result.stdout, "")
        self.assertFalse(os.path.exists(os.path.join(out, "fig9a_area.png")))

    def test_plot_traction_draws_the_top_and_its_energy(self):
        if importlib.util.find_spec("matplotlib") is None:
            self.skipTest("no matplotlib")
        out = os.path.join(WORK, "traction")
        result = self.run_tool(os.path.join(TOOLS, "plot_traction.py"), RUN, out)
        self.assertEqual(result.returncode, 0, result.stderr)
        for name in ("traction_map.png", "traction_energy.png"):
            self.assertGreater(os.path.getsize(os.path.join(out, name)), 1000, name)
        rows = [line.split() for line in result.stdout.splitlines() if not line.startswith("#")]
        self.assertEqual(len(rows), 6)  # one per snapshot: t, U, F_x, F_z
        self.assertEqual(float(rows[0][1]), 0.0)  # nothing has moved at t = 0: U = 0
        with h5py.File(os.path.join(RUN, "results.h5"), "r") as f:
            last = f["snapshots"][sorted(f["snapshots"].keys())[-1]]["substrate"]
            # printed to 6 significant digits: half a unit of the 6th
            self.assertAlmostEqual(float(rows[-1][1]), float(last["traction_energy_J"][0]),
                                   delta=5e-6 * abs(float(last["traction_energy_J"][0])))

    def test_plot_traction_refuses_a_run_without_substrate(self):
        if importlib.util.find_spec("matplotlib") is None:
            self.skipTest("no matplotlib")
        folder = os.path.join(WORK, "free")
        env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="passive")
        run = subprocess.run([CELLSPREAD, "run", os.path.join(SOURCE, "studies", "free_drop2d.toml"), "--out", folder,
                              "-q", "--set", "time.t_end=1e-8"], capture_output=True, text=True, env=env, timeout=120)
        self.assertEqual(run.returncode, 0, run.stderr)
        result = self.run_tool(os.path.join(TOOLS, "plot_traction.py"), folder, os.path.join(WORK, "free_traction"))
        self.assertEqual(result.returncode, 2)
        self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)
        self.assertIn("no substrate", result.stderr)
        self.assertFalse(os.path.exists(os.path.join(WORK, "free_traction")))

    def test_plot_beyond_tables_a_case_and_refuses_an_empty_folder(self):
        if importlib.util.find_spec("matplotlib") is None:
            self.skipTest("no matplotlib")
        data = os.path.join(WORK, "beyond_data")
        os.makedirs(os.path.join(data, "crawl2d"), exist_ok=True)
        shutil.copytree(RUN, os.path.join(data, "crawl2d", "a000"), dirs_exist_ok=True)
        out = os.path.join(WORK, "beyond_figures")
        result = self.run_tool(os.path.join(TOOLS, "plot_beyond.py"), data, out)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertGreater(os.path.getsize(os.path.join(out, "beyond_crawl.png")), 1000)
        with open(os.path.join(out, "beyond.md")) as handle:
            table = handle.read()
        with h5py.File(os.path.join(RUN, "results.h5"), "r") as f:
            x = f["series/cell_centroid_m"][:, 0]
        rows = [line for line in table.splitlines() if line.startswith("| a000 |")]
        self.assertEqual(len(rows), 1, table)
        # the travel column, printed to 3 significant digits (um): half a unit of the 3rd
        travel_um = float(rows[0].split("|")[3])
        self.assertAlmostEqual(travel_um, (x[-1] - x[0]) * 1e6, delta=5e-3 * abs(x[-1] - x[0]) * 1e6 + 1e-12)
        self.assertIn("durotaxis2d: no runs", table)
        empty = os.path.join(WORK, "beyond_empty")
        os.makedirs(empty, exist_ok=True)
        refused = self.run_tool(os.path.join(TOOLS, "plot_beyond.py"), empty, os.path.join(WORK, "beyond_nothing"))
        self.assertEqual(refused.returncode, 2)
        self.assertEqual(len(refused.stderr.strip().splitlines()), 1, refused.stderr)
        self.assertFalse(os.path.exists(os.path.join(WORK, "beyond_nothing")))


def main(argv):
    global CELLSPREAD, WORK, RUN
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    CELLSPREAD = os.path.abspath(argv[1])
    scratch = os.path.abspath(argv[2])
    if not os.access(CELLSPREAD, os.X_OK):
        print(f"test_results_loader: {CELLSPREAD}: not an executable", file=sys.stderr)
        return 1
    os.makedirs(scratch, exist_ok=True)
    WORK = tempfile.mkdtemp(prefix="results_loader.", dir=scratch)
    try:
        RUN = run_study()
    except (RuntimeError, subprocess.TimeoutExpired) as error:
        print(f"test_results_loader: {error}", file=sys.stderr)
        return 1
    suite = unittest.defaultTestLoader.loadTestsFromModule(sys.modules[__name__])
    outcome = unittest.TextTestRunner(verbosity=2).run(suite)
    if outcome.wasSuccessful():
        shutil.rmtree(WORK, ignore_errors=True)
        return 0
    print(f"test_results_loader: failed; its files are kept in {WORK}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
