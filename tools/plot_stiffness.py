#!/usr/bin/python3
"""Figs. 10-12 of Fan & Li from the stiffness sweep (studies/fig10_12_stiffness*.toml).

    /usr/bin/python3 tools/plot_stiffness.py paper/data/fig10_12 paper/figures

SWEEP is the sweep's output folder (one sub-folder per case with its results.h5). Writes into OUT:
  fig10_area_stiffness.png  A/A0 against t/t0 (A0 = 78.54 um^2, t0 = 20 us) for substrates I, II,
                            III (solid) and the one-factor-at-a-time variants (dashed);
  fig11_final_shapes.png    side views (x-z) of the cell's outer surface at the last snapshot of
                            I, II, III, with the substrate's top;
  fig12_order_parameter.png cos(theta-bar) of the director on horizontal cuts 1500, 1000, 500 nm
                            above the cell's base (rows; the base rests ~0.6 um above the
                            substrate's top on the adhesion well) for I, II, III (columns), from the element
                            field `order_parameter` of the last snapshot with finite values
                            (each element the plane crosses drawn as its section; the number
                            of elements per cut printed); a run without the director gets a
                            panel that says so.
Missing cases are left out (and named on stderr), so a partial sweep still draws. What it cannot
draw it refuses with one line on stderr and exit code 2: a SWEEP that is not a folder or holds one
run's results.h5 instead of case folders, a sweep with no case results at all, and 2D cases
(the figures are of the 3D scene).
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import ResultsError, load  # noqa: E402

T0_S = 20e-6                  # the paper's time unit t0 (Sec. 3.1)
A0_M2 = np.pi * (5e-6) ** 2   # the paper's area unit A0 = 78.54 um^2 (5 um cell radius)
E0_PA = 20e3                  # Eq. 49-51's base Young's modulus
SUBSTRATES = ["I", "II", "III"]
SUBSTRATE_COLOUR = {"I": "tab:blue", "II": "tab:green", "III": "tab:red"}
# One factor at a time: (case, label, colour of the substrate whose changed factor it shares).
VARIANTS = [
    ("E_I_eps_II", r"E = 2 $E_0$, $\varepsilon_{II}$ (stiffness alone)", "tab:blue"),
    ("E_III_eps_II", r"E = 10 $E_0$, $\varepsilon_{II}$ (stiffness alone)", "tab:red"),
    ("E_II_eps_I", r"E = 5 $E_0$, $\varepsilon_{I}$ (adhesion alone)", "tab:cyan"),
    ("E_II_eps_III", r"E = 5 $E_0$, $\varepsilon_{III}$ (adhesion alone)", "tab:orange"),
]
CUT_HEIGHTS_M = [1500e-9, 1000e-9, 500e-9]
# The eight corners of a hex8's six faces (the library's local numbering: bottom 0-3, top 4-7).
HEX_FACES = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]


def decode(value):
    return value.decode() if isinstance(value, bytes) else value


def read_case(folder):
    """The series, parameters and last snapshot of one case, or None without results.h5. Raises
    cellspread_results.ResultsError (one line) for a file that is not a readable result."""
    path = os.path.join(folder, "results.h5")
    if not os.path.isfile(path):
        return None
    with load(path, allow_running=True) as results:
        series = dict(results.series)
        # A run still being written may have one series a row ahead of another: use the common rows.
        rows = min(series["time"].size, series["spreading_area_m2"].size)
        series["time"], series["spreading_area_m2"] = series["time"][:rows], series["spreading_area_m2"][:rows]
        if not results.snapshots:
            raise ResultsError(f"{path}: no snapshots")

        def body_coordinates(snapshot, body):
            return snapshot.coordinates(body) if body in snapshot.bodies else None

        last = results.snapshots[-1]
        snapshot = {"time": last.time, "coordinates": last.coordinates("cell"),
                    "substrate": body_coordinates(last, "substrate")}
        # Fig. 12's snapshot: the last one whose order parameter is finite (a failed run's final
        # snapshot holds NaN element fields when an element was already inverted).
        director_snapshot = None
        for s in reversed(results.snapshots):
            if "order_parameter" not in s.fields("cell"):
                break
            values = s.field("cell", "order_parameter")
            if np.all(np.isfinite(values)):
                director_snapshot = {"time": s.time, "coordinates": s.coordinates("cell"), "order_parameter": values,
                                     "substrate": body_coordinates(s, "substrate")}
                break
        snapshot["order_parameter"] = None if director_snapshot is None else director_snapshot["order_parameter"]
        topology = results.mesh("cell").topology
        # The substrate's top surface: the nodes at the reference mesh's highest z.
        top_nodes = None
        if "substrate" in results.bodies and results.mesh("substrate").coordinates is not None:
            reference = results.mesh("substrate").coordinates
            top_nodes = np.nonzero(reference[:, -1] >= reference[:, -1].max() - 1e-12)[0]
        return {"series": series, "parameters": results.parameters, "snapshot": snapshot,
                "director_snapshot": director_snapshot, "topology": topology, "substrate_top_nodes": top_nodes,
                "status": results.status, "dim": results.dim, "path": results.path}


def director_enabled(case):
    nematic = case["parameters"].get("nematic", {})
    enabled = nematic.get("enabled", True)
    return bool(enabled) and case["snapshot"]["order_parameter"] is not None


def boundary_faces(topology):
    """The quads of a hex8 mesh that belong to one element only: the outer surface."""
    count = {}
    for element in topology:
        for face in HEX_FACES:
            quad = tuple(int(element[i]) for i in face)
            key = tuple(sorted(quad))
            count.setdefault(key, [0, quad])[0] += 1
    return np.array([quad for n, quad in count.values() if n == 1])


def substrate_top(case, snapshot=None):
    """Height of the substrate's top near the axis (within 1 um), m; 0 without a substrate."""
    substrate = (snapshot or case["snapshot"])["substrate"]
    if substrate is None:
        return 0.0
    near = np.hypot(substrate[:, 0], substrate[:, 1]) < 1e-6
    return float(substrate[near, 2].max() if near.any() else substrate[:, 2].max())


