#!/usr/bin/python3
"""Figs. 8 and 9 of Fan & Li from a spreading run's results.h5 (studies/fig7_9_spreading*.toml).

    /usr/bin/python3 tools/plot_spreading.py runs/quick/results.h5 figures/quick
    /usr/bin/python3 tools/plot_spreading.py RUN/results.h5 OUT --early 0.01 0.12 --late 0.44 0.80

Writes into OUT (created if needed):
  fig9a_area.png        spreading area A/A0 against t/t0 (A0 = pi r^2 = 78.54 um^2, t0 = 20 us),
                        the actin switch-on marked; the paper's node-ring measure (solid) and,
                        where the run wrote it, the contact line between the nodes (dashed:
                        spreading_area_interpolated_m2, continuous where the rings jump);
  fig9b_loglog.png      the same on log-log axes with least-squares power laws A ~ t^alpha fitted
                        to log A over the early and the late window: exponent, its standard
                        uncertainty and the window in the legend;
  fig8_mcl_rings.png    the moving-contact-line nodes at three instants projected on the
                        substrate plane (x, y), closed by angle about their centroid;
  diagnostics.png       contact angle, worst scaled Jacobian and energy-balance residual.
and prints the fitted exponents and the areas at the snapshot instants.

What it cannot draw it refuses with one line on stderr and exit code 2, writing nothing: a file
that is not a readable result (tools/cellspread_results.py says why), a 2D result (the figures
are of the 3D scene: a 2D run's "area" is its contact width in m), a run without contact, and a
run that ends before a fit window starts (the window and the run's end are named; give
--early / --late inside the run). A run still being written is drawn as far as it has published.

The uncertainty is the standard error of the slope from the scatter of the residuals about the
fitted line (sigma^2 = sum r^2 / (n - 2), se = sigma / sqrt(sum (x - mean x)^2)). The series
rows are not independent samples, so it measures how straight the curve is in the window, not
the sampling error of a physical exponent; the windows' choice moves alpha by more.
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

T0_S = 20e-6  # the paper's time unit t0 (Sec. 3.1)


def read_run(path):
    """(results, series, parameters, snapshots, status) of a spreading run; snapshots as dicts of
    time, the cell's coordinates, its contact-line nodes and the substrate's coordinates. A run
    still being written is read as far as it has published (and noted on stderr)."""
    results = load(path, allow_running=True)
    snapshots = []
    for s in results.snapshots:
        fields = s.fields("cell")
        snapshots.append({"time": s.time, "coordinates": s.coordinates("cell"),
                          "mcl": s.field("cell", "mcl_nodes") if "mcl_nodes" in fields else np.zeros(0, dtype=int),
                          "substrate": s.coordinates("substrate") if "substrate" in s.bodies else None})
    return results, results.series, results.parameters, snapshots, results.status


def refuse(reason):
    """What this script cannot draw: one line on stderr, exit code 2."""
    print(f"plot_spreading: {reason}", file=sys.stderr)
    sys.exit(2)


def window_text(window):
    return f"t/t0 in [{window[0]:.4g}, {window[1]:.4g}]"


def centre_gap(snapshot, radius_m=1.0e-6):
    """Cell bottom minus substrate top within radius_m of the vertical axis, m (None without a
    substrate): the lowest cell node and the highest substrate node there."""
    cell, substrate = snapshot["coordinates"], snapshot["substrate"]
    if substrate is None:
        return None
    near_cell = np.hypot(cell[:, 0], cell[:, 1]) < radius_m
    near_substrate = np.hypot(substrate[:, 0], substrate[:, 1]) < radius_m
    if not near_cell.any() or not near_substrate.any():
        return None
    return cell[near_cell, 2].min() - substrate[near_substrate, 2].max()


def power_law_fit(t, area, window):
    """Least-squares line through (log t, log A) in window [t_lo, t_hi] (both in t0): returns
    (alpha, se_alpha, prefactor, n, (t_first, t_last)) or None with fewer than 3 points."""
    keep = (t >= window[0]) & (t <= window[1]) & (area > 0) & (t > 0)
    if np.count_nonzero(keep) < 3:
        return None
    x, y = np.log(t[keep]), np.log(area[keep])
    (alpha, log_c), residuals, *_ = np.polyfit(x, y, 1, full=True)
    n = x.size
    sigma2 = float(residuals[0]) / (n - 2) if residuals.size else 0.0
    se = np.sqrt(sigma2 / np.sum((x - x.mean()) ** 2))
    return alpha, se, np.exp(log_c), n, (t[keep][0], t[keep][-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", help="results.h5 of a spreading run")
    parser.add_argument("out", help="folder for the PNG files")
    parser.add_argument("--early", nargs=2, type=float, default=None, metavar=("T_LO", "T_HI"),
                        help="early-stage fit window in t/t0 (default: 0.015 to 0.12)")
    parser.add_argument("--late", nargs=2, type=float, default=None, metavar=("T_LO", "T_HI"),
                        help="late-stage fit window in t/t0 (default: actin_on_time + 0.08 t0 to the end: past the switch-on transient)")
    parser.add_argument("--rings", nargs=3, type=float, default=[0.08, 0.40, 0.80], metavar="T",
                        help="instants (t/t0) of the MCL rings; the nearest snapshots are used")
    args = parser.parse_args()

    try:
        results, series, parameters, snapshots, status = read_run(args.results)
    except ResultsError as error:
        refuse(str(error))
    # Figs. 8-9 are of the 3D scene: a 2D run's "area" is its contact width (m), and its contact
    # line two points, so A / (pi r^2) and the rings would be numbers without meaning.
    if results.dim != 3:
        refuse(f"{results.path} is a {results.dim}D result (mesh.dim = {results.dim}): Figs. 8-9 are drawn from a "
               "3D spreading run (studies/fig7_9_spreading*.toml); in 2D the spreading 'area' is a contact width in m")
    if series["time"].size == 0:
        refuse(f"{results.path}: no series rows yet")
    radius = float(parameters["cell"]["radius"])
    a0 = np.pi * radius**2
    actin_on = float(parameters["interface"]["actin_on_time"]) / T0_S
    if float(parameters["interface"]["gamma_actin"]) <= 0.0:
        actin_on = None
    t = series["time"] / T0_S
    area = series["spreading_area_m2"] / a0
    # The contact line between the nodes (observe/contact_line.hpp), in results that have it.
    between = series["spreading_area_interpolated_m2"] / a0 if "spreading_area_interpolated_m2" in series else None
    label = os.path.basename(os.path.dirname(os.path.abspath(results.path)))
    if not np.any(area > 0):
        refuse(f"{results.path}: the spreading area is 0 in every row to t/t0 = {t[-1]:.4g}: nothing to draw or fit")

    first_contact = t[np.argmax(area > 0)] if np.any(area > 0) else 0.0
    # The first rows carry the contact band's initial weight (a plateau, not spreading): start at 0.015 t0.
    early = args.early or [max(first_contact, 0.015), 0.12]
    late = args.late or ([actin_on + 0.08, t[-1]] if actin_on is not None else [0.5 * t[-1], t[-1]])
    # Fig. 9b fits a power law over each window: a run that ends before one starts has no rows to fit.
    windows = {"early": early, "late": late}
    for stage, given in (("early", args.early), ("late", args.late)):
        if given is not None and given[1] <= given[0]:
            refuse(f"--{stage} {given[0]:g} {given[1]:g}: an empty fit window (T_LO must be below T_HI)")
    beyond = [stage for stage, window in windows.items() if window[0] >= t[-1]]
    if beyond:
        refuse(f"{results.path}: the run ends at t/t0 = {t[-1]:.4g} (t = {series['time'][-1]:.4g} s), before "
               + " and ".join(f"the {stage} fit window {window_text(windows[stage])}" for stage in beyond)
               + " starts: no rows to fit Fig. 9b's power law (run to a later time.t_end, or give "
               + " and ".join(f"--{stage}" for stage in beyond) + " T_LO T_HI inside the run)")
    if status != "complete":
        print(f"note: run status is '{status}'", file=sys.stderr)
    os.makedirs(args.out, exist_ok=True)
    fits = {"early": power_law_fit(t, area, early), "late": power_law_fit(t, area, late)}

    plt.rcParams.update({"font.size": 11, "axes.grid": True, "grid.alpha": 0.3})
    stage_colour = {"early": "tab:blue", "late": "tab:red"}

    # Fig. 9a
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    ax.plot(t, area, color="k", lw=1.8, label=f"{label}: node rings (the paper's measure)")
    if between is not None:
        ax.plot(t, between, color="0.45", lw=1.4, ls="--", label="between the nodes")
    if actin_on is not None:
        ax.axvline(actin_on, color="tab:red", ls="--", lw=1)
        ax.text(actin_on, 0.97, "  actin tension on", color="tab:red", transform=ax.get_xaxis_transform(), va="top")
    snapshot_t = np.array([s["time"] for s in snapshots]) / T0_S
    ax.plot(snapshot_t, np.interp(snapshot_t, t, area), "o", ms=4, color="0.4", label="snapshots (Fig. 7)")
    ax.set_xlabel(r"time $t/t_0$  ($t_0$ = 20 $\mu$s)")
    ax.set_ylabel(r"spreading area $A/A_0$  ($A_0 = \pi r^2$ = %.2f $\mu$m$^2$)" % (a0 * 1e12))
    ax.set_xlim(0, t[-1])
    ax.set_ylim(bottom=0)
    ax.set_title("Fig. 9a: spreading area")
    ax.legend(loc="lower right")
    fig.savefig(os.path.join(args.out, "fig9a_area.png"), dpi=150)
    plt.close(fig)

    # Fig. 9b
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    positive = (t > 0) & (area > 0)
    ax.loglog(t[positive], area[positive], color="k", lw=1.8, label=f"{label}: node rings")
    if between is not None:
        ok = (t > 0) & (between > 0)
        ax.loglog(t[ok], between[ok], color="0.45", lw=1.4, ls="--", label="between the nodes")
    for stage, fit in fits.items():
        if fit is None:
            continue
        alpha, se, c, n, (lo, hi) = fit
        tt = np.geomspace(lo, hi, 50)
        ax.loglog(tt, c * tt**alpha, color=stage_colour[stage], lw=3, alpha=0.6,
                  label=r"%s: $A \propto t^{%.3f \pm %.3f}$, $t/t_0 \in$ [%.3g, %.3g], n = %d"
                  % (stage, alpha, se, lo, hi, n))
    if actin_on is not None:
        ax.axvline(actin_on, color="tab:red", ls="--", lw=1)
    ax.set_xlabel(r"time $t/t_0$  ($t_0$ = 20 $\mu$s)")
    ax.set_ylabel(r"spreading area $A/A_0$")
    ax.set_title("Fig. 9b: power laws (least squares on log A, ± standard error)", fontsize=10)
    ax.legend(loc="lower right", fontsize=8.5)
    fig.savefig(os.path.join(args.out, "fig9b_loglog.png"), dpi=150)
    plt.close(fig)

    # Fig. 8: MCL rings projected on the substrate plane
    fig, ax = plt.subplots(figsize=(5.6, 5.2), constrained_layout=True)
    colours = plt.cm.viridis(np.linspace(0.1, 0.85, len(args.rings)))
    for colour, wanted in zip(colours, args.rings):
        snapshot = min(snapshots, key=lambda s: abs(s["time"] / T0_S - wanted))
        if snapshot["mcl"].size == 0:
            continue
        xy = snapshot["coordinates"][snapshot["mcl"], :2] * 1e6
        centre = xy.mean(axis=0)
        order = np.argsort(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
        ring = np.vstack([xy[order], xy[order[:1]]])
        ax.plot(ring[:, 0], ring[:, 1], "-o", ms=3, color=colour, label=r"$t/t_0$ = %.2f" % (snapshot["time"] / T0_S))
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ ($\mu$m)")
    ax.set_ylabel(r"$y$ ($\mu$m)")
    ax.set_title("Fig. 8: moving contact line (substrate plane)")
    ax.legend(loc="upper right", fontsize=9)
    fig.savefig(os.path.join(args.out, "fig8_mcl_rings.png"), dpi=150)
    plt.close(fig)

    # Diagnostics: is the run healthy?
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 7.0), sharex=True, constrained_layout=True)
    measure_t = t[: series["contact_angle_deg"].size]
    axes[0].plot(measure_t, series["contact_angle_deg"], color="k")
    axes[0].set_ylabel("contact angle (deg)")
    axes[1].plot(measure_t, series["min_scaled_jacobian"], color="k")
    axes[1].set_ylabel("worst scaled Jacobian (-)")
    axes[1].set_ylim(bottom=0)
    axes[2].plot(t, series["energy_residual_J"], color="k", label="balance residual")
    axes[2].plot(t, series["energy_stored_J"] - series["energy_stored_J"][0], color="0.6", label="stored - stored(0)")
    axes[2].set_ylabel("energy (J)")
    axes[2].legend(fontsize=8)
    axes[2].set_xlabel(r"time $t/t_0$")
    for a in axes:
        if actin_on is not None:
            a.axvline(actin_on, color="tab:red", ls="--", lw=1)
    fig.suptitle(f"{label}: run health ({status})", fontsize=10)
    fig.savefig(os.path.join(args.out, "diagnostics.png"), dpi=130)
    plt.close(fig)

    for stage, fit in fits.items():
        if fit is None:
            print(f"{stage}: too few points in the window")
        else:
            alpha, se, c, n, (lo, hi) = fit
            print(f"{stage}: alpha = {alpha:.4f} +- {se:.4f} over t/t0 in [{lo:.4g}, {hi:.4g}] ({n} rows)")
    if between is not None:
        for stage, window in windows.items():
            fit = power_law_fit(t, between, window)
            if fit is not None:
                print(f"{stage}, between the nodes: alpha = {fit[0]:.4f} +- {fit[1]:.4f} ({fit[3]} rows)")
    sigma0 = float(parameters["adhesion"]["sigma0"])
    g_star = 15 ** (-1 / 6) * sigma0
    for s in snapshots:
        gap = centre_gap(s)
        gap_text = f", centre gap {gap * 1e6:.3f} um (g* = {g_star * 1e6:.3f} um)" if gap is not None else ""
        print(f"t/t0 = {s['time'] / T0_S:.3f}: A/A0 = {np.interp(s['time'] / T0_S, t, area):.4f}{gap_text}")
    print(f"min scaled Jacobian {np.min(series['min_scaled_jacobian']):.3f}; max |energy residual| "
          f"{np.max(np.abs(series['energy_residual_J'])):.3g} J; figures in {args.out}")


if __name__ == "__main__":
    main()
