"""Parametric robots: design parameters in, a loaded closed-loop robot out.

Three kinds, one interface (``defaults()`` -> ``{name: value}``, ``build(values)``
-> robot, ``files(values)`` -> ``{file name: text}`` of the design's URDF and
closure sidecar), each picklable so that the parameters and the builder, not a
loaded Pinocchio robot, travel to the Dask workers:

- :class:`XacroRobot`: a xacro file (the ROS convention for a parametric URDF,
  expanded by the ``xacro`` package) whose ``<xacro:arg name default>`` are the
  design parameters; its closure sidecar is found beside it as for a URDF:
  ``X.urdf.xacro`` (or ``X.xacro``) finds ``X.closures.yaml``, else ``X.yaml``
  (``robot.urdf.xacro`` finds ``robot.yaml``); none: a serial robot;
- :class:`CallableRobot`: any picklable Python callable ``params -> robot``;
- :class:`PaperMachine`: the paper's 2-PRR Orthoglide (+ table), parameters
  ``gamma1``, ``theta1`` (rad) and ``length`` (m) of :class:`pkm.paper.design.Design`.

Values are m for lengths and rad for angles (as the xacro file uses them).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from pkm.core.task import axes_name
from pkm.errors import PkmError
from pkm.util.text import brief

__all__ = [
    "CallableRobot",
    "PaperMachine",
    "Parameter",
    "XacroRobot",
    "builder_for",
    "require",
    "sidecar_yaml",
]

_XACRO_NS = "http://www.ros.org/wiki/xacro"

#: what ``pip install`` brings the synthesis dependencies
_EXTRA = "pip install 'pkm-kinematics[synthesis]'"


def require(module: str, what: str):
    """Import an optional dependency of the synthesis, or a PkmError naming the extra."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise PkmError(f"{what} needs the Python package '{module.split('.')[0]}': {_EXTRA}") from None


