"""The forward-dynamics pieces of the model section (issue 15): dense against articulated body.

`BM_ForwardDynamics` forms B and factors it (O(n^2) to O(n^3)); `BM_ForwardDynamics_ABA`
is the articulated-body recursion (O(n), cpp/src/articulated_body.cpp). The plant picks
between them by n (cpp/src/plant/plant_dynamics.cpp); the crossover measured here is what
that threshold is taken from.
"""

from __future__ import annotations

DENSE = "BM_ForwardDynamics"
ARTICULATED = "BM_ForwardDynamics_ABA"
INVERSE = "BM_InverseDynamics_On"
# Claimed O(n) up to n = 128 (issue 15): tighter than the products' 1.2, since
# over n = 10..128 an n log n cost already fits about 1.1.
LINEAR_FAMILIES = (ARTICULATED, INVERSE)
EXPONENT_LIMIT = 1.1


def crossover(dense: dict[int, float], articulated: dict[int, float]) -> int | None:
    """Smallest measured n from which the recursion is faster at every larger measured n.

    None if it is not faster at the largest n measured by both.
    """
    common = sorted(set(dense) & set(articulated))
    first = None
    for n in reversed(common):
        if articulated[n] < dense[n]:
            first = n
        else:
            break
    return first


def comparison_lines(dense: dict[int, float], articulated: dict[int, float]) -> list[str]:
    """A table of both algorithms at the sizes both ran, and the crossover; [] if none."""
    common = sorted(set(dense) & set(articulated))
    if not common:
        return []
    lines = ["### Forward dynamics: dense against articulated body", "",
             f"`{DENSE}` (B formed, Cholesky) against `{ARTICULATED}` (articulated-body "
             "recursion, B never formed), median real time per call of the same run.", "",
             "| n | dense [ns] | articulated body [ns] | dense / articulated |", "|--:|--:|--:|--:|"]
    for n in common:
        d, a = dense[n], articulated[n]
        lines.append(f"| {n} | {d:,.0f} | {a:,.0f} | {d / a:,.2f}× |")
    n_cross = crossover(dense, articulated)
    lines.append("")
    if n_cross is None:
        lines.append(f"Crossover: the recursion is not faster at n = {common[-1]}, the largest size measured.")
    elif n_cross == common[0]:
        lines.append(f"Crossover: the recursion is faster at every size measured (n ≥ {n_cross}).")
    else:
        lines.append(f"Crossover: the recursion is faster from n = {n_cross} on (of the sizes measured); "
                     "the plant's threshold (`kArticulatedBodyFromSegments`, cpp/src/plant/plant_dynamics.cpp) "
                     "is taken from it.")
    lines.append("")
    return lines
