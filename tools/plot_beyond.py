#!/usr/bin/python3
"""Beyond the paper: the crawling and durotaxis studies drawn and summed up, every number read
from the runs.

    /usr/bin/python3 tools/plot_beyond.py DATA OUT

DATA holds one folder per study (any of crawl2d, crawl3d, durotaxis2d, durotaxis3d), each the
output of `cellspread run studies/<study>.toml`, i.e. one sub-folder per sweep case with its
results.h5 (what `cellspread figures` writes to OUT/data/beyond/). Writes into OUT (created if
needed):
  beyond_crawl.png       the centre of mass along the polarity against t for every asymmetry a
                         (2D and 3D), and the speed against a with its least-squares line
                         through the origin;
  beyond_durotaxis.png   the drift along the gradient against t for the one-factor split (both
                         E and eps graded, the stiffness alone, no gradient);
  beyond.md              the tables the report includes (speeds, the fit's worst deviation,
                         drifts, the worst scaled Jacobian, the net traction at the end).
A study that is missing is left out of both (the table says so); a case that did not finish is
drawn to where it stopped and marked. What it cannot read it refuses with one line on stderr and
exit code 2.

The speed of a case is the least-squares slope of the centroid's displacement along the polarity
over the last 30 % of the time after the actin tension switched on (its transient left out); the
line through the origin v = k a is fitted to the polarised cases, and its worst relative deviation
is the linearity the report states.
"""

import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import ResultsError, load, write_whole  # noqa: E402

CRAWL_STUDIES = ("crawl2d", "crawl3d")
DUROTAXIS_STUDIES = ("durotaxis2d", "durotaxis3d")
DUROTAXIS_CASES = ("both", "stiffness_alone", "adhesion_alone", "uniform")
DUROTAXIS_LABELS = {"both": "E and eps graded", "stiffness_alone": "stiffness alone", "adhesion_alone": "adhesion alone",
                    "uniform": "no gradient"}
SPEED_WINDOW = 0.3  # of the time after the actin switched on


def refuse(reason):
    print(f"plot_beyond: {reason}", file=sys.stderr)
    sys.exit(2)


def read_case(folder):
    """The series a chart needs from one case, or None when it has no results."""
    try:
        results = load(folder)
    except ResultsError as error:
        if not os.path.exists(os.path.join(folder, "results.h5")):
            return None
        refuse(str(error))
    with results:
        s = results.series
        t = np.asarray(s["time"], dtype=float)
        if "cell_centroid_m" not in s:
            refuse(f"{folder}: no /series/cell_centroid_m (a result of an older cellspread?)")
        centroid = np.asarray(s["cell_centroid_m"], dtype=float)
        polarity = math.radians(float(results.parameter("interface.actin_polarity_deg")))
        direction = np.zeros(centroid.shape[1])
        direction[0] = math.cos(polarity)
        if results.dim == 3:
            direction[1] = math.sin(polarity)
        along = (centroid - centroid[0]) @ direction
        jacobian = np.asarray(s["min_scaled_jacobian"], dtype=float)
        net = None
        if results.snapshots:
            last = results.snapshots[-1]
            if "substrate" in last.bodies and "net_traction_N" in last.fields("substrate"):
                net = float(np.asarray(last.field("substrate", "net_traction_N"), dtype=float)[:len(direction)]
                            @ direction)
        try:
            turn = float(results.parameter("interface.actin_turn_time"))
        except KeyError:  # a result from before turning cells
            turn = 0.0
        plane = (centroid[:, :2] - centroid[0, :2]) if results.dim == 3 else None
        case = {
            "turn": turn,
            "plane": plane,
            "t": t,
            "along": along,
            # in the substrate's plane, across the polarity (the vertical axis, the last, left out)
            "lateral": np.abs(plane[:, 1] * math.cos(polarity) - plane[:, 0] * math.sin(polarity))
            if plane is not None else np.zeros_like(along),
            "a": float(results.parameter("interface.actin_asymmetry")),
            "on": float(results.parameter("interface.actin_on_time")),
            "gamma_actin": float(results.parameter("interface.gamma_actin")),
            "adhesion_order": int(results.parameter("adhesion.quadrature_order")),
            "radius": float(results.parameter("cell.radius")),
            "jacobian": float(np.nanmin(jacobian)) if jacobian.size else float("nan"),
            "complete": results.status == "complete",
            "status": results.status,
            "dim": results.dim,
            "net_traction": net,
        }
        case["speed"] = speed(case)
        return case


def cases_of(folder):
    if not os.path.isdir(folder):
        return {}
    found = {}
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if os.path.isdir(path):
            case = read_case(path)
            if case is not None:
                found[name] = case
    return found


def speed(case):
    """Least-squares slope (m/s) of the displacement along the polarity over the speed window."""
    t, x = case["t"], case["along"]
    start = case["on"] + (1.0 - SPEED_WINDOW) * (t[-1] - case["on"])
    window = t >= start
    if np.count_nonzero(window) < 3:
        return float("nan")
    slope, _ = np.polyfit(t[window], x[window], 1)
    return float(slope)


