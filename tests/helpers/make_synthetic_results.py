#!/usr/bin/python3
"""A tiny synthetic results set in the layout `cellspread figures` writes (for tests/test_figures.cpp).

    /usr/bin/python3 tests/helpers/make_synthetic_results.py OUT

Writes OUT/data/fig7_9/results.h5 and OUT/data/fig10_12/<case>/results.h5 for the seven sweep
cases: a spherical-cap-like A(t) = a t (early) growing slower late, a single hex8 "cell" and a
single hex8 substrate (meshes and two snapshots for Fig. 7), the director off (the quick studies now carry it; this tests the "no director"
panel), status "complete". Only the groups the drawing scripts and make_report.py read are
written; the numbers mean nothing physically.
"""
import os
import sys

import h5py
import numpy as np

T0_S = 20e-6
CASES = {"I": (4e4, 2e-16), "II": (1e5, 5e-16), "III": (2e5, 1e-15), "E_I_eps_II": (4e4, 5e-16),
         "E_III_eps_II": (2e5, 5e-16), "E_II_eps_I": (1e5, 2e-16), "E_II_eps_III": (1e5, 1e-15)}
HEX = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
# The hex8's six faces (VTK corner order), the cell's "outer" face set for Fig. 7.
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])


def write(path, youngs_modulus, epsilon, t_end_t0):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    t = np.linspace(0.0, t_end_t0 * T0_S, 81)
    scale = epsilon / 5e-16
    area_m2 = 78.54e-12 * scale * np.where(t < 0.12 * T0_S, 20 * t / T0_S, 2.4 * (t / (0.12 * T0_S)) ** 0.3)
    with h5py.File(path, "w") as f:
        series = f.create_group("series")
        series["time"] = t
        series["spreading_area_m2"] = area_m2
        series["contact_radius_m"] = np.sqrt(area_m2 / np.pi)
        series["contact_angle_deg"] = np.full_like(t, 60.0)
        series["min_scaled_jacobian"] = np.full_like(t, 0.5)
        series["energy_residual_J"] = np.zeros_like(t)
        series["energy_stored_J"] = np.zeros_like(t)
        sections = {"cell": {"radius": 5e-6, "density": 1e3}, "interface": {"actin_on_time": 8e-6, "gamma_actin": 0.019,
                    "gamma_cm": 0.0728}, "adhesion": {"sigma0": 1e-6, "epsilon": epsilon},
                    "substrate": {"youngs_modulus": youngs_modulus}, "nematic": {"enabled": False}}
        for name, attributes in sections.items():
            group = f.create_group("parameters/" + name)
            for key, value in attributes.items():
                group.attrs[key] = value
        f.create_group("provenance").attrs["status"] = "complete"
        cell_x = (HEX - [0.5, 0.5, 0.0]) * 4e-6 + [0, 0, 0.6e-6]
        f["mesh/cell/coordinates"] = cell_x
        f["mesh/cell/topology"] = np.arange(8).reshape(1, 8)
        f["mesh/cell/face_sets/outer"] = HEX_FACES
        substrate_x = np.array([[x, y, z] for z in (-1e-6, 0.0) for y in (-2e-6, 2e-6) for x in (-2e-6, 2e-6)])
        f["mesh/substrate/coordinates"] = substrate_x
        f["mesh/substrate/topology"] = np.array([[0, 1, 3, 2, 4, 5, 7, 6]])
        f["mesh/substrate/face_sets/top"] = np.array([[4, 5, 7, 6]])
        f["mesh/substrate/node_sets/top"] = np.array([4, 5, 6, 7])
        for index, when in enumerate([0.0, t[-1]]):
            snapshot = f.create_group("snapshots/%06d" % index)
            snapshot.attrs["time"] = when
            snapshot["cell/coordinates"] = cell_x
            snapshot["cell/velocity"] = np.full((8, 3), 1e-3)
            snapshot["cell/mcl_nodes"] = np.arange(4)
            snapshot["substrate/coordinates"] = substrate_x
            snapshot["substrate/velocity"] = np.zeros((8, 3))


def main(argv):
    if len(argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    data = os.path.join(argv[1], "data")
    write(os.path.join(data, "fig7_9", "results.h5"), 2.2e5, 5e-16, 0.8)
    for name, (youngs_modulus, epsilon) in CASES.items():
        write(os.path.join(data, "fig10_12", name, "results.h5"), youngs_modulus, epsilon, 0.6)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
