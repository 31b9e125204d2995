#!/usr/bin/python3
"""The axisymmetric twin against the 3D scene: A(t) of Figs. 7-9 in (r, z) on a refinement series
beside the 3D paper mesh, and a table of both at the nine Fig. 7 instants.

    /usr/bin/python3 tools/plot_twin.py OUT TWIN_RUN/results.h5 ... [--three-d RUN3D/results.h5]

The twin runs are results of studies/fig7_9_twin.toml (or its refinement series,
studies/fig7_9_twin_convergence.toml: give the cases' results.h5 coarsest first, each mesh the
last one's elements halved). Writes into OUT (created if needed):
  twin_vs_3d.png   A/A0 against t/t0 on log-log axes (Fig. 9b style): every twin mesh (the contact
                   line between the nodes, solid; the paper's node-ring measure, dotted) and the
                   3D run (both measures, dashed), the actin switch-on marked;
  twin_vs_3d.md    the table: at each Fig. 7 instant A/A0 of each twin mesh, the observed order
                   p = log2(|A_2h - A_4h| / |A_h - A_2h|) of the last three meshes, the
                   Richardson estimate A_h + (A_h - A_2h) / (2^p - 1) and the finest mesh's grid
                   convergence index (Fs = 1.25; tools/convergence.py) where the series is
                   monotone with p in (0.5, 6) (else "-" and the band 3 |A_h - A_2h|: not in the
                   asymptotic range there), the finest mesh against the estimate, the 3D run's
                   two measures and their difference from the finest twin, in percent; then the
                   early and late exponents alpha (A ~ t^alpha fitted on log-log axes over
                   0.015-0.12 t0 and from the actin onset + 0.08 t0 to the end) of each mesh,
                   each with its range when either end of its window moves by up to 25 % of
                   the window, and the late stage alone (A - A_on against t - t_on).
and prints the table. A/A0 with A0 = pi r^2 of the study's cell radius, t0 = 20 us (Sec. 3.1).

What it cannot draw it refuses with one line on stderr and exit code 2, writing nothing: a file
that is not a readable result, a twin run that is not axisymmetric, a 3D run that is not 3D.
"""

import argparse
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import convergence  # noqa: E402
from cellspread_results import ResultsError, load, write_whole  # noqa: E402
from plot_spreading import power_law_fit  # noqa: E402

T0_S = 20e-6  # the paper's time unit t0 (Sec. 3.1)
FIG7_INSTANTS = [0.04, 0.08, 0.24, 0.32, 0.40, 0.48, 0.64, 0.72, 0.80]  # t/t0 of Fig. 7


def refuse(reason):
    print(f"plot_twin: {reason}", file=sys.stderr)
    sys.exit(2)


def read(path, want_axisymmetric):
    """(label, t/t0, A/A0 between the nodes, A/A0 node rings, actin onset t/t0 or None)."""
    try:
        results = load(path, allow_running=True)
    except ResultsError as error:
        refuse(str(error))
    parameters = results.parameters
    geometry = parameters["mesh"].get("geometry", "cartesian")
    if want_axisymmetric and geometry != "axisymmetric":
        refuse(f"{path}: mesh.geometry is \"{geometry}\", not an axisymmetric twin run")
    if not want_axisymmetric and results.dim != 3:
        refuse(f"{path}: a {results.dim}D result; --three-d takes a 3D spreading run")
    series = results.series
    if series["time"].size < 2:
        refuse(f"{path}: fewer than two series rows")
    a0 = math.pi * float(parameters["cell"]["radius"]) ** 2
    onset = float(parameters["interface"]["actin_on_time"]) / T0_S
    if float(parameters["interface"]["gamma_actin"]) <= 0.0:
        onset = None
    mesh = parameters["mesh"]
    k = int(mesh.get("refinement", 1))
    counts = (f"cell {k * int(mesh['cell_core_cells'])}/{k * int(mesh['cell_shell_layers'])}, "
              f"substrate {k * int(mesh['substrate_core_cells'])}/{k * int(mesh['substrate_ring_layers'])}/"
              f"{k * int(mesh['substrate_layers'])}")
    label = ((f"twin k = {k} ({counts})" if k > 1 else f"twin ({counts})")
             if want_axisymmetric else
             f"3D (cell {mesh['cell_core_cells']}/{mesh['cell_shell_layers']})")
    t = series["time"] / T0_S
    return label, t, series["spreading_area_interpolated_m2"] / a0, series["spreading_area_m2"] / a0, onset


