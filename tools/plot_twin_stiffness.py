#!/usr/bin/python3
"""Fig. 10 in (r, z): the seven substrates of studies/fig10_12_twin.toml (the axisymmetric twin),
on one mesh or two.

    /usr/bin/python3 tools/plot_twin_stiffness.py OUT SWEEP_K1 [SWEEP_K2]

Each SWEEP is the sweep's output folder (`cellspread run studies/fig10_12_twin.toml -o SWEEP`; one
sub-folder per case with its results.h5); a second one is the same sweep with every element halved
(--set mesh.refinement=2). Writes into OUT (created if needed):
  fig10_twin.png  A/A0 against t/t0 (Fig. 10 style), one panel per sweep: substrates I, II,
                  III (solid) and the one-factor-at-a-time cases (dashed); a run that did not
                  complete ends in an x;
  fig10_twin.md   the table: A/A0 of every case at 0.1 / 0.4 / 0.6 / 0.8 t0 on each mesh (and
                  the finer against the coarser, in percent; "-" past a run's end), then each
                  case's status and cost (steps and wall seconds from /provenance, one thread
                  per case);
and prints the table. A/A0 is the contact line between the nodes (series
spreading_area_interpolated_m2, the measure tools/plot_twin.py shows converging), A0 = pi r^2 of
the study's cell radius (78.54 um^2), t0 = 20 us (Sec. 3.1).

Missing cases are left out and named on stderr, so a partial sweep still draws. What it cannot
draw it refuses with one line on stderr and exit code 2, writing nothing: a SWEEP that is not a
folder, a sweep without any case result, a case that is not an axisymmetric run.
"""

import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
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


def read_case(path):
    """The case's t/t0, A/A0, parameters, status and cost, or None without results.h5."""
    if not os.path.isfile(path):
        return None
    try:
        with load(path, allow_running=True) as results:
            parameters = results.parameters
            if parameters["mesh"].get("geometry", "cartesian") != "axisymmetric":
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


def read_sweep(folder):
    if not os.path.isdir(folder):
        refuse(f"{folder}: not a folder (give the sweep's output folder)")
    cases = {}
    for name, *_ in CASES:
        case = read_case(os.path.join(folder, name, "results.h5"))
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


def table(sweeps):
    labels = [f"k = {sweep[next(iter(sweep))]['refinement']}" for sweep in sweeps]
    header = ["case", "E / E0", "eps, J"]
    meshes = " / ".join(labels) + (" (change, %)" if len(sweeps) == 2 else "")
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
            cell = " / ".join(number(v) for v in values)
            if len(sweeps) == 2 and all(math.isfinite(v) for v in values):
                cell += f" ({100.0 * (values[1] / values[0] - 1.0):+.1f})"
            cells.append(cell)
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
            stop = "complete" if case["status"] == "complete" else status_note(case).strip(" ()")
            steps = "-" if case["steps"] is None else f"{case['steps']:,}"
            wall = "-" if case["wall_s"] is None else f"{case['wall_s']:.1f}"
            cells.append(f"{stop}, {steps}, {wall}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def chart(sweeps, path):
    """One panel per mesh, coarsest first, on shared axes."""
    fig, axes = plt.subplots(1, len(sweeps), figsize=(6.4 * len(sweeps), 4.9), sharey=True, squeeze=False,
                             constrained_layout=True)
    for ax, sweep in zip(axes[0], sweeps):
        k = sweep[next(iter(sweep))]["refinement"]
        actin_on = None
        for name, label, colour, solid in CASES:
            case = sweep.get(name)
            if case is None:
                continue
            p = case["parameters"]
            if solid:
                label = r"%s: E = %g $E_0$, $\varepsilon$ = %.0e J" % (
                    label, float(p["substrate"]["youngs_modulus"]) / E0_PA, float(p["adhesion"]["epsilon"]))
            ax.plot(case["t"], case["area"], color=colour, lw=2.0 if solid else 1.3, ls="-" if solid else "--",
                    label=label + status_note(case).replace(" t0", r" t$_0$"))
            if case["status"] != "complete":
                ax.plot(case["t"][-1], case["area"][-1], "x", color=colour, ms=9, mew=2)
            if float(p["interface"]["gamma_actin"]) > 0.0:
                actin_on = float(p["interface"]["actin_on_time"]) / T0_S
        if actin_on is not None:
            ax.axvline(actin_on, color="0.5", lw=0.8, ls=":")
            ax.text(actin_on, 0.97, " actin on", color="0.4", fontsize=8, va="top",
                    transform=ax.get_xaxis_transform())
        ax.set_xlabel(r"time $t/t_0$  ($t_0$ = 20 $\mu$s)")
        ax.set_xlim(0, 0.8)
        ax.grid(alpha=0.3)
        ax.set_title(f"mesh.refinement k = {k} (x: the run failed there)", fontsize=9)
        ax.legend(fontsize=7.5, loc="lower right")
    top = max(float(np.max(case["area"])) for sweep in sweeps for case in sweep.values() if case["area"].size)
    axes[0][0].set_ylim(0, 1.06 * top)  # shared: every panel's highest point in view
    axes[0][0].set_ylabel(r"spreading area $A/A_0$  ($A_0$ = 78.54 $\mu$m$^2$)")
    fig.suptitle("Fig. 10 on the axisymmetric twin: substrates I, II, III (solid), one factor at a time (dashed)",
                 fontsize=10)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main():
    if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0)
    if len(sys.argv) not in (3, 4):
        refuse("usage: plot_twin_stiffness.py OUT SWEEP_K1 [SWEEP_K2]")
    out = sys.argv[1]
    sweeps = [read_sweep(folder) for folder in sys.argv[2:]]
    text = table(sweeps)
    os.makedirs(out, exist_ok=True)
    png = os.path.join(out, "fig10_twin.png")
    chart(sweeps, png)
    with open(os.path.join(out, "fig10_twin.md"), "w", encoding="utf-8") as md:
        md.write(text)
    print(text, end="")
    print(f"wrote {png} and {os.path.join(out, 'fig10_twin.md')}")


if __name__ == "__main__":
    main()
