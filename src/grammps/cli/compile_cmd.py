"""``grammps compile``: the plannable form of a mission, one component a line."""

from __future__ import annotations

import argparse
import json

from grammps.cli._common import EXAMPLE_MISSION, load_mission, load_scenario
from grammps.mission.compile import compile_mission
from grammps.mission.plannable import Component, PAnd, Plannable, PNode, POr, PThen
from grammps.mission.printer import format_mission

__all__ = ["add_arguments", "format_plannable", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's arguments."""
    p.add_argument(
        "mission",
        nargs="?",
        help=f"mission text, or @FILE (default: the example {EXAMPLE_MISSION!r})",
    )
    p.add_argument("--scenario", metavar="FILE", help="check names against this scenario")
    p.add_argument("--json", action="store_true", help="print the plannable form as JSON")


_STRENGTH = {PAnd: 3, POr: 2, PThen: 1}
_OP = {PAnd: " & ", POr: " | ", PThen: " -> "}


def _tree(n: PNode, outer: int = 0) -> str:
    if isinstance(n, Component):
        return f"c{n.id}"
    s = _STRENGTH[type(n)]
    text = _OP[type(n)].join(_tree(p, s) for p in n.parts)
    return f"({text})" if s <= outer else text


def format_plannable(p: Plannable) -> str:
    """The plannable form as text: the tree over components, then one component a line."""
    lines = [f"form: {_tree(p.root)}"]
    width = max(len(c.kind.value) for c in p.components)
    for c in p.components:
        lines.append(f"  c{c.id:<3} {c.kind.value:<{width}}  {c.text()}")
    for n in p.walk():
        if isinstance(n, PAnd):
            for e in n.edges:
                a = p.components[e.before[0]]
                b = p.components[e.after[0]]
                lines.append(
                    f"  edge c{a.id}.{a.slots[e.before[1]].goal} before "
                    f"c{b.id}.{b.slots[e.after[1]].goal}"
                )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Compile and print."""
    scenario = load_scenario(args.scenario) if args.scenario else None
    arg = args.mission if (args.mission is not None or scenario is not None) else EXAMPLE_MISSION
    mission, _ = load_mission(arg, scenario)
    plannable = compile_mission(mission)
    if args.json:
        out = {"mission": format_mission(mission), **plannable.to_dict()}
        print(json.dumps(out, indent=2))
    else:
        print(f"mission: {format_mission(mission)}")
        print(format_plannable(plannable))
    return 0