def substrate_profile(case, band_m=0.3e-6):
    """The substrate's top surface in the x-z plane, um: its top nodes within band_m of y = 0,
    sorted by x; None without a substrate."""
    substrate, nodes = case["snapshot"]["substrate"], case.get("substrate_top_nodes")
    if substrate is None or nodes is None:
        return None
    top = substrate[nodes]
    top = top[np.abs(top[:, 1]) < band_m]
    if len(top) < 2:
        return None
    top = top[np.argsort(top[:, 0])]
    return np.column_stack([top[:, 0], top[:, 2]]) * 1e6


def cell_base(snapshot, radius_m=1.0e-6):
    """Height of the cell's bottom near the axis (lowest cell node within radius_m of it), m: the
    cell rests on the adhesion well a gap g ~ 0.6 um above the substrate's top (g* = 0.637 um)."""
    x = snapshot["coordinates"]
    near = np.hypot(x[:, 0], x[:, 1]) < radius_m
    return float(x[near, 2].min() if near.any() else x[:, 2].min())


def failed_note(case):
    """' (failed at 0.18 t0)' for a run that did not complete, '' otherwise."""
    if case["status"] == "complete":
        return ""
    return " (%s at %.2f t$_0$)" % (case["status"].split(":")[0], case["series"]["time"][-1] / T0_S)


def mark_end(ax, case, colour):
    """An x at the last row of a run that did not complete."""
    if case["status"] != "complete":
        s = case["series"]
        ax.plot(s["time"][-1] / T0_S, s["spreading_area_m2"][-1] / A0_M2, "x", color=colour, ms=9, mew=2)


