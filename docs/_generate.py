"""Pages of the documentation made from the code itself, so they cannot drift from it.

* ``generated/cli/<command>.rst`` — one how-to page per command and subcommand, from the argparse
  parsers ``ocnet`` runs: the description, the usage line and every flag with its help text.
* ``generated/parameters.rst`` — every scenario parameter by section, with its default, allowed range
  and unit, read from the scenario's field definitions (the same ones that refuse bad input).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import textwrap
from pathlib import Path


def _rst_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace("*", "\\*").replace("`", "\\`").replace("|", "\\|")


def _subcommands(parser: argparse.ArgumentParser, prefix: str) -> list[tuple[str, argparse.ArgumentParser]]:
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                full = f"{prefix} {name}"
                children = _subcommands(sub, full)
                out.append((full, sub))
                out.extend(children)
    return out


def _flags(parser: argparse.ArgumentParser) -> list[str]:
    lines = []
    for group in parser._action_groups:
        actions = [a for a in group._group_actions
                   if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]
        if not actions:
            continue
        title = group.title or "options"
        lines += ["", f".. rubric:: {_rst_escape(title.capitalize())}", ""]
        for a in actions:
            if a.help == argparse.SUPPRESS:
                continue
            names = ", ".join(a.option_strings) or a.dest
            meta = ""
            if a.option_strings and a.nargs != 0:
                m = a.metavar or a.dest.upper()
                meta = " " + (" ".join(m) if isinstance(m, tuple) else str(m))
                if a.nargs in ("+", "*"):
                    meta += " ..."
            lines.append(f"``{names}{meta}``")
            help_text = (a.help or "").replace("%(default)s", str(a.default)).replace("%%", "%")
            for line in textwrap.wrap(_rst_escape(help_text) or "(no help)", 100):
                lines.append(f"    {line}")
            lines.append("")
    return lines


def write_cli(out: Path) -> list[str]:
    """One page per command; returns the commands in order."""
    from ocnet.cli import build_parser

    parser = build_parser()
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for full, sub in _subcommands(parser, "ocnet"):
        slug = full.replace(" ", "-")
        title = f"``{full}``"
        usage = sub.format_usage().replace("usage: ", "").strip()
        desc = _rst_escape(sub.description or "")
        body = [title, "=" * len(title), "", desc, "", ".. code-block:: text", "",
                *("    " + line for line in usage.splitlines()), "", *_flags(sub)]
        (out / f"{slug}.rst").write_text("\n".join(body) + "\n", encoding="utf-8")
        names.append(slug)
    top = ["``ocnet``", "=" * 9, "", _rst_escape(parser.description or ""), "", ".. code-block:: text", "",
           *("    " + line for line in parser.format_usage().replace("usage: ", "").strip().splitlines()), "",
           ".. toctree::", "   :maxdepth: 1", "", *(f"   {n}" for n in names), ""]
    (out / "index.rst").write_text("\n".join(top), encoding="utf-8")
    return names


def _range(meta: dict) -> str:
    if "choices" in meta:
        return "one of " + ", ".join(f"``{c}``" for c in meta["choices"])
    lo, hi, lo_open, hi_open = meta["range"]

    def fmt(v):
        return "∞" if v is None or (isinstance(v, float) and math.isinf(v)) else f"{v:g}"

    return f"{'(' if lo_open else '['}{'−∞' if lo is None else fmt(lo)}, {fmt(hi)}{')' if hi_open else ']'}"


def _default(v) -> str:
    if isinstance(v, tuple):
        return "(" + ", ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v) + ")"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def write_parameters(out: Path) -> None:
    from ocnet.scenario import _OPTIONAL_SECTIONS, _SECTIONS

    lines = ["Every parameter of a scenario", "=============================", "",
             "A scenario file (TOML) has one table per section below; ``ocnet.Scenario().with_changes(section="
             "{field: value})`` changes fields from Python. Each value is checked against its range when the "
             "scenario is built, and a value out of range is refused naming the field. This page is generated "
             "from those same definitions.", ""]
    for section, cls in _SECTIONS.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        optional = " (optional section)" if section in _OPTIONAL_SECTIONS else ""
        lines += [f"``[{section}]``{optional}", "-" * (len(section) + 6 + len(optional)), "", _rst_escape(doc), "",
                  ".. list-table::", "   :header-rows: 1", "   :widths: 28 16 22 8 40", "",
                  "   * - field", "     - default", "     - allowed", "     - unit", "     - meaning"]
        for f in dataclasses.fields(cls):
            meta = f.metadata
            if "range" not in meta and "choices" not in meta:
                continue
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            lines += [f"   * - ``{f.name}``", f"     - {_rst_escape(_default(default))}", f"     - {_range(meta)}",
                      f"     - {meta.get('unit', '') or '—'}", f"     - {_rst_escape(meta.get('doc', '')) or '—'}"]
        lines.append("")
    out.mkdir(parents=True, exist_ok=True)
    (out / "parameters.rst").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_all(out: Path) -> None:
    write_cli(out / "cli")
    write_parameters(out)
