"""How a Monte-Carlo pile is made: every protocol choice of :func:`rodsim.pile.build_pile`, and presets.

A :class:`Protocol` holds the knobs; :data:`PRESETS` names three sets of them:

* ``project``: the simulator's defaults (the piles it has always built, bit for bit);
* ``paper``: the simulation as Stokely, Diacou & Franklin (2003) describe it (fixed 5000-move
  window, every rod may move, a lattice of 1 D with the rod "placed at its last allowable
  position", rotation free of the step);
* ``experiment``: a dense pour of aligned rods, as the paper's experiment made its piles (rods
  spread on a plate, neighbours forced to align, the plate turned upright).

:func:`resolve_protocol` starts from a preset and applies explicit values; it is what
``build_pile``, ``rodsim pile`` and the sensitivity study use. ``docs/protocols.md`` maps each
knob of ``paper`` to the sentence of the paper it comes from.
"""

from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from rodsim.errors import InputError

POUR_ZONES = ("box", "funnel")
INITIAL_ANGLES = ("uniform", "aligned")
MOBILE_RULES = ("surface", "column", "groups", "all")
TOLERANCE_UNITS = ("d", "l")
LATTICE_STOPS = ("drop", "last_node")
FLOORS = ("flat", "sticky")


def _knob(default, kind, help_text, choices=None, minimum=0.0, allow_zero=True):
    """A dataclass field with what the CLI and the validation need (type, help, choices, range)."""
    return field(default=default, metadata={"kind": kind, "help": help_text, "choices": choices,
                                            "minimum": minimum, "allow_zero": allow_zero})


@dataclass(frozen=True)
class Protocol:
    """Every choice of how a pile is poured and settled (see ``docs/protocols.md``).

    ``None`` (``max_step_d``, ``group_size``, ``funnel_x_frac``) means the value derived from
    the pile's size; 0 switches off ``window`` (per moving rod instead), ``lattice_d``
    (continuous) and ``max_turn_deg`` (rotation tied to the step).
    """

    pour_cover: float = _knob(0.1, float, "largest fraction of the pour zone a group covers", allow_zero=False)
    pour_rods_per_l2: float = _knob(2.0, float, "most rods per L^2 of the pour zone", allow_zero=False)
    group_size: int = _knob(None, int, "rods poured per group (default: group_rods_per_l per L of box width)",
                            allow_zero=False)
    group_rods_per_l: float = _knob(5.0, float, "rods per group per L of box width (when group_size is not given)",
                                    allow_zero=False)
    pour_zone: str = _knob("box", str, "where a group is poured: across the box, or through a funnel", POUR_ZONES)
    funnel_width_l: float = _knob(2.0, float, "funnel width, in L (pour_zone funnel)", allow_zero=False)
    funnel_x_frac: float = _knob(0.5, float, "funnel centre as a fraction of the box width (pour_zone funnel)")
    initial_angles: str = _knob("uniform", str, "angles of poured rods: uniform, or aligned domains",
                                INITIAL_ANGLES)
    domain_l: float = _knob(1.0, float, "side of an aligned domain, in L (initial_angles aligned)", allow_zero=False)
    domain_spread_deg: float = _knob(10.0, float, "angles within a domain spread +- this about its director, "
                                     "in degrees (initial_angles aligned)")
    mobile: str = _knob("surface", str, "which rods may move while a group settles: within mobile_depth_l of the "
                        "lowest column top (surface) or of their own column's top (column), the last "
                        "mobile_groups groups, or all", MOBILE_RULES)
    mobile_depth_l: float = _knob(1.0, float, "depth below the surface at which rods stop moving, in L")
    mobile_groups: int = _knob(1, int, "how many of the last groups may move (mobile groups)", allow_zero=False)
    window: int = _knob(0, int, "energy window in attempted moves (0: window_per_rod per moving rod)")
    window_per_rod: int = _knob(10, int, "energy window per moving rod, in attempted moves (window 0)",
                                allow_zero=False)
    energy_tol: float = _knob(1e-3, float, "settled when the centre heights fell by less than this per moving rod "
                              "over the window, in energy_tol_unit")
    energy_tol_unit: str = _knob("d", str, "unit of energy_tol: rod diameters or rod lengths", TOLERANCE_UNITS)
    max_windows: int = _knob(200, int, "most energy windows per group before it is ended anyway", allow_zero=False)
    lattice_d: float = _knob(0.0, float, "snap centres to a lattice of this spacing, in D (0: continuous)")
    lattice_stop: str = _knob("drop", str, "a lattice move that is blocked: not made (drop), or the rod placed at "
                              "the last lattice node it reached (last_node)", LATTICE_STOPS)
    max_step_d: float = _knob(None, float, "longest distance a point of a rod travels in one move, in D "
                              "(default L/6)", allow_zero=False)
    max_turn_deg: float = _knob(0.0, float, "largest rotation of one move, in degrees, drawn apart from the "
                                "displacement (0: tied to the step, the tip travelling at most max_step_d)")
    floor: str = _knob("flat", str, "the floor: flat, or sticky (a rod stays where its lowest point landed on it)",
                       FLOORS)

    def as_dict(self):
        """The knobs as a plain dict (what ``pile.json`` records under ``knobs``)."""
        return asdict(self)


