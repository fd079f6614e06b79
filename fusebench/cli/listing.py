"""``fusebench list``: the registered plugins with variants, parameters and metadata.

(Named ``listing``, not ``list``, so as not to shadow the built-in where it is imported.)
"""

from __future__ import annotations

import argparse
from typing import Any

from ..registry import (
    ALGORITHMS,
    DATASETS,
    DEFAULT_VARIANT,
    DIRECTION_PHRASES,
    METRICS,
    Plugin,
    Registry,
)
from .common import add_command

REGISTRIES = {"algorithms": ALGORITHMS, "metrics": METRICS, "datasets": DATASETS}


def add_parser(commands) -> None:
    """Add the ``list`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "list",
        run,
        "list algorithms, metrics and datasets",
        "List the registered plugins (built-in and third-party) with their variants, parameters "
        "and defaults, each with its choices {a|b} or allowed range [low, high]; metrics with "
        "direction (which is better), kind (reference or blind) and range. A plugin is "
        "addressed as NAME or NAME:VARIANT.",
    )
    parser.add_argument(
        "kind",
        nargs="?",
        choices=sorted(REGISTRIES),
        metavar="KIND",
        help="algorithms, metrics or datasets (default: all three)",
    )
    parser.add_argument(
        "--citations",
        action="store_true",
        help="print the references instead: each work once, numbered, with the "
        "plugins (NAME:VARIANT) that cite it",
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench list``: registered plugins with variants, parameters and metadata."""
    kinds = [args.kind] if args.kind else list(REGISTRIES)
    render = _citations if args.citations else _listing
    print("\n\n".join(render(kind, REGISTRIES[kind]) for kind in kinds))
    return 0


def _citations(kind: str, registry: Registry) -> str:
    """The works a kind's plugins cite, in order of first citation, each with its citers."""
    citers: dict[str, list[str]] = {}
    for plugin in registry:
        cited = plugin.info.citation if plugin.info is not None else plugin.meta.get("citation")
        # a variant citing the paper and the copy it reproduces joins them with "; "
        for work in filter(None, (part.strip() for part in (cited or "").split("; "))):
            citers.setdefault(work, []).append(plugin.key)
    lines = [f"{kind}: {len(citers)} works cited"]
    for number, (work, keys) in enumerate(citers.items(), start=1):
        lines += [f"  [{number}] {work}", f"      cited by {', '.join(keys)}"]
    return "\n".join(lines)


def _listing(kind: str, registry: Registry) -> str:
    plugins = list(registry)
    names = [_display_name(plugin, registry) for plugin in plugins]
    width = max(map(len, names), default=0) + 2
    lines = [f"{kind} ({len(registry.names())})"]
    for plugin, name in zip(plugins, names):
        lines.append(f"  {name.ljust(width)}{plugin.description}")
        lines.extend(f"  {'':{width}}{detail}" for detail in _details(plugin))
    return "\n".join(lines)


def _display_name(plugin: Plugin, registry: Registry) -> str:
    variants = [p.variant for p in registry if p.name == plugin.name]
    if variants == [DEFAULT_VARIANT]:
        return plugin.name
    is_default = plugin.variant == registry.default_variant(plugin.name)
    return plugin.key + (" (default)" if is_default else "")


def _details(plugin: Plugin) -> list[str]:
    """Lines under a plugin's name: metric or dataset facts, then the parameters."""
    meta = plugin.meta
    details = []
    if plugin.info is not None:
        info = plugin.info
        low, high = info.range
        details.append(
            f"{DIRECTION_PHRASES[info.direction]}; {info.kind}; range "
            f"[{low:g}, {high:g}]" + ("; colour as is" if info.colour else "")
        )
        if info.citation:
            details.append(f"ref: {info.citation}")
    if plugin.kind == "dataset":
        details.append("with reference" if meta["has_reference"] else "no reference")
    params = [
        f"{name}={_cli_value(default)}" + _allowed(plugin, name)
        for name, default in plugin.params.items()
    ]
    if params:
        details.append("params: " + ", ".join(params))
    return details


def _allowed(plugin: Plugin, name: str) -> str:
    """`` {a|b}`` for a parameter with choices, `` [1, 16]`` for one with a declared range."""
    if name in plugin.choices:
        return f" {{{'|'.join(map(_cli_value, plugin.choices[name]))}}}"
    interval = plugin.param_range(name)
    return f" {interval}" if interval else ""


def _cli_value(value: Any) -> str:
    """A value as it would be written after --param KEY= (``""`` for an empty one)."""
    if isinstance(value, (tuple, list)):
        return ",".join(map(_cli_value, value)) or '""'
    if isinstance(value, bool):
        return str(value).lower()
    return str(value) or '""'
