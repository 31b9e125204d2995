#!/usr/bin/python3
"""Figs. 10-12 of Fan & Li from the stiffness sweep (studies/fig10_12_stiffness*.toml).

    /usr/bin/python3 tools/plot_stiffness.py paper/data/fig10_12 paper/figures

SWEEP is the sweep's output folder (one sub-folder per case with its results.h5). Writes into OUT:
  fig10_area_stiffness.png  A/A0 against t/t0 (A0 = 78.54 um^2, t0 = 20 us) for substrates I, II,
                            III (solid) and the one-factor-at-a-time variants (dashed);
  fig11_final_shapes.png    side views (x-z) of the cell's outer surface at the last snapshot of
                            I, II, III, with the substrate's top;
  fig12_order_parameter.png cos(theta-bar) of the director on horizontal cuts 1500, 1000, 500 nm
                            above the substrate (rows) for I, II, III (columns), from the element
                            field `order_parameter` of the last snapshot; a run without the
                            director gets a panel that says so.
Missing cases are left out (and named on stderr), so a partial sweep still draws.
"""

import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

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
    """The series, parameters and last snapshot of one case, or None without results.h5."""
    path = os.path.join(folder, "results.h5")
    if not os.path.isfile(path):
        return None
    with h5py.File(path, "r") as f:
        series = {name: f["series/" + name][()] for name in f["series"].keys()}
        # A run still being written may have one series a row ahead of another: use the common rows.
        rows = min(series["time"].size, series["spreading_area_m2"].size)
        series["time"], series["spreading_area_m2"] = series["time"][:rows], series["spreading_area_m2"][:rows]
        parameters = {section: dict(f["parameters/" + section].attrs) for section in f["parameters"].keys()}
        names = sorted(f["snapshots"].keys())
        last = f["snapshots/" + names[-1]]
        cell = last["cell"]
        snapshot = {"time": float(last.attrs["time"]), "coordinates": cell["coordinates"][()],
                    "order_parameter": cell["order_parameter"][()] if "order_parameter" in cell else None,
                    "substrate": last["substrate/coordinates"][()] if "substrate" in last else None}
        topology = f["mesh/cell/topology"][()]
        status = decode(f["provenance"].attrs.get("status", b""))
    return {"series": series, "parameters": parameters, "snapshot": snapshot, "topology": topology, "status": status}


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


def substrate_top(case):
    """Height of the substrate's top near the axis (within 1 um), m; 0 without a substrate."""
    substrate = case["snapshot"]["substrate"]
    if substrate is None:
        return 0.0
    near = np.hypot(substrate[:, 0], substrate[:, 1]) < 1e-6
    return float(substrate[near, 2].max() if near.any() else substrate[:, 2].max())


def figure10(cases, out):
    fig, ax = plt.subplots(figsize=(6.8, 4.6), constrained_layout=True)
    for name in SUBSTRATES:
        case = cases.get(name)
        if case is None:
            continue
        s = case["series"]
        e = float(case["parameters"]["substrate"]["youngs_modulus"])
        eps = float(case["parameters"]["adhesion"]["epsilon"])
        ax.plot(s["time"] / T0_S, s["spreading_area_m2"] / A0_M2, color=SUBSTRATE_COLOUR[name], lw=2,
                label=r"%s: E = %g $E_0$, $\varepsilon$ = %.1e J" % (name, e / E0_PA, eps))
    for name, label, colour in VARIANTS:
        case = cases.get(name)
        if case is None:
            continue
        s = case["series"]
        ax.plot(s["time"] / T0_S, s["spreading_area_m2"] / A0_M2, color=colour, lw=1.3, ls="--", label=label)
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
        ax.axhline(top, color="0.3", lw=2)
        ax.fill_between([-12, 12], top - 2, top, color="0.85", zorder=0)
        ax.set_xlim(-10, 10)
        ax.set_ylim(top - 1, top + 10)
        ax.set_aspect("equal")
        area = case["series"]["spreading_area_m2"][-1] / A0_M2
        ax.set_title("%s (E = %g E$_0$): t/t$_0$ = %.2f, A/A$_0$ = %.2f"
                     % (name, float(case["parameters"]["substrate"]["youngs_modulus"]) / E0_PA,
                        case["snapshot"]["time"] / T0_S, area), fontsize=9)
    axes[0].set_ylabel(r"$z$ ($\mu$m)")
    fig.suptitle("Fig. 11: final shapes (side view of the cell's outer surface, substrate top grey)", fontsize=10)
    fig.savefig(os.path.join(out, "fig11_final_shapes.png"), dpi=150)
    plt.close(fig)


