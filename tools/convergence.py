"""Grid convergence of one quantity on a refinement series: observed order, Richardson estimate and
the grid convergence index (GCI), the error bar a mesh study states (Roache, "Quantification of
uncertainty in computational fluid dynamics", Annu. Rev. Fluid Mech. 29, 1997; Celik et al., "Procedure
for estimation and reporting of uncertainty due to discretization in CFD applications", J. Fluids
Eng. 130, 078001, 2008).

For three meshes with a constant ratio r = h_coarse / h_medium = h_medium / h_fine (2 for a halving)
and values f3 (coarse), f2, f1 (fine):
  p      = ln(|f3 - f2| / |f2 - f1|) / ln r                 observed order (monotone series only)
  f_ext  = f1 + (f1 - f2) / (r^p - 1)                       Richardson estimate of the h -> 0 value
  GCI_21 = Fs |(f1 - f2) / f1| / (r^p - 1)                  the fine mesh's relative error band
  GCI_32 = Fs |(f2 - f3) / f2| / (r^p - 1)
  R      = GCI_32 / (r^p GCI_21)                            1 in the asymptotic range
with the safety factor Fs = 1.25 for a three-mesh study. Outside a monotone series (the two
differences of opposite sign), or where p falls outside (0.5, 3), the three meshes are not in their
asymptotic range: no order, no estimate, and the band falls back to Fs = 3 times the larger of the
last difference and the one before it over r (Roache's two-mesh rule with p unknown, and no smaller
than first-order convergence from the coarse pair would leave), flagged as such. Why the upper 3:
the schemes are at most second order, so an observed order above 3 is two curves crossing near the
finest mesh, not convergence (measured: the Fig. 10 twin's case II at 0.1 t0, 1.714 / 1.737 / 1.737,
gave p = 5.3 and a band of 0.0004 on the last difference alone).

Pure functions of numbers: tests/test_convergence.py checks them on series with a known limit.
"""

import math

SAFETY_FACTOR = 1.25  # Roache's Fs for a three-mesh study with an observed order
FALLBACK_FACTOR = 3.0  # Roache's Fs when the order cannot be observed (two meshes, or not asymptotic)
ORDER_RANGE = (0.5, 3.0)  # observed orders outside this are taken as out of the asymptotic range


def three_mesh(coarse, medium, fine, ratio=2.0):
    """The convergence of one quantity on three meshes (coarse, medium, fine), h falling by `ratio`.

    Returns a dict: order (None unless monotone and in ORDER_RANGE), extrapolated (Richardson,
    None without an order), gci_fine (relative band of the fine value, a fraction), gci_medium,
    asymptotic_ratio (GCI_32 / (r^p GCI_21), 1 in the asymptotic range; None without an order),
    asymptotic (bool: an order was observed), band (absolute half-width of the fine value's
    error bar, in the quantity's units) and fine_to_extrapolated (|f1 / f_ext - 1|, None without
    an estimate).
    """
    values = (coarse, medium, fine)
    result = {"order": None, "extrapolated": None, "gci_fine": None, "gci_medium": None,
              "asymptotic_ratio": None, "asymptotic": False, "band": None, "fine_to_extrapolated": None}
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values) or not ratio > 1.0:
        return result
    d_coarse, d_fine = medium - coarse, fine - medium
    fallback = FALLBACK_FACTOR * max(abs(d_fine), abs(d_coarse) / ratio)
    if d_fine == 0.0 and d_coarse == 0.0:
        result.update(gci_fine=0.0, gci_medium=0.0, band=0.0, asymptotic=True, extrapolated=fine,
                      fine_to_extrapolated=0.0)
        return result
    if d_fine == 0.0 or d_coarse == 0.0 or d_coarse * d_fine < 0.0:
        result.update(band=fallback, gci_fine=fallback / abs(fine) if fine != 0.0 else None)
        return result
    order = math.log(abs(d_coarse) / abs(d_fine)) / math.log(ratio)
    if not ORDER_RANGE[0] < order < ORDER_RANGE[1]:
        result.update(band=fallback, gci_fine=fallback / abs(fine) if fine != 0.0 else None)
        return result
    growth = ratio**order - 1.0
    extrapolated = fine + d_fine / growth
    gci_fine = SAFETY_FACTOR * abs(d_fine / fine) / growth
    gci_medium = SAFETY_FACTOR * abs(d_coarse / medium) / growth
    result.update(order=order, extrapolated=extrapolated, gci_fine=gci_fine, gci_medium=gci_medium,
                  asymptotic_ratio=gci_medium / (ratio**order * gci_fine), asymptotic=True,
                  band=gci_fine * abs(fine), fine_to_extrapolated=abs(fine / extrapolated - 1.0))
    return result


def series(values, ratio=2.0):
    """three_mesh on the last three of `values` (coarsest first); with two values only the
    fallback band FALLBACK_FACTOR |f1 - f2|; with fewer, nothing."""
    if len(values) >= 3:
        return three_mesh(values[-3], values[-2], values[-1], ratio)
    result = three_mesh(float("nan"), float("nan"), float("nan"), ratio)
    if len(values) == 2 and all(math.isfinite(v) for v in values):
        result["band"] = FALLBACK_FACTOR * abs(values[1] - values[0])
        result["gci_fine"] = result["band"] / abs(values[1]) if values[1] != 0.0 else None
    return result
