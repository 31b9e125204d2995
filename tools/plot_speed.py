#!/usr/bin/env python3
"""The speed charts from the runs of studies/speed/ (`cellspread figures` runs them).

usage: plot_speed.py DATA_SPEED_DIR FIGURES_DIR [--fidelity quick|paper]

DATA_SPEED_DIR holds one folder per study (wp_droplet2d[_quick], wp_spreading3d[_quick],
stability[_quick], scaling[_quick]), one results.h5 per case inside. Writes
  FIGURES_DIR/speed_wp_droplet2d.png    error of the 2D contact angle against wall time
  FIGURES_DIR/speed_wp_spreading3d.png  error of the 3D spreading area against wall time
  FIGURES_DIR/speed_stability.png       which f = dt / dt_crit ran and which failed, per option
  FIGURES_DIR/speed_scaling.png         wall time per step against elements and contact faces
and DATA_SPEED_DIR/speed_tables.md: a caption line and a table per chart (every point's settings),
which tools/make_report.py puts into REPORT.md. A study with no data is reported as missing and
its chart is not drawn; the exit code is 0 unless a chart fails to draw. The charts label the
cases in words (case_words: 'n4_bulk16' -> 'mesh n = 4, bulk modulus / 16'); the tables give
each case's folder name with its words and its settings.
"""

import argparse
import math
import os
import re
import sys

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # runs may still be writing

import numpy as np  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import ResultsError, load, write_whole  # noqa: E402

T0 = 20e-6  # s, the paper's time unit


def save(fig, figures, name):
    """Writes one chart into FIGURES_DIR and closes it."""
    fig.tight_layout()
    fig.savefig(os.path.join(figures, name), dpi=130)
    plt.close(fig)


def read_case(folder):
    """One case's results.h5: provenance cost, the series, the case's settings. None when absent
    or unreadable (said on stdout)."""
    path = os.path.join(folder, "results.h5")
    if not os.path.isfile(path):
        return None
    try:
        with load(path, allow_running=True) as r:
            prov = r.provenance
            snapshot_times = r.parameters["output"].get("snapshot_times", [])
            run = {
                "name": os.path.basename(folder),
                "status": r.status or "unknown",
                "wall": float(prov["wall_seconds"]) if "wall_seconds" in prov else math.nan,
                "steps": int(prov["steps"]) if "steps" in prov else -1,
                "rss": float(prov["peak_rss_MiB"]) if "peak_rss_MiB" in prov else math.nan,
                "overrides": r.overrides,
                "series": r.series,
                "derived": r.derived,
                "t_end": float(r.parameter("time.t_end")),
                "dt_fixed": float(r.parameter("time.dt")),
                "snapshot_times": np.atleast_1d(np.asarray(snapshot_times, dtype=float)),
                "elements": sum(r.mesh(b).element_count for b in r.bodies),
                "faces": sum(len(r.mesh(b).face_sets.get(s, ())) for b, s in (("cell", "outer"), ("substrate", "top"))
                             if b in r.bodies),
            }
            # A silent failure: a run that says complete but wrote non-finite numbers. The contact
            # angle and radius are NaN by design while there is no contact; every other series and
            # the last snapshot's coordinates must be finite.
            bad = [k for k, v in run["series"].items()
                   if k not in ("contact_angle_deg", "contact_radius_m") and np.issubdtype(np.asarray(v).dtype, np.floating)
                   and not np.all(np.isfinite(v))]
            if r.snapshots:
                last = r.snapshots[-1]
                for body in last.bodies:
                    if not np.all(np.isfinite(last.coordinates(body))):
                        bad.append(f"snapshot {last.name} {body} coordinates")
            run["nonfinite"] = bad
            return run
    except (ResultsError, OSError, KeyError) as error:
        print(f"plot_speed: {path}: unreadable ({error})")
        return None


