"""Time discretisation of the transported displacement in transient rolling (docs/contact.md).

The local shift of a step is S = W + Δt·Du/Dt, the material derivative taken along the
characteristics x + V t on which the material flows through the patch. The paper's eq 8,
S = W + u − u′ (u′ the previous step's displacement carried one element), is the backward-Euler
(BDF1) difference; BDF-k uses k earlier steps: S_I = W_I + Σ_{j=0..k} a_j u_{n+1−j}(x_I + j l).
BDF1 dissipates part of the creep work numerically (first order in l/a: 81 % of the Archard
energy identity at l = 1 mm on the paper's case); BDF3 meets it to 0.4 %.
"""

from __future__ import annotations

from types import MappingProxyType

#: a_j of S = W + Σ_j a_j u_{n+1−j}(x + j l), j = 0 … k, per scheme name.
BDF_COEFFICIENTS = MappingProxyType(
    {
        "paper": (1.0, -1.0),
        "bdf2": (1.5, -2.0, 0.5),
        "bdf3": (11.0 / 6.0, -3.0, 1.5, -1.0 / 3.0),
    }
)


def coefficients(scheme: str, steps_taken: int) -> tuple[float, ...]:
    """The coefficients a_j for the next step after ``steps_taken`` steps from rest.

    The order ramps up from rest (BDF1, then BDF2, then the scheme's order): a multistep
    difference over a history that began at rest would miss the jump of the first step
    (Mindlin's stiffness of the first step from rest is that of BDF1).
    """
    full = BDF_COEFFICIENTS[scheme]
    order = min(len(full) - 1, steps_taken + 1)
    ramp = ("paper", "bdf2", "bdf3")[order - 1]
    return BDF_COEFFICIENTS[ramp] if order < len(full) - 1 else full


def increment_weights(scheme: str) -> tuple[float, ...]:
    """β_i of the scheme's difference of a rigid displacement y over its last k increments:
    Σ_j a_j y_{n+1−j} = Σ_{i<k} β_i Δ_{n+1−i}, Δ_m = y_m − y_{m−1}, β_i = Σ_{j≤i} a_j
    (paper: 1; BDF2: 3/2, −1/2; BDF3: 11/6, −7/6, 1/3).

    The structures' motion enters the local shift as a rigid slip W; taken with the same
    difference as the contact's own displacement, a contact in full stick follows the wheel
    exactly (S = 0 ⇔ u + y constant). Taken as the last increment alone (BDF1) against a BDF2/3
    transport, the stick force lags the displacement by half a step: negative damping
    ζ ≈ ω Δt/4 of the modes the contact's stiffness holds (docs/interaction.md, "Low speeds").
    """
    a = BDF_COEFFICIENTS[scheme]
    out, acc = [], 0.0
    for aj in a[:-1]:
        acc += aj
        out.append(acc)
    return tuple(out)
