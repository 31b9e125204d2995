#!/usr/bin/python3
"""Traction maps of a run as a traction force microscopy (TFM) experiment reports them: the
substrate top's traction t and displacement u at one snapshot, and the contractile strain energy
U and the net traction F over the run (observe/traction.hpp; reference/results.md).

    /usr/bin/python3 tools/plot_traction.py RUN OUT [--time T]

RUN is a run folder or its results.h5 (any run with a substrate); T the snapshot instant (s; the
last snapshot by default, else the one nearest T). Writes into OUT (created if needed):
  traction_map.png     3D: the top seen from above where it is loaded, arrows of the in-plane
                       traction over its magnitude (Pa); plane strain
                       and the (r, z) twin: t and u along the top against x (r), in Pa and nm;
  traction_energy.png  U (J; J/m in plane strain) and the net traction F (N; N/m) against t, the
                       net force a momentum check (zero for a cell at rest or moving steadily);
and prints one line per snapshot: t, U, F.

What it cannot draw it refuses with one line on stderr and exit code 2, writing nothing: a file
that is not a readable result, a run without a substrate or without traction fields.
"""

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import ResultsError, load  # noqa: E402


def refuse(reason):
    print(f"plot_traction: {reason}", file=sys.stderr)
    sys.exit(2)


def top_nodes(results):
    """Indices of the substrate's top nodes: those with the largest reference height."""
    reference = results.mesh("substrate").reference
    height = reference[:, -1]
    return np.flatnonzero(height > height.max() - 1e-12 * max(1.0, abs(height.max()))), reference


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", help="a run folder or its results.h5")
    parser.add_argument("out", help="folder for the PNGs")
    parser.add_argument("--time", type=float, default=None, help="snapshot instant, s (default: the last)")
    arguments = parser.parse_args()
    try:
        results = load(arguments.run, allow_running=True)
    except ResultsError as error:
        refuse(str(error))
    if "substrate" not in results.bodies:
        refuse(f"{arguments.run}: the run has no substrate")
    snapshots = results.snapshots
    if not snapshots or "traction" not in snapshots[0].fields("substrate"):
        refuse(f"{arguments.run}: no traction fields in the snapshots (written by an older cellspread?)")
    snapshot = snapshots[-1] if arguments.time is None else results.snapshot_at(arguments.time)
    revolved = results.parameters["mesh"].get("geometry", "cartesian") == "axisymmetric"
    dim = results.dim
    top, reference = top_nodes(results)
    traction = snapshot.field("substrate", "traction")[top]
    displacement = snapshot.field("substrate", "displacement")[top]
    plane = "J" if (dim == 3 or revolved) else "J/m"
    force_unit = "N" if (dim == 3 or revolved) else "N/m"

    # The series over the snapshots: U and F.
    times, energies, forces = [], [], []
    for s in snapshots:
        fields = s.fields("substrate")
        if "traction_energy_J" not in fields:
            continue
        times.append(s.time)
        energies.append(float(s.field("substrate", "traction_energy_J")[0]))
        forces.append(np.asarray(s.field("substrate", "net_traction_N"), dtype=float))
    times, energies, forces = np.array(times), np.array(energies), np.array(forces)

    os.makedirs(arguments.out, exist_ok=True)
    if dim == 3:
        figure = plt.figure(figsize=(7.5, 6.2))
        axis = figure.add_subplot(1, 1, 1)
        xy = reference[top, :2] * 1e6
        in_plane = traction[:, :2]
        magnitude = np.linalg.norm(in_plane, axis=1)
        largest = max(magnitude.max(), 1e-300)
        strong = magnitude > 0.02 * largest
        # The window: where the traction is, padded by 2 um (the whole top if it is nowhere).
        window = xy[strong] if strong.any() else xy
        lo, hi = window.min(axis=0) - 2.0, window.max(axis=0) + 2.0
        shown = np.all((xy >= lo) & (xy <= hi), axis=1)
        order = np.argsort(magnitude[shown])
        scatter = axis.scatter(xy[shown][order, 0], xy[shown][order, 1], c=magnitude[shown][order], s=22, cmap="viridis")
        figure.colorbar(scatter, ax=axis, label="|t| in plane (Pa)")
        # The longest arrow about 1/12 of the window.
        arrows = strong & shown
        axis.quiver(xy[arrows, 0], xy[arrows, 1], in_plane[arrows, 0], in_plane[arrows, 1], color="crimson",
                    width=0.0035, scale_units="xy", angles="xy", scale=largest / ((hi - lo).max() / 12.0))
        axis.set_xlim(lo[0], hi[0])
        axis.set_ylim(lo[1], hi[1])
        axis.set_aspect("equal")
        axis.set_xlabel("x (um)")
        axis.set_ylabel("y (um)")
        axis.set_title(f"in-plane traction on the substrate's top, t = {snapshot.time * 1e6:.3g} us")
    else:
        figure = plt.figure(figsize=(10, 4.2))
        x = reference[top, 0] * 1e6
        order = np.argsort(x)
        axes = figure.subplots(1, 2)
        names = ("t_r", "t_z") if revolved else ("t_x", "t_z")
        axes[0].plot(x[order], traction[order, 0], label=names[0])
        axes[0].plot(x[order], traction[order, 1], label=names[1])
        axes[0].set_ylabel("traction (Pa)")
        axes[1].plot(x[order], displacement[order, 0] * 1e9, label="u_r" if revolved else "u_x")
        axes[1].plot(x[order], displacement[order, 1] * 1e9, label="u_z")
        axes[1].set_ylabel("displacement (nm)")
        for axis in axes:
            axis.set_xlabel("r (um)" if revolved else "x (um)")
            axis.axhline(0.0, color="0.7", linewidth=0.8)
            axis.legend()
        figure.suptitle(f"the substrate's top at t = {snapshot.time * 1e6:.3g} us")
    figure.tight_layout()
    figure.savefig(os.path.join(arguments.out, "traction_map.png"), dpi=130)
    plt.close(figure)

    figure, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    axes[0].plot(times * 1e6, energies, marker="o", markersize=3)
    axes[0].set_xlabel("t (us)")
    axes[0].set_ylabel(f"U = 1/2 sum f . u ({plane})")
    axes[0].set_title("contractile strain energy")
    labels = ("F_r (0: rings)", "F_z") if revolved else (("F_x", "F_z") if dim == 2 else ("F_x", "F_y", "F_z"))
    for c, label in enumerate(labels):
        axes[1].plot(times * 1e6, forces[:, c], marker="o", markersize=3, label=label)
    axes[1].axhline(0.0, color="0.7", linewidth=0.8)
    axes[1].set_xlabel("t (us)")
    axes[1].set_ylabel(f"net traction ({force_unit})")
    axes[1].set_title("net traction (momentum check)")
    axes[1].legend()
    figure.tight_layout()
    figure.savefig(os.path.join(arguments.out, "traction_energy.png"), dpi=130)
    plt.close(figure)

    print(f"# t (s), U ({plane}), net traction ({force_unit})")
    for t, u, f in zip(times, energies, forces):
        print(f"{t:.6g} {u:.6g} " + " ".join(f"{v:.6g}" for v in f))
    return 0


if __name__ == "__main__":
    sys.exit(main())
