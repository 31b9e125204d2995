#!/usr/bin/python3
"""Fig. 10 in (r, z): the seven substrates of studies/fig10_12_twin.toml (the axisymmetric twin),
on a refinement series of one or more meshes.

    /usr/bin/python3 tools/plot_twin_stiffness.py OUT SWEEP_K1 [SWEEP_K2 ...] [--three-d SWEEP_3D]

Each SWEEP is the sweep's output folder (`cellspread run studies/fig10_12_twin.toml -o SWEEP`; one
sub-folder per case with its results.h5), coarsest first, each the previous with every element
halved (--set mesh.refinement=2, 4, 8). Writes into OUT (created if needed):
  fig10_twin.png  A/A0 against t/t0 (Fig. 10 style) on the finest mesh, with the error band of
                  each case where the series gives one: substrates I, II, III (solid) and the
                  one-factor-at-a-time cases (dashed); a run that did not complete ends in an x;
  fig10_twin.md   A/A0 of every case at 0.1 / 0.4 / 0.6 / 0.8 t0 on each mesh; the finest mesh's
                  value with its band (tools/convergence.py on the last three meshes: the grid
                  convergence index with Fs = 1.25 where the order is observed, else 3 x the last
                  change; two meshes: 3 x their change) and the observed order; then the effects
                  the paper's argument rests on, each a difference of two cases on the finest mesh
                  with its margin (the sum of the two bands), "resolved" only where the difference
                  exceeds twice the margin: the paper's ordering (II - I, III - II), the stiffness
                  alone at eps_II (E_III_eps_II - E_I_eps_II) and the adhesion alone at E_II
                  (E_II_eps_III - E_II_eps_I); then each case's status and cost (steps and wall
                  seconds from /provenance, one thread per case);
  fig10_twin.json the effects as numbers (instant, difference, margin, resolved) and the finest
                  mesh's values with their bands, for tools/make_report.py's claims table;
and prints the tables. With --three-d, a 3D sweep of the same seven cases (studies/fig10_12_fast.toml)
is set beside the finest twin mesh: its A/A0 at the instants, the difference in percent and whether
it lies within the twin's band, and its curves dashed-dotted in the chart. A/A0 is the contact line between the nodes (series
spreading_area_interpolated_m2, the measure tools/plot_twin.py shows converging), A0 = pi r^2 of
the study's cell radius (78.54 um^2), t0 = 20 us (Sec. 3.1).

Missing cases are left out and named on stderr, so a partial sweep still draws. What it cannot
draw it refuses with one line on stderr and exit code 2, writing nothing: a SWEEP that is not a
folder, a sweep without any case result, a case that is not an axisymmetric run.
"""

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
from cellspread_results import ResultsError, load  # noqa: E402

T0_S = 20e-6    # the paper's time unit t0 (Sec. 3.1)
E0_PA = 20e3    # Eq. 49-51's base Young's modulus
INSTANTS = [0.1, 0.4, 0.6, 0.8]  # t/t0 of the table
# (case, label, colour, solid): the paper's substrates, then one factor at a time.
CASES = [
    ("I", "I", "tab:blue", True),
    ("II", "II", "tab:green", True),
    ("III", "III", "tab:red", True),
    ("E_I_eps_II", r"E_I_eps_II: E = 2 $E_0$, $\varepsilon_{II}$ (stiffness alone)", "tab:blue", False),
    ("E_III_eps_II", r"E_III_eps_II: E = 10 $E_0$, $\varepsilon_{II}$ (stiffness alone)", "tab:red", False),
    ("E_II_eps_I", r"E_II_eps_I: E = 5 $E_0$, $\varepsilon_{I}$ (adhesion alone)", "tab:cyan", False),
    ("E_II_eps_III", r"E_II_eps_III: E = 5 $E_0$, $\varepsilon_{III}$ (adhesion alone)", "tab:orange", False),
]


def refuse(reason):
    print(f"plot_twin_stiffness: {reason}", file=sys.stderr)
    sys.exit(2)