def figure10(cases, out):
    fig, ax = plt.subplots(figsize=(6.8, 4.6), constrained_layout=True)
    actin_on = None
    for name in SUBSTRATES:
        case = cases.get(name)
        if case is None:
            continue
        s = case["series"]
        e = float(case["parameters"]["substrate"]["youngs_modulus"])
        eps = float(case["parameters"]["adhesion"]["epsilon"])
        ax.plot(s["time"] / T0_S, s["spreading_area_m2"] / A0_M2, color=SUBSTRATE_COLOUR[name], lw=2,
                label=r"%s: E = %g $E_0$, $\varepsilon$ = %.1e J" % (name, e / E0_PA, eps) + failed_note(case))
        mark_end(ax, case, SUBSTRATE_COLOUR[name])
        actin_on = float(case["parameters"].get("interface", {}).get("actin_on_time", 8e-6)) / T0_S
    for name, label, colour in VARIANTS:
        case = cases.get(name)
        if case is None:
            continue
        s = case["series"]
        ax.plot(s["time"] / T0_S, s["spreading_area_m2"] / A0_M2, color=colour, lw=1.3, ls="--",
                label=label + failed_note(case))
        mark_end(ax, case, colour)
    if actin_on is not None:
        ax.axvline(actin_on, color="0.5", lw=0.8, ls=":")
        ax.text(actin_on, 0.97, " actin on", color="0.4", fontsize=8, va="top", transform=ax.get_xaxis_transform())
    ax.set_xlabel(r"time $t/t_0$  ($t_0$ = 20 $\mu$s)")
    ax.set_ylabel(r"spreading area $A/A_0$  ($A_0$ = 78.54 $\mu$m$^2$)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.set_title("Fig. 10: spreading area on substrates I, II, III (dashed: one factor at a time)", fontsize=10)
    ax.legend(fontsize=7.5, loc="lower right")
    fig.savefig(os.path.join(out, "fig10_area_stiffness.png"), dpi=150)
    plt.close(fig)


def figure11(cases, out):
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8), constrained_layout=True)
    for ax, name in zip(axes, SUBSTRATES):
        case = cases.get(name)
        ax.set_xlabel(r"$x$ ($\mu$m)")
        ax.set_xlim(-10, 10)
        ax.set_aspect("equal")
        if case is None:
            ax.set_ylim(0, 11)
            ax.text(0.5, 0.5, "no run", transform=ax.transAxes, ha="center")
            continue
        x = case["snapshot"]["coordinates"] * 1e6
        faces = boundary_faces(case["topology"])
        quads = x[faces]                          # (faces, 4, 3)
        normal = np.cross(quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-30
        # The viewer looks along +y: draw the faces that look at it, far ones first, lit from the
        # viewer's upper left, so the projection reads as a shaded 3D body.
        facing = normal[:, 1] < 0
        order = np.argsort(-quads[facing, :, 1].mean(axis=1))
        light = np.array([-0.4, -0.8, 0.45]) / np.linalg.norm([-0.4, -0.8, 0.45])
        shade = np.clip(normal[facing] @ light, 0.0, 1.0)[order]
        polygons = quads[facing][order][:, :, [0, 2]]
        colours = plt.cm.Greens(0.35 + 0.6 * shade)
        ax.add_collection(PolyCollection(polygons, facecolors=colours, edgecolors="0.25", linewidths=0.2))
        top = substrate_top(case) * 1e6
        profile = substrate_profile(case)
        if profile is None:
            ax.axhline(top, color="0.3", lw=2)
            ax.fill_between([-12, 12], top - 2, top, color="0.85", zorder=0)
        else:
            # The substrate's top in the x-z plane (a soft substrate is dimpled under the cell).
            ax.plot(profile[:, 0], profile[:, 1], color="0.3", lw=2)
            ax.fill_between(profile[:, 0], top - 2, profile[:, 1], color="0.85", zorder=0)
        ax.set_xlim(-10, 10)
        ax.set_ylim(top - 1, top + 10)
        ax.set_aspect("equal")
        area = case["series"]["spreading_area_m2"][-1] / A0_M2
        ax.set_title("%s (E = %g E$_0$): t/t$_0$ = %.2f, A/A$_0$ = %.2f%s"
                     % (name, float(case["parameters"]["substrate"]["youngs_modulus"]) / E0_PA,
                        case["snapshot"]["time"] / T0_S, area,
                        "" if case["status"] == "complete" else "\n(run %s: last good state)" % case["status"].split(":")[0]),
                     fontsize=9)
    axes[0].set_ylabel(r"$z$ ($\mu$m)")
    fig.suptitle("Fig. 11: final shapes (side view of the cell's outer surface; grey: the substrate, its top in the "
                 "x-z plane)", fontsize=10)
    fig.savefig(os.path.join(out, "fig11_final_shapes.png"), dpi=150)
    plt.close(fig)


# The twelve edges of a hex8 (the library's local numbering: bottom 0-3, top 4-7).
HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


def plane_sections(corners, z):
    """The sections of hex8 elements by the plane at height z: for each element its edges cross,
    the polygon (x, y) of the crossing points ordered by angle about their mean. Returns
    (element indices, polygons)."""
    elements, polygons = [], []
    lowest, highest = corners[:, :, 2].min(axis=1), corners[:, :, 2].max(axis=1)
    for e in np.nonzero((lowest <= z) & (highest >= z))[0]:
        points = []
        for a, b in HEX_EDGES:
            za, zb = corners[e, a, 2], corners[e, b, 2]
            if (za - z) * (zb - z) < 0 or (za == z) != (zb == z):
                s = (z - za) / (zb - za) if zb != za else 0.0
                points.append(corners[e, a, :2] + s * (corners[e, b, :2] - corners[e, a, :2]))
        if len(points) < 3:
            continue
        points = np.array(points)
        centre = points.mean(axis=0)
        order = np.argsort(np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0]))
        elements.append(e)
        polygons.append(points[order])
    return np.array(elements, dtype=int), polygons


