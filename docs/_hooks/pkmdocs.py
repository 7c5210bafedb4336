"""MkDocs hook of pkm-kinematics: pages generated from the code, so they never drift from it.

- ``cli.md``: the marker ``<!-- pkm-cli-reference -->`` is replaced by the reference of every
  subcommand and option, generated from :func:`pkm.cli.main.build_parser`;
- ``api/<module>.md``: one mkdocstrings page per public module found under ``pkm/`` (no leading
  underscore, not the deprecated aliases of ``pkm/_compat.py``);
- the nav's "Tutorials": the notebooks of ``notebooks/``, which ``docs/tutorials`` links to (a
  symbolic link; mkdocs-jupyter renders them without executing them).

The generated pages are appended to the nav of ``mkdocs.yml`` ("Tutorials", "API reference").
The functions below are plain Python so the tests can call them without MkDocs.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MARKER = "<!-- pkm-cli-reference -->"

#: layer order of the API reference (pkm's layers, bottom up), then anything else found
LAYERS = (
    "pkm",
    "pkm.errors",
    "pkm.util",
    "pkm.core",
    "pkm.paper",
    "pkm.describe",
    "pkm.analysis",
    "pkm.reproduction",
    "pkm.planning",
    "pkm.cli",
)


# --- API reference ------------------------------------------------------------------------------


def api_modules(root: Path = ROOT) -> list[str]:
    """Dotted names of the public modules and packages of ``pkm`` (file system walk, no import)."""
    pkg = root / "pkm"
    names = []
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(p.startswith("_") for p in parts) or "__pycache__" in parts:
            continue
        if parts[:2] == ["pkm", "cli"] and len(parts) == 3 and parts[2] != "main":
            continue  # one module per subcommand: documented on the CLI page
        names.append(".".join(parts))

    def key(name: str):
        top = next((i for i, layer in enumerate(LAYERS) if name == layer or name.startswith(layer + ".")), len(LAYERS))
        return (top, name.count(".") > 1 if top else 0, name)

    return sorted(names, key=key)


def api_page(module: str) -> str:
    """Markdown of one API page (mkdocstrings directive)."""
    options = "    options:\n      members_order: source\n"
    if module.count(".") <= 1 and module not in ("pkm.errors",):
        # packages: their docstring and member list; their modules have their own pages
        options += "      members: false\n" if module != "pkm" else "      members: false\n"
    return f"::: {module}\n{options}"


def api_uri(module: str) -> str:
    return f"api/{module}.md"


# --- CLI reference ------------------------------------------------------------------------------


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _help_of(parser: argparse.ArgumentParser, name: str) -> str:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                if choice.dest == name:
                    return choice.help or ""
    return ""


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for a in parser._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if a.option_strings:
            name = ", ".join(f"`{o}`" for o in a.option_strings)
            meta = a.metavar if a.metavar is not None else (None if a.nargs == 0 else a.dest.upper())
            if isinstance(meta, tuple):
                meta = " ".join(meta)
            if meta and a.nargs != 0:
                name += f" `{meta}`"
        else:
            name = f"`{a.metavar or a.dest}`"
        parts = [a.help or ""]
        if a.choices is not None and not isinstance(a.choices, dict):
            parts.append("choices: " + ", ".join(f"`{c}`" for c in a.choices))
        if a.default not in (None, False, argparse.SUPPRESS) and a.nargs != 0 and "default" not in (a.help or ""):
            parts.append(f"default: `{a.default}`")
        if a.required and a.option_strings:
            parts.append("required")
        rows.append(f"| {_cell(name)} | {_cell('; '.join(p for p in parts if p))} |")
    return rows


def cli_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The reference of every subcommand of ``pkm-kinematics`` (Markdown)."""
    if parser is None:
        from pkm.cli.main import build_parser

        parser = build_parser()
    out = [parser.description or "", ""]
    for name, sub in _subparsers(parser).items():
        out += [f"## `{parser.prog} {name}`", "", _help_of(parser, name), ""]
        if sub.description:
            out += [sub.description, ""]
        usage = sub.format_usage().strip()
        if usage.startswith("usage: "):
            usage = usage[len("usage: ") :]
        out += ["```text", usage, "```", ""]
        rows = _option_rows(sub)
        if rows:
            out += ["| argument | meaning |", "|---|---|", *rows, ""]
    return "\n".join(out)


# --- tutorials ----------------------------------------------------------------------------------


def notebooks(root: Path = ROOT) -> list[Path]:
    return sorted((root / "notebooks").glob("*.ipynb"))


def notebook_title(path: Path) -> str:
    """The notebook's first Markdown heading without its number ('1. Reproducing X' -> 'Reproducing X'),
    else its file name ('01_reproduce_the_paper.ipynb' -> 'Reproduce the paper')."""
    import json

    try:
        cells = json.loads(path.read_text(encoding="utf-8")).get("cells", [])
    except (OSError, ValueError):
        cells = []
    for cell in cells:
        if cell.get("cell_type") == "markdown":
            src = "".join(cell.get("source", []))
            m = re.search(r"^#\s+(?:\d+\.\s*)?(.+?)\s*$", src, flags=re.M)
            if m:
                return m.group(1)
            break
    stem = path.stem.split("_", 1)[-1] if path.stem[:2].isdigit() else path.stem
    return stem.replace("_", " ").capitalize()


# --- MkDocs events ------------------------------------------------------------------------------


def on_config(config, **kwargs):
    nav = [
        item for item in config["nav"] if not (isinstance(item, dict) and set(item) & {"Tutorials", "API reference"})
    ]
    nav.append({"Tutorials": [{notebook_title(p): f"tutorials/{p.name}"} for p in notebooks()]})
    nav.append({"API reference": [{m: api_uri(m)} for m in api_modules()]})
    config["nav"] = nav
    return config


def _first(fn):
    """Run this event before the plugins' (mkdocs-jupyter must see the notebook files)."""
    try:
        from mkdocs.plugins import event_priority
    except ImportError:  # plain Python (tests): no MkDocs needed
        return fn
    return event_priority(100)(fn)


@_first
def on_files(files, config, **kwargs):
    from mkdocs.structure.files import File

    for m in api_modules():
        files.append(File.generated(config, api_uri(m), content=api_page(m)))
    return files


_SPHINX_ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj):(?=<code>)")


def strip_sphinx_roles(html: str) -> str:
    """``:class:<code>X</code>`` -> ``<code>X</code>``: docstrings written with Sphinx roles render
    as plain code (mkdocstrings does not resolve reST roles)."""
    return _SPHINX_ROLE.sub("", html)


def on_page_content(html, page, config, files, **kwargs):
    return strip_sphinx_roles(html)


def on_page_markdown(markdown, page, config, files, **kwargs):
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, cli_markdown())
    return markdown
