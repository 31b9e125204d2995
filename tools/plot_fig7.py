#!/usr/bin/python3
"""Fig. 7 of Fan & Li from a 3D spreading run's results.h5 (studies/fig7_9_spreading*.toml).

    /usr/bin/python3 tools/plot_fig7.py runs/quick/results.h5 figures/quick
    /usr/bin/python3 tools/plot_fig7.py RUN/results.h5 OUT --times 0.04 0.40 0.80 --colour order

Writes OUT/fig7_snapshots.png (OUT created if needed): the cell at the run's snapshot instants
after t = 0 (the Fig. 7 studies write nine: t/t0 = 0.04 ... 0.80, t0 = 20 us), one column each
(up to 9 a row), titled a, b, ... with t/t0, each a pair of panels:
  upper  side view: the section of the cell by the plane y = 0 (its hexahedra cut by the plane,
         the outer surface's cut in black), coloured per element, over the substrate's section
         (grey) and its top surface; red dots: the moving-contact-line (MCL) nodes near the plane;
  lower  view from above: the cell's outer faces seen from +z, coloured the same way, its outline
         in black, and the MCL (its nodes joined by angle about their centroid) in red.
Colour: the element's mean node speed |v| (m/s, log scale, the integrator's half-step velocity)
or, with --colour order, the director's order parameter cos(theta-bar) (-) when the snapshots
hold it. All panels share the axes (um, equal aspect) and the colour scale. More than 18
snapshots: nine spread evenly over the run are drawn; --times T ... picks the nearest ones.
Prints one line saying what it drew.

What it cannot draw it refuses with one line on stderr and exit code 2, writing nothing: a file
that is not a readable result (tools/cellspread_results.py says why), a 2D result, a run with no
snapshot after t = 0, a cell mesh without its 'outer' face set, --colour order on snapshots
without the director. A run still being written is drawn from the snapshots it has published.
"""

import argparse
import os
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import ResultsError, load  # noqa: E402

T0_S = 20e-6  # the paper's time unit t0 (Sec. 3.1)
UM = 1e6
HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
QUAD_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0)]
HEX_FACES = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
MAX_PANELS = 18


def refuse(reason):
    """What this script cannot draw: one line on stderr, exit code 2."""
    print(f"plot_fig7: {reason}", file=sys.stderr)
    sys.exit(2)


def section(x, items, edges):
    """Cuts each element or face (rows of node indices into x, N x 3 in m) by the plane y = 0:
    (indices of the cut items, their cut polygons as (x, z) point lists in um, ordered by angle)."""
    kept, polygons = [], []
    a, b = np.array(edges).T
    da, db = x[items[:, a], 1], x[items[:, b], 1]
    crossing = (da < 0) != (db < 0)
    for i in np.nonzero(crossing.any(axis=1))[0]:
        k = np.nonzero(crossing[i])[0]
        s = (da[i, k] / (da[i, k] - db[i, k]))[:, None]
        p = (x[items[i, a[k]]] + s * (x[items[i, b[k]]] - x[items[i, a[k]]]))[:, [0, 2]] * UM
        if len(p) > 2:
            c = p.mean(axis=0)
            p = p[np.argsort(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))]
        kept.append(i), polygons.append(p)
    return np.array(kept, dtype=int), polygons


def face_owners(topology, faces):
    """The element each boundary face belongs to (faces as rows of 4 node indices)."""
    owner = {}
    for e, hexa in enumerate(topology):
        for f in HEX_FACES:
            owner[tuple(sorted(hexa[list(f)]))] = e
    return np.array([owner.get(tuple(sorted(f)), -1) for f in faces])


def face_edges(faces):
    """The edges shared by two of the faces: (E x 2 node indices, E x 2 face indices)."""
    e = np.sort(faces[:, QUAD_EDGES].reshape(-1, 2), axis=1)
    owner = np.repeat(np.arange(len(faces)), len(QUAD_EDGES))
    order = np.lexsort((e[:, 1], e[:, 0]))
    e, owner = e[order], owner[order]
    shared = (e[1:] == e[:-1]).all(axis=1)
    return e[:-1][shared], np.stack([owner[:-1][shared], owner[1:][shared]], axis=1)


