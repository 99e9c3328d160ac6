"""Command ``models``: the bundled arm models, or a summary of one model file."""

from __future__ import annotations

from typing import Annotated, Optional

import typer


def register(app: typer.Typer) -> None:
    @app.command("models")
    def models(
        model: Annotated[Optional[str], typer.Argument(
            help="A bundled model name or a URDF/MJCF file: print its joints, masses and limits.")] = None,
    ) -> None:
        """List the bundled arm models (usable as plant.model), or check and summarise one.

        Exit code 2 if the file is not a serial chain we can simulate (the message names
        the link or joint)."""
        from rich.table import Table

        from ...definitions import models as nm
        from ._common import console, handle_errors

        if model is None:
            table = Table("model", "joints", "joint names", "effort limits")
            for name in nm.available():
                ch = nm.load(name)
                table.add_row(name, str(ch.n), ", ".join(ch.joint_names),
                              "yes" if ch.effort_limits is not None else "no")
            console.print(table)
            return
        with handle_errors():
            ch = nm.load(model)
        console.print(f"{ch.name}: {ch.n} joints, gravity {ch.gravity_acceleration.tolist()} m/s², "
                      f"from {ch.source}", highlight=False, soft_wrap=True)
        table = Table("joint", "type", "mass (kg)", "range (rad or m)", "effort limit")
        for i, jn in enumerate(ch.joint_names):
            rng = "—" if ch.position_limits is None else f"[{ch.position_limits[i, 0]:g}, {ch.position_limits[i, 1]:g}]"
            eff = "—" if ch.effort_limits is None else f"{ch.effort_limits[i]:g}"
            table.add_row(jn, ("revolute", "prismatic")[int(ch.joint_type[i])], f"{ch.mass[i]:g}", rng, eff)
        console.print(table)
