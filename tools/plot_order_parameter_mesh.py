#!/usr/bin/python3
"""Fig. 12 against the mesh: cos(theta-bar) (Eq. 46) and the dipole (Eq. 43) of the 3D scene on
cell meshes n = 10, 14, 18 (studies/fig12_mesh.toml).

    /usr/bin/python3 tools/plot_order_parameter_mesh.py OUT SWEEP

SWEEP is the sweep's output folder (`cellspread run studies/fig12_mesh.toml -o SWEEP`, one
sub-folder per case). In the continuum the scene is a swirl-free spread of revolution, its dipole
m = -h x s azimuthal and the material axis meridional, so cos(theta-bar) = 0 everywhere (the twin
verifies it: verification case axisymmetric_order_parameter_vanishes); whatever the 3D mesh shows
is discretisation. Per case, at its last snapshot, on the cuts 1500, 1000, 500 nm above the cell's
base (tools/plot_stiffness.py's, each element the plane crosses weighted by its section's area):
  rms    the root mean square of cos(theta-bar) (all of it discretisation),
  m4     the amplitude of its four-fold azimuthal part, 2 |sum w c exp(-4 i phi)| (the
         cube-sphere's symmetry), phi the section centre's azimuth about the cell's axis,
  max    the largest |cos(theta-bar)|,
  |p|    the mean dipole magnitude and p.e_theta its mean azimuthal component, Pa (the physical
         observables: non-zero in the continuum);
and over the whole cell the volume-weighted rms of cos(theta-bar) and the |m|-weighted mean of
|cos(theta-bar)| (the tilt of the dipole that carries the stress). Each is followed from mesh to
mesh with its ratio and the observed order ln(a_coarse / a_fine) / ln(n_fine / n_coarse) (positive:
shrinking with h). Writes OUT/fig12_mesh.png (the 1000 nm cut of every mesh on one scale, the
amplitudes against n, the radial profiles of p.e_theta and |p|) and OUT/fig12_mesh.md (the table),
and OUT/fig12_mesh.json (the whole-cell and per-cut measures per mesh, for tools/make_report.py's
claims table), and prints the table. Refuses with one line on stderr and exit code 2, writing nothing: a SWEEP that
is not a folder, no 3D case with the director in it.
"""

import json
import math
import os
import sys

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import ResultsError, load  # noqa: E402
from plot_stiffness import CUT_HEIGHTS_M, cell_base, plane_sections  # noqa: E402

T0_S = 20e-6  # the paper's time unit t0 (Sec. 3.1)
MODE = 4      # the cube-sphere's azimuthal symmetry


def refuse(reason):
    print(f"plot_order_parameter_mesh: {reason}", file=sys.stderr)
    sys.exit(2)


def polygon_area(points):
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))


def hex_volumes(corners):
    """Volumes of hex8 elements (corners (elements, 8, 3)) by the six-tetrahedra split of each."""
    tets = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
    volume = np.zeros(len(corners))
    for a, b, c, d in tets:
        volume += np.abs(np.einsum("ij,ij->i", corners[:, b] - corners[:, a],
                                   np.cross(corners[:, c] - corners[:, a], corners[:, d] - corners[:, a]))) / 6.0
    return volume


def read_case(folder):
    """The last snapshot's element fields and geometry, or None (with the reason on stderr)."""
    try:
        result = load(folder)
    except ResultsError as error:
        print(f"plot_order_parameter_mesh: {folder}: {error}", file=sys.stderr)
        return None
    with result:
        if result.dim != 3:
            return None
        snapshot = result.snapshots[-1]
        if "order_parameter" not in snapshot.fields("cell") or "dipole" not in snapshot.fields("cell"):
            return None
        topology = np.asarray(result.mesh("cell").topology)
        x = np.asarray(snapshot.coordinates("cell"))
        return {
            "n": int(result.parameter("mesh.cell_core_cells")),
            "layers": int(result.parameter("mesh.cell_shell_layers")),
            "time": float(snapshot.time),
            "status": result.status,
            "x": x,
            "corners": x[topology],
            "c": np.asarray(snapshot.field("cell", "order_parameter"), dtype=float).reshape(len(topology), -1)[:, 0],
            "dipole": np.asarray(snapshot.field("cell", "dipole"), dtype=float).reshape(len(topology), 3),
        }