# --- cases in words -----------------------------------------------------------------------------
# The studies under studies/speed/ name their cases by short codes joined by "_" (n4_bulk16,
# imexsubrz_bulk16_nodir_f1.6, ...): each code one change to the scene's scheme, as each study's
# header and [[sweep]] sets say. The charts label the cases in words; the tables keep the codes
# (the case folders' names) beside the words.
WORDS = [
    (r"ref", "reference"),
    (r"n(\d+)", lambda m: f"mesh n = {m.group(1)}"),
    (r"s([0-9.]+)", lambda m: f"step factor {m.group(1)}"),
    (r"eb", "cell bulk explicit"),
    (r"ib", "implicit cell bulk"),
    (r"isb", "implicit substrate bulk"),
    (r"sub1", "one director update per step"),
    (r"sub(\d+)", lambda m: f"{m.group(1)} director substeps"),
    (r"bulk(\d+)", lambda m: f"bulk modulus / {m.group(1)}"),
    (r"rho(\d+)", lambda m: f"density x {m.group(1)}"),
    (r"nodir", "director off"),
    (r"far(\d+)", lambda m: f"far-field adhesion beyond {m.group(1)} sigma0"),
    (r"fast", "fast settings"),
    (r"impdir", "every limit implicit, the director's too"),
    (r"imex", "implicit viscosity"),
    (r"imexbulk", "implicit viscosity and cell bulk"),
    (r"imexsub", "implicit viscosity, cell and substrate bulk"),
    (r"imexsubrz", "implicit viscosity, cell and substrate bulk, rezones on a time interval"),
    (r"imexdirrz", "implicit viscosity, cell and substrate bulk and director diffusion, rezones on a time interval"),
    (r"base", "the study's scheme"),
]


def case_words(name, mesh=True):
    """A case's code in words: 'n4_bulk16' -> 'mesh n = 4, bulk modulus / 16'; 'n10_ref' -> 'mesh n =
    10, reference scheme'. mesh=False leaves the mesh out (a chart of one mesh); a code that names
    the mesh alone is then "the mesh series' scheme". A code not known is kept as it is."""
    words = []
    tokens = name.split("_")
    for index, token in enumerate(tokens):
        if token == "ref" and index > 0:
            words.append("reference scheme")
            continue
        for pattern, text in WORDS:
            match = re.fullmatch(pattern, token)
            if match:
                if pattern == r"n(\d+)" and not mesh:
                    break
                words.append(text(match) if callable(text) else text)
                break
        else:
            words.append(token)
    if words[:1] == ["reference"]:
        words = ["finest run"] + words[1:]
    if not words and not mesh:
        return "the mesh series' scheme"  # the code names the mesh alone
    return ", ".join(words) or name


def wrapped(text, width=44):
    """Text broken into lines of about `width` characters at word boundaries (tick labels)."""
    import textwrap
    return "\n".join(textwrap.wrap(text, width)) or text


def read_study(data, stem):
    folder = os.path.join(data, stem)
    if not os.path.isdir(folder):
        return {}
    runs = {}
    for name in sorted(os.listdir(folder)):
        if os.path.isdir(os.path.join(folder, name)):
            run = read_case(os.path.join(folder, name))
            if run is not None:
                runs[name] = run
    return runs


def settings(run, drop=()):
    return ", ".join(s for s in run["overrides"] if not any(s.startswith(d) for d in drop)) or "(the study's)"


def short_status(run):
    status = run["status"]
    if status == "complete":
        return "complete" + (" **NaN written: silent failure**" if run["nonfinite"] else "")
    return status.split(":")[0]


def failure_kind(status):
    for key, label in (("inverted element", "inverted element"), ("non-finite", "non-finite state"),
                       ("kinetic energy grew", "kinetic-energy bound"), ("energy grew", "energy-balance bound"),
                       ("critical step collapsed", "critical step collapsed"), ("non-finite energy", "non-finite energy"),
                       ("velocities flip sign", "sign-flipping velocities"),
                       ("conjugate gradients did not converge", "implicit solve diverged")):
        if key in status:
            return label
    return status.split(":")[0]


def fmt(x, digits=3):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


# --- 2D droplet ---------------------------------------------------------------------------------

