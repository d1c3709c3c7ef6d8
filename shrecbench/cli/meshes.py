"""``shrecbench inspect``: read mesh files and report what validation finds."""

from __future__ import annotations

import json

import click

from shrecbench.core.geometry.context import ShapeContext
from shrecbench.core.errors import ShrecbenchError
from shrecbench.core.geometry.io import read_mesh
from shrecbench.core.geometry.validate import inspect_mesh


@click.command("inspect")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def inspect_command(files: tuple[str, ...], as_json: bool) -> None:
    """Read mesh FILES (OFF, OBJ, PLY, STL, optionally .gz) and report sizes and problems.

    Every file is reported, the good ones too; exit status 2 if any could not be read.
    """
    rows = []
    for path in files:
        try:
            mesh = read_mesh(path, report=False)
        except ShrecbenchError as exc:
            rows.append({"file": path, "error": str(exc)})
            continue
        report = inspect_mesh(mesh.vertices, mesh.faces, path)
        ctx = ShapeContext(mesh)
        rows.append({
            "file": path, "vertices": mesh.n_vertices, "faces": mesh.n_faces, "area": ctx.area,
            "bbox_diagonal": ctx.bbox_diagonal, "mean_edge_length": ctx.mean_edge_length,
            "components": report.components, "boundary_edges": report.boundary_edges,
            "boundary_loops": report.boundary_loops, "degenerate_faces": report.degenerate_faces,
            "nonmanifold_edges": report.nonmanifold_edges, "nonmanifold_vertices": report.nonmanifold_vertices,
            "flipped_edges": report.flipped_edges, "problems": report.notes, "hash": mesh.content_hash,
        })
    bad = [row for row in rows if "error" in row]
    if as_json:
        click.echo(json.dumps(rows, indent=2))
    else:
        for row in rows:
            if "error" in row:
                click.echo(f"Error: {row['error']}", err=True)
                continue
            boundary = (f", boundary {row['boundary_edges']} edges in {row['boundary_loops']} loops"
                        if row["boundary_edges"] else ", closed")
            click.echo(
                f"{row['file']}: {row['vertices']} vertices, {row['faces']} faces, area {row['area']:.6g}, "
                f"bbox diagonal {row['bbox_diagonal']:.6g}, mean edge {row['mean_edge_length']:.4g}, "
                f"{row['components']} component{'s' if row['components'] != 1 else ''}{boundary}"
            )
            for problem in row["problems"]:
                click.echo(f"  warning: {problem}")
    if bad:
        raise SystemExit(2)


COMMANDS = [inspect_command]