KNOBS = tuple(f.name for f in fields(Protocol))
"""Every knob's name: a keyword of build_pile and, with dashes, a ``rodsim pile`` option."""

PRESETS = {
    "project": Protocol(),
    "paper": Protocol(mobile="all", window=5000, lattice_d=1.0, lattice_stop="last_node", max_turn_deg=20.0),
    "experiment": Protocol(pour_cover=0.33, pour_rods_per_l2=8.0, group_rods_per_l=20.0, initial_angles="aligned"),
}


def knob_fields():
    """The dataclass fields of :class:`Protocol` (name, default, metadata kind/help/choices)."""
    return fields(Protocol)


def _checked(spec, value):
    """``value`` converted to the knob's kind and checked against its range; InputError naming it."""
    name, meta = spec.name, spec.metadata
    if value is None:
        if spec.default is None:
            return None
        raise InputError(f"{name}: a value is needed (default {spec.default!r})")
    if meta["kind"] is str:
        if value not in meta["choices"]:
            raise InputError(f"{name}: expected one of {', '.join(meta['choices'])}, got {value!r}")
        return value
    if isinstance(value, bool):
        raise InputError(f"{name}: expected a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(number):
        raise InputError(f"{name}: must be finite, got {value!r}")
    if meta["kind"] is int:
        if not number.is_integer():
            raise InputError(f"{name}: must be a whole number, got {value!r}")
        number = int(number)
    if number < meta["minimum"] or (number == 0 and not meta["allow_zero"]):
        bound = "positive" if not meta["allow_zero"] else "zero or positive"
        raise InputError(f"{name}: must be {bound}, got {value!r}")
    if name == "funnel_x_frac" and number > 1:
        raise InputError(f"{name}: must lie between 0 and 1 (a fraction of the box width), got {value!r}")
    return number


def resolve_protocol(protocol=None, **knobs):
    """The preset ``protocol`` with the knobs given (not None) put in, every value checked.

    Parameters
    ----------
    protocol : str or Protocol, optional
        A name of :data:`PRESETS` (default ``"project"``) or a Protocol.
    **knobs
        Knob values (see :class:`Protocol`); None leaves the preset's value.

    Returns
    -------
    (str, Protocol)
        The preset's name (``"custom"`` for a Protocol passed in) and the resolved protocol.

    Raises
    ------
    InputError
        An unknown preset or knob, or a bad value (the message names it).
    """
    if protocol is None:
        name, base = "project", PRESETS["project"]
    elif isinstance(protocol, Protocol):
        name, base = "custom", protocol
    elif protocol in PRESETS:
        name, base = protocol, PRESETS[protocol]
    else:
        raise InputError(f"protocol: expected one of {', '.join(PRESETS)}, got {protocol!r}")
    unknown = sorted(set(knobs) - set(KNOBS))
    if unknown:
        raise InputError(f"{unknown[0]}: not a protocol knob (knobs: {', '.join(KNOBS)})")
    merged = replace(base, **{key: value for key, value in knobs.items() if value is not None})
    return name, Protocol(**{spec.name: _checked(spec, getattr(merged, spec.name)) for spec in knob_fields()})