def crawl_tables(studies):
    lines = []
    fits = {}
    for name, cases in studies.items():
        if not cases:
            lines.append(f"*{name}: no runs in the data folder.*\n")
            continue
        rows = sorted(cases.items(), key=lambda item: item[1]["a"])
        # The line through the origin: the polarised cases that keep their polarity.
        polarised = [(c["a"], c["speed"]) for _, c in rows
                     if c["a"] > 0 and c["turn"] <= 0.0 and math.isfinite(c["speed"])]
        k = None
        if polarised:
            a = np.array([p[0] for p in polarised])
            v = np.array([p[1] for p in polarised])
            k = float(a @ v / (a @ a))
            fits[name] = (k, polarised)
        any_case = rows[0][1]
        lines.append(f"**{name}** ({any_case['dim']}D; gamma_actin = {any_case['gamma_actin']:.4g} N/m, on at "
                     f"{any_case['on'] * 1e6:.3g} us; speed over the last {SPEED_WINDOW:.0%} of the time after it):\n")
        lines.append("| case | a | travel (um) | at t (us) | speed (m/s) | speed / (k a) | lateral (um) | off the polarity (deg) | worst scaled Jacobian | net traction along the polarity at the end (N; N/m in 2D) | run |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for case_name, c in rows:
            v = c["speed"]
            ratio = v / (k * c["a"]) if k and c["a"] > 0 and c["turn"] <= 0.0 else float("nan")
            net = "-" if c["net_traction"] is None else f"{c['net_traction']:.2g}"
            lines.append(f"| {case_name} | {c['a']:g} | {c['along'][-1] * 1e6:.3g} | {c['t'][-1] * 1e6:.3g} | {v:.3g} | "
                         f"{ratio:.3f} | {c['lateral'][-1] * 1e6:.2g} | "
                         f"{math.degrees(math.atan2(c['lateral'][-1], abs(c['along'][-1]))):.2f} | {c['jacobian']:.3f} | {net} | {c['status']} |")
        if k is not None:
            worst = max(abs(v / (k * a) - 1.0) for a, v in polarised)
            order = any_case["adhesion_order"]
            if order >= 5:
                # Orders 5 and 8 move crawl2d's weakly pulled droplet alike to 2 % (studies/crawl2d.toml).
                why = (f"The adhesion's quadrature (order {order}) has converged; on this substrate the ridges under "
                       "the contact lines respond on a substrate mesh that is not converged (studies/crawl2d.toml), "
                       "and on one 10x stiffer the speed is linear in a within 10 % "
                       "(verification/crawl_linear_in_asymmetry2d).")
            else:
                why = (f"Weak pulls feel the sliding corrugation of the adhesion's quadrature (order {order}), which "
                       "the continuum does not have (AdhesionTerm.SlidingForceOfAFlatBlockIsTheQuadraturesCorrugation; "
                       "studies/crawl2d.toml).")
            lines.append(f"\nLine through the origin: v = {k:.3g} m/s x a; its worst deviation over the polarised "
                         f"cases {worst:.1%} (linear within 10 % is the aim). {why}")
            radius = any_case["radius"]
            travelled = max(c["along"][-1] for _, c in rows)
            lines.append(f"Furthest travel {travelled * 1e6:.3g} um = {travelled / radius:.2f} cell radii.\n")
    return "\n".join(lines), fits


def durotaxis_tables(studies):
    lines = []
    for name, cases in studies.items():
        if not cases:
            lines.append(f"*{name}: no runs in the data folder.*\n")
            continue
        any_case = next(iter(cases.values()))
        lines.append(f"**{name}** ({any_case['dim']}D): drift of the centre of mass along +x (the stiff side).\n")
        lines.append("| case | drift (um) | at t (us) | drift / radius | worst scaled Jacobian | run |")
        lines.append("|---|---|---|---|---|---|")
        for case_name in DUROTAXIS_CASES + tuple(sorted(set(cases) - set(DUROTAXIS_CASES))):
            if case_name not in cases:
                continue
            c = cases[case_name]
            lines.append(f"| {DUROTAXIS_LABELS.get(case_name, case_name)} | {c['along'][-1] * 1e6:+.3g} | "
                         f"{c['t'][-1] * 1e6:.3g} | {c['along'][-1] / c['radius']:+.2e} | {c['jacobian']:.3f} | "
                         f"{c['status']} |")
        if "both" in cases and "stiffness_alone" in cases:
            both, stiff = cases["both"]["along"][-1], cases["stiffness_alone"]["along"][-1]
            control = abs(cases["uniform"]["along"][-1]) if "uniform" in cases else 0.0
            lines.append(f"\nBoth minus the stiffness alone: {(both - stiff) * 1e6:+.3g} um of the {both * 1e6:+.3g} um "
                         f"drift; the control moves {control * 1e6:.2g} um.")
            if "adhesion_alone" in cases:
                adhesion = cases["adhesion_alone"]["along"][-1]
                lines.append(f"The two factors alone add to {(stiff + adhesion) * 1e6:+.3g} um against "
                             f"{both * 1e6:+.3g} um together: additive to {abs(stiff + adhesion - both) / abs(both):.0%} "
                             "of the drift.")
            lines.append("")
    return "\n".join(lines)


def draw_crawl(studies, fits, out):
    shown = [name for name in CRAWL_STUDIES if studies.get(name)]
    if not shown:
        return False
    paths = [(name, case_name, c) for name in shown for case_name, c in studies[name].items()
             if c["turn"] > 0.0 and c["plane"] is not None]
    panels = len(shown) + 1 + (1 if paths else 0)
    fig, axes = plt.subplots(1, panels, figsize=(4.6 * panels, 3.8))
    for ax, name in zip(axes, shown):
        for case_name, c in sorted(studies[name].items(), key=lambda item: item[1]["a"]):
            style = "-" if c["complete"] else "--"
            label = f"a = {c['a']:g}" + (f", turns at {c['turn'] * 1e6:.3g} us" if c["turn"] > 0.0 else "")
            ax.plot(c["t"] * 1e6, c["along"] * 1e6, style, label=label + ("" if c["complete"] else " (stopped)"))
        if studies[name]:
            ax.axhline(next(iter(studies[name].values()))["radius"] * 1e6, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("t (us)")
        ax.set_ylabel("centre of mass along the polarity (um)")
        ax.set_title(f"{name}: trajectories (dotted: one radius)")
        ax.legend(fontsize=8)
    ax = axes[len(shown)]
    for name in shown:
        if name not in fits:
            continue
        k, points = fits[name]
        a = np.array([p[0] for p in points])
        v = np.array([p[1] for p in points])
        line = ax.plot(a, v, "o", label=f"{name}")[0]
        grid = np.linspace(0.0, a.max() * 1.05, 20)
        ax.plot(grid, k * grid, "-", color=line.get_color(), lw=0.8, label=f"{name}: v = {k:.3g} a")
    ax.set_xlabel("asymmetry a")
    ax.set_ylabel("speed (m/s)")
    ax.set_title("speed against a, line through the origin")
    ax.legend(fontsize=8)
    # A turning cell's path in the substrate's plane (3D), with the instant of the turn marked.
    if paths:
        ax = axes[-1]
        for name, case_name, c in paths:
            ax.plot(c["plane"][:, 0] * 1e6, c["plane"][:, 1] * 1e6, "-", label=f"{name}/{case_name}")
            i = int(np.argmin(np.abs(c["t"] - c["turn"])))
            ax.plot(c["plane"][i, 0] * 1e6, c["plane"][i, 1] * 1e6, "o", color="tab:red", ms=5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (um)")
        ax.set_ylabel("y (um)")
        ax.set_title("a turning cell's path (dot: the turn)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "beyond_crawl.png"), dpi=130)
    plt.close(fig)
    return True


def draw_durotaxis(studies, out):
    shown = [name for name in DUROTAXIS_STUDIES if studies.get(name)]
    if not shown:
        return False
    fig, axes = plt.subplots(1, len(shown), figsize=(4.8 * len(shown), 3.8), squeeze=False)
    for ax, name in zip(axes[0], shown):
        for case_name in DUROTAXIS_CASES:
            c = studies[name].get(case_name)
            if c is None:
                continue
            ax.plot(c["t"] * 1e6, c["along"] * 1e6, "-" if c["complete"] else "--", label=DUROTAXIS_LABELS[case_name])
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("t (us)")
        ax.set_ylabel("drift along +x, the stiff side (um)")
        ax.set_title(f"{name}: the one-factor split")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "beyond_durotaxis.png"), dpi=130)
    plt.close(fig)
    return True


def main(argv):
    if len(argv) != 3:
        refuse("usage: plot_beyond.py DATA OUT")
    data, out = argv[1], argv[2]
    if not os.path.isdir(data):
        refuse(f"{data}: no such folder")
    crawl = {name: cases_of(os.path.join(data, name)) for name in CRAWL_STUDIES}
    durotaxis = {name: cases_of(os.path.join(data, name)) for name in DUROTAXIS_STUDIES}
    if not any(crawl.values()) and not any(durotaxis.values()):
        refuse(f"{data}: no runs of {', '.join(CRAWL_STUDIES + DUROTAXIS_STUDIES)} in it")
    os.makedirs(out, exist_ok=True)
    crawl_text, fits = crawl_tables(crawl)
    drew_crawl = draw_crawl(crawl, fits, out)
    drew_durotaxis = draw_durotaxis(durotaxis, out)
    text = ["### A cell that crawls (studies/crawl2d.toml, crawl3d.toml)\n"]
    if drew_crawl:
        text.append("![crawling](figures/beyond_crawl.png)\n")
    text.append(crawl_text)
    text.append("\n### Durotaxis: the one-factor split (studies/durotaxis2d.toml, durotaxis3d.toml)\n")
    if drew_durotaxis:
        text.append("![durotaxis](figures/beyond_durotaxis.png)\n")
    text.append(durotaxis_tables(durotaxis))
    write_whole(os.path.join(out, "beyond.md"), "\n".join(text) + "\n")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