def figure12(cases, out):
    """cos(theta-bar) on the cuts: each element the plane crosses drawn as its section, coloured by
    the element's value on one symmetric scale shared by the nine panels (+- the largest |value|
    shown: the coarse quick runs stay far inside [-1, 1]). Prints how many elements each cut crosses."""
    panels, gaps = {}, {}
    for name in SUBSTRATES:
        case = cases.get(name)
        snapshot = case.get("director_snapshot") if case is not None else None
        if case is None or snapshot is None or not director_enabled(case):
            continue
        corners = snapshot["coordinates"][case["topology"]]      # (elements, 8, 3)
        values = np.asarray(snapshot["order_parameter"]).reshape(len(corners), -1)[:, 0]
        top, base = substrate_top(case, snapshot), cell_base(snapshot)
        gaps[name] = base - top
        for height in CUT_HEIGHTS_M:
            # Above the cell's base, not the substrate's top: the cell floats g ~ 0.6 um above the
            # substrate on the adhesion well, so a cut 500 nm above the substrate would lie in the gap
            # (measured: 16 contact-line elements only). The paper's cell touches its substrate.
            z = base + height
            elements, polygons = plane_sections(corners, z)
            panels[name, height] = (elements, polygons, values[elements])
            print(f"plot_stiffness: Fig. 12 {name}, cut {round(height * 1e9)} nm above the cell base (z = "
                  f"{z * 1e6:.3f} um, gap to the substrate {(base - top) * 1e9:.0f} nm) at "
                  f"t/t0 = {snapshot['time'] / T0_S:.3f}: {len(elements)} elements crossed"
                  + (f", cos(theta-bar) {values[elements].min():+.4f} .. {values[elements].max():+.4f}, "
                     f"mean {values[elements].mean():+.4f}" if len(elements) else ""))
    largest = max([float(np.abs(v).max()) for _, _, v in panels.values() if len(v)] + [0.0])
    # A round limit just above the largest |value| (1, 2 or 5 x 10^k), at most 1.
    limit = 1.0
    if largest > 0:
        decade = 10.0 ** np.floor(np.log10(largest))
        limit = min(1.0, next(m * decade for m in (1, 2, 5, 10) if m * decade >= largest))
    fig, axes = plt.subplots(3, 3, figsize=(10.5, 10), constrained_layout=True, sharex=True, sharey=True)
    mappable = None
    for column, name in enumerate(SUBSTRATES):
        case = cases.get(name)
        snapshot = case.get("director_snapshot") if case is not None else None
        for row, height in enumerate(CUT_HEIGHTS_M):
            ax = axes[row, column]
            ax.set_aspect("equal")
            ax.set_xlim(-9, 9)
            ax.set_ylim(-9, 9)
            ax.grid(alpha=0.25)
            if row == 2:
                ax.set_xlabel(r"$x$ ($\mu$m)")
            if column == 0:
                ax.set_ylabel("%d nm above the cell base\n" % round(height * 1e9) + r"$y$ ($\mu$m)")
            if row == 0:
                title = "substrate %s" % name
                if case is not None and snapshot is not None:
                    title += " (E = %g E$_0$), t/t$_0$ = %.2f" % (
                        float(case["parameters"]["substrate"]["youngs_modulus"]) / E0_PA, snapshot["time"] / T0_S)
                    if name in gaps:
                        title += "\nbase %.0f nm above the substrate" % (gaps[name] * 1e9)
                    if case["status"] != "complete":
                        title += "\n(run %s; last finite snapshot)" % case["status"].split(":")[0]
                ax.set_title(title, fontsize=9)
            if case is None:
                ax.text(0.5, 0.5, "no run", transform=ax.transAxes, ha="center")
                continue
            if (name, height) not in panels:
                ax.text(0.5, 0.5, "no director in this run\n(nematic.enabled = false)", transform=ax.transAxes,
                        ha="center", va="center", fontsize=9, color="tab:red")
                continue
            elements, polygons, values = panels[name, height]
            if not len(elements):
                ax.text(0.5, 0.5, "no element at this height", transform=ax.transAxes, ha="center", fontsize=9)
                continue
            mappable = PolyCollection([p * 1e6 for p in polygons], array=values, cmap="coolwarm",
                                      edgecolors="0.3", linewidths=0.3)
            mappable.set_clim(-limit, limit)
            ax.add_collection(mappable)
            ax.text(0.03, 0.03, "%d elements" % len(elements), transform=ax.transAxes, fontsize=8, color="0.2")
    if mappable is not None:
        fig.colorbar(mappable, ax=axes, shrink=0.6,
                     label=r"order parameter $\cos\bar\theta = \bar{p}\cdot n$ (-), scale $\pm$%g" % limit)
    fig.suptitle(r"Fig. 12: $\cos\bar\theta$ (Eq. 46) on horizontal cuts 1500, 1000, 500 nm above the cell's base "
                 "(each element's section coloured by its value)", fontsize=10)
    fig.savefig(os.path.join(out, "fig12_order_parameter.png"), dpi=130)
    plt.close(fig)