def measure(case):
    """The cut and whole-cell measures of one case (see the module comment)."""
    corners, c, dipole = case["corners"], case["c"], case["dipole"]
    axis = case["x"][:, :2].mean(axis=0)
    base = cell_base({"coordinates": case["x"]})
    volume = hex_volumes(corners)
    weight = volume / volume.sum()
    magnitude = np.linalg.norm(dipole, axis=1)
    whole = {"rms": math.sqrt(float(np.sum(weight * c * c))),
             "tilt": float(np.sum(weight * magnitude * np.abs(c)) / np.sum(weight * magnitude))}
    cuts = {}
    for height in CUT_HEIGHTS_M:
        elements, polygons = plane_sections(corners, base + height)
        if not len(elements):
            cuts[height] = None
            continue
        area = np.array([polygon_area(p) for p in polygons])
        w = area / area.sum()
        centre = np.array([p.mean(axis=0) for p in polygons]) - axis
        phi = np.arctan2(centre[:, 1], centre[:, 0])
        radius = np.hypot(centre[:, 0], centre[:, 1])
        values = c[elements]
        e_theta = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
        azimuthal = np.sum(dipole[elements, :2] * e_theta, axis=1)
        cuts[height] = {
            "elements": len(elements), "polygons": polygons, "values": values, "radius": radius,
            "azimuthal": azimuthal, "magnitude": magnitude[elements],
            "rms": math.sqrt(float(np.sum(w * values * values))),
            "m4": 2.0 * abs(complex(np.sum(w * values * np.exp(-1j * MODE * phi)))),
            "max": float(np.abs(values).max()),
            "p": float(np.sum(w * magnitude[elements])),
            "p_theta": float(np.sum(w * azimuthal)),
        }
    return whole, cuts


def order(coarse, fine, n_coarse, n_fine):
    if coarse <= 0 or fine <= 0:
        return float("nan")
    return math.log(coarse / fine) / math.log(n_fine / n_coarse)


def table(cases, measures):
    lines = ["| quantity | " + " | ".join(f"n = {c['n']}/{c['layers']}" for c in cases) + " | " +
             " | ".join(f"order {a['n']}->{b['n']}" for a, b in zip(cases, cases[1:])) + " |",
             "|---" * (1 + len(cases) + len(cases) - 1) + "|"]

    def row(label, values, with_order=True):
        cells = [f"{v:.4f}" if isinstance(v, float) and not math.isnan(v) else "-" for v in values]
        orders = []
        for (a, b), (va, vb) in zip(zip(cases, cases[1:]), zip(values, values[1:])):
            ok = with_order and isinstance(va, float) and isinstance(vb, float)
            orders.append(f"{order(va, vb, a['n'], b['n']):+.2f}" if ok else "-")
        lines.append(f"| {label} | " + " | ".join(cells) + " | " + " | ".join(orders) + " |")

    row("whole cell: rms cos(theta-bar)", [m[0]["rms"] for m in measures])
    row("whole cell: |m|-weighted mean |cos(theta-bar)|", [m[0]["tilt"] for m in measures])
    for height in CUT_HEIGHTS_M:
        label = f"{round(height * 1e9)} nm"
        cut = [m[1][height] for m in measures]
        row(f"{label}: elements crossed", [float(x["elements"]) if x else float("nan") for x in cut], False)
        row(f"{label}: rms cos(theta-bar)", [x["rms"] if x else float("nan") for x in cut])
        row(f"{label}: four-fold amplitude m4", [x["m4"] if x else float("nan") for x in cut])
        row(f"{label}: largest abs cos(theta-bar)", [x["max"] if x else float("nan") for x in cut], False)
        row(f"{label}: mean abs p (Pa)", [x["p"] if x else float("nan") for x in cut], False)
        row(f"{label}: mean p.e_theta (Pa)", [x["p_theta"] if x else float("nan") for x in cut], False)
    return lines


def radial_profile(radius, values, edges):
    index = np.digitize(radius, edges) - 1
    centres, means = [], []
    for b in range(len(edges) - 1):
        inside = index == b
        if inside.any():
            centres.append(0.5 * (edges[b] + edges[b + 1]))
            means.append(float(values[inside].mean()))
    return np.array(centres), np.array(means)


