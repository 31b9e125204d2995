#!/usr/bin/python3
"""Chart of the 2D droplet's contact-angle error (verification/young_angle_droplet2d).

Reads the CSV that `young_angle_droplet2d --adhesion-sweep --data FILE` writes and draws two
panels: the error against the smallest cell element for theta = 60, 90, 120 deg (the mesh
refinement series) and the error of the 90 deg droplet against the adhesion's strength w /
gamma_cm, where the model stops obeying Young's law. The issue's tolerance (2 deg) is shaded.

    /usr/bin/python3 tools/plot_young.py paper/data/young_angle_droplet2d.csv paper/figures/young_angle_error.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_rows(path):
    with open(path, newline="") as handle:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(handle)]


def main(argv):
    if len(argv) != 3:
        sys.stderr.write("usage: plot_young.py DATA.csv OUT.png\n")
        return 2
    rows = read_rows(argv[1])
    base_work = 0.1
    fig, (mesh_ax, work_ax) = plt.subplots(1, 2, figsize=(11.5, 4.4), constrained_layout=True)

    colours = {60.0: "tab:blue", 90.0: "tab:green", 120.0: "tab:red"}
    for theta, colour in colours.items():
        series = sorted((r for r in rows if r["requested_deg"] == theta and r["work_over_gamma_cm"] == base_work),
                        key=lambda r: r["smallest_element_m"])
        if not series:
            continue
        h = [r["smallest_element_m"] * 1e9 for r in series]
        err = [r["error_deg"] for r in series]
        mesh_ax.plot(h, err, "o-", color=colour, label=f"theta_Y = {theta:.0f} deg")
        for r, x, y in zip(series, h, err):
            mesh_ax.annotate(f"n={int(r['core_cells'])}", (x, y), textcoords="offset points", xytext=(4, 4),
                             fontsize=7, color=colour)
    mesh_ax.axhspan(-2, 2, color="0.9", zorder=0, label="tolerance +-2 deg")
    mesh_ax.axhline(0, color="0.5", lw=0.8)
    mesh_ax.set_xlabel("smallest cell element h_min (nm)")
    mesh_ax.set_ylabel("measured - requested angle (deg)")
    mesh_ax.set_title(f"mesh refinement (w / gamma_cm = {base_work}, sigma0 / r = 0.2)")
    mesh_ax.invert_xaxis()
    mesh_ax.legend(fontsize=8)

    sweep = sorted((r for r in rows if r["requested_deg"] == 90.0 and r["core_cells"] == 8),
                   key=lambda r: r["work_over_gamma_cm"])
    if sweep:
        work_ax.semilogx([r["work_over_gamma_cm"] for r in sweep], [r["error_deg"] for r in sweep], "s-",
                         color="tab:green", label="theta_Y = 90 deg, core 8")
    work_ax.axhspan(-2, 2, color="0.9", zorder=0, label="tolerance +-2 deg")
    work_ax.axhline(0, color="0.5", lw=0.8)
    work_ax.set_xlabel("adhesion work / gamma_cm (-)")
    work_ax.set_ylabel("measured - requested angle (deg)")
    work_ax.set_title("adhesion strength (gamma_ms derived from theta_Y)")
    work_ax.legend(fontsize=8)

    fig.suptitle("2D droplet: contact angle against Young's law with the adhesion's work counted", fontsize=11)
    fig.savefig(argv[2], dpi=150)
    print(f"wrote {argv[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
