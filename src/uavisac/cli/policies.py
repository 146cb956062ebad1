"""``uavisac policies``: every trajectory-design policy, with its geometries and origin."""

from __future__ import annotations

import json

import typer

from uavisac.cli.main import app


@app.command("policies")
def policies_command(
    load: list[str] | None = typer.Argument(
        None, help="Python files (PATH.py) or modules whose policies to list too."),
    as_json: bool = typer.Option(False, "--json", help="One JSON object per policy."),
) -> None:
    """List the policies `--policy` takes: the built-ins, those of installed packages
    (entry points `uavisac.policies`) and those of the files or modules given (origin
    `batch`: a batch policy, run by the stepped engine)."""
    from uavisac.design import registry

    for item in load or []:
        registry.load_policies(item)
    rows: dict[str, dict] = {}
    for spec in registry.all_policies():
        row = rows.setdefault(spec.name, {"name": spec.name, "geometries": [],
                                          "origin": spec.origin, "ref": spec.ref,
                                          "doc": spec.doc, "batch": spec.batch})
        row["geometries"].append(spec.geometry)
    if as_json:
        for row in rows.values():
            typer.echo(json.dumps(row))
        return
    width = max(len(n) for n in rows)
    typer.echo(f"{'name':<{width}}  {'geometries':<10}  {'origin':<9}  doc")
    for row in rows.values():
        geoms = ",".join(row["geometries"])
        origin = "built-in" if row["origin"] == "built-in" else (
            "batch" if row["batch"] else "external")
        ref = "" if row["origin"] == "built-in" else f"  [{row['ref']}]"
        typer.echo(f"{row['name']:<{width}}  {geoms:<10}  {origin:<9}  {row['doc']}{ref}")
