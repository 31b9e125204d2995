#!/usr/bin/env python3
"""The fast-settings benchmark: the fast run of the Figs. 7-9 scene against its reference.

usage: fast_vs_reference.py OUT_DIR

OUT_DIR holds reference/ and fast/ (one results.h5 each) and reference.time, fast.time (bash time
lines "wall_s user_s", written by fast_vs_reference.sh; the peak memory is the run's own,
/provenance peak_rss_MiB). Prints a Markdown report and
writes it to OUT_DIR/fast_vs_reference.md: A/A0 of both runs at every Fig. 7 instant (the
snapshot instants, which the run loop lands on exactly), the relative difference, and each run's
steps, wall, CPU and peak memory with their ratio. Exit code 0 when both runs are complete, 1
otherwise (the report then says which is not).
"""

import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from plot_speed import area_at_instants, read_case  # noqa: E402

T0 = 20e-6  # s, the paper's time unit
A0 = math.pi * 5e-6 ** 2  # m^2, the initial cell's cross-section (R = 5 um, Sec. 3.1)


def read_time(path):
    """(wall s, user s) from a bash time line, NaNs when absent."""
    try:
        with open(path) as f:
            wall, user = f.read().split()[-2:]
        return float(wall), float(user)
    except (OSError, ValueError):
        return math.nan, math.nan


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    out = argv[1]
    runs = {name: read_case(os.path.join(out, name)) for name in ("reference", "fast")}
    lines = ["# Fast settings against the reference", ""]
    missing = [n for n, r in runs.items() if r is None or r["status"] != "complete"]
    for name, run in runs.items():
        lines.append(f"- {name}: {run['status'] if run else 'no results.h5'}; overrides: "
                     f"{', '.join(run['overrides']) if run and run['overrides'] else '(none)'}")
    lines.append("")
    if not missing:
        ref, fast = runs["reference"], runs["fast"]
        t_ref, a_ref = area_at_instants(ref)
        t_fast, a_fast = area_at_instants(fast)
        lines += ["| t / t0 | A/A0 reference | A/A0 fast | difference |", "|---|---|---|---|"]
        worst = 0.0
        for ti, ar, af in zip(t_ref, a_ref, a_fast):
            diff = (af - ar) / ar
            worst = max(worst, abs(diff))
            lines.append(f"| {ti / T0:.2f} | {ar / A0:.4f} | {af / A0:.4f} | {100 * diff:+.2f} % |")
        lines += ["", f"Largest |difference| over the {len(t_ref)} instants: **{100 * worst:.2f} %** "
                  f"(target: within 2 %).", ""]
        cost = {n: read_time(os.path.join(out, n + ".time")) for n in runs}
        lines += ["| run | steps | wall s | CPU s (user) | CPU ms / step | peak RSS MiB |", "|---|---|---|---|---|---|"]
        for name, run in runs.items():
            wall, user = cost[name]
            lines.append(f"| {name} | {run['steps']} | {wall:.1f} | {user:.1f} | {1e3 * user / run['steps']:.2f} | "
                         f"{run['rss']:.0f} |")
        (w_ref, u_ref), (w_fast, u_fast) = cost["reference"], cost["fast"]
        lines += ["", f"Ratio reference / fast: CPU {u_ref / u_fast:.2f}x, wall {w_ref / w_fast:.2f}x, "
                  f"steps {ref['steps'] / fast['steps']:.2f}x (both runs side by side, one thread each).", ""]
        for name, label in (("fast_alone", "one thread"), ("fast_2threads", "two threads")):
            again = read_case(os.path.join(out, name))
            if again is None or again["status"] != "complete":
                continue
            w_again, u_again = read_time(os.path.join(out, name + ".time"))
            same = all(a == b for a, b in zip(area_at_instants(again)[1], a_fast))
            lines += [f"The fast settings alone on {label}: {w_again:.1f} s wall, {u_again:.1f} s CPU, "
                      f"{again['steps']} steps; A at the instants {'bitwise that of' if same else 'NOT equal to'} "
                      f"the run beside the reference; wall ratio to the one-thread reference {w_ref / w_again:.1f}x.", ""]
    else:
        lines += [f"Not compared: {', '.join(missing)} not complete.", ""]
    text = "\n".join(lines)
    with open(os.path.join(out, "fast_vs_reference.md"), "w") as f:
        f.write(text)
    print(text)
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
