"""Validated parameters of a rub problem (docs/theory.md §1-§4).

A `Config` is frozen, plain data: the normalised parameter set of the paper's
Table 1 (rotor mass and stiffness are the units of mass and stiffness, time is
in ``1/omega_r``, lengths in the unit of the clearance ``h``), the formulation
and the solver settings. Every field has the Table 1 default, so ``Config()``
and an empty TOML file are the paper's case. A ``[dimensional]`` table (kg,
N/m, N s/m, mm) is the alternative input; it is converted to the normalised
set here and kept for reporting. ``formulation = "general"`` takes named
tables instead (nodes, springs, wing modes, contact stations, unbalances,
loads: `rubdyn.config.system`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import tomli_w
from pydantic import (
    BaseModel,
    BeforeValidator,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    model_validator,
)

from rubdyn.config.base import (
    RATIO_MAX,
    RATIO_MIN,
    Complex2,
    DampingFactors,
    NonNegative,
    Positive,
    StiffnessFactors,
    _Section,
    contact_law_options,
)
from rubdyn.config.checks import check_path
from rubdyn.config.event import Event, check_event
from rubdyn.config.fatigue import Fatigue, check_fatigue
from rubdyn.config.limits import (
    LYAPUNOV_MIN_PERIODS,
    MASS_MAX_KG,
    MASS_MIN_KG,
    STIFFNESS_MAX,
    STIFFNESS_MIN,
    check_record_samples,
)
from rubdyn.config.messages import SchemaTree, bounds, format_error, submodel
from rubdyn.config.readers import (  # noqa: F401 - re-exported: their old place, kept for one release
    _is_number,
    files_beside,
    parse_toml,
    read_pairs_csv,
    read_text,
    read_toml,
)
from rubdyn.config.rotor_model import RotorModel, resolve_paths
from rubdyn.config.system import (
    BUILTIN_SECTIONS,
    Loads,
    Mode,
    Name,
    Node,
    Spring,
    Stations,
    Unbalance,
    Units,
    check_general,
    general_layout,
    general_options,
)
from rubdyn.errors import ConfigError, shown

Formulation = Literal["rotor-stator", "paper", "coupled", "general"]
FORMULATIONS: tuple[str, ...] = ("rotor-stator", "paper", "coupled", "general")


Ratio = Annotated[float, Field(ge=RATIO_MIN, le=RATIO_MAX)]
RATIO_RANGE = f"within [{RATIO_MIN:g}, {RATIO_MAX:g}]"


class _Checked(_Section):
    """A model whose constructor raises `ConfigError` (one line) instead of pydantic's ValidationError.

    ``model_validate`` goes through ``__init__`` too (pydantic calls a custom
    ``__init__``); there the ConfigError becomes a ``value_error`` that
    `_format_error` prints unchanged, so both paths give the same line.
    """

    def __init__(self, /, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise ConfigError(_format_error(exc)) from None
        except RecursionError:
            raise ConfigError(f"{type(self).__name__}: the input is nested too deeply") from None


class Rotor(_Section):
    """Rotor (eq. 6): damping ratio, unbalance ``eps_m``, offset ``eps_r``, support anisotropy.

    ``stiffness_xy = [kx, ky]`` scales the support stiffness ``k_r`` in x and y
    (x: ``kx k_r``), ``damping_xy = [cx, cy]`` the damping coefficient ``c_r``.
    The normalisation stays on the nominal ``k_r`` (``omega_r = sqrt(k_r/m_r)``),
    so the rotor alone has natural frequencies ``sqrt(kx)`` and ``sqrt(ky)``.
    """

    zeta: NonNegative = 0.05
    unbalance: Complex2 = (0.0, 1.0)
    offset: Complex2 = (0.0, 0.0)
    stiffness_xy: StiffnessFactors = (1.0, 1.0)
    damping_xy: DampingFactors = (1.0, 1.0)

    @property
    def eps_m(self) -> complex:
        return complex(*self.unbalance)

    @property
    def eps_r(self) -> complex:
        return complex(*self.offset)


class Stator(_Section):
    """Stator (eq. 7): ``gamma_m = m_s/m_r``, ``gamma_k = k_s/k_r``, damping, offset ``eps_s``.

    ``damping_convention = "paper"`` reads ``zeta`` as ``c_s = 2 zeta k_s/omega_s``
    with ``omega_s^2 = k_s/m_r`` (the paper's); ``"modal"`` as the usual
    ``c_s = 2 zeta sqrt(k_s m_s)``. ``stiffness_xy = [kx, ky]`` scales ``k_s``
    in x and y, ``damping_xy = [cx, cy]`` the damping coefficient ``c_s``
    (`damping`, the nominal value, is unchanged by them).
    """

    mass_ratio: Ratio = Field(0.5, description=f"gamma_m = m_s/m_r, {RATIO_RANGE}")
    stiffness_ratio: Ratio = Field(2.0, description=f"gamma_k = k_s/k_r, {RATIO_RANGE}")
    zeta: NonNegative = 0.05
    damping_convention: Literal["paper", "modal"] = "paper"
    offset: Complex2 = (0.0, 1.0)
    stiffness_xy: StiffnessFactors = (1.0, 1.0)
    damping_xy: DampingFactors = (1.0, 1.0)

    @property
    def eps_s(self) -> complex:
        return complex(*self.offset)

    @property
    def damping(self) -> float:
        """Normalised damping coefficient ``c_s/(m_r omega_r)``."""
        if self.damping_convention == "paper":
            return 2.0 * self.zeta * math.sqrt(self.stiffness_ratio)
        return 2.0 * self.zeta * math.sqrt(self.stiffness_ratio * self.mass_ratio)


class Contact(_Section):
    """Contact (eq. 1-3): clearance ``h``, ``gamma_c = k_c/k_r``, damping ``c_c``, friction ``mu``.

    Options beyond the paper (docs/theory.md §4.2-§4.4; `rubdyn.model.system.contact_force_cs`):

    - ``exponent``: the elastic normal force is ``k_c (|d| - h)^exponent``
      (1: the paper's linear spring; 1.5: Hertzian point contact). ``k_c``
      then has units of force per ``length^exponent``.
    - ``damping_law``: with ``c_c > 0``, ``"no-pull"`` (default) takes the
      normal force ``max(0, k_c pen^e + c_c pen')`` along ``d/|d|``, so it never
      pulls (the paper's Fig. 2 discussion); ``"paper"`` is eq. 2 literally,
      ``c_c d(delta)/dt``, which pulls while the rotor leaves the stator.
    - ``friction_law``: ``"paper"`` is ``f_c = (1 + i mu) f_n`` whatever the
      motion; ``"sliding"`` opposes the slip velocity of the contact point,
      ``v_slip = R Omega + (tangential relative velocity)``:
      ``f_c = (1 + i mu s) f_n`` with ``s = v_slip/sqrt(v_slip^2 + v_reg^2)``
      (a smooth sign; ``v_reg = slip_regularisation``). ``radius`` is the
      rotor radius ``R`` in clearance units.
    """

    clearance: Positive = 2.0
    stiffness_ratio: Ratio = Field(20.0, description=f"gamma_c = k_c/k_r, {RATIO_RANGE}")
    damping: NonNegative = 0.0
    friction: NonNegative = 0.1
    exponent: Annotated[float, Field(ge=1.0, le=3.0)] = 1.0
    damping_law: Literal["no-pull", "paper"] = "no-pull"
    friction_law: Literal["paper", "sliding"] = "paper"
    radius: Positive = 100.0
    slip_regularisation: Annotated[float, Field(gt=0, le=10.0)] = 0.01


class ContactStation(Contact):
    """A contact station: a contact law between a ``rotor`` and a ``static`` node.

    ``law = "rub"`` (default) is the built-in contact law (`Contact`, docs/theory.md §4.1-§4.5);
    ``law = "deadband"`` a radial-clearance deadband spring (§4.6): zero force for ``|d| <= clearance``,
    ``stiffness_ratio (|d| - clearance)`` plus ``damping`` times the radial velocity beyond it, never
    pulling, without friction.

    ``rotor_offset`` (``eps_r``) turns with the shaft; ``static_offset``
    (``eps_s``) is fixed. The defaults are those of the built-in ``[contact]``;
    the offsets default to zero. In SI input (`rubdyn.config.system.Units`)
    ``stiffness`` may give ``k_c`` in N/m^exponent instead of ``stiffness_ratio``.
    """

    rotor: Name
    static: Name
    rotor_offset: Complex2 = (0.0, 0.0)
    static_offset: Complex2 = (0.0, 0.0)
    stiffness: Annotated[float, Field(ge=STIFFNESS_MIN, le=STIFFNESS_MAX)] | None = None
    law: Literal["rub", "deadband"] = "rub"


def _contact_kind(value: Any) -> str:
    """``[contact]`` is one table in a built-in formulation, named stations in a general config."""
    if isinstance(value, Stations) or (
        isinstance(value, dict) and value and all(isinstance(v, ContactStation) for v in value.values())
    ):
        return STATIONS_TAG
    return CONTACT_TAG


# the tags of the two forms of [contact]; in brackets, so error locations drop them (`_format_error`)
CONTACT_TAG, STATIONS_TAG = "[contact]", "[stations]"
ContactTables = Annotated[
    Annotated[Contact, Tag(CONTACT_TAG)] | Annotated[dict[str, ContactStation], Tag(STATIONS_TAG)],
    Discriminator(_contact_kind),
]


class Wing(_Section):
    """Wing (formulations ``paper`` and ``coupled``): ``gamma_w``, ``kappa_w``, ``zeta_w``.

    ``zeta_w`` is the damping ratio of the wing alone, ``c_w = 2 zeta_w sqrt(k_w m_w)``.
    """

    mass_ratio: Ratio = Field(3.0, description=f"gamma_w = m_w/m_r, {RATIO_RANGE}")
    stiffness_ratio: Ratio = Field(1.6, description=f"kappa_w = k_w/k_r, {RATIO_RANGE}")
    zeta: NonNegative = 0.0

    @property
    def damping(self) -> float:
        """Normalised damping coefficient ``c_w/(m_r omega_r)``."""
        return 2.0 * self.zeta * math.sqrt(self.stiffness_ratio * self.mass_ratio)


class Solver(_Section):
    """Integrator and steady-state settings.

    The transient lasts at least ``transient_periods`` forcing periods and is
    extended, in blocks, while the stroboscopic map has not converged to
    ``steady_tol``, up to ``max_transient_periods``. ``initial`` picks the
    state at ``t = 0`` (`rubdyn.model.system.initial_state`): ``"auto"`` the linear
    steady response where it does not touch the stator, else rest;
    ``"linear"`` or ``"rest"`` always.
    A response that reaches ``runaway_amplitude`` (normalised length) is
    stopped and reported as a runaway. ``lyapunov`` says at which points the
    largest Lyapunov exponent is computed (docs/theory.md §7.1): ``"auto"``
    where the response does not settle to a periodic orbit, ``"all"``
    everywhere, ``"off"`` nowhere (such points are then ``undetermined``);
    it is averaged over ``lyapunov_periods`` forcing periods from the start
    of the recorded window; unset, over `rubdyn.timeint.lyapunov.DEFAULT_PERIODS`,
    shortened where that would more than double the cost of the point.
    """

    method: Literal["dop853", "dopri5"] = "dop853"
    rtol: Annotated[float, Field(gt=0, le=1e-2)] = 1e-8
    atol: Annotated[float, Field(gt=0, le=1.0)] = 1e-10
    transient_periods: Annotated[int, Field(ge=0, le=10**7)] = 300
    warm_transient_periods: Annotated[int, Field(ge=0, le=10**7)] = 50
    max_transient_periods: Annotated[int, Field(ge=0, le=10**7)] = 5000
    record_periods: Annotated[int, Field(ge=1, le=10**6)] = 100
    samples_per_period: Annotated[int, Field(ge=4, le=2**16)] = 64
    steady_tol: Annotated[float, Field(gt=0, lt=1)] = 1e-6
    runaway_amplitude: Positive = 1000.0
    max_steps: Annotated[int, Field(ge=100)] = 50_000_000
    initial: Literal["auto", "linear", "rest"] = "auto"
    lyapunov: Literal["auto", "all", "off"] = "auto"
    lyapunov_periods: Annotated[int, Field(ge=LYAPUNOV_MIN_PERIODS, le=10**6)] | None = None

    @model_validator(mode="after")
    def _record_fits(self) -> Solver:
        check_record_samples(self.record_periods, self.samples_per_period)
        return self


# Physical bounds of dimensional masses (kg) and stiffnesses (N/m) (`rubdyn.config.limits`); the ratios
# derived from them are bounded too (RATIO_MIN, RATIO_MAX).
Mass = Annotated[float, Field(ge=MASS_MIN_KG, le=MASS_MAX_KG)]
Stiffness = Annotated[float, Field(ge=STIFFNESS_MIN, le=STIFFNESS_MAX)]


class Dimensional(_Section):
    """Dimensional input: masses in kg, stiffnesses in N/m, damping in N s/m, lengths in mm.

    Only the rotor mass and stiffness are required; every other quantity
    defaults to the Table 1 ratio applied to the rotor's values. Normalised
    lengths are then in mm and speeds relative to ``omega_r = sqrt(k_r/m_r)``.
    Masses are bounded to [1e-9, 1e12] kg, stiffnesses to [1e-6, 1e18] N/m,
    and the ratios they give to the normalised sections' bounds.
    """

    rotor_mass: Mass
    rotor_stiffness: Stiffness
    rotor_damping: NonNegative | None = None
    stator_mass: Mass | None = None
    stator_stiffness: Stiffness | None = None
    stator_damping: NonNegative | None = None
    contact_stiffness: Stiffness | None = None
    contact_damping: NonNegative = 0.0
    wing_mass: Mass | None = None
    wing_stiffness: Stiffness | None = None
    wing_damping: NonNegative = 0.0
    clearance: Positive = 2.0
    unbalance: Complex2 = (0.0, 1.0)
    rotor_offset: Complex2 = (0.0, 0.0)
    stator_offset: Complex2 = (0.0, 1.0)

    @model_validator(mode="after")
    def _finite_omega_r(self) -> Dimensional:
        omega_r = self.omega_r
        if not (math.isfinite(omega_r) and omega_r > 0.0):
            raise ValueError(
                f"dimensional: rotor_stiffness = {shown(self.rotor_stiffness)} and rotor_mass = "
                f"{shown(self.rotor_mass)} give omega_r = sqrt(k_r/m_r) = {omega_r!r} rad/s; "
                "it must be a finite number > 0"
            )
        return self

    @property
    def omega_r(self) -> float:
        """Rotor natural frequency in rad/s."""
        return math.sqrt(self.rotor_stiffness) / math.sqrt(self.rotor_mass)

    def normalised(self, damping_convention: str) -> dict[str, dict[str, Any]]:
        """The normalised sections this table stands for.

        Square roots are taken of each factor, so tiny or huge masses and
        stiffnesses give tiny or huge ratios (which the sections reject by
        name), never a division by zero.
        """
        m_r, k_r = self.rotor_mass, self.rotor_stiffness
        root = math.sqrt(k_r) * math.sqrt(m_r)
        m_s = self.stator_mass if self.stator_mass is not None else 0.5 * m_r
        k_s = self.stator_stiffness if self.stator_stiffness is not None else 2.0 * k_r
        m_w = self.wing_mass if self.wing_mass is not None else 3.0 * m_r
        k_w = self.wing_stiffness if self.wing_stiffness is not None else 1.6 * k_r
        k_c = self.contact_stiffness if self.contact_stiffness is not None else 20.0 * k_r
        zeta_r = 0.05 if self.rotor_damping is None else self.rotor_damping / (2.0 * root)
        stator_ref = math.sqrt(k_s) * math.sqrt(m_r if damping_convention == "paper" else m_s)
        zeta_s = 0.05 if self.stator_damping is None else self.stator_damping / (2.0 * stator_ref)
        return {
            "rotor": {"zeta": zeta_r, "unbalance": self.unbalance, "offset": self.rotor_offset},
            "stator": {
                "mass_ratio": m_s / m_r,
                "stiffness_ratio": k_s / k_r,
                "zeta": zeta_s,
                "offset": self.stator_offset,
            },
            "contact": {
                "clearance": self.clearance,
                "stiffness_ratio": k_c / k_r,
                "damping": self.contact_damping / root,
            },
            "wing": {
                "mass_ratio": m_w / m_r,
                "stiffness_ratio": k_w / k_r,
                "zeta": self.wing_damping / (2.0 * math.sqrt(k_w) * math.sqrt(m_w)),
            },
        }


# the [dimensional] keys each derived normalised value comes from, so an error names the user's key
DERIVED_FROM: dict[tuple[str, str], tuple[str, ...]] = {
    ("rotor", "zeta"): ("rotor_damping", "rotor_mass", "rotor_stiffness"),
    ("rotor", "unbalance"): ("unbalance",),
    ("rotor", "offset"): ("rotor_offset",),
    ("stator", "mass_ratio"): ("stator_mass", "rotor_mass"),
    ("stator", "stiffness_ratio"): ("stator_stiffness", "rotor_stiffness"),
    ("stator", "zeta"): ("stator_damping", "stator_stiffness", "stator_mass"),
    ("stator", "offset"): ("stator_offset",),
    ("contact", "clearance"): ("clearance",),
    ("contact", "stiffness_ratio"): ("contact_stiffness", "rotor_stiffness"),
    ("contact", "damping"): ("contact_damping", "rotor_mass", "rotor_stiffness"),
    ("wing", "mass_ratio"): ("wing_mass", "rotor_mass"),
    ("wing", "stiffness_ratio"): ("wing_stiffness", "rotor_stiffness"),
    ("wing", "zeta"): ("wing_damping", "wing_mass", "wing_stiffness"),
}


def _check_derived(dim: Dimensional, section: str, values: dict[str, Any], merged: dict[str, Any]) -> None:
    """Raise a ValueError naming the user's [dimensional] keys if a derived value of ``section`` is out of range."""
    model = submodel(Config.model_fields[section].annotation)[0]
    if model is None:  # not a table of keys: nothing derived to check
        return
    try:
        model.model_validate(merged)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = str(err["loc"][0]) if err["loc"] else ""
        if field not in values:
            return  # a key the user gave in [section]: reported as usual
        keys = DERIVED_FROM.get((section, field), ())
        given = [k for k in keys if k in dim.model_fields_set] or list(keys[:1])
        sources = " and ".join(f"dimensional.{k} = {shown(getattr(dim, k))}" for k in given)
        raise ValueError(
            f"{sources} give{'s' if len(given) == 1 else ''} {section}.{field} = {shown(values[field])}: "
            f"{bounds((section, field), None, _TREE) or err['msg']}"
        ) from None


class Config(_Checked):
    """A whole rub problem: formulation, physical sections, solver settings.

    ``Config(...)`` and `replace` raise `rubdyn.ConfigError` with one line
    naming the field for a bad value. A general config (``formulation =
    "general"``) has the tables ``node``, ``spring``, ``mode``, ``unbalance``,
    ``loads``, ``system`` and named stations in ``contact`` instead of the
    built-in ``rotor``, ``stator``, ``wing`` (`rubdyn.config.system`).
    """

    formulation: Formulation = "coupled"
    rotor: Rotor = Rotor()
    stator: Stator = Stator()
    contact: ContactTables = Contact()
    wing: Wing = Wing()
    solver: Solver = Solver()
    dimensional: Dimensional | None = None
    # the tables of formulation = "general" (rubdyn.config.system)
    node: dict[str, Node] | None = None
    spring: dict[str, Spring] | None = None
    mode: dict[str, Mode] | None = None
    unbalance: dict[str, Unbalance] | None = None
    loads: Loads | None = None
    system: Units | None = None
    rotor_model: RotorModel | None = None
    # a blade release and run-down (rubdyn.config.event, rubdyn event)
    event: Event | None = None
    # the S-N curve of the mounts and the diversion time (rubdyn.config.fatigue), any formulation
    fatigue: Fatigue | None = None

    @model_validator(mode="before")
    @classmethod
    def _from_dimensional(cls, data: Any) -> Any:
        data = general_layout(data)
        if not isinstance(data, dict) or data.get("dimensional") is None:
            return data
        raw = data["dimensional"]
        if not isinstance(raw, (dict, Dimensional)):
            raise ValueError(
                f"dimensional = {shown(raw)}: must be a table of keys ([dimensional] in TOML), "
                f"allowed: {', '.join(Dimensional.model_fields)}"
            )
        try:
            dim = raw if isinstance(raw, Dimensional) else Dimensional.model_validate(raw)
        except ValidationError as exc:
            raise ValueError(_format_error(exc, prefix="dimensional")) from None
        convention = (data.get("stator") or {}).get("damping_convention", "paper")
        if isinstance(data.get("stator"), Stator):
            convention = data["stator"].damping_convention
        merged = dict(data)
        for section, values in dim.normalised(convention).items():
            given = data.get(section) or {}
            if isinstance(given, BaseModel):
                given = given.model_dump(exclude_defaults=True)
            if not isinstance(given, dict):
                continue  # not a table: the section's own validation says so
            clash = sorted(set(given) & set(values))
            if clash:
                raise ValueError(
                    f"{section}.{clash[0]} is set by the [dimensional] table; give it there, not in [{section}]"
                )
            merged[section] = {**given, **values}
            _check_derived(dim, section, values, merged[section])
        merged["dimensional"] = dim
        return merged

    @model_validator(mode="after")
    def _general_checks(self) -> Config:
        if self.formulation == "general":
            check_general(self)
        # bounds relative to the references of this config (its units), once they are known
        if self.event is not None:
            check_event(self, self.event)
        if self.fatigue is not None:
            check_fatigue(self, self.fatigue)
        return self

    @property
    def is_general(self) -> bool:
        """Whether the config is a general system (named nodes, springs, modes and stations)."""
        return self.formulation == "general"

    @property
    def stations(self) -> dict[str, ContactStation]:
        """The contact stations of a general config by name (empty for a built-in formulation)."""
        return self.contact if isinstance(self.contact, dict) else {}

    def options(self) -> list[str]:
        """The options beyond the paper that are on, as short phrases (empty for the paper's model)."""
        if self.is_general:
            return general_options(self)
        out = []
        for part in ("rotor", "stator"):
            sec = getattr(self, part)
            if sec.stiffness_xy != (1.0, 1.0) or sec.damping_xy != (1.0, 1.0):
                out.append(f"{part} supports k_xy {list(sec.stiffness_xy)}, c_xy {list(sec.damping_xy)}")
        out.extend(contact_law_options(self.contact))
        return out

    @property
    def has_wing(self) -> bool:
        if self.is_general:
            return bool(self.mode)
        return self.formulation != "rotor-stator"

    def replace(self, **changes: Any) -> Config:
        """A validated copy with top-level fields replaced (e.g. ``formulation``)."""
        data = self.to_dict()
        data.update(changes)
        return config_from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """The config as it would be written to TOML (reloads to an equal Config)."""
        data = self.model_dump(mode="json", exclude_none=True)
        if self.is_general:
            for section in BUILTIN_SECTIONS:
                data.pop(section, None)
            if not isinstance(self.contact, dict):
                data.pop("contact", None)  # a ROSS rotor alone has no station: the built-in contact law is not its
            for station in data.get("contact", {}).values():
                if "stiffness" in station:
                    # SI: the ratio is derived from the stiffness in N/m^exponent, which is what the user gave
                    station.pop("stiffness_ratio", None)
            # the order of the documentation: parts first, solver settings last
            order = ("formulation", "system", "node", "spring", "mode", "contact", "unbalance", "loads")
            data = {**{k: data[k] for k in order if k in data}, **{k: v for k, v in data.items() if k not in order}}
        if self.dimensional is not None:
            derived = self.dimensional.normalised(self.stator.damping_convention)
            for section, values in derived.items():
                for key in values:
                    data[section].pop(key, None)
                if not data[section]:
                    del data[section]
        return data

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())


#: the Config's models, as `rubdyn.config.messages.format_error` reads a validation error's location
_TREE = SchemaTree(Config, {CONTACT_TAG: (Contact, False), STATIONS_TAG: (ContactStation, True)})


_T = TypeVar("_T")


def _given(value: _T | None, key: str) -> _T:
    """A ramp's ``key`` that its kind needs: `RampProfile` checks on validation that it is given."""
    if value is None:
        raise ValueError(f"the ramp has no '{key}'")
    return value


def _rows(value: Any) -> Any:
    """Accept a list of ``[time, speed]`` lists (TOML, JSON, Python) for a ramp table."""
    if isinstance(value, (list, tuple)):
        return tuple(tuple(row) if isinstance(row, list) else row for row in value)
    return value


class RampProfile(_Checked):
    """A shaft-speed history ``Omega(t)`` for a run-down or run-up (`rubdyn.ramp`).

    - ``linear``: from ``start`` to ``stop`` at ``|dOmega/dt| = rate``
      (units ``omega_r^2``); it lasts ``|stop - start|/rate``.
    - ``exponential``: ``Omega = stop + (start - stop) exp(-t/tau)``, the
      spool-down of a windmilling engine to its windmilling speed ``stop``;
      it lasts ``duration`` (default ``5 tau``).
    - ``table``: ``(time, speed)`` nodes, linear in between (a measured
      run-down); times are shifted to start at 0.

    The phase is ``phi = int Omega dt`` (exact for each kind).
    """

    kind: Literal["linear", "exponential", "table"] = "linear"
    start: Positive | None = None
    stop: Positive | None = None
    rate: Positive | None = None
    tau: Positive | None = None
    duration: Positive | None = None
    table: Annotated[tuple[tuple[float, float], ...] | None, BeforeValidator(_rows)] = None

    @model_validator(mode="after")
    def _complete(self) -> RampProfile:
        need = {"linear": ("start", "stop", "rate"), "exponential": ("start", "stop", "tau"), "table": ("table",)}[
            self.kind
        ]
        for key in need:
            if getattr(self, key) is None:
                raise ValueError(f"a {self.kind} ramp needs '{key}'")
        unused = [
            k
            for k in ("start", "stop", "rate", "tau", "duration", "table")
            if k not in need and getattr(self, k) is not None
        ]
        if self.kind == "exponential" and "duration" in unused:
            unused.remove("duration")
        if unused:
            raise ValueError(
                f"'{unused[0]}' does not apply to {'an' if self.kind == 'exponential' else 'a'} {self.kind} ramp"
            )
        if self.kind == "linear" and self.start == self.stop:
            raise ValueError("a linear ramp needs stop != start")
        if self.kind == "exponential" and self.start == self.stop:
            raise ValueError("an exponential ramp needs stop != start")
        if self.kind == "table":
            rows = _given(self.table, "table")
            if len(rows) < 2:
                raise ValueError("a table ramp needs at least 2 (time, speed) rows")
            for k, (t, w) in enumerate(rows):
                if not (math.isfinite(t) and math.isfinite(w)) or w <= 0.0:
                    raise ValueError(
                        f"table row {k + 1}: time must be finite and speed a finite number > 0, got ({t}, {w})"
                    )
                if k and t <= rows[k - 1][0]:
                    raise ValueError(f"table row {k + 1}: times must increase strictly, got {t} after {rows[k - 1][0]}")
        if not math.isfinite(self.length):
            raise ValueError(
                f"the {self.kind} ramp would last {self.length} time units: use a larger rate or a shorter ramp"
            )
        return self

    @property
    def length(self) -> float:
        """Duration of the ramp (``1/omega_r``)."""
        if self.kind == "linear":
            return abs(_given(self.stop, "stop") - _given(self.start, "start")) / _given(self.rate, "rate")
        if self.kind == "exponential":
            return self.duration if self.duration is not None else 5.0 * _given(self.tau, "tau")
        rows = _given(self.table, "table")
        return rows[-1][0] - rows[0][0]

    @property
    def speeds(self) -> tuple[float, float]:
        """Lowest and highest speed over the ramp."""
        if self.kind == "table":
            values = [w for _, w in _given(self.table, "table")]
            return min(values), max(values)
        start, stop = _given(self.start, "start"), _given(self.stop, "stop")
        return min(start, stop), max(start, stop)

    @property
    def initial_speed(self) -> float:
        return _given(self.table, "table")[0][1] if self.kind == "table" else _given(self.start, "start")

    def describe(self) -> str:
        if self.kind == "linear":
            return f"linear {self.start:g} -> {self.stop:g} at {self.rate:g} omega_r^2"
        if self.kind == "exponential":
            return f"exponential {self.start:g} -> {self.stop:g}, tau {self.tau:g}, for {self.length:g}"
        rows = _given(self.table, "table")
        return f"table of {len(rows)} nodes, {rows[0][1]:g} -> {rows[-1][1]:g} over {self.length:g}"


def ramp_profile(source: str = "ramp", **fields: Any) -> RampProfile:
    """Validate ramp fields into a `RampProfile`, or raise ConfigError with one line naming the field."""
    try:
        return RampProfile.model_validate({k: v for k, v in fields.items() if v is not None})
    except ValidationError as exc:
        raise ConfigError(_format_error(exc, source)) from None


def _format_error(exc: ValidationError, source: str | None = None, prefix: str | None = None) -> str:
    """One line naming the first offending field of a Config, its value and the allowed range (`format_error`)."""
    return format_error(exc, _TREE, source, prefix)


def config_from_dict(data: dict[str, Any], source: str = "config") -> Config:
    """Validate a plain dict (the parsed TOML) into a Config, or raise ConfigError."""
    if isinstance(data, Config):
        return data
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a Config or a dict of its keys, got {type(data).__name__}")
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_format_error(exc, source)) from None
    except RecursionError:
        raise ConfigError(f"{source}: the input is nested too deeply") from None


def as_config(cfg: Any, what: str = "cfg") -> Config:
    """``cfg`` if it is a Config, a dict of its keys validated into one, else a ConfigError naming the type."""
    return config_from_dict(cfg, what)


def load_config(path: str | Path | None = None, **overrides: Any) -> Config:
    """Read a TOML config file (``None``: the Table 1 defaults).

    ``overrides`` replace top-level keys, e.g. ``formulation="paper"``.
    """
    data: dict[str, Any] = {}
    source = "config"
    if path is not None:
        check_path(path, "path")
        source = str(path)
        data = resolve_paths(read_toml(path, "config"), path)
        files_beside(data, Path(path).parent)
    data.update({k: v for k, v in overrides.items() if v is not None})
    cfg = config_from_dict(data, source)
    if path is not None and cfg.rotor_model is not None:
        cfg.rotor_model._config_dir = str(Path(path).resolve().parent)
    return cfg