def at(t, values, instant):
    """The value at `instant` (t/t0) by linear interpolation; NaN outside the run."""
    if instant < t[0] or instant > t[-1] * (1 + 1e-9):
        return float("nan")
    return float(np.interp(instant, t, values))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", help="folder for the chart and the table")
    parser.add_argument("twin", nargs="+", help="results.h5 of twin runs, coarsest mesh first")
    parser.add_argument("--three-d", default=None, help="results.h5 of the 3D run to compare with")
    args = parser.parse_args()

    twins = [read(path, True) for path in args.twin]
    three_d = read(args.three_d, False) if args.three_d else None

    rows = []
    for instant in FIG7_INSTANTS:
        values = [at(t, between, instant) for _, t, between, _, _ in twins]
        row = {"instant": instant, "twin": values, **convergence.series(values)}
        if three_d:
            _, t3, between3, rings3, _ = three_d
            row["3d_between"], row["3d_rings"] = at(t3, between3, instant), at(t3, rings3, instant)
        rows.append(row)

    def number(value, digits=3):
        return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"

    def percent(value, digits=2):
        return "-" if value is None or not math.isfinite(value) else f"{100.0 * value:.{digits}f}"

    header = ["t/t0"] + [label for label, *_ in twins] + ["observed order", "Richardson", "GCI of the finest, %",
                                                           "finest - Richardson, %"]
    if three_d:
        header += ["3D between nodes", "3D node rings", "3D between - twin, %", "3D rings - twin, %"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [f"{row['instant']:.2f}"] + [number(v) for v in row["twin"]]
        gci = percent(row["gci_fine"])
        if row["gci_fine"] is not None and not row["asymptotic"]:
            gci += " (not asymptotic: 3 x the larger of the last change and the one before over 2)"
        offset = (None if row["extrapolated"] is None else row["twin"][-1] / row["extrapolated"] - 1.0)
        cells += [number(row["order"], 2), number(row["extrapolated"]), gci, percent(offset)]
        if three_d:
            finest = row["twin"][-1]
            cells += [number(row["3d_between"]), number(row["3d_rings"]),
                      number(100.0 * (row["3d_between"] / finest - 1.0), 1),
                      number(100.0 * (row["3d_rings"] / finest - 1.0), 1)]
        lines.append("| " + " | ".join(cells) + " |")
    within = [r for r in rows if r["fine_to_extrapolated"] is not None and r["fine_to_extrapolated"] <= 0.005]
    lines.append("")
    lines.append(f"Finest mesh within 0.5 % of the Richardson estimate at {len(within)} of {len(rows)} instants "
                 f"(an estimate exists at {sum(r['extrapolated'] is not None for r in rows)}).")
    # The exponents of Fig. 9b, each mesh: early 0.015-0.12 t0, late from the actin onset + 0.08 t0.
    # Each exponent also with its window's ends moved by -25 %, 0 or +25 % of the window (the range
    # over the nine combinations; an end past the run stays at its end), and the late stage by
    # itself: log (A - A_on) against log (t - t_on), A_on the area at the actin onset t_on, over the
    # same window.
    def window_range(t, area, window):
        width = window[1] - window[0]
        alphas = []
        for lo_shift in (-0.25, 0.0, 0.25):
            for hi_shift in (-0.25, 0.0, 0.25):
                hi = min(window[1] + hi_shift * width, t[-1])
                fit = power_law_fit(t, area, [window[0] + lo_shift * width, hi])
                if fit:
                    alphas.append(fit[0])
        return (min(alphas), max(alphas)) if alphas else None

    def band(fit, spread):
        if not fit:
            return "-"
        return f"{fit[0]:.3f}" + (f" ({spread[0]:.3f} ... {spread[1]:.3f})" if spread else "")

    def exponent_summary(fit, spread):
        if not fit:
            return None
        return {"alpha": float(fit[0]), "window_low": float(spread[0]) if spread else None,
                "window_high": float(spread[1]) if spread else None}

    exponent_rows = []
    summaries = []
    for label, t, between, _, onset in twins:
        early_window = [0.015, 0.12]
        early = power_law_fit(t, between, early_window)
        late, late_spread, excess, excess_spread = None, None, None, None
        if onset is not None:
            late_window = [onset + 0.08, t[-1]]
            late = power_law_fit(t, between, late_window)
            late_spread = window_range(t, between, late_window)
            after = t > onset
            if np.count_nonzero(after) >= 3:
                area_on = float(np.interp(onset, t, between))
                shifted_t, shifted_a = t[after] - onset, between[after] - area_on
                shifted_window = [late_window[0] - onset, late_window[1] - onset]
                excess = power_law_fit(shifted_t, shifted_a, shifted_window)
                excess_spread = window_range(shifted_t, shifted_a, shifted_window)
        cells = (label, band(early, window_range(t, between, early_window)), band(late, late_spread),
                 band(excess, excess_spread))
        exponent_rows.append((label, early, late, cells))
        summaries.append({"label": label,
                          "early": exponent_summary(early, window_range(t, between, early_window)),
                          "late": exponent_summary(late, late_spread),
                          "late_alone": exponent_summary(excess, excess_spread)})
    lines += ["", "Exponents alpha of A ~ t^alpha on log-log axes, each with the range when either end of its "
              "window moves by up to 25 % of the window (in brackets):", "",
              "| mesh | early alpha (0.015-0.12 t0) | late alpha (onset + 0.08 t0 to the end) | "
              "late stage alone: A - A_on ~ (t - t_on)^alpha, same window |", "|---|---|---|---|"]
    for *_, cells in exponent_rows:
        lines.append("| " + " | ".join(cells) + " |")
    if len(exponent_rows) >= 2 and exponent_rows[-1][2] and exponent_rows[-2][2]:
        lines.append("")
        lines.append(f"Late alpha between the two finest meshes: {exponent_rows[-2][2][0]:.3f} -> "
                     f"{exponent_rows[-1][2][0]:.3f} (change {abs(exponent_rows[-1][2][0] - exponent_rows[-2][2][0]):.3f}).")
    table = "\n".join(lines) + "\n"

    os.makedirs(args.out, exist_ok=True)
    figure, axes = plt.subplots(figsize=(7.0, 5.0))
    colours = plt.cm.viridis(np.linspace(0.1, 0.85, len(twins)))
    for colour, (label, t, between, rings, _) in zip(colours, twins):
        keep = t > 0
        axes.loglog(t[keep], between[keep], color=colour, lw=1.6, label=f"{label}, between the nodes")
        axes.loglog(t[keep], rings[keep], color=colour, lw=0.9, ls=":", label=f"{label}, node rings")
    banded = [r for r in rows if r["band"] is not None and math.isfinite(r["twin"][-1])]
    if banded:
        axes.errorbar([r["instant"] for r in banded], [r["twin"][-1] for r in banded],
                      yerr=[r["band"] for r in banded], fmt="o", ms=3, color="black", capsize=3, lw=1.0,
                      label="finest twin with its grid convergence band (Fs = 1.25)")
    if three_d:
        label, t, between, rings, _ = three_d
        keep = t > 0
        axes.loglog(t[keep], between[keep], color="crimson", lw=1.6, ls="--", label=f"{label}, between the nodes")
        axes.loglog(t[keep], rings[keep], color="crimson", lw=0.9, ls="-.", label=f"{label}, node rings")
    onset = twins[-1][4]
    if onset is not None:
        axes.axvline(onset, color="grey", lw=0.8, ls="--")
        axes.text(onset, axes.get_ylim()[1] / 1.15, " actin on", color="grey", fontsize=8)
    axes.set_xlabel("t / t0  (t0 = 20 us)")
    axes.set_ylabel("A / A0  (A0 = pi r^2)")
    axes.set_title("Spreading area: the axisymmetric twin and the 3D mesh" if three_d
                   else "Spreading area: the axisymmetric twin, a refinement series")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=7, loc="lower right")
    figure.tight_layout()
    chart = os.path.join(args.out, "twin_vs_3d.png")
    figure.savefig(chart, dpi=150)
    def finite(value):
        return float(value) if value is not None and math.isfinite(value) else None

    # The series' numbers for tools/make_report.py's claims table.
    summary = {"meshes": summaries,
               "instants": [{"t_over_t0": r["instant"], "finest": finite(r["twin"][-1]), "order": finite(r["order"]),
                             "richardson": finite(r["extrapolated"]), "band": finite(r["band"]),
                             "asymptotic": bool(r["asymptotic"]),
                             "finest_to_richardson": finite(r["fine_to_extrapolated"])} for r in rows],
               "within_half_percent": len(within),
               "estimates": sum(r["extrapolated"] is not None for r in rows)}
    write_whole(os.path.join(args.out, "twin_vs_3d.md"), table)
    write_whole(os.path.join(args.out, "twin_vs_3d.json"), json.dumps(summary, indent=1) + "\n")
    print(table, end="")
    print(f"wrote {chart}, {os.path.join(args.out, 'twin_vs_3d.md')} and twin_vs_3d.json")


if __name__ == "__main__":
    main()
