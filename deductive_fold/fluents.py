"""The fluent registry: every named, real-valued measure of the cloth, with unit and a
one-line description. Perception registers its larger dictionary here too; the narrator
takes the words for each fluent from the phrasebook in ``explain/``.
"""

import re
from dataclasses import dataclass

_LENGTH_UNIT = re.compile(r"^(m|cm|mm)(\^?2|²|\^?3|³)?$")


def is_length_unit(unit):
    """Whether ``unit`` is a length, area or volume (m, cm, mm, m^2, m³ ...): a fluent in
    such a unit is a size of the cloth, which cannot be negative and which carries across
    garments when measured against the garment's own flat size."""
    return bool(_LENGTH_UNIT.match(str(unit or "").strip()))


@dataclass(frozen=True)
class FluentSpec:
    name: str
    unit: str
    description: str


_REGISTRY: dict[str, FluentSpec] = {}


def register_fluent(name, unit, description, *, replace=False):
    if name in _REGISTRY and not replace and _REGISTRY[name] != FluentSpec(name, unit, description):
        raise ValueError(f"fluent {name!r} is already registered differently")
    spec = FluentSpec(name, unit, description)
    _REGISTRY[name] = spec
    return spec


def fluent_spec(name) -> FluentSpec:
    """The registered spec, or a unit-less placeholder for a fluent nobody registered."""
    return _REGISTRY.get(name) or FluentSpec(name, "", f"fluent {name}")


def registered_fluents():
    return dict(_REGISTRY)


# The 12 columns of data/cloth_folding/fluents.dat, as its README defines them.
PAPER_FLUENTS = [
    register_fluent("thickness", "m", "largest distance of a cloth point above the table plane"),
    register_fluent("width", "m", "extent along the cloth's first principal axis"),
    register_fluent("height", "m", "extent along the cloth's second principal axis"),
    register_fluent("x_symmetry", "", "share of mask pixels equal to their mirror across the "
                    "horizontal axis, in [0, 0.5]"),
    register_fluent("y_symmetry", "", "share of mask pixels equal to their mirror across the "
                    "vertical axis, in [0, 0.5]"),
    *[register_fluent(f"hu{i}", "", f"Hu moment {i} of the aligned mask, "
                      + ("-sign(h)*log10|h|" if i <= 4 else "log10|h|"))
      for i in range(1, 8)],
]
PAPER_FLUENT_NAMES = [s.name for s in PAPER_FLUENTS]
