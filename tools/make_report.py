#!/usr/bin/python3
"""paper/REPORT.md: what Fan & Li state beside what the toolkit measured.

    /usr/bin/python3 tools/make_report.py --out-dir paper --fidelity quick --source .

Reads OUT/data/fig7_9/results.h5 and OUT/data/fig10_12/<case>/results.h5 (any missing run is
reported as missing, not guessed), links the figures of OUT/figures/ and writes OUT/REPORT.md.
`cellspread figures` runs it last. Units: A0 = pi (5 um)^2 = 78.54 um^2, t0 = 20 us as the paper.
"""

import argparse
import datetime
import json
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cellspread_results import write_whole  # noqa: E402
from plot_spreading import power_law_fit  # noqa: E402  (the same fit as Fig. 9b)
from plot_stiffness import (CUT_HEIGHTS_M, cell_base, director_enabled, plane_sections,  # noqa: E402  (Fig. 12's cuts)
                            read_case, substrate_top)

T0_S = 20e-6
A0_M2 = np.pi * (5e-6) ** 2
E0_PA = 20e3
SUBSTRATES = ["I", "II", "III"]
# Parameters added after some runs were made, with the value those older runs had: a run without
# the key is compared as if it held this value.
ADDED_LATER = {("substrate", "material"): "st_venant_kirchhoff"}
VARIANTS = {"E_I_eps_II": "E = 2 E0 at eps_II (stiffness alone)", "E_III_eps_II": "E = 10 E0 at eps_II (stiffness alone)",
            "E_II_eps_I": "eps_I at E = 5 E0 (adhesion alone)", "E_II_eps_III": "eps_III at E = 5 E0 (adhesion alone)"}
REPORT_TIMES_T0 = [0.4, 0.8]


def decode(value):
    return value.decode() if isinstance(value, bytes) else value