def figure12(cases, out):
    fig, axes = plt.subplots(3, 3, figsize=(10, 9.6), constrained_layout=True, sharex=True, sharey=True)
    mappable = None
    for column, name in enumerate(SUBSTRATES):
        case = cases.get(name)
        for row, height in enumerate(CUT_HEIGHTS_M):
            ax = axes[row, column]
            ax.set_aspect("equal")
            ax.set_xlim(-8, 8)
            ax.set_ylim(-8, 8)
            if row == 2:
                ax.set_xlabel(r"$x$ ($\mu$m)")
            if column == 0:
                ax.set_ylabel("%d nm above substrate\n" % round(height * 1e9) + r"$y$ ($\mu$m)")
            if row == 0:
                ax.set_title("substrate %s" % name)
            if case is None:
                ax.text(0.5, 0.5, "no run", transform=ax.transAxes, ha="center")
                continue
            if not director_enabled(case):
                ax.text(0.5, 0.5, "no director in this run\n(nematic.enabled = false)", transform=ax.transAxes,
                        ha="center", va="center", fontsize=9, color="tab:red")
                continue
            corners = case["snapshot"]["coordinates"][case["topology"]]      # (elements, 8, 3)
            centroid = corners.mean(axis=1)
            half_height = 0.5 * (corners[:, :, 2].max(axis=1) - corners[:, :, 2].min(axis=1))
            cut = np.abs(centroid[:, 2] - (substrate_top(case) + height)) <= half_height
            values = np.asarray(case["snapshot"]["order_parameter"]).reshape(len(centroid), -1)[:, 0]
            if not cut.any():
                ax.text(0.5, 0.5, "no element at this height", transform=ax.transAxes, ha="center", fontsize=9)
                continue
            mappable = ax.scatter(centroid[cut, 0] * 1e6, centroid[cut, 1] * 1e6, c=values[cut], s=28,
                                  cmap="coolwarm", vmin=-1, vmax=1, edgecolors="none")
    if mappable is not None:
        fig.colorbar(mappable, ax=axes, shrink=0.6, label=r"order parameter $\cos\bar\theta$ (-)")
    fig.suptitle(r"Fig. 12: $\cos\bar\theta$ on horizontal cuts at the last snapshot (element centroids within half "
                 "an element of the cut)", fontsize=10)
    fig.savefig(os.path.join(out, "fig12_order_parameter.png"), dpi=130)
    plt.close(fig)


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    sweep, out = argv[1], argv[2]
    os.makedirs(out, exist_ok=True)
    cases = {}
    for name in SUBSTRATES + [v[0] for v in VARIANTS]:
        case = read_case(os.path.join(sweep, name))
        if case is None:
            print(f"plot_stiffness: no results for case {name} in {sweep}", file=sys.stderr)
            continue
        if case["status"] != "complete":
            print(f"plot_stiffness: case {name} status '{case['status']}'", file=sys.stderr)
        cases[name] = case
    plt.rcParams.update({"font.size": 10})
    figure10(cases, out)
    figure11(cases, out)
    figure12(cases, out)
    print(f"plot_stiffness: {len(cases)} cases drawn into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