def read_case(path, three_d=False):
    """The case's t/t0, A/A0, parameters, status and cost, or None without results.h5; three_d:
    a 3D run is expected instead of an axisymmetric one."""
    if not os.path.isfile(path):
        return None
    try:
        with load(path, allow_running=True) as results:
            parameters = results.parameters
            if three_d:
                if int(parameters["mesh"]["dim"]) != 3:
                    refuse(f"{path}: --three-d needs a 3D run (mesh.dim {parameters['mesh']['dim']})")
            elif parameters["mesh"].get("geometry", "cartesian") != "axisymmetric":
                refuse(f"{path}: not an axisymmetric run (mesh.geometry "
                       f"\"{parameters['mesh'].get('geometry', 'cartesian')}\")")
            series = results.series
            rows = min(series["time"].size, series["spreading_area_interpolated_m2"].size)
            a0 = math.pi * float(parameters["cell"]["radius"]) ** 2
            provenance = results.provenance
            return {
                "t": series["time"][:rows] / T0_S,
                "area": series["spreading_area_interpolated_m2"][:rows] / a0,
                "parameters": parameters,
                "status": results.status,
                "steps": int(provenance["steps"]) if "steps" in provenance else None,
                "wall_s": float(provenance["wall_seconds"]) if "wall_seconds" in provenance else None,
                "refinement": int(parameters["mesh"].get("refinement", 1)),
            }
    except ResultsError as error:
        refuse(str(error))


def read_sweep(folder, three_d=False):
    if not os.path.isdir(folder):
        refuse(f"{folder}: not a folder (give the sweep's output folder)")
    cases = {}
    for name, *_ in CASES:
        case = read_case(os.path.join(folder, name, "results.h5"), three_d)
        if case is None:
            print(f"plot_twin_stiffness: {folder}: no results for case {name}, left out", file=sys.stderr)
        else:
            cases[name] = case
    if not cases:
        refuse(f"{folder}: no case results (expected {', '.join(n for n, *_ in CASES)})")
    return cases


def at(case, instant):
    """A/A0 at `instant` (t/t0) by linear interpolation; NaN past the run's last row."""
    t = case["t"]
    if t.size == 0 or instant < t[0] or instant > t[-1] * (1 + 1e-9):
        return float("nan")
    return float(np.interp(instant, t, case["area"]))


def number(value, digits=3):
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def status_note(case):
    """'' for a complete run, else its status and where it stopped."""
    if case["status"] == "complete":
        return ""
    return f" ({case['status'].split(':')[0]} at {case['t'][-1]:.3f} t0)"


def cost_cell(case, digits):
    """"status, steps, wall s" of one run (wall seconds to `digits` decimals)."""
    stop = "complete" if case["status"] == "complete" else status_note(case).strip(" ()")
    steps = "-" if case["steps"] is None else f"{case['steps']:,}"
    wall = "-" if case["wall_s"] is None else f"{case['wall_s']:.{digits}f}"
    return f"{stop}, {steps}, {wall}"


def finest_with_band(sweeps, name, instant):
    """(finest value, band, order) of case `name` at `instant` over the series; NaN where the finest
    run did not get there, band None with one mesh."""
    values = [at(sweep[name], instant) if sweep.get(name) else float("nan") for sweep in sweeps]
    fine = values[-1]
    if not math.isfinite(fine):
        return float("nan"), None, None
    known = [v for v in values if math.isfinite(v)]
    if len(known) != len(values) or len(values) < 2:
        return fine, None, None
    result = convergence.series(values)
    return fine, result["band"], result["order"]


# The effects the paper's argument rests on: (label, case a, case b), each b - a on the finest mesh.
EFFECTS = [
    ("II - I (the paper's I -> II)", "I", "II"),
    ("III - II (the paper's II -> III)", "II", "III"),
    ("stiffness alone at eps_II: E_III_eps_II - E_I_eps_II", "E_I_eps_II", "E_III_eps_II"),
    ("adhesion alone at E_II: E_II_eps_III - E_II_eps_I", "E_II_eps_I", "E_II_eps_III"),
]


def effect_at(sweeps, a, b, instant):
    """Case b minus case a at `instant` on the finest mesh with its margin (the two bands summed) and
    whether it is resolved (|b - a| > 2 x margin); None where either value or band is missing."""
    fa, ba, _ = finest_with_band(sweeps, a, instant)
    fb, bb, _ = finest_with_band(sweeps, b, instant)
    if not (math.isfinite(fa) and math.isfinite(fb)) or ba is None or bb is None:
        return None
    difference, margin = fb - fa, ba + bb
    return {"t_over_t0": instant, "difference": difference, "margin": margin,
            "resolved": abs(difference) > 2.0 * margin}


def summary(sweeps):
    """The finest mesh's values with bands and the effects with margins, as plain numbers."""
    finest = {}
    for name, *_ in CASES:
        rows = []
        for instant in INSTANTS:
            fine, band, order = finest_with_band(sweeps, name, instant)
            rows.append({"t_over_t0": instant, "value": fine if math.isfinite(fine) else None, "band": band,
                         "order": order})
        finest[name] = rows
    effects = []
    for label, a, b in EFFECTS:
        rows = [effect for effect in (effect_at(sweeps, a, b, instant) for instant in INSTANTS) if effect is not None]
        effects.append({"effect": label, "a": a, "b": b, "instants": rows})
    meshes = [sweep[next(iter(sweep))]["refinement"] for sweep in sweeps]
    return {"refinements": meshes, "finest": finest, "effects": effects}