def read_results(path):
    if not os.path.isfile(path):
        return None
    with h5py.File(path, "r") as f:
        run = {"series": {name: f["series/" + name][()] for name in f["series"].keys()},
               "parameters": {s: dict(f["parameters/" + s].attrs) for s in f["parameters"].keys()},
               "status": decode(f["provenance"].attrs.get("status", b"")),
               "created": decode(f["provenance"].attrs.get("created_utc", b"")),
               "steps": int(f["series/step"][-1]) if "step" in f["series"] and f["series/step"].size else None}
        wall_seconds = f["provenance"].attrs.get("wall_seconds")
        wall_seconds = float(wall_seconds) if wall_seconds is not None else None
    # A run still being written may have one series a row ahead of another: use the common rows.
    rows = min(run["series"]["time"].size, run["series"]["spreading_area_m2"].size)
    run["t"] = run["series"]["time"][:rows] / T0_S
    run["area"] = run["series"]["spreading_area_m2"][:rows] / A0_M2
    run["path"] = path
    # Wall time: the run's own (provenance wall_seconds, summed over the segments of a resumed run,
    # the time between an interruption and its resume excluded); without it (a run still going,
    # or one from before that attribute), from the run's start to the file's last write.
    run["wall_s"] = wall_seconds
    if run["wall_s"] is None:
        try:
            start = datetime.datetime.strptime(run["created"], "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=datetime.timezone.utc)
            run["wall_s"] = os.path.getmtime(path) - start.timestamp()
        except ValueError:
            pass
    return run


def mesh_quality_history(run):
    """The worst scaled Jacobian of a run at tenths of t0 and at its last row, as a sentence: how
    a Lagrangian mesh degenerated before a failure (empty if the series lacks it)."""
    quality = run["series"].get("min_scaled_jacobian")
    if quality is None or quality.size == 0:
        return ""
    rows = min(quality.size, run["t"].size)
    marks = [(float(run["t"][i]), float(quality[i]))
             for i in sorted({int(np.searchsorted(run["t"][:rows], tenth)) for tenth in np.arange(0.1, run["t"][rows - 1], 0.1)}
                             | {rows - 1})]
    history = ", ".join(f"{q:.3f} at {t:.2f} t0" for t, q in marks)
    return f" Worst scaled Jacobian over the run: {history}."


def order_parameter_cuts(run):
    """Fig. 12's cuts of one run, as plot_stiffness draws them: per cut height the snapshot time,
    the base's gap, the number of elements crossed and cos(theta-bar) over them; [] without a
    director snapshot."""
    if run is None:
        return []
    case = read_case(os.path.dirname(run["path"]))
    snapshot = case["director_snapshot"] if case is not None else None
    if snapshot is None or not director_enabled(case):
        return []
    corners = snapshot["coordinates"][case["topology"]]
    values = np.asarray(snapshot["order_parameter"]).reshape(len(corners), -1)[:, 0]
    base = cell_base(snapshot)
    rows = []
    for height in CUT_HEIGHTS_M:
        elements, _ = plane_sections(corners, base + height)
        v = values[elements]
        rows.append({"time_t0": snapshot["time"] / T0_S, "gap_m": base - substrate_top(case, snapshot),
                     "height_nm": round(height * 1e9), "elements": len(elements),
                     "min": float(v.min()) if len(v) else None, "mean": float(v.mean()) if len(v) else None,
                     "max": float(v.max()) if len(v) else None})
    return rows


def area_at(run, t_over_t0):
    """A/A0 at t/t0 (linear between series rows), None past the run's end."""
    if t_over_t0 > run["t"][-1] + 1e-9:
        return None
    return float(np.interp(t_over_t0, run["t"], run["area"]))


def fmt(value, digits=3):
    return "n/a" if value is None else f"{value:.{digits}f}"


def fit_text(fit):
    if fit is None:
        return "too few rows in the window"
    alpha, se, _, n, (lo, hi) = fit
    return f"{alpha:.3f} +- {se:.3f} over t/t0 in [{lo:.3g}, {hi:.3g}] ({n} rows)"


def parameter(run, section, key, default=None):
    value = run["parameters"].get(section, {}).get(key, default)
    return decode(value) if value is not None else default


def scheme_text(run):
    """The time scheme a run used, from its resolved parameters (the [time] and [nematic] options)."""
    scheme = parameter(run, "time", "scheme", None)
    if scheme is None:  # written before time.scheme: its switch
        implicit = str(parameter(run, "time", "implicit_viscosity", "false")).lower() in ("true", "1")
    else:
        implicit = scheme != "explicit"
    bulk = float(parameter(run, "cell", "bulk_modulus", 0.0))
    if not implicit:
        return f"explicit (bulk modulus {bulk:.4g} Pa)"
    return (f"IMEX ({scheme or 'imex'}): implicit cell viscosity, bulk modulus {bulk:.4g} Pa, up to "
            f"{parameter(run, 'nematic', 'max_substeps', '?')} director substeps")


def spreading_section(run, lines, where="data/fig7_9"):
    """Figs. 8-9 and the checks against the published laws."""
    lines += ["## Fig. 9: spreading area and power laws", ""]
    lines += ["**Paper (Sec. 3.2):** \"the temporal evolution of the cell spreading area approximately follows the "
              "trend A ~ t in the early stage\" (t = 0 to 0.12 t0); the late stage starts at 0.40 t0 with the actin "
              "tension, and \"both the early stage (A) and late stage (C) are well fitted by straight lines\" on "
              "log-log axes (power laws; the late exponent is not printed). Cuvelier et al. (2007), quoted there: "
              "contact radius ~ t^(1/2), i.e. A ~ t, early.", ""]
    if run is None:
        lines += [f"**Toolkit:** no Fig. 7-9 run in {where} (not run or failed).", ""]
        return None
    actin_on = float(parameter(run, "interface", "actin_on_time", 8e-6)) / T0_S
    t, area = run["t"], run["area"]
    early = power_law_fit(t, area, [0.015, 0.12])
    late = power_law_fit(t, area, [actin_on + 0.08, t[-1]])
    lines += [f"**Toolkit** (run {where}, {scheme_text(run)}; status `{run['status']}`, to t/t0 = {t[-1]:.3f}; fits by least squares on log A, "
              "+- the slope's standard error about the line, which measures straightness, not sampling error):", "",
              "| quantity | paper | toolkit |", "|---|---|---|",
              f"| early exponent alpha (A ~ t^alpha) | 1 (A ~ t) | {fit_text(early)} |",
              f"| late exponent alpha | power law, value not printed | {fit_text(late)} |"]
    for when in REPORT_TIMES_T0:
        lines.append(f"| A/A0 at t = {when} t0 | (Fig. 9a, read-off not attempted) | {fmt(area_at(run, when))} |")
    angle = run["series"].get("contact_angle_deg")
    if angle is not None and angle.size:
        lines.append(f"| contact angle at the end | 60 deg early, Eq. 2-3 late | {angle[-1]:.1f} deg |")
    lines += ["", "![Fig. 9a](figures/fig9a_area.png)", "",
              "*Fig. 9a: spreading area A/A0 (A0 = 78.54 um^2) against t/t0 (t0 = 20 us); the dashed line marks the "
              "actin tension's switch-on.*", "", "![Fig. 9b](figures/fig9b_loglog.png)", "",
              "*Fig. 9b: the same on log-log axes with the fitted power laws (exponent +- standard error, window).*", "",
              "## Fig. 8: moving contact line", "", "**Paper:** red rings at the fringe of the contact region at "
              "three instants (early soft contact, intermediate, late).", "",
              "![Fig. 8](figures/fig8_mcl_rings.png)", "",
              "*Fig. 8: contact-line nodes projected on the substrate plane, x and y in um, at t/t0 = 0.08, 0.40, "
              "0.80 (nearest snapshots).*", ""]

    # Inertial spreading: r = C (gamma R / rho)^(1/4) t^(1/2) (Biance et al. 2004 for drops; the
    # constant C is O(1)), against the measured contact radius in the early window.
    gamma = float(parameter(run, "interface", "gamma_cm", 0.0728))
    radius = float(parameter(run, "cell", "radius", 5e-6))
    density = float(parameter(run, "cell", "density", 1e3))
    prefactor = (gamma * radius / density) ** 0.25
    lines += ["## Checks against published spreading laws", ""]
    r = run["series"].get("contact_radius_m")
    if r is None or not r.size:
        lines += ["No contact_radius_m series in the run.", ""]
        return {"early": early, "late": late}
    time_s = run["series"]["time"][: r.size]
    window = (time_s / T0_S >= 0.015) & (time_s / T0_S <= 0.12) & (r > 0)
    measured_exponent = power_law_fit(time_s / T0_S, r, [0.015, 0.12])
    ratio = None
    if np.count_nonzero(window) >= 3:
        # the best prefactor of r = c t^(1/2) over the window (least squares in log r, exponent fixed)
        measured_c = float(np.exp(np.mean(np.log(r[window]) - 0.5 * np.log(time_s[window]))))
        ratio = measured_c / prefactor
    lines += [f"- **Inertial spreading** r(t) ~ (gamma R / rho)^(1/4) t^(1/2) with gamma = gamma_cm = {gamma:g} N/m, "
              f"R = {radius * 1e6:g} um, rho = {density:g} kg/m^3: prefactor {prefactor:.3e} m s^-1/2, i.e. "
              f"r = {prefactor * np.sqrt(0.05 * T0_S) * 1e6:.2f} um at 0.05 t0 and "
              f"{prefactor * np.sqrt(0.12 * T0_S) * 1e6:.2f} um at 0.12 t0.",
              f"  Measured early contact radius: r ~ t^({fit_text(measured_exponent)}); best r = c t^(1/2) over the "
              f"same window has c / (gamma R/rho)^(1/4) = {fmt(ratio, 3)}"
              + (" (r at 0.05 t0 measured %.2f um)." % (np.interp(0.05, time_s / T0_S, r) * 1e6) if ratio else "."),
              "  Caveat: the inertial law holds for a drop touching a wetting plane at a point; here the cell "
              "starts inside the adhesion's range (sigma0 = 1 um, a fifth of the cell) with an initial contact band, "
              "and the Ohnesorge number is ~0.5 (cellspread params), so viscosity is not negligible either: the "
              "comparison tests the order of magnitude of the prefactor, not the regime.",
              "- **Experimental early law** (Cuvelier et al. 2007): contact radius ~ t^(1/2), A ~ t. The toolkit's "
              f"early A exponent {fmt(early[0] if early else None)} (r exponent "
              f"{fmt(measured_exponent[0] if measured_exponent else None)}) against 1 (1/2).", ""]
    return {"early": early, "late": late}


def stiffness_section(cases, fidelity, lines):
    lines += ["## Fig. 10: substrates of three stiffnesses", "",
              "**Paper (Sec. 3.3, Eq. 49-51):** E0 = 20 kPa, nu0 = 0.493; substrates I, II, III have E = 2, 5, 10 E0 "
              "with eps = 2e-16, 5e-16, 1e-15 J (the adhesion is assumed stronger on stiffer substrates). \"The "
              "stiffer the substrate, the more (large area) the cell spreads\"; \"for a fixed instant, the stiffer "
              "the substrate, the larger the spreading area\".", "",
              "**Toolkit:** the calibrated beta is kept, so w scales with eps: w/gamma_cm = 0.08, 0.2, 0.4; effective "
              "angles early / late 67.7 / 49.8, 60.0 / 40.0, 45.6 / 15.0 deg (header of "
              f"studies/fig10_12_stiffness{'_quick' if fidelity == 'quick' else ''}.toml).", ""]
    if not cases:
        lines += ["No Fig. 10-12 runs in data/fig10_12.", ""]
        return
    end_times = sorted({float(np.floor(float(c["t"][-1]) * 1000 + 1e-6)) / 1000 for c in cases.values()})  # inside each run
    # 0.1 t0: inside every run's life when a strongly adhering case fails early (quick mesh).
    times = sorted(set([0.1, 0.2, 0.4] + [t for t in end_times if t > 0.4]))
    header = ("| case | E / E0 | eps (J) | status | reached t/t0 | steps (last series row) | wall (s) | "
              + " | ".join(f"A/A0 at {t:g} t0" for t in times) + " |")
    lines += [header, "|---" * (7 + len(times)) + "|"]
    for name in SUBSTRATES + list(VARIANTS):
        case = cases.get(name)
        if case is None:
            lines.append(f"| {name} | | | missing | | | | " + " | ".join("" for _ in times) + " |")
            continue
        e = float(parameter(case, "substrate", "youngs_modulus")) / E0_PA
        eps = float(parameter(case, "adhesion", "epsilon"))
        label = name if name in SUBSTRATES else f"{name} ({VARIANTS[name]})"
        lines.append(f"| {label} | {e:g} | {eps:.1e} | {case['status'].split(':')[0]} | {case['t'][-1]:.3f} | "
                     f"{case['steps'] if case['steps'] is not None else 'n/a'} | {fmt(case['wall_s'], 0)} | "
                     + " | ".join(fmt(area_at(case, t)) for t in times) + " |")
    lines.append("")
    # Numerical settings a case changes beyond E and eps (a per-case remedy), against case II's.
    reference = cases.get("II") or next(iter(cases.values()))

    def reference_value(section, key):
        value = reference["parameters"][section].get(key)
        return decode(value) if value is not None else ADDED_LATER.get((section, key))

    for name, case in cases.items():
        changed = [f"{section}.{key} = {decode(value)} (II: {reference_value(section, key)})"
                   for section in ("adhesion", "mesh", "nematic", "time", "substrate")
                   for key, value in case["parameters"].get(section, {}).items()
                   if section in reference["parameters"] and key not in ("epsilon", "youngs_modulus")
                   and str(decode(value)) != str(reference_value(section, key))]
        if changed:
            lines.append(f"- Case {name} also sets " + ", ".join(changed)
                         + " (the study's [[sweep]] entry says why, and what the setting moves where measured).")
    for when in times:
        values = {n: area_at(cases[n], when) for n in SUBSTRATES if n in cases}
        if len(values) == 3 and None not in values.values():
            ordered = values["I"] < values["II"] < values["III"]
            lines.append(f"- At t = {when:g} t0: A_I < A_II < A_III is **{'true' if ordered else 'false'}** "
                         f"({values['I']:.3f}, {values['II']:.3f}, {values['III']:.3f}).")
        elif values.get("I") is not None and values.get("II") is not None:
            missing = [n for n in SUBSTRATES if values.get(n) is None]
            lines.append(f"- At t = {when:g} t0: A_I < A_II is **{'true' if values['I'] < values['II'] else 'false'}** "
                         f"({values['I']:.3f}, {values['II']:.3f}; {', '.join(missing)} did not reach it).")

    def effect(low, mid, high, when):
        a = [area_at(cases[n], when) if n in cases else None for n in (low, mid, high)]
        return None if None in a else (a[0], a[1], a[2])

    for when in [t for t in times if t >= 0.4]:
        stiff = effect("E_I_eps_II", "II", "E_III_eps_II", when)
        adh = effect("E_II_eps_I", "II", "E_II_eps_III", when)
        if stiff:
            lines.append(f"- Stiffness alone (eps_II; E = 2, 5, 10 E0) at {when:g} t0: A/A0 = {stiff[0]:.3f}, "
                         f"{stiff[1]:.3f}, {stiff[2]:.3f} (range {max(stiff) - min(stiff):.3f}).")
        if adh:
            lines.append(f"- Adhesion alone (E = 5 E0; eps_I, eps_II, eps_III) at {when:g} t0: A/A0 = {adh[0]:.3f}, "
                         f"{adh[1]:.3f}, {adh[2]:.3f} (range {max(adh) - min(adh):.3f}).")
    # The Laplace pressure over the substrate's stiffness: the strain scale of the substrate under the
    # cell, which says whether stiffness alone can matter at all.
    laplace_pa = 2 * 0.0728 / 5e-6
    lines += ["", f"Scale: the Laplace pressure 2 gamma_cm / R = {laplace_pa:.2e} Pa against E = 40, 100, 200 kPa "
              f"gives substrate strains p/E ~ {laplace_pa / 4e4:.2f}, {laplace_pa / 1e5:.2f}, {laplace_pa / 2e5:.2f} "
              "under the contact, while the adhesion well moves the effective angle (Eq. 1-3 with w) and with it the "
              "equilibrium area (spherical caps: A/A0 = 2.59 at 60 deg, 3.66 at 40 deg). The one-factor-at-a-time "
              "rows above say which of the two the ordering comes from.", "",
              "![Fig. 10](figures/fig10_area_stiffness.png)", "",
              "*Fig. 10: A/A0 (A0 = 78.54 um^2) against t/t0 (t0 = 20 us) on substrates I, II, III (solid) and the "
              "one-factor-at-a-time variants (dashed).*", "",
              "## Fig. 11: final shapes", "", "**Paper:** the cell is flatter on the stiffer substrate.", "",
              "![Fig. 11](figures/fig11_final_shapes.png)", "",
              "*Fig. 11: side views (x-z, um) of the cell's outer surface at the last snapshot on I, II, III; the "
              "grey band is the substrate.*", ""]
    angles = {n: cases[n]["series"]["contact_angle_deg"][-1] for n in SUBSTRATES
              if n in cases and cases[n]["series"].get("contact_angle_deg", np.zeros(0)).size}
    if angles:
        lines += ["Measured final contact angles: " + ", ".join(f"{n} {a:.1f} deg" for n, a in angles.items()) + ".", ""]
    director = {n: bool(parameter(cases[n], "nematic", "enabled", True)) for n in SUBSTRATES if n in cases}
    lines += ["## Fig. 12: order parameter on horizontal cuts", "",
              "**Paper:** cos theta-bar on cuts 1500, 1000, 500 nm above the substrate for I, II, III; the patterns "
              "\"seem to indicate that the distributed moment field actually exerted torques on the center of the "
              "cell\".", ""]
    if not any(director.values()):
        lines += ["**Toolkit:** these runs have the director off (nematic.enabled = false), so the panels say \"no "
                  "director in this run\". Fig. 12 needs a run with the director on.", ""]
    else:
        lines += ["**Toolkit:** the element field `order_parameter` (cos theta-bar = p/|p| . n, Eq. 46) of each case's "
                  "last snapshot with finite values; every element the cut plane crosses is drawn as its section. The "
                  "cuts are measured from the cell's base (its lowest node within 1 um of the axis), not from the "
                  "substrate's top: the cell rests on the adhesion well a gap g above the substrate (g* = 0.637 um), "
                  "so a cut 500 nm above the substrate would lie in the gap.", "",
                  "| case | snapshot t/t0 | gap base-substrate (nm) | cut (nm above base) | elements crossed | "
                  "cos theta-bar min / mean / max |", "|---|---|---|---|---|---|"]
        all_rows = []
        for name in SUBSTRATES:
            for row in order_parameter_cuts(cases.get(name)):
                all_rows.append(row)
                lines.append(f"| {name} | {row['time_t0']:.3f} | {row['gap_m'] * 1e9:.0f} | {row['height_nm']} | "
                             f"{row['elements']} | " + (f"{row['min']:+.4f} / {row['mean']:+.4f} / {row['max']:+.4f}"
                                                        if row['elements'] else "-") + " |")
        lines.append("")
        crossed = [row for row in all_rows if row["elements"]]
        if crossed:
            largest = max(max(abs(row["min"]), abs(row["max"])) for row in crossed)
            mean = max(abs(row["mean"]) for row in crossed)
            lines += [f"Over all cuts |cos theta-bar| <= {largest:.3f} and every cut's mean is within {mean:.4f} of 0"
                      + (": p stays nearly perpendicular to the director" if largest < 0.2 else "")
                      + ". The figure's colour bar spans +- a round value above the largest |cos theta-bar|, not "
                      "[-1, 1].", ""]
    lines += ["![Fig. 12](figures/fig12_order_parameter.png)", "",
              "*Fig. 12: cos theta-bar (-) in x-y (um) on cuts 1500, 1000, 500 nm above the cell's base (rows) for "
              "I, II, III (columns), each crossed element's section coloured by its value.*", ""]


def calibration_section(source, lines):
    lines += ["## Calibration: what changed from the printed parameters", "",
              "The printed set cannot hold (`cellspread params studies/presets/paper-as-printed.toml`: cos theta_Y = "
              "13.34, w = 5.3e17 J/m^2, an explicit step of 3e-18 s). `studies/presets/paper-calibrated.toml` changes "
              "(derivations in [reference/calibration.md](../reference/calibration.md)):", "",
              "| parameter | printed | calibrated | why |", "|---|---|---|---|",
              "| beta_cell = beta_substrate | 3.3e28 1/m^3 | 5.687e18 1/m^3 | w = 0.2 gamma_cm at eps = 5e-16 J: holds the "
              "cell without swamping the tensions |",
              "| gamma_ms | 0.985 N/m | 0.03534 N/m | effective angle 60 deg (the paper's text) with w counted |",
              "| gamma_actin | 0.063 N/m | 0.019368 N/m | a late-stage angle exists only below 0.0364 N/m; 40 deg chosen |",
              "| mesh grading (not printed) | 0.5 | 0.358 cell, 0.428 substrate | every critical step above the "
              "printed dt = 1.25e-10 s |", ""]


def differences_section(fits, cases, fidelity, lines):
    lines += ["## Where the results differ, and why", ""]
    if fits and fits.get("early"):
        lines.append(f"- Early exponent {fits['early'][0]:.2f} against the paper's 1 (A ~ t): the run starts with the "
                     "cell already inside the adhesion's range (0.5-1 um gap, sigma0 = 1 um) and the contact band's "
                     "smooth weight gives an initial area; the window's choice moves alpha by more than its standard "
                     "error.")
    if fidelity == "quick":
        director = any(bool(parameter(c, "nematic", "enabled", True)) for c in cases.values())
        lines.append("- Quick fidelity: coarse meshes (cell 256 hex8, substrate 448 hex8), director "
                     + ("on (nematic.max_substeps substeps)" if director else "off")
                     + "; the quick study's header estimates the late curve uncertain by ~20 % from discretisation; "
                     "the Fig. 10-12 quick sweep stops at 0.6 t0 (budget), so its late stage covers 0.2 t0. Fig. 12's "
                     "cuts cross at most 8 elements across the cell's diameter (4^3 core + 2 shell layers): a pattern, "
                     "not a resolved field.")
    for name, case in cases.items():
        if case["status"] != "complete":
            lines.append(f"- Case {name} did not complete: status `{case['status']}` at t/t0 = {case['t'][-1]:.3f} (its log "
                         f"in data/fig10_12/{name}.log names the cause); its curve ends there and the orderings above "
                         "use only the instants it reached." + mesh_quality_history(case))
    if fidelity == "quick":
        lines.append("- Paper fidelity (`cellspread figures --fidelity paper --only paper`, its own report): the seven "
                     "Fig. 10-12 cases on the paper's meshes to 0.8 t0 under IMEX settings, Figs. 7-9 from "
                     "studies/fig7_9_reference.toml (the Fig. 7-9 scene under the same settings). "
                     "The explicit paper-mesh run of studies/fig7_9_spreading.toml (its header; substrate side then "
                     "free) had a late exponent of 0.13 against this quick run's ~0.5: the late stage is mesh-dependent.")
    if fidelity == "paper":
        lines.append("- Paper fidelity: the paper's meshes (cell 4000 hex8, substrate 2916 hex8) and duration (0.8 t0), "
                     "director on (unless a case's settings above say otherwise); every case runs the IMEX settings "
                     "of studies/fig10_12_stiffness.toml (implicit cell "
                     "viscosity, bulk modulus 220 MPa / 16, up to 16 director substeps) instead of the printed explicit "
                     "dt, validated on the Fig. 7-9 scene (E = 220 kPa) against its explicit paper run: A/A0 within "
                     "0.26 % at every Fig. 7 instant to 0.64 t0 (BENCHMARKS.md, \"IMEX\"; substrate side then free). "
                     "Figs. 7-9 are that scene under these settings (studies/fig7_9_reference.toml), not case II "
                     "(E = 100 kPa). The one-factor-at-a-time cases that carry a remedy (listed above) differ from II in it "
                     "too: the study's [[sweep]] entries give what each remedy moves in A, measured, and the stiffness-"
                     "alone spread should be read against it.")
    lines += ["- The paper's areas are not tabulated, so the comparison is of trends and exponents, not of values.", ""]


def equation_table(source, lines):
    path = os.path.join(source, "paper", "README.md")
    lines += ["## Equation to function", ""]
    if not os.path.isfile(path):
        lines += ["(paper/README.md not found)", ""]
        return
    with open(path) as handle:
        table = [line.rstrip("\n") for line in handle if line.startswith("|")]
    lines += ["From [paper/README.md](README.md):", ""] + table + [""]


def series_file(source, out_dir, relative):
    """A refinement series' table or summary (`relative` to the source tree, under paper/): the
    one beside this report (OUT/..., as `cellspread figures --fidelity converged` writes it) if
    there is one, else the source tree's."""
    beside = os.path.join(out_dir, os.path.relpath(relative, "paper"))
    return beside if os.path.isfile(beside) else os.path.join(source, relative)


def read_json(path):
    if not os.path.isfile(path):
        return None
    with open(path) as handle:
        return json.load(handle)


def figs7_9_claims(series, lines):
    """The claims of Figs. 7-9 against the twin's refinement series (paper/twin/twin_vs_3d.json,
    tools/plot_twin.py): the two exponents on the finest mesh with their fit-window ranges and
    the change from the next-finest mesh, and A/A0 with its band."""
    if series is None:
        lines.append("| Figs. 7-9 claims | - | (no paper/twin/twin_vs_3d.json: run tools/plot_twin.py) | - |")
        return
    meshes = [m for m in series["meshes"] if m["early"] and m["late"]]
    if len(meshes) < 2:
        lines.append("| Figs. 7-9 claims | - | (the twin's series has fewer than two meshes with both exponents) | - |")
        return
    finest, next_finest = meshes[-1], meshes[-2]

    def exponent(which):
        fit = finest[which]
        window = (f" (fit window's ends +-25 %: {fit['window_low']:.3f} ... {fit['window_high']:.3f})"
                  if fit["window_low"] is not None else "")
        change = abs(fit["alpha"] - next_finest[which]["alpha"]) if next_finest[which] else float("nan")
        return fit, f"{fit['alpha']:.3f}{window}; {change:.3f} from the next-finest mesh", change

    early, early_text, _ = exponent("early")
    inside = early["window_low"] is not None and early["window_low"] <= 1.0 <= early["window_high"]
    lines.append(f"| the early stage follows A ~ t (Sec. 3.1, Fig. 9a; Cuvelier et al. 2007) | alpha = 1 | "
                 f"{early_text} ({finest['label']}) | "
                 + ("1 lies inside the fit window's range" if inside else
                    "1 lies outside the fit window's range: " + ("faster" if early["alpha"] > 1 else "slower") +
                    " than A ~ t") + " |")
    late, late_text, late_change = exponent("late")
    alone = finest.get("late_alone")
    alone_text = f"; the late stage alone (A - A_on against t - t_on) {alone['alpha']:.3f}" if alone else ""
    spread = (late["window_high"] - late["window_low"]) if late["window_low"] is not None else float("nan")
    lines.append(f"| the late stage is a power law after the actin onset (Sec. 3.1, Fig. 9b) | a straight line on "
                 f"log-log axes, value not printed | {late_text}{alone_text} | "
                 + (f"converged in the mesh (change {late_change:.3f}) but not a single power law: the exponent "
                    f"moves by {spread:.3f} with the fit window" if spread > 0.5 * max(late["alpha"], 1e-12) else
                    f"a power law, alpha = {late['alpha']:.3f}") + " |")
    instants = [i for i in series["instants"] if i["finest"] is not None]
    if instants:
        text = "; ".join(f"{i['t_over_t0']:.2f} t0: {i['finest']:.3f}"
                         + (f" +- {i['band']:.3f}" if i["band"] is not None else "") for i in instants)
        lines.append(f"| A/A0 at the Fig. 7 instants (Fig. 9a) | read from the figure only | {text} "
                     f"({finest['label']}, band from the series) | the finest mesh within 0.5 % of its Richardson "
                     f"estimate at {series['within_half_percent']} of {len(series['instants'])} instants "
                     f"(an estimate at {series['estimates']}; elsewhere the series is not in its asymptotic range) |")


def claims_section(source, out_dir, lines):
    """The paper's claims of Figs. 10 and 12 against the converged answers: each claim, the paper's
    value, ours with its margin, and the verdict (resolved only where a difference exceeds twice
    its margin), from the series' summaries (paper/twin/fig10_twin.json, paper/fig12_mesh/
    fig12_mesh.json) that the drawing tools wrote."""
    lines += ["## Claims against the converged answers", "",
              "Each number below is read from the refinement series' summaries (the twin's series k = 1 ... 8 for "
              "Figs. 7-9; the twin under one scheme for Fig. 10; the 3D cell meshes n = 10, 14, 18 for Fig. 12). "
              "Margins: the sum of the two cases' bands "
              "(tools/convergence.py); a difference is resolved where it exceeds twice its margin.", "",
              "| claim (paper) | paper's value | ours, with margin | verdict |", "|---|---|---|---|"]
    figs7_9_claims(read_json(series_file(source, out_dir, "paper/twin/twin_vs_3d.json")), lines)
    fig10 = read_json(series_file(source, out_dir, "paper/twin/fig10_twin.json"))
    if fig10 is None:
        lines += ["| Fig. 10 claims | - | (no paper/twin/fig10_twin.json: run tools/plot_twin_stiffness.py) | - |"]
    else:
        effects = {e["b"] + "-" + e["a"]: e for e in fig10["effects"]}
        meshes = "k = " + ", ".join(str(k) for k in fig10["refinements"])

        def describe(effect):
            rows = effect["instants"]
            text = "; ".join(f"{r['t_over_t0']:.1f} t0: {r['difference']:+.3f} +- {r['margin']:.3f}" for r in rows)
            resolved = [f"{r['t_over_t0']:.1f}" for r in rows if r["resolved"]]
            return text, resolved

        ordering = [effects.get("II-I"), effects.get("III-II")]
        if all(ordering):
            texts = [describe(e) for e in ordering]
            both = sorted(set(texts[0][1]) & set(texts[1][1]))
            positive = all(r["difference"] > 0 for e in ordering for r in e["instants"])
            verdict = ("holds at every instant" if positive else "does not hold at every instant") + (
                f"; both steps resolved at {', '.join(both)} t0" if both else "; both steps resolved at no instant")
            lines.append(f"| at a fixed instant, the stiffer substrate (I -> II -> III) spreads more (Sec. 3.3) | "
                         f"I < II < III | A/A0 differences II - I: {texts[0][0]}; III - II: {texts[1][0]} ({meshes}) | "
                         f"{verdict} |")
        stiffness, adhesion = effects.get("E_III_eps_II-E_I_eps_II"), effects.get("E_II_eps_III-E_II_eps_I")
        if stiffness and adhesion:
            s_text, s_resolved = describe(stiffness)
            a_text, a_resolved = describe(adhesion)
            verdict = (f"stiffness alone resolved at {', '.join(s_resolved) + ' t0' if s_resolved else 'no instant'}, "
                       f"adhesion alone at {', '.join(a_resolved) + ' t0' if a_resolved else 'no instant'}: ")
            verdict += ("the ordering comes from the adhesion that Eq. 49-51 tie to E" if len(a_resolved) > len(s_resolved)
                        else "neither factor dominates within the margins")
            lines.append(f"| the spread follows the stiffness (Sec. 3.3: \"the stiffer the substrate, the more the cell "
                         f"spreads\"; eps raised with E by assumption, Eq. 49-51) | E the cause | stiffness alone "
                         f"(E = 2 -> 10 E0 at eps_II): {s_text}; adhesion alone (eps_I -> eps_III at E_II): {a_text} | "
                         f"{verdict} |")
    fig12 = read_json(series_file(source, out_dir, "paper/fig12_mesh/fig12_mesh.json"))
    if fig12 is None:
        lines += ["| Fig. 12 claims | - | (no paper/fig12_mesh/fig12_mesh.json: run tools/plot_order_parameter_mesh.py) | - |"]
    else:
        rms = ", ".join(f"n = {m['n']}: {m['rms_whole_cell']:.3f}" for m in fig12)
        m4 = ", ".join(f"{(m['cuts'].get('1000') or {}).get('m4', float('nan')):.3f}" for m in fig12)
        growing = all(b["rms_whole_cell"] > a["rms_whole_cell"] for a, b in zip(fig12, fig12[1:]))
        verdict = ("a mesh pattern: cos(theta-bar) is 0 in the continuum (verification "
                   "axisymmetric_order_parameter_vanishes) and " + ("grows" if growing else "does not shrink") +
                   " with refinement in 3D")
        lines.append(f"| the cos(theta-bar) pattern on the cuts shows the dipole field's torques on the centre (Fig. 12) | "
                     f"a four-fold pattern | whole-cell rms {rms}; four-fold amplitude at 1000 nm {m4} | {verdict} |")
    lines.append("")


ERROR_BAR_TABLES = [
    ("Figs. 7-9: the twin's refinement series beside the 3D scene", "paper/twin/twin_vs_3d.md",
     "cellspread run studies/fig7_9_twin_convergence.toml; tools/plot_twin.py"),
    ("Figs. 7-9: the 3D scene with its substrate at 2x beside the twin", "paper/twin/3d_substrate2/twin_vs_3d.md",
     "cellspread run studies/fig7_9_3d_vs_twin.toml; tools/plot_twin.py --three-d"),
    ("Fig. 10: the seven substrates on the twin under one scheme, with bands, effects and the 3D sweep",
     "paper/twin/fig10_twin.md",
     "cellspread run studies/fig10_12_twin.toml --set mesh.refinement=K; studies/fig10_12_fast.toml; "
     "tools/plot_twin_stiffness.py"),
    ("Fig. 12: cos(theta-bar) against the cell mesh", "paper/fig12_mesh/fig12_mesh.md",
     "cellspread run studies/fig12_mesh.toml; tools/plot_order_parameter_mesh.py"),
]


def error_bars_section(source, out_dir, lines):
    """The refinement series' tables (error bands, observed orders, effects with margins) as the
    drawing tools wrote them beside their charts (series_file: beside this report, else in the
    source tree); `cellspread figures --fidelity converged` reruns every series and redraws them."""
    lines += ["## Error bars: refinement series", "",
              "The tables below are the ones the series' drawing tools wrote from their runs. "
              "`cellspread figures --fidelity converged -j 2` reruns every series (37 min on two cores; "
              "paper/README.md gives each study alone and its cost) and redraws them. Bands are the grid "
              "convergence index (Fs = 1.25) where three meshes give an order in (0.5, 3), else 3 x the larger "
              "of the last change and the one before over 2 (tools/convergence.py).", ""]
    for title, relative, command in ERROR_BAR_TABLES:
        path = series_file(source, out_dir, relative)
        lines += [f"### {title}", "", f"From `{relative}` ({command}).", ""]
        if not os.path.isfile(path):
            lines += ["(not there: run the command above)", ""]
            continue
        with open(path) as handle:
            body = [line.rstrip("\n") for line in handle if not line.startswith("# ")]
        lines += body + [""]


def include_tables(path, missing, lines):
    """The markdown a drawing script wrote beside its charts, or a line saying why it is not there."""
    if os.path.isfile(path):
        with open(path) as handle:
            lines += handle.read().rstrip("\n").split("\n")
    else:
        lines.append(missing)


def speed_section(data, lines):
    """The speed charts: the tables and captions tools/plot_speed.py wrote beside its charts."""
    lines += ["## Speed: work-precision, stability, scaling", ""]
    include_tables(os.path.join(data, "speed", "speed_tables.md"),
                   "(no data/speed/speed_tables.md: the speed charts were not made; "
                   "`cellspread figures --only speed` makes them)", lines)
    lines.append("")


def beyond_section(out_dir, lines):
    """Beyond the paper: the crawling and durotaxis tables tools/plot_beyond.py wrote beside its
    charts (OUT/figures/beyond.md)."""
    lines += ["## Beyond the paper: a cell that crawls, durotaxis", "",
              "The paper ends at \"a specific asymmetrical actin tension effect ... might lead to the cell crawling "
              "phenomenon\" (Sec. 3.1, 4); these studies run it, with a contact friction the paper does not have "
              "(reference/running.md, \"Beyond the paper\").", ""]
    include_tables(os.path.join(out_dir, "figures", "beyond.md"),
                   "(no figures/beyond.md: the crawling and durotaxis studies were not run; "
                   "`cellspread figures --only beyond` runs and draws them)", lines)
    if os.path.isfile(os.path.join(out_dir, "figures", "beyond_traction", "traction_map.png")):
        lines += ["", "### Traction maps of the crawling cell (crawl3d, a = 0.5, the last snapshot)", "",
                  "What a traction force microscopy experiment would see under the cell: the substrate top's traction "
                  "t (Pa) with arrows of its in-plane part, and the strain energy U and net traction F over the run "
                  "(tools/plot_traction.py).", "",
                  "![traction map](figures/beyond_traction/traction_map.png)", "",
                  "![traction energy](figures/beyond_traction/traction_energy.png)"]
    lines.append("")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out-dir", required=True, help="the figures command's folder (data/, figures/)")
    parser.add_argument("--fidelity", choices=["quick", "paper"], default="quick")
    parser.add_argument("--source", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        help="the source tree (paper/README.md, reference/)")
    parser.add_argument("--spreading", default=None,
                        help="the Fig. 7-9 run's results.h5 (default OUT/data/fig7_9/results.h5)")
    args = parser.parse_args(argv)
    data = os.path.join(args.out_dir, "data")
    spreading_path = args.spreading or os.path.join(data, "fig7_9", "results.h5")
    spreading = read_results(spreading_path)
    cases = {}
    for name in SUBSTRATES + list(VARIANTS):
        run = read_results(os.path.join(data, "fig10_12", name, "results.h5"))
        if run is not None:
            cases[name] = run
    lines = ["# Fan & Li, reproduced: report", "",
             f"Generated by `cellspread figures --fidelity {args.fidelity}` (tools/make_report.py) on "
             f"{datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}. A0 = 78.54 um^2, t0 = 20 us as in the paper; "
             "SI units otherwise. Every number below is read from the runs in data/; a missing run says so.", ""]
    fits = spreading_section(spreading, lines, os.path.relpath(os.path.dirname(spreading_path), args.out_dir))
    stiffness_section(cases, args.fidelity, lines)
    lines += ["## Verification chart: the 2D droplet's contact angle", "",
              "**Paper:** the tensions give the 60 deg angle of Young's law (Eq. 1). **Toolkit:** "
              "verification/young_angle_droplet2d, angle error against mesh size and adhesion strength "
              "(data paper/data/young_angle_droplet2d.csv, not rerun by the figures command: ~2 min).", "",
              "![Young angle error](figures/young_angle_error.png)", "",
              "*Verification: contact-angle error (deg) of the 2D droplet against the smallest element (um) for 60, "
              "90, 120 deg, and against w/gamma_cm; the 2 deg tolerance shaded.*", ""]
    speed_section(data, lines)
    beyond_section(args.out_dir, lines)
    claims_section(args.source, args.out_dir, lines)
    error_bars_section(args.source, args.out_dir, lines)
    calibration_section(args.source, lines)
    differences_section(fits, cases, args.fidelity, lines)
    equation_table(args.source, lines)
    out = os.path.join(args.out_dir, "REPORT.md")
    write_whole(out, "\n".join(lines))
    print(f"make_report: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