def draw(cases, measures, out):
    count = len(cases)
    fig = plt.figure(figsize=(4.0 * max(count, 3), 8.2), constrained_layout=True)
    grid = fig.add_gridspec(2, max(count, 3))
    mappable = None
    middle = CUT_HEIGHTS_M[1]
    for column, (case, (_, cuts)) in enumerate(zip(cases, measures)):
        ax = fig.add_subplot(grid[0, column])
        ax.set_aspect("equal")
        ax.set_xlim(-9, 9)
        ax.set_ylim(-9, 9)
        ax.set_xlabel(r"$x$ ($\mu$m)")
        ax.set_ylabel(r"$y$ ($\mu$m)")
        cut = cuts[middle]
        ax.set_title(f"n = {case['n']}/{case['layers']}, {round(middle * 1e9)} nm above the base, "
                     f"t/t$_0$ = {case['time'] / T0_S:.2f}", fontsize=9)
        if cut is None:
            ax.text(0.5, 0.5, "no element at this height", transform=ax.transAxes, ha="center")
            continue
        centre = case["x"][:, :2].mean(axis=0)
        mappable = PolyCollection([(p - centre) * 1e6 for p in cut["polygons"]], array=cut["values"], cmap="coolwarm",
                                  edgecolors="0.3", linewidths=0.2)
        mappable.set_clim(-1.0, 1.0)
        ax.add_collection(mappable)
        ax.text(0.03, 0.03, f"rms {cut['rms']:.3f}, m4 {cut['m4']:.3f}", transform=ax.transAxes, fontsize=8)
    if mappable is not None:
        fig.colorbar(mappable, ax=fig.axes[:count], shrink=0.8, label=r"$\cos\bar\theta$ (-): 0 in the continuum")
    n = np.array([c["n"] for c in cases], dtype=float)
    ax = fig.add_subplot(grid[1, 0])
    styles = {1500e-9: "o-", 1000e-9: "s-", 500e-9: "^-"}
    for height in CUT_HEIGHTS_M:
        rms = [m[1][height]["rms"] if m[1][height] else np.nan for m in measures]
        m4 = [m[1][height]["m4"] if m[1][height] else np.nan for m in measures]
        ax.loglog(n, rms, styles[height], color="tab:blue", label=f"rms, {round(height * 1e9)} nm")
        ax.loglog(n, m4, styles[height], color="tab:red", mfc="none", label=f"m4, {round(height * 1e9)} nm")
    ax.loglog(n, [m[0]["rms"] for m in measures], "k*-", label="rms, whole cell")
    ax.loglog(n, measures[0][0]["rms"] * n[0] / n, "k:", label=r"$\propto h$")
    ax.set_xlabel("cell core cells n (h ~ 1/n)")
    ax.set_ylabel(r"$\cos\bar\theta$ measure (-)")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xticks(n)
    ax.set_xticklabels([str(int(v)) for v in n])
    ax.legend(fontsize=6.5, ncol=2)
    ax.set_title("discretisation in cos(theta-bar) against the mesh", fontsize=9)
    edges = np.linspace(0.0, 9e-6, 19)
    for index, (key, label) in enumerate([("azimuthal", r"$\mathbf{p}\cdot\mathbf{e}_\theta$ (Pa)"),
                                          ("magnitude", r"$|\mathbf{p}|$ (Pa)")]):
        ax = fig.add_subplot(grid[1, 1 + index])
        for case, (_, cuts), colour in zip(cases, measures, ["tab:blue", "tab:orange", "tab:green", "tab:red"]):
            for height, style in zip(CUT_HEIGHTS_M, ["-", "--", ":"]):
                cut = cuts[height]
                if cut is None:
                    continue
                r, v = radial_profile(cut["radius"], cut[key], edges)
                ax.plot(r * 1e6, v, style, color=colour, label=f"n = {case['n']}, {round(height * 1e9)} nm")
        ax.set_xlabel(r"$r$ ($\mu$m)")
        ax.set_ylabel(label)
        ax.set_title(f"radial profile of {label.split(' (')[0]} on the cuts", fontsize=9)
        ax.grid(alpha=0.3)
        if index == 0:
            ax.legend(fontsize=6, ncol=2)
    fig.suptitle(r"Fig. 12 against the mesh: $\cos\bar\theta$ (Eq. 46) should vanish; the dipole's azimuthal "
                 r"part is the observable", fontsize=10)
    fig.savefig(os.path.join(out, "fig12_mesh.png"), dpi=120)
    plt.close(fig)


def main(argv):
    if len(argv) != 3:
        refuse("usage: plot_order_parameter_mesh.py OUT SWEEP")
    out, sweep = argv[1], argv[2]
    if not os.path.isdir(sweep):
        refuse(f"{sweep}: not a folder")
    cases = []
    for name in sorted(os.listdir(sweep)):
        folder = os.path.join(sweep, name)
        if os.path.isfile(os.path.join(folder, "results.h5")):
            case = read_case(folder)
            if case is not None:
                cases.append(case)
    if not cases:
        refuse(f"{sweep}: no 3D case with the director (fields order_parameter and dipole)")
    cases.sort(key=lambda c: c["n"])
    measures = [measure(c) for c in cases]
    lines = table(cases, measures)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "fig12_mesh.md"), "w") as handle:
        handle.write("# Fig. 12 against the mesh: cos(theta-bar) and the dipole on n = " +
                     ", ".join(str(c["n"]) for c in cases) + "\n\n")
        handle.write("Written by tools/plot_order_parameter_mesh.py from `cellspread run studies/fig12_mesh.toml` "
                     f"(last snapshot, t/t0 = {cases[-1]['time'] / T0_S:.2f}). cos(theta-bar) is 0 in the continuum: "
                     "every value below is discretisation. Order: ln(a_coarse / a_fine) / ln(n_fine / n_coarse), "
                     "positive when the measure shrinks with h.\n\n")
        handle.write("\n".join(lines) + "\n")
    with open(os.path.join(out, "fig12_mesh.json"), "w") as handle:
        json.dump([{"n": case["n"], "t_over_t0": case["time"] / T0_S, "rms_whole_cell": whole["rms"],
                    "cuts": {f"{round(h * 1e9)}": None if cut is None else
                             {"rms": cut["rms"], "m4": cut["m4"], "mean_abs_p_Pa": cut["p"]}
                             for h, cut in cuts.items()}}
                   for case, (whole, cuts) in zip(cases, measures)], handle, indent=1)
    draw(cases, measures, out)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