def table(sweeps, three_d=None):
    labels = [f"k = {sweep[next(iter(sweep))]['refinement']}" for sweep in sweeps]
    header = ["case", "E / E0", "eps, J"]
    meshes = " / ".join(labels)
    header += [f"A/A0 at {instant:.1f} t0, {meshes}" for instant in INSTANTS]
    lines = ["Fig. 10 on the axisymmetric twin (studies/fig10_12_twin.toml, drawn by tools/plot_twin_stiffness.py):",
             "A/A0 with the contact line between the nodes, A0 = pi r^2 of the cell; \"-\" past the end of a run",
             "that failed (its status below). E0 = 20 kPa.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, *_ in CASES:
        present = [sweep.get(name) for sweep in sweeps]
        known = next((case for case in present if case is not None), None)
        if known is None:
            continue
        e = float(known["parameters"]["substrate"]["youngs_modulus"]) / E0_PA
        eps = float(known["parameters"]["adhesion"]["epsilon"])
        cells = [name, f"{e:g}", f"{eps:.0e}"]
        for instant in INSTANTS:
            values = [at(case, instant) if case else float("nan") for case in present]
            cells.append(" / ".join(number(v) for v in values))
        lines.append("| " + " | ".join(cells) + " |")
    if len(sweeps) >= 2:
        lines += ["", f"The finest mesh ({labels[-1]}) with its band (+-, from the series; the observed order in "
                  "brackets where the last three meshes give one):", "",
                  "| case | " + " | ".join(f"{instant:.1f} t0" for instant in INSTANTS) + " |",
                  "|---|" + "---|" * len(INSTANTS)]
        for name, *_ in CASES:
            if all(sweep.get(name) is None for sweep in sweeps):
                continue
            cells = [name]
            for instant in INSTANTS:
                fine, band, order = finest_with_band(sweeps, name, instant)
                if band is None:
                    cells.append(number(fine))
                else:
                    cells.append(f"{number(fine)} +- {number(band)}" + (f" [{order:.1f}]" if order else ""))
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", "Effects on the finest mesh (b - a, margin = the two bands summed; resolved where |b - a| > "
                  "2 x margin):", "", "| effect | " + " | ".join(f"{instant:.1f} t0" for instant in INSTANTS) + " |",
                  "|---|" + "---|" * len(INSTANTS)]
        for label, a, b in EFFECTS:
            cells = [label]
            for instant in INSTANTS:
                effect = effect_at(sweeps, a, b, instant)
                if effect is None:
                    cells.append("-")
                    continue
                verdict = "resolved" if effect["resolved"] else "not resolved"
                cells.append(f"{effect['difference']:+.3f} +- {effect['margin']:.3f} ({verdict})")
            lines.append("| " + " | ".join(cells) + " |")
    if three_d:
        lines += ["", f"The 3D sweep beside the twin's finest mesh ({labels[-1]}): 3D A/A0, its difference from the "
                  "twin in percent, and \"in band\" where it lies within the twin's band:", "",
                  "| case | " + " | ".join(f"{instant:.1f} t0" for instant in INSTANTS) + " | 3D status, steps, wall s |",
                  "|---|" + "---|" * (len(INSTANTS) + 1)]
        for name, *_ in CASES:
            case = three_d.get(name)
            if case is None:
                continue
            cells = [name]
            for instant in INSTANTS:
                value = at(case, instant)
                fine, band, _ = finest_with_band(sweeps, name, instant)
                if not (math.isfinite(value) and math.isfinite(fine)):
                    cells.append(number(value))
                    continue
                note = ""
                if band is not None:
                    note = ", in band" if abs(value - fine) <= band else ""
                cells.append(f"{number(value)} ({100.0 * (value / fine - 1.0):+.1f} %{note})")
            cells.append(cost_cell(case, 0))
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "| case | " + " | ".join(f"{label}: status, steps, wall s" for label in labels) + " |",
              "|---|" + "---|" * len(labels)]
    for name, *_ in CASES:
        if all(sweep.get(name) is None for sweep in sweeps):
            continue
        cells = [name]
        for sweep in sweeps:
            case = sweep.get(name)
            if case is None:
                cells.append("-")
                continue
            cells.append(cost_cell(case, 1))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def band_curve(sweeps, name):
    """The finest case's band at its rows: the series' band interpolated from the Fig. 7-style
    instants 0.04 ... 0.8 t0 (where every mesh has the case), None where it cannot."""
    instants = np.linspace(0.04, 0.8, 20)
    bands = []
    for instant in instants:
        _, band, _ = finest_with_band(sweeps, name, instant)
        bands.append(np.nan if band is None else band)
    bands = np.array(bands)
    if not np.isfinite(bands).any():
        return None
    return instants, bands