def droplet_chart(runs, figures, lines):
    lines += ["### Work-precision: the 2D droplet", ""]
    if not runs:
        lines += ["(no runs of studies/speed/wp_droplet2d*.toml in data/speed: not drawn)", ""]
        return
    window = 2e-6  # s: the last 2 us, a few of the substrate's ringing periods (droplet2d.toml header)
    for run in runs.values():
        t, a = run["series"]["time"], run["series"]["contact_angle_deg"]
        keep = (t >= t[-1] - window) & np.isfinite(a)
        run["angle"] = float(np.mean(a[keep])) if run["status"] == "complete" and keep.any() else math.nan
        run["target"] = float(run["derived"].get("theta_effective_deg", math.nan))
        run["n"] = int(next(s.split("=")[1] for s in run["overrides"] if s.startswith("mesh.cell_core_cells=")))
        run["safety"] = float(next(s.split("=")[1] for s in run["overrides"] if s.startswith("time.safety=")))
    finest = max((r for r in runs.values() if math.isfinite(r["angle"])), key=lambda r: (r["n"], -r["safety"]), default=None)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for safety, marker in ((0.25, "o"), (0.5, "s"), (1.0, "^")):
        pts = sorted((r for r in runs.values() if r["safety"] == safety and math.isfinite(r["angle"])), key=lambda r: r["n"])
        if pts:
            ax.loglog([r["wall"] for r in pts], [max(abs(r["angle"] - r["target"]), 1e-3) for r in pts], marker + "-",
                      label=f"step factor {safety:g} (time.safety)")
            for r in pts:
                ax.annotate(f"mesh n = {r['n']}", (r["wall"], max(abs(r["angle"] - r["target"]), 1e-3)), fontsize=7,
                            xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("wall time of the run (s, one thread)")
    ax.set_ylabel("|contact angle - Young angle| (deg)")
    ax.set_title("2D droplet: work-precision")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, figures, "speed_wp_droplet2d.png")
    lines += ["![work-precision 2D](figures/speed_wp_droplet2d.png)", "",
              "*Work-precision of the 2D droplet (studies/speed/wp_droplet2d*.toml): error of the contact angle "
              "(mean over the last 2 us) against the analytic Young angle with the adhesion's work "
              f"({fmt(finest['target'] if finest else math.nan, 4)} deg), against the run's wall time; one line per "
              "step factor time.safety, n = cell core cells.*", "",
              f"| case | n | safety | status | steps | wall (s) | angle (deg) | err vs Young (deg) | err vs finest "
              f"({finest['name'] if finest else '-'}) (deg) | settings |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(runs.values(), key=lambda r: (r["n"], r["safety"])):
        err_ref = abs(r["angle"] - finest["angle"]) if finest and math.isfinite(r["angle"]) else math.nan
        lines.append(f"| {r['name']} | {r['n']} | {r['safety']:g} | {short_status(r)} | {r['steps']} | {fmt(r['wall'])} | "
                     f"{fmt(r['angle'], 5)} | {fmt(abs(r['angle'] - r['target']))} | {fmt(err_ref)} | {settings(r)} |")
    lines.append("")


# --- 3D spreading -------------------------------------------------------------------------------

def area_at_instants(run):
    t, a = run["series"]["time"], run["series"]["spreading_area_m2"]
    instants = [ti for ti in run["snapshot_times"] if ti <= run["t_end"] * (1 + 1e-9)] or [run["t_end"]]
    values = []
    for ti in instants:
        i = int(np.argmin(np.abs(t - ti)))
        # the loop lands on every instant exactly (dynamics.cpp); 1e-6 relative is round-off
        values.append(float(a[i]) if abs(t[i] - ti) <= 1e-6 * ti else math.nan)
    return np.array(instants), np.array(values)


def spreading_chart(runs, figures, lines):
    lines += ["### Work-precision: the 3D spreading", ""]
    if not runs:
        lines += ["(no runs of studies/speed/wp_spreading3d*.toml in data/speed: not drawn)", ""]
        return
    # Left panel's reference: the finest run, ref_*. Right panel's: the options' mesh under its finest
    # scheme, *_ref (paper fidelity: n10_ref) or else at the smallest step, *_s0.25 (quick: n4_s0.25).
    ref = next((r for n, r in runs.items() if n.startswith("ref_")), None)
    base_ref = next((r for n, r in runs.items() if n.endswith("_ref")), None) or \
        next((r for n, r in runs.items() if n.endswith("_s0.25") and not n.startswith("ref_")), None)
    for r in runs.values():
        r["instants"], r["areas"] = area_at_instants(r)

    def error(r, against):
        if against is None or r is against or len(r["areas"]) != len(against["areas"]):
            return math.nan
        rel = np.abs(r["areas"] - against["areas"]) / against["areas"]
        return float(np.max(rel)) if np.all(np.isfinite(rel)) else math.nan

    # Left: against the finest run (mesh + step + scheme error); right: against the same mesh under
    # its finest scheme (the scheme's own error: the step factor and the step-lengthening options).
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.8))
    groups = (("mesh resolution n", lambda n: n.startswith("n") and n[1:].isdigit(), "o-"),
              ("mesh resolution n, the cell's bulk explicit", lambda n: re.fullmatch(r"n\d+_eb", n), "o--"),
              ("the reference scheme on this mesh", lambda n: n.endswith("_ref"), "X"),
              ("step factor (time.safety)", lambda n: re.search(r"_s[0-9.]+$", n) and not n.startswith("ref_"), "s"),
              ("step-lengthening options", lambda n: any(k in n for k in ("bulk", "rho", "sub", "nodir", "far")), "D"),
              ("fast settings (all shortcuts)", lambda n: "_fast" in n, "*"),
              ("all physics, every limit implicit", lambda n: n.endswith("_impdir"), "^"))
    def named_left(name):
        return re.fullmatch(r"n\d+(_eb)?", name) or name.endswith("_ref") or "_fast" in name

    for ax, against, title in ((axes[0], ref, "against the finest run"), (axes[1], base_ref, "against the same mesh")):
        # The right panel holds the runs on its reference's mesh (the same element count) only.
        same_mesh = (lambda r: True) if ax is axes[0] else (lambda r: against is not None and r["elements"] == against["elements"])
        for index, (label, member, style) in enumerate(groups):
            pts = sorted((r for n, r in runs.items() if member(n) and same_mesh(r) and math.isfinite(error(r, against))),
                         key=lambda r: r["wall"])
            if not pts:
                continue
            ax.loglog([r["wall"] for r in pts], [max(error(r, against), 1e-6) for r in pts], style, label=label,
                      color=f"C{index}")  # one colour per group on both panels
            for r in pts:
                # Against the finest run the options on one mesh share its mesh error and crowd
                # together: there only the mesh series, the reference scheme and the fast settings
                # are named (the table names every point).
                if ax is axes[0] and not named_left(r["name"]):
                    continue
                # Words: on the right panel every point shares the mesh, which is then left out.
                ax.annotate(case_words(r["name"], mesh=ax is axes[0]), (r["wall"], max(error(r, against), 1e-6)),
                            fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("wall time of the run (s, one thread)")
        ax.set_ylabel("max relative error of A(t) at the Fig. 7 instants")
        words = case_words(against["name"]) if against else "missing"
        ax.set_title(f"{title} ({words.replace('finest run, ', '')})", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("3D spreading: work-precision")
    save(fig, figures, "speed_wp_spreading3d.png")
    instants = ", ".join(f"{t / T0:g}" for t in (ref["instants"] if ref else []))
    lines += ["![work-precision 3D](figures/speed_wp_spreading3d.png)", "",
              "*Work-precision of the 3D spreading (studies/speed/wp_spreading3d*.toml): the largest relative error "
              f"of the spreading area A at t/t0 = {instants} against the reference run "
              f"{ref['name'] if ref else '(missing)'} (the finest run; left) and against "
              f"{base_ref['name'] if base_ref else '(missing)'} (the options' mesh under its finest scheme; right), "
              "against the run's wall time; mesh resolutions n (the cell's core cells per edge, the substrate "
              "refined with it), step factors, the step-lengthening options and "
              "far-field adhesion one at a time, the fast settings (studies/fig7_9_fast.toml) together, and "
              "all physics with every limit but the capillary waves' implicit, the director's diffusion too "
              "(studies/fig7_9_paper.toml: *_impdir in the quick study, the mesh sweep and step "
              "factors in the paper one). Each case's settings are in the table.*", "",
              f"| case | status | steps | wall (s) | peak MiB | A/A0 at t/t0 = {instants} | err vs {ref['name'] if ref else 'ref'} "
              f"| err vs {base_ref['name'] if base_ref else 'same-mesh ref'} | settings |",
              "|---|---|---|---|---|---|---|---|---|"]
    a0 = 7.853981634e-11  # m^2, pi R^2 of the 5 um cell (the paper's A0)
    for r in sorted(runs.values(), key=lambda r: r["name"]):
        areas = " / ".join(fmt(a / a0, 4) for a in r["areas"])
        lines.append(f"| {r['name']} ({case_words(r['name'])}) | {short_status(r)} | {r['steps']} | {fmt(r['wall'])} | "
                     f"{fmt(r['rss'])} | {areas} | "
                     f"{fmt(error(r, ref))} | {fmt(error(r, base_ref))} | {settings(r)} |")
    lines.append("")


# --- stability map ------------------------------------------------------------------------------

def stability_chart(runs, figures, lines):
    lines += ["### Stability map", ""]
    if not runs:
        lines += ["(no runs of studies/speed/stability*.toml in data/speed: not drawn)", ""]
        return
    options = {}
    for name, r in runs.items():
        option, f = name.rsplit("_f", 1)
        r["f"] = float(f)
        r["dt_crit"] = r["dt_fixed"] / r["f"]
        options.setdefault(option, []).append(r)
    order = list(dict.fromkeys(n.rsplit("_f", 1)[0] for n in runs))  # the study's order (sorted names)
    kinds = {}
    fig, ax = plt.subplots(figsize=(10.0, 0.55 * len(order) + 1.8))
    markers = {"complete": ("o", "tab:green")}
    palette = ["tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray"]
    for y, option in enumerate(order):
        for r in options[option]:
            if r["status"] == "complete":
                kind = "complete, NaN written (silent)" if r["nonfinite"] else "complete"
            else:
                kind = "failed: " + failure_kind(r["status"])
            if kind not in kinds:
                kinds[kind] = markers.get(kind, ("x", palette[len(kinds) % len(palette)]))
            m, c = kinds[kind]
            ax.plot(r["f"], y, m, color=c, markersize=8, label=kind)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_xscale("log")
    fs = sorted({r["f"] for r in runs.values()})
    ax.set_xticks(fs)
    ax.set_xticklabels([f"{f:g}" for f in fs], fontsize=8)
    ax.minorticks_off()
    ax.set_yticks(range(len(order)))
    ax.set_yticklabels([wrapped(case_words(option)) for option in order], fontsize=8)
    ax.set_xlabel("f = dt / dt_crit (fixed step; dt_crit = the option's binding critical step at t = 0)")
    ax.set_title("Stability map: which fixed steps run")
    ax.axvline(1.0, color="k", lw=0.5, ls="--")
    ax.grid(True, which="both", axis="x", alpha=0.3)
    save(fig, figures, "speed_stability.png")
    lines += ["![stability map](figures/speed_stability.png)", "",
              "*Stability map (studies/speed/stability*.toml): short runs at a fixed step dt = f x dt_crit, per scheme "
              "option; a circle ran to its end, a cross failed (the engine's reason in the legend).*", "",
              "| option | dt_crit (s) | largest f complete | its dt / smallest dt_crit of the run | smallest f failed | "
              "its dt / smallest dt_crit of the run | dt at that f (s) | how it failed | silent failures | settings |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for option in order:
        rs = sorted(options[option], key=lambda r: r["f"])
        ok = [r for r in rs if r["status"] == "complete" and not r["nonfinite"]]
        failed = [r for r in rs if r["status"] != "complete"]
        silent = [r["name"] for r in rs if r["status"] == "complete" and r["nonfinite"]]
        first = failed[0] if failed else None
        last_ok = max(ok, key=lambda r: r["f"], default=None)
        how = first["status"].replace("failed: ", "").replace("|", "/") if first else "-"

        def current_f(r):
            # dt against the smallest critical step the run's series recorded (the mesh deforms)
            if r is None or not len(r["series"].get("dt_critical_s", [])):
                return None
            return r["dt_fixed"] / float(np.nanmin(r["series"]["dt_critical_s"]))
        lines.append(f"| {option} ({case_words(option)}) | {fmt(rs[0]['dt_crit'], 4)} | {fmt(last_ok['f'] if last_ok else None)} | "
                     f"{fmt(current_f(last_ok))} | "
                     f"{fmt(first['f']) if first else 'none up to ' + fmt(rs[-1]['f'])} | {fmt(current_f(first))} | "
                     f"{fmt(first['dt_fixed'], 4) if first else '-'} | {how} | {', '.join(silent) or 'none'} | "
                     f"{settings(rs[0], drop=('time.',))} |")
    lines.append("")


# --- scaling ------------------------------------------------------------------------------------

def scaling_chart(runs, figures, lines):
    lines += ["### Scaling: cost per step", ""]
    good = [r for r in runs.values() if r["steps"] > 0 and math.isfinite(r["wall"])]
    if not good:
        lines += ["(no runs of studies/speed/scaling*.toml in data/speed: not drawn)", ""]
        return
    good.sort(key=lambda r: r["elements"])
    per_step = [1e3 * r["wall"] / r["steps"] for r in good]
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8))
    for ax, key, label in ((axes[0], "elements", "elements (cell + substrate hex8)"),
                           (axes[1], "faces", "contact faces (cell outer + substrate top)")):
        x = [r[key] for r in good]
        slope = np.polyfit(np.log(x), np.log(per_step), 1)[0] if len(x) > 1 else math.nan
        ax.loglog(x, per_step, "o-", label=f"measured (fitted slope {slope:.2f})")
        ax.loglog(x, [per_step[0] * xi / x[0] for xi in x], "k--", lw=0.7, label="slope 1 (linear)")
        for r, y in zip(good, per_step):
            ax.annotate(case_words(r["name"]), (r[key], y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel(label)
        ax.set_ylabel("wall time per step (ms, one thread)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Scaling: cost of one step against problem size")
    save(fig, figures, "speed_scaling.png")
    lines += ["![scaling](figures/speed_scaling.png)", "",
              "*Scaling (studies/speed/scaling*.toml): wall time per step (the run's wall_seconds / steps, set-up "
              "included) against the element count and against the surface faces the contact terms work on.*", "",
              "| case | elements | contact faces | steps | wall (s) | ms / step | peak MiB | status | settings |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r, y in zip(good, per_step):
        lines.append(f"| {r['name']} | {r['elements']} | {r['faces']} | {r['steps']} | {fmt(r['wall'])} | {fmt(y)} | "
                     f"{fmt(r['rss'])} | {short_status(r)} | {settings(r)} |")
    lines.append("")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("data", help="OUT/data/speed")
    parser.add_argument("figures", help="OUT/figures")
    parser.add_argument("--fidelity", choices=["quick", "paper"], default="quick")
    args = parser.parse_args(argv)
    suffix = "_quick" if args.fidelity == "quick" else ""
    os.makedirs(args.figures, exist_ok=True)
    lines = [f"Runs of studies/speed/*{suffix}.toml ({args.fidelity} fidelity), one thread each; wall times on a "
             "2-core machine shared with other jobs (BENCHMARKS.md).", ""]
    for stem, chart in (("wp_droplet2d", droplet_chart), ("wp_spreading3d", spreading_chart),
                        ("stability", stability_chart), ("scaling", scaling_chart)):
        chart(read_study(args.data, stem + suffix), args.figures, lines)
    os.makedirs(args.data, exist_ok=True)
    out = os.path.join(args.data, "speed_tables.md")
    write_whole(out, "\n".join(lines) + "\n")
    print(f"plot_speed: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