@dataclass(frozen=True)
class Parameter:
    """A design parameter searched over [lo, hi].

    Attributes:
        name: Parameter name (a xacro arg, a key of the callable's dict, or ``gamma1``...).
        lo, hi: Bounds (m or rad), finite, lo < hi.
    """

    name: str
    lo: float
    hi: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise PkmError(f"a parameter needs a name, got {brief(self.name)}")
        for k in ("lo", "hi"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise PkmError(f"parameter '{self.name}': {k} must be a finite number (m or rad), got {brief(v)}")
            object.__setattr__(self, k, float(v))
        if not self.lo < self.hi:
            raise PkmError(f"parameter '{self.name}': LO must be below HI, got [{self.lo:g}, {self.hi:g}]")


def sidecar_yaml(spec) -> str:
    """The closure sidecar text (community format) of a parsed :class:`~pkm.core.sidecar.ClosureSpec`:
    its closures, actuators and conversions, the default task and home it declares (``effector``,
    ``reference``, ``rows``, ``home``; those it leaves to the loader stay out, so that the robot
    loaded from the text derives them as the spec's did) and its other keys."""
    doc: dict = {
        "closed_loop": [list(p) for p in spec.pairs],
        "type": list(spec.types),
        "name_mot": list(spec.actuated),
    }
    if spec.joint_names:
        doc["joint_name"] = list(spec.joint_names)
        doc["joint_type"] = list(spec.joint_types)
    for k in ("effector", "reference", "rows", "home"):
        v = getattr(spec, k, None)
        if v is not None:
            doc[k] = [float(x) for x in v] if k == "home" else axes_name(v) if k == "rows" else v
    for k, v in spec.extras.items():
        doc[k] = dict(v) if isinstance(v, Mapping) else v
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def _fmt(v: float) -> str:
    return repr(float(v))


def _xacro_sidecar(path: Path) -> Path | None:
    """``X.urdf.xacro`` / ``X.xacro`` -> ``X.closures.yaml``, else ``X.yaml`` beside it, else None."""
    name = path.name
    for suffix in (".urdf.xacro", ".xacro"):
        if name.endswith(suffix):
            stem = name[: -len(suffix)]
            break
    else:
        stem = path.stem
    for cand in (path.with_name(stem + ".closures.yaml"), path.with_name(stem + ".yaml")):
        if cand.is_file():
            return cand
    return None


@dataclass(frozen=True)
class XacroRobot:
    """A robot described by a xacro file whose ``<xacro:arg>`` are its design parameters.

    Attributes:
        path: The xacro file (absolute).
        closures: Its closure sidecar (found beside it), or None (serial robot).
        args: ``{arg: default}`` of every ``<xacro:arg>`` with a numeric default.

    Raises:
        PkmError: no such file, not XML, no numeric ``<xacro:arg>``, or the xacro
            package missing (names the extra).
    """

    path: Path
    closures: Path | None = None
    args: Mapping[str, float] = field(default_factory=dict)

    @classmethod
    def from_file(cls, path, closures=None) -> XacroRobot:
        """Read a xacro file's arguments and find its sidecar."""
        require("xacro", "a parametric xacro robot")
        p = Path(os.fspath(path)).resolve()
        if not p.is_file():
            raise PkmError(f"no xacro file at {brief(str(path), 200)}")
        try:
            root = ET.parse(p).getroot()
        except ET.ParseError as exc:
            raise PkmError(f"{p}: not well-formed XML: {exc}") from None
        args: dict[str, float] = {}
        for el in root.iter(f"{{{_XACRO_NS}}}arg"):
            name, default = el.get("name"), el.get("default")
            try:
                args[str(name)] = float(default) if default is not None else math.nan
            except ValueError:
                continue  # a string argument (a mesh folder, say): not a design parameter
        if not args:
            raise PkmError(f"{p}: no <xacro:arg name=... default=...> with a numeric default: no design parameters")
        side = Path(closures).resolve() if closures is not None else _xacro_sidecar(p)
        return cls(p, side, dict(args))

    def defaults(self) -> dict[str, float]:
        """``{arg: default}`` (m or rad)."""
        return dict(self.args)

    def urdf(self, values: Mapping[str, float]) -> str:
        """The URDF text of a design (the file expanded with these argument values)."""
        xacro = require("xacro", "a parametric xacro robot")
        unknown = sorted(set(values) - set(self.args))
        if unknown:
            raise PkmError(f"{self.path.name}: no xacro arg {', '.join(unknown)}; args: {', '.join(self.args)}")
        mappings = {k: _fmt(v) for k, v in {**self.args, **values}.items() if not math.isnan(v)}
        try:
            doc = xacro.process_file(str(self.path), mappings=mappings)
        except Exception as exc:  # noqa: BLE001 - xacro raises its own and Python's errors
            raise PkmError(f"{self.path.name}: xacro failed: {brief(str(exc), 300)}") from None
        return doc.toprettyxml(indent="  ")

    def build(self, values: Mapping[str, float]):
        """The loaded robot of a design."""
        from pkm.core.loader import load_urdf

        return load_urdf(self.urdf(values), closures=self.closures, package_dirs=str(self.path.parent))

    def files(self, values: Mapping[str, float], name: str) -> dict[str, str]:
        """``{name.urdf: URDF, name.closures.yaml: sidecar}`` of a design (no sidecar for a serial robot)."""
        out = {f"{name}.urdf": self.urdf(values)}
        if self.closures is not None:
            out[f"{name}.closures.yaml"] = self.closures.read_text(encoding="utf-8")
        return out

    def describe(self) -> str:
        return f"xacro {self.path}"


@dataclass(frozen=True)
class CallableRobot:
    """A Python callable ``params -> robot`` as a parametric robot.

    Attributes:
        fn: The callable; it gets ``{name: value}`` (every default, updated by the
            searched values) and returns a loaded robot. It must pickle (a function
            defined at module level) to run on Dask workers.
        params: ``{name: default}`` (m or rad).
    """

    fn: Callable
    params: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise PkmError(f"a parametric robot needs a callable params -> robot, got {brief(self.fn)}")

    def defaults(self) -> dict[str, float]:
        return dict(self.params)

    def build(self, values: Mapping[str, float]):
        robot = self.fn({**self.params, **values})
        if not hasattr(robot, "jacobian") or not hasattr(robot, "actuated"):
            raise PkmError(f"the builder returned {brief(robot)}, not a loaded robot")
        return robot

    def files(self, values: Mapping[str, float], name: str) -> dict[str, str]:
        robot = self.build(values)
        out = {f"{name}.urdf": robot.urdf_xml}
        if robot.spec is not None:
            out[f"{name}.closures.yaml"] = sidecar_yaml(robot.spec)
        return out

    def describe(self) -> str:
        return f"callable {getattr(self.fn, '__module__', '?')}.{getattr(self.fn, '__qualname__', self.fn)}"


@dataclass(frozen=True)
class PaperMachine:
    """The paper's machine (docs/model.md section 1) as a parametric robot.

    Parameters ``gamma1`` and ``theta1`` (rad) and ``length`` (m); the joint limits
    stay the paper's. The task defaults to the paper's: ``tool`` in ``table``, rows xy.

    Attributes:
        table: With the translational table (the assisted PKM) or not (the Orthoglide alone).
    """

    table: bool = True

    def defaults(self) -> dict[str, float]:
        return {"gamma1": math.pi / 4, "theta1": math.pi / 4, "length": 1.0}

    def design(self, values: Mapping[str, float]):
        from pkm.paper.design import Design

        unknown = sorted(set(values) - set(self.defaults()))
        if unknown:
            raise PkmError(f"the paper's machine has no parameter {', '.join(unknown)}; it has gamma1, theta1, length")
        v = {**self.defaults(), **values}
        return Design(v["gamma1"], v["theta1"], v["length"], table=self.table)

    def build(self, values: Mapping[str, float]):
        from pkm.describe.bundled import load_design

        return load_design(self.design(values))

    def files(self, values: Mapping[str, float], name: str) -> dict[str, str]:
        from pkm.describe.urdf_gen import sidecar_text, urdf_text

        d = self.design(values)
        return {f"{name}.urdf": urdf_text(d, name), f"{name}.closures.yaml": sidecar_text(d, name)}

    def describe(self) -> str:
        return "the paper's machine" + (" (assisted PKM)" if self.table else " (Orthoglide alone)")


#: names that select the paper's machine
PAPER_NAMES = {"paper": True, "assisted_pkm": True, "orthoglide_2dof": False}


def builder_for(robot, closures=None):
    """The parametric robot of a CLI/API argument.

    Args:
        robot: ``"paper"``/``"assisted_pkm"``/``"orthoglide_2dof"``, a xacro file
            path, a builder of this module, or a callable ``params -> robot``.
        closures: Sidecar of a xacro file (default: found beside it).

    Raises:
        PkmError: anything else (named).
    """
    if isinstance(robot, (XacroRobot, CallableRobot, PaperMachine)):
        return robot
    if isinstance(robot, str) and robot in PAPER_NAMES:
        return PaperMachine(table=PAPER_NAMES[robot])
    if isinstance(robot, (str, os.PathLike)):
        s = os.fspath(robot)
        if str(s).endswith(".xacro"):
            return XacroRobot.from_file(s, closures)
        raise PkmError(
            f"a parametric robot is a .xacro file or one of {', '.join(PAPER_NAMES)}, got {brief(str(s), 200)}"
        )
    if callable(robot):
        return CallableRobot(robot)
    raise PkmError(f"a parametric robot is a .xacro path, a paper name or a callable, got {brief(robot)}")