def refuse(reason):
    """What this script cannot draw: one line on stderr, exit code 2."""
    print(f"plot_stiffness: {reason}", file=sys.stderr)
    return 2


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    sweep, out = argv[1], argv[2]
    names = SUBSTRATES + [v[0] for v in VARIANTS]
    if not os.path.isdir(sweep):
        return refuse(f"{sweep}: no such folder" if not os.path.exists(sweep) else
                      f"{sweep}: a file, not the sweep's folder (one sub-folder per case: {', '.join(names)})")
    if os.path.isfile(os.path.join(sweep, "results.h5")):
        return refuse(f"{sweep} holds one run's results.h5, not a sweep: give the stiffness sweep's folder "
                      f"(studies/fig10_12_stiffness*.toml; one sub-folder per case: {', '.join(names)})")
    cases, notes = {}, []
    for name in names:
        try:
            case = read_case(os.path.join(sweep, name))
        except ResultsError as error:
            notes.append(f"case {name} left out: {error}")
            continue
        if case is None:
            notes.append(f"no results for case {name} in {sweep}")
            continue
        if case["status"] != "complete":
            notes.append(f"case {name} status '{case['status']}'")
        cases[name] = case
    if not cases:
        unreadable = [n for n in notes if " left out: " in n]
        return refuse(f"{sweep}: no case of the stiffness sweep has results ({', '.join(names)}): nothing to draw"
                      + (f" ({unreadable[0]}{' ...' if len(unreadable) > 1 else ''})" if unreadable else ""))
    # Figs. 10-12 are of the 3D scene: side views of hex8 surfaces, horizontal cuts, A / (pi r^2).
    flat = [f"{name} ({case['dim']}D)" for name, case in cases.items() if case["dim"] != 3]
    if flat:
        return refuse(f"{sweep}: case {', '.join(flat)} {'is' if len(flat) == 1 else 'are'} not 3D: Figs. 10-12 are "
                      "drawn from the 3D stiffness sweep (studies/fig10_12_stiffness*.toml)")
    for note in notes:
        print(f"plot_stiffness: {note}", file=sys.stderr)
    os.makedirs(out, exist_ok=True)
    plt.rcParams.update({"font.size": 10})
    figure10(cases, out)
    figure11(cases, out)
    figure12(cases, out)
    print(f"plot_stiffness: {len(cases)} cases drawn into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
