"""Building blocks shared by the config schemas (`rubdyn.config.schema`, `rubdyn.config.system`)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError

# Physical bounds of the mass and stiffness ratios (to the rotor's): six decades either way cover
# every real engine, stator and wing; beyond them the modes are numerical noise (eigenvalues that
# span more than the digits of a double), not physics.
RATIO_MIN = 1e-6
RATIO_MAX = 1e6


def _pair(value: Any) -> Any:
    """Accept a TOML array ``[x, y]`` for a complex value."""
    if isinstance(value, list):
        return tuple(value)
    return value


Complex2 = Annotated[tuple[float, float], BeforeValidator(_pair)]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


def _factors(lower: float, strict: bool):
    """A validator of an ``(x, y)`` pair of support factors bounded below by ``lower``.

    The error is raised on the whole field (not an element), so `_format_error`
    names the field, shows the pair and says the bound in one line.
    """
    bound = f"> {lower:g}" if strict else f">= {lower:g}"

    def check(value: tuple[float, float]) -> tuple[float, float]:
        if any(not (v > lower if strict else v >= lower) for v in value):
            raise PydanticCustomError(
                "factor_pair", "each factor of [x, y] must be finite and {bound}", {"bound": bound}
            )
        return value

    return AfterValidator(check)


# per-axis factors ``[x, y]`` on a nominal support stiffness (> 0) or damping coefficient (>= 0)
StiffnessFactors = Annotated[tuple[float, float], BeforeValidator(_pair), _factors(0.0, strict=True)]
DampingFactors = Annotated[tuple[float, float], BeforeValidator(_pair), _factors(0.0, strict=False)]


def contact_law_options(law: Any) -> list[str]:
    """The contact-law options beyond the paper's that a ``[contact]`` table (or a station) turns on, as phrases."""
    if getattr(law, "law", "rub") == "deadband":
        return [f"deadband law (radial clearance), damping {law.damping:g}"]
    out = []
    if law.exponent != 1.0:
        out.append(f"Hertz exponent {law.exponent:g}")
    if law.damping > 0.0:
        out.append(f"contact damping {law.damping:g} ({law.damping_law})")
    if law.friction_law == "sliding":
        out.append(f"sliding friction, R = {law.radius:g}, v_reg = {law.slip_regularisation:g}")
    return out
