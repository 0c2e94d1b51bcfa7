"""The sweep spec: a TOML file naming a task kind, its options, the axes to cross and the starts.

::

    kind = "coverage"              # coverage | reach-protocol | circle-protocol | body | census (sweep.kinds.KINDS)

    [options]                      # the kind's options, the same for every task
    resolution = 0.05              # coverage: target cell size [m]
    tolerances = [0.01, 0.02]      # coverage: ε [m], one map per start and ε

    [axes]                         # crossed: one task per combination (× each start)
    kappa = [2.0, 2.5]
    tau = [100.0]
    arm = ["paper"]                # "paper", a robot name (dep-arm --robot) or a URDF path
    seed = [0]

    [starts]                       # one of:
    every_cell = 0.05              #   the centre of every reachable cell at this resolution [m]
    # list = [[0.6, 0.3], [-0.2, 0.5]]   #   these positions [m]
    # random = 100                 #   random positions (joint angles uniform, then FK), with
    # seed = 0                     #   numpy default_rng([seed, 0]) as the reach protocol's starts

A ``body`` spec (classic DEP through the simulated body, one run per task) has no ``[starts]``::

    kind = "body"
    [options]                      # defaults: dep-arm experiment body's
    seconds = 60.0                 # simulated time per run [s]
    physics_hz = 1000.0            # physics step rate [Hz], a whole multiple of control_hz
    control_hz = 50.0              # DEP and servo-target rate [Hz]
    c0 = "rule"                    # the initial C: "rule" (each rule's own), "zero" or "identity"
    push = {time = 30.0, joint = 0, torque = 60.0, duration = 0.1}   # once, [s], index or name, [N m],
                                   #   [s]; missing keys as the experiment (time: half the run); or "none"
                                   #   (no push, no twin run)
    [axes]                         # arm, kappa, tau, rho, h, plane ("xy", "xz"), rule, servo_hz,
    kappa = [1.0, 2.0, 3.0]        #   effort, mass_scale, gravity, seed
    rule = ["dep", "depcpp"]       # dep, depcpp, frozen, hebbian, none
    effort = "auto"                # servo limit [N m]: a number, "urdf" (each URDF's), or "auto" (the
                                   #   paper's arm 30 N m as the experiment, another arm its URDF's)

A missing axis takes the library's default (one value; for ``body``, dep-arm experiment body's: κ 1, 2,
3, both planes, seeds 0-19, τ = 10, ρ = 1e-12); a scalar stands for a one-element list.
Every key and value is checked here, before Ray starts or a file is written: a ParameterError names
the key, the value and what is valid. The digest of the normalised spec (defaults filled in, each
URDF's content hashed) is what a resumed sweep must match.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from pathlib import Path

from dep_arm.errors import ParameterError
from dep_arm.checks import check_count, check_length, check_point, check_whole
from dep_arm.strict_json import canonical_json as canonical
from dep_arm.sweep.kinds import KINDS
from dep_arm.sweep.tasks import PAPER_ARM, Kind

TOP_LEVEL = ("kind", "options", "axes", "starts")
START_FORMS = ("every_cell", "list", "random")


@dataclass(frozen=True)
class SweepSpec:
    """A validated spec: ``kind``, its ``options`` (defaults filled in), every axis of the kind
    (a tuple of values each) and ``starts`` (one of :data:`START_FORMS`, or {} for the protocol's own
    random starts). ``arm_digests``: sha256 of each URDF file named in the arm axis."""

    kind: str
    options: dict
    axes: dict
    starts: dict
    arm_digests: dict

    def to_json(self) -> dict:
        return {"kind": self.kind, "options": self.options, "axes": {k: list(v) for k, v in self.axes.items()},
                "starts": self.starts, "arm_digests": self.arm_digests}

    @property
    def digest(self) -> str:
        """sha256 of the normalised spec: equal digests, the same tasks with the same results."""
        return hashlib.sha256(canonical(self.to_json()).encode()).hexdigest()


def load_spec(path: Path | str) -> SweepSpec:
    """Read and validate the TOML spec at ``path``."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as error:
        raise ParameterError("SPEC", str(path), f"cannot be read ({error.strerror or error}); give a TOML file") \
            from None
    except UnicodeDecodeError as error:
        raise ParameterError("SPEC", str(path), f"is not UTF-8 text (byte {error.start}); give a TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError("SPEC", str(path), f"is not valid TOML ({error})") from None
    return parse_spec(data, base=path.parent)


def parse_spec(data: dict, base: Path | None = None) -> SweepSpec:
    """Validate a spec given as a dict (the parsed TOML); URDF paths are relative to ``base``."""
    _no_unknown("spec", data, TOP_LEVEL)
    name = data.get("kind")
    if name not in KINDS:
        raise ParameterError("kind", name, f"must be one of {', '.join(KINDS)}")
    kind = KINDS[name]
    options = _options(kind, _table(data, "options"))
    axes = _axes(kind, _table(data, "axes"))
    digests = {}
    if "arm" in axes:  # a census has no arm
        axes["arm"], digests = _arms(axes["arm"], base or Path.cwd())
    starts = _starts(kind, _table(data, "starts"))
    if options.get("sampler") == "grid" and options.get("candidates") is not None:
        raise ParameterError("options.candidates", options["candidates"], "sets the budget of the random and sobol "
                             "samplers; the grid has grid_size ** (n*n) candidates: leave it out or set sampler")
    if options.get("sampler") == "grid" and name == "coverage" and len(axes["seed"]) > 1:
        raise ParameterError("axes.seed", list(axes["seed"]), "seeds the random and sobol C0 samplers; the grid has "
                             "no seed, so every seed would repeat the same maps: give one seed or options.sampler")
    return SweepSpec(name, options, axes, starts, digests)


def _table(data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ParameterError(key, value, f"must be a table: [{key}]")
    return value


def _no_unknown(where: str, table: dict, valid) -> None:
    for key in table:
        if key not in valid:
            raise ParameterError(f"{where}.{key}" if where != "spec" else key, table[key],
                                 f"is not a key of {where}; valid: {', '.join(valid)}")


def _options(kind: Kind, table: dict) -> dict:
    _no_unknown("options", table, kind.options)
    out = {}
    for key, (default, check) in kind.options.items():
        value = table.get(key, default)
        out[key] = None if value is None else check(f"options.{key}", value)
    return out


def _axes(kind: Kind, table: dict) -> dict:
    _no_unknown("axes", table, kind.axes)
    out = {}
    for key, (default, check) in kind.axes.items():
        values = table.get(key, list(default) if isinstance(default, tuple) else [default])
        if not isinstance(values, list):
            values = [values]
        if not values:
            raise ParameterError(f"axes.{key}", values, "must list at least one value (leave the key out for the "
                                 f"default, {default!r})")
        checked = tuple(check(f"axes.{key}", v) for v in values)
        if len(set(checked)) != len(checked):
            raise ParameterError(f"axes.{key}", values, "lists a value twice; give each value once")
        out[key] = checked
    return out


def _arms(names, base: Path) -> tuple[tuple, dict]:
    """Arm names as given ("paper", a robot name) or URDF paths made absolute, and each URDF's sha256."""
    from dep_arm.kinematics.robots import ROBOTS

    arms, digests = [], {}
    for name in names:
        if name == PAPER_ARM or name in ROBOTS:
            arms.append(name)
            continue
        path = (base / name).resolve()
        if not path.is_file():
            raise ParameterError("axes.arm", name, f"is neither {PAPER_ARM!r}, a robot name ({', '.join(ROBOTS)}) "
                                 f"nor a URDF file (looked at {str(path)!r})")
        arms.append(str(path))
        digests[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return tuple(arms), digests


def _starts(kind: Kind, table: dict) -> dict:
    if not kind.takes_starts:
        if table:
            raise ParameterError("starts", table, f"{kind.name} tasks have no starts ({kind.no_starts}): leave out "
                                 "[starts]")
        return {}
    _no_unknown("starts", table, (*START_FORMS, "seed"))
    forms = [f for f in START_FORMS if f in table]
    if not forms:
        if "seed" in table:
            raise ParameterError("starts.seed", table["seed"], "seeds random = N starts; give random too")
        if not kind.own_starts:
            raise ParameterError("starts", table, f"{kind.name} needs starts: give every_cell = RESOLUTION, "
                                 "list = [[x, y], …] or random = N in [starts]")
        return {}
    if len(forms) > 1:
        raise ParameterError("starts", table, f"gives {' and '.join(forms)}: give one of {', '.join(START_FORMS)}")
    form = forms[0]
    if form != "random" and "seed" in table:
        raise ParameterError("starts.seed", table["seed"], "seeds random = N starts only")
    if form == "every_cell":
        return {"every_cell": check_length("starts.every_cell", table["every_cell"])}
    if form == "random":
        return {"random": check_count("starts.random", table["random"]),
                "seed": check_whole("starts.seed", table.get("seed", 0))}
    points = table["list"]
    if not isinstance(points, list) or not points:
        raise ParameterError("starts.list", points, "must be a non-empty list of positions [x, y] or [x, y, z] [m]")
    checked = [check_point(f"starts.list[{k}]", p) for k, p in enumerate(points)]
    for k, point in enumerate(checked):
        if point in checked[:k]:
            raise ParameterError(f"starts.list[{k}]", points[k], f"repeats starts.list[{checked.index(point)}]; give "
                                 "each start once (as each axis value)")
    return {"list": checked}
