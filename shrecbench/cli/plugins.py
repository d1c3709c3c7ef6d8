"""``shrecbench list`` and ``shrecbench plugins``."""

from __future__ import annotations

import json

import click

from shrecbench.core.plugin.protocols import KINDS
from shrecbench.core.plugin.registry import default_registry

_PLURAL = {k + "s": k for k in KINDS}


@click.command("list")
@click.argument("kind", required=False, type=click.Choice(sorted(_PLURAL)))
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def list_command(kind: str | None, as_json: bool) -> None:
    """List detectors, descriptors, transformations and metrics with their parameters."""
    registry = default_registry()
    infos = registry.infos(_PLURAL[kind] if kind else None)
    if as_json:
        click.echo(json.dumps([i.describe() for i in infos], indent=2, default=str))
        return
    current = None
    for info in infos:
        if info.kind != current:
            current = info.kind
            click.secho(f"\n{current.upper()}S", bold=True)
        origin = f"{info.distribution} {info.distribution_version}"
        extra = ""
        if info.kind == "descriptor":
            extra = " [dense]" if info.dense else f" [on {info.detector} points]"
        click.echo(f"  {click.style(info.name, fg='cyan')}  {info.summary}{extra}  ({origin})")
        defaults = info.defaults()
        for param in info.params.params:
            click.echo(f"      {param.name}={defaults[param.name]!r}  {param.help} [{param.allowed()}]")
    if registry.failures:
        click.secho(f"\n{len(registry.failures)} plugins failed to load; see 'shrecbench plugins'", fg="yellow", err=True)


@click.command("plugins")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def plugins_command(as_json: bool) -> None:
    """Show which plugins loaded, which failed and why, and name conflicts."""
    registry = default_registry()
    conflicts = {f"{k}:{n}": [i.distribution for i in infos] for (k, n), infos in registry.conflicts().items()}
    if as_json:
        click.echo(json.dumps({
            "loaded": [{"plugin": p, "distribution": d, "version": v} for p, d, v in registry.loaded],
            "failed": [{"plugin": f.plugin, "distribution": f.distribution, "error": f.error} for f in registry.failures],
            "conflicts": conflicts,
        }, indent=2))
        return
    click.secho("Loaded", bold=True)
    for plugin, dist, version in registry.loaded:
        click.echo(f"  {plugin}  ({dist} {version})")
    if registry.failures:
        click.secho("Failed", bold=True, fg="red")
        for failure in registry.failures:
            click.echo(f"  {failure.plugin}  ({failure.distribution}): {failure.error}")
    if conflicts:
        click.secho("Name conflicts (these names are unusable until one is uninstalled)", bold=True, fg="red")
        for name, dists in conflicts.items():
            click.echo(f"  {name}: {', '.join(dists)}")


COMMANDS = [list_command, plugins_command]