def outline(x, faces, edges, pairs):
    """The cell's outline seen from +z, (x, y) in um: of the edges between a face turned up and one
    turned down, those with the projected faces on one side only."""
    p = x[faces][:, :, :2] * UM
    d1, d2 = p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]
    up = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0
    rim = edges[up[pairs[:, 0]] != up[pairs[:, 1]]]
    a, b = x[rim[:, 0], :2] * UM, x[rim[:, 1], :2] * UM
    t = (b - a) / np.maximum(np.hypot(*(b - a).T), 1e-12)[:, None]
    normal = 1e-3 * np.ptp(p.reshape(-1, 2), axis=0).max() * np.stack([-t[:, 1], t[:, 0]], axis=1)

    def covered(q):  # q: K x 2 points inside any projected (convex) face
        c = np.cross(np.roll(p, -1, axis=1)[None] - p[None], q[:, None, None, :] - p[None])
        return ((c > 0).all(axis=2) | (c < 0).all(axis=2)).any(axis=1)

    middle = 0.5 * (a + b)
    keep = covered(middle + normal) != covered(middle - normal)
    return np.stack([a[keep], b[keep]], axis=1)


def mcl_ring(x, mcl):
    """The MCL nodes' (x, y) in um, closed and ordered by angle about their centroid."""
    xy = x[mcl, :2] * UM
    c = xy.mean(axis=0)
    order = np.argsort(np.arctan2(xy[:, 1] - c[1], xy[:, 0] - c[0]))
    return np.vstack([xy[order], xy[order[:1]]])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", help="results.h5 of a 3D spreading run (or its folder)")
    parser.add_argument("out", help="folder for fig7_snapshots.png")
    parser.add_argument("--times", nargs="+", type=float, metavar="T", help="instants (t/t0): the nearest snapshots")
    parser.add_argument("--colour", choices=["speed", "order"], default="speed", help="speed |v| or order parameter")
    args = parser.parse_args()

    try:
        results = load(args.results, allow_running=True)
    except ResultsError as error:
        refuse(str(error))
    if results.dim != 3:
        refuse(f"{results.path} is a {results.dim}D result: Fig. 7 is drawn from a 3D spreading run "
               "(studies/fig7_9_spreading*.toml)")
    running = results.status == "running"
    late = [s for s in results.snapshots if s.time > 0]
    if not late:
        refuse(f"{results.path}: no snapshot after t = 0 ({len(results.snapshots)} snapshot(s)"
               + (", the run is still being written" if running else "") + "): nothing to draw")
    cell = results.mesh("cell")
    if "outer" not in cell.face_sets:
        refuse(f"{results.path}: the cell mesh has no 'outer' face set (face sets: {', '.join(cell.face_sets) or 'none'})")
    if args.times:
        picked = {min(range(len(late)), key=lambda i: abs(late[i].time / T0_S - t)) for t in args.times}
    else:
        picked = np.unique(np.linspace(0, len(late) - 1, 9).round()) if len(late) > MAX_PANELS else range(len(late))
    shots = [late[int(i)] for i in sorted(picked)]
    if args.colour == "order":
        missing = [s for s in shots if "order_parameter" not in s.fields("cell")]
        if missing:
            refuse(f"{results.path}: --colour order, but the snapshot at t/t0 = {missing[0].time / T0_S:.3g} has no "
                   "cell/order_parameter (written with the director on: nematic.enabled = true); colour by speed instead")

    topology, outer = cell.topology, cell.face_sets["outer"]
    owners = face_owners(topology, outer)
    edges, pairs = face_edges(outer)
    substrate = results.mesh("substrate") if "substrate" in results.bodies else None
    frames = [{"time": s.time, "x": s.coordinates("cell"),
               "value": s.field("cell", "order_parameter").astype(float).ravel() if args.colour == "order"
               else np.linalg.norm(s.velocity("cell"), axis=1)[topology].mean(axis=1),
               "mcl": s.field("cell", "mcl_nodes") if "mcl_nodes" in s.fields("cell") else np.zeros(0, int),
               "substrate": s.coordinates("substrate") if substrate is not None and "substrate" in s.bodies else None}
              for s in shots]

    values = np.concatenate([f["value"] for f in frames])
    values = values[np.isfinite(values)]
    values = values if values.size else np.ones(1)
    if args.colour == "order":  # cos(theta-bar) is signed: a diverging scale about 0
        bound = np.abs(values).max() or 1.0
        norm, cmap, label = Normalize(-bound, bound), plt.get_cmap("PRGn"), r"order parameter $\cos\bar\theta$ (-)"
    else:
        top = np.percentile(values, 99.5) if values.max() > 0 else 1.0
        norm = LogNorm(max(np.percentile(values, 1), top * 1e-3), top)
        cmap, label = plt.get_cmap("viridis"), r"speed $|v|$ (m/s)"
    cmap.set_bad("0.8")

    reach = max(np.abs(f["x"][:, :2]).max() for f in frames) * UM * 1.08
    z_top = max(f["x"][:, 2].max() for f in frames) * UM
    ground = [f["substrate"][substrate.node_sets["top"], 2].max() * UM for f in frames
              if f["substrate"] is not None and "top" in substrate.node_sets]
    z_floor = min(ground) if ground else min(f["x"][:, 2].min() for f in frames) * UM
    z_lo, z_hi = z_floor - 1.2, z_top + 0.6

    n = len(frames)
    ncols = n if n <= 9 else int(np.ceil(n / np.ceil(n / 9)))
    nrows = int(np.ceil(n / ncols))
    # The layout in inches: equal-aspect panels of width w, side views side_h tall.
    w = float(np.clip(12.0 / ncols, 1.75, 3.0))
    side_h = w * (z_hi - z_lo) / (2 * reach)
    left, right, gap, block = 0.6, 1.1, 0.08, 0.27 + side_h + 0.08 + w + 0.45
    fig_w = left + ncols * w + (ncols - 1) * gap + right
    source = os.path.basename(os.path.dirname(os.path.abspath(results.path)))
    title = textwrap.fill(f"Fig. 7: cell spreading on the elastic substrate ({source}{', still running' if running else ''}): "
                          r"section $y$ = 0 (top), seen from above (bottom); red: the moving contact line", int(fig_w * 13))
    header = 0.15 + 0.2 * (title.count("\n") + 1)
    fig_h = header + nrows * block
    fig = plt.figure(figsize=(fig_w, fig_h))
    fig.suptitle(title, fontsize=10, y=1 - 0.1 / fig_h, va="top")

    def box(x0, y_top, width, height):  # inches from the top left
        return fig.add_axes([x0 / fig_w, (fig_h - y_top - height) / fig_h, width / fig_w, height / fig_h])

    for digits in range(2, 6):  # enough decimals to tell the instants apart
        stamps = [f"{f['time'] / T0_S:.{digits}f}" for f in frames]
        if len(set(stamps)) == n and float(stamps[0]) > 0:
            break
    for k, frame in enumerate(frames):
        col, x, colour = k % ncols, frame["x"], frame["value"]
        x0, y0 = left + col * (w + gap), header + (k // ncols) * block + 0.27
        side, above = box(x0, y0, w, side_h), box(x0, y0 + side_h + 0.08, w, w)
        if frame["substrate"] is not None:
            side.add_collection(PolyCollection(section(frame["substrate"], substrate.topology, HEX_EDGES)[1],
                                               facecolors="0.82", edgecolors="0.82", linewidths=0.3))
            if "top" in substrate.face_sets:
                segments = section(frame["substrate"], substrate.face_sets["top"], QUAD_EDGES)[1]
                side.add_collection(LineCollection([p for p in segments if len(p) == 2], colors="0.25", linewidths=0.9))
        cut, polygons = section(x, topology, HEX_EDGES)
        side.add_collection(PolyCollection(polygons, array=colour[cut], cmap=cmap, norm=norm,
                                           edgecolors="face", linewidths=0.2))
        segments = section(x, outer, QUAD_EDGES)[1]
        side.add_collection(LineCollection([p for p in segments if len(p) == 2], colors="k", linewidths=0.9))
        order = np.argsort(x[outer, 2].mean(axis=1))  # drawn bottom up: the view from +z
        faces = [x[f, :2] * UM for f in outer[order]]
        face_colour = np.where(owners[order] >= 0, colour[np.maximum(owners[order], 0)], np.nan)
        above.add_collection(PolyCollection(faces, array=face_colour, cmap=cmap, norm=norm,
                                            edgecolors=(0, 0, 0, 0.15), linewidths=0.2))
        above.add_collection(LineCollection(outline(x, outer, edges, pairs), colors="k", linewidths=0.9))
        if frame["mcl"].size:
            near = frame["mcl"][np.abs(x[frame["mcl"], 1]) < 0.05 * reach / UM]
            side.plot(x[near, 0] * UM, x[near, 2] * UM, "o", ms=2.5, color="tab:red", zorder=5)
            if frame["mcl"].size > 2:
                ring = mcl_ring(x, frame["mcl"])
                above.plot(ring[:, 0], ring[:, 1], "-", color="tab:red", lw=1.0, zorder=5)
                above.plot(ring[:-1, 0], ring[:-1, 1], "o", ms=1.8, color="tab:red", zorder=5)
        letter = chr(ord("a") + k) if k < 26 else str(k + 1)
        side.set_title(r"$\bf{%s}$  $t/t_0$ = %s" % (letter, stamps[k]), fontsize=9)
        for ax, (lo, hi) in ((side, (z_lo, z_hi)), (above, (-reach, reach))):
            ax.set(xlim=(-reach, reach), ylim=(lo, hi), aspect="equal")
            ax.tick_params(labelsize=7, direction="in", length=2, labelleft=col == 0)
        if col == 0:
            side.set_ylabel(r"$z$ ($\mu$m)"), above.set_ylabel(r"$y$ ($\mu$m)")
        side.tick_params(labelbottom=False)
        above.set_xlabel(r"$x$ ($\mu$m)", labelpad=1)

    span = nrows * block - 0.27 - 0.45
    bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap),
                       cax=box(fig_w - right + 0.15, header + 0.27 + 0.1 * span, 0.14, 0.8 * span))
    if isinstance(norm, LogNorm):
        ticks = [m * 10.0**e for e in range(int(np.floor(np.log10(norm.vmin))), int(np.ceil(np.log10(norm.vmax))) + 1)
                 for m in (1, 2, 5) if norm.vmin <= m * 10.0**e <= norm.vmax]
        bar.ax.minorticks_off()
        bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
    bar.set_label(label)

    os.makedirs(args.out, exist_ok=True)
    target = os.path.join(args.out, "fig7_snapshots.png")
    fig.savefig(target, dpi=150)
    plt.close(fig)
    times = ", ".join(f"{f['time'] / T0_S:.3g}" for f in frames)
    unit = "-" if args.colour == "order" else "m/s"
    state = (f"still being written: drawn from what it has published, {len(late)} snapshot{'s' if len(late) > 1 else ''} "
             f"after t = 0 to t = {late[-1].time:.4g} s") if running else results.status
    print(f"{target}: {n} snapshot{'s' if n > 1 else ''} of {results.path} ({state}) at t/t0 = {times}, coloured by "
          f"{'order parameter' if args.colour == 'order' else 'speed |v|'} ({norm.vmin:.3g} to {norm.vmax:.3g} "
          f"{unit}), MCL of {frames[-1]['mcl'].size} nodes at the last")


if __name__ == "__main__":
    main()