def chart(sweeps, path, three_d=None):
    """The finest mesh's curves with the series' bands shaded (one panel); with one mesh, no band."""
    fig, ax = plt.subplots(figsize=(7.6, 5.2), constrained_layout=True)
    finest = sweeps[-1]
    k = finest[next(iter(finest))]["refinement"]
    actin_on = None
    for name, label, colour, solid in CASES:
        case = finest.get(name)
        if case is None:
            continue
        p = case["parameters"]
        if solid:
            label = r"%s: E = %g $E_0$, $\varepsilon$ = %.0e J" % (
                label, float(p["substrate"]["youngs_modulus"]) / E0_PA, float(p["adhesion"]["epsilon"]))
        ax.plot(case["t"], case["area"], color=colour, lw=2.0 if solid else 1.3, ls="-" if solid else "--",
                label=label + status_note(case).replace(" t0", r" t$_0$"))
        band = band_curve(sweeps, name) if len(sweeps) >= 2 else None
        if band is not None:
            instants, bands = band
            centre = np.interp(instants, case["t"], case["area"])
            ax.fill_between(instants, centre - bands, centre + bands, color=colour, alpha=0.18, lw=0)
        if case["status"] != "complete":
            ax.plot(case["t"][-1], case["area"][-1], "x", color=colour, ms=9, mew=2)
        if float(p["interface"]["gamma_actin"]) > 0.0:
            actin_on = float(p["interface"]["actin_on_time"]) / T0_S
        solid_3d = (three_d or {}).get(name)
        if solid_3d is not None:
            ax.plot(solid_3d["t"], solid_3d["area"], color=colour, lw=1.0, ls="-.", alpha=0.9)
    if three_d:
        ax.plot([], [], color="0.3", lw=1.0, ls="-.", label="3D (studies/fig10_12_fast.toml), same colours")
    if actin_on is not None:
        ax.axvline(actin_on, color="0.5", lw=0.8, ls=":")
        ax.text(actin_on, 0.97, " actin on", color="0.4", fontsize=8, va="top", transform=ax.get_xaxis_transform())
    ax.set_xlabel(r"time $t/t_0$  ($t_0$ = 20 $\mu$s)")
    ax.set_xlim(0, 0.8)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    meshes = ", ".join(str(s[next(iter(s))]["refinement"]) for s in sweeps)
    ax.set_title(f"finest mesh k = {k}; shaded: the error band from k = {meshes} (x: the run failed there)",
                 fontsize=9)
    ax.legend(fontsize=7.5, loc="lower right")
    ax.set_ylabel(r"spreading area $A/A_0$  ($A_0$ = 78.54 $\mu$m$^2$)")
    fig.suptitle("Fig. 10 on the axisymmetric twin: substrates I, II, III (solid), one factor at a time (dashed)",
                 fontsize=10)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main():
    if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0)
    arguments = sys.argv[1:]
    three_d = None
    if "--three-d" in arguments:
        index = arguments.index("--three-d")
        if index + 1 >= len(arguments):
            refuse("--three-d needs the 3D sweep's folder")
        three_d = read_sweep(arguments[index + 1], three_d=True)
        del arguments[index:index + 2]
    if len(arguments) < 2:
        refuse("usage: plot_twin_stiffness.py OUT SWEEP_K1 [SWEEP_K2 ...] [--three-d SWEEP_3D]")
    out = arguments[0]
    sweeps = [read_sweep(folder) for folder in arguments[1:]]
    text = table(sweeps, three_d)
    os.makedirs(out, exist_ok=True)
    png = os.path.join(out, "fig10_twin.png")
    chart(sweeps, png, three_d)
    with open(os.path.join(out, "fig10_twin.md"), "w", encoding="utf-8") as md:
        md.write(text)
    with open(os.path.join(out, "fig10_twin.json"), "w", encoding="utf-8") as handle:
        json.dump(summary(sweeps), handle, indent=1)
    print(text, end="")
    print(f"wrote {png} and {os.path.join(out, 'fig10_twin.md')}")


if __name__ == "__main__":
    main()
