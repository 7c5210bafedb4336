"""Read a tool-path file: G-code, or a JSON/YAML path description, with bounded parsing.

YAML is read with the safe loader (no code execution), YAML 1.2 numbers
(``1e-2`` is a float, not a string), and checked on its event stream before
anything is built: nesting depth at most :data:`MAX_DEPTH`, at most
:data:`MAX_ALIASES` aliases and :data:`MAX_NODES` nodes once aliases are
expanded (a few hundred bytes of nested aliases, the "billion laughs", would
otherwise expand to gigabytes). Files larger than :data:`MAX_BYTES` are refused.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import yaml

from pkm.errors import PkmError
from pkm.planning.toolpath import ToolPath, from_description, parse_gcode, short
from pkm.util.files import read_text_bounded
from pkm.util.text import path_text

__all__ = ["DESCRIPTION_SUFFIXES", "MAX_ALIASES", "MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "load_yaml", "read_path"]

#: largest tool-path file, bytes
MAX_BYTES = 50_000_000
#: deepest nesting of lists/mappings in a path description
MAX_DEPTH = 32
#: most aliases (``*name``) in a path description
MAX_ALIASES = 100
#: most nodes of a path description once its aliases are expanded
MAX_NODES = 2_000_000
#: suffixes read as path descriptions (anything else is G-code)
DESCRIPTION_SUFFIXES = (".json", ".yaml", ".yml")


class _Loader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema's numbers: ``1e-2`` is a float, and YAML 1.1's
    sexagesimal ``1:30`` (90) is not a number (a string, refused where a number belongs)."""


_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:int",
    re.compile(r"^(?:[-+]?(?:0|[1-9][0-9]*)|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"),
)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
    list("-+0123456789."),
)


def _check_events(text: str, name: str) -> None:
    """Depth, alias and expanded-size bounds, from the event stream (no recursion, no expansion)."""
    sizes: dict[str, int] = {}
    stack: list[list] = [[None, 0]]  # [anchor, expanded node count] per open collection
    aliases = 0
    try:
        for ev in yaml.parse(text, Loader=_Loader):
            if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                if len(stack) > MAX_DEPTH:
                    raise PkmError(f"{name}: nested deeper than {MAX_DEPTH} levels")
                stack.append([ev.anchor, 1])
            elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                anchor, n = stack.pop()
                if anchor is not None:
                    sizes[anchor] = n
                stack[-1][1] += n
            elif isinstance(ev, yaml.ScalarEvent):
                if ev.anchor is not None:
                    sizes[ev.anchor] = 1
                stack[-1][1] += 1
            elif isinstance(ev, yaml.AliasEvent):
                aliases += 1
                if aliases > MAX_ALIASES:
                    raise PkmError(f"{name}: more than {MAX_ALIASES} aliases")
                if ev.anchor not in sizes:
                    raise PkmError(f"{name}: alias '*{short(ev.anchor, 30)}' refers to an unfinished or unknown anchor")
                stack[-1][1] += sizes[ev.anchor]
            if stack[-1][1] > MAX_NODES:
                raise PkmError(f"{name}: more than {MAX_NODES} values once aliases are expanded")
    except yaml.YAMLError as exc:
        raise PkmError(f"{name}: malformed path description: {short(str(exc).splitlines()[0], 120)}") from None


def load_yaml(text: str, name: str = "path description"):
    """Parse a JSON/YAML document within the bounds of this module.

    Raises:
        PkmError: malformed, too deep, too many aliases or too large once expanded.
    """
    _check_events(text, name)
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise PkmError(f"{name}: malformed path description: {short(str(exc).splitlines()[0], 120)}") from None
    except RecursionError:
        raise PkmError(f"{name}: nested too deeply") from None


def read_path(path) -> ToolPath:
    """The tool path in a file: ``.json``/``.yaml``/``.yml`` descriptions
    (:func:`~pkm.planning.toolpath.from_description`, m), anything else G-code
    (:func:`~pkm.planning.gcode.parse_gcode`, mm or inch).

    Raises:
        PkmError: unreadable, too large or malformed (naming the file, and the
            entry or line).
    """
    if path is None or isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise PkmError(f"tool path must be a file path, got {type(path).__name__}")
    p = Path(path)
    text = read_text_bounded(p, MAX_BYTES, "tool path")
    label = path_text(p, 80)  # a long path keeps its file name
    try:
        if p.suffix.lower() in DESCRIPTION_SUFFIXES:
            return from_description(load_yaml(text, label))
        return parse_gcode(text)
    except PkmError as exc:
        msg = str(exc)
        raise PkmError(msg if msg.startswith(label) else f"{label}: {msg}") from None
