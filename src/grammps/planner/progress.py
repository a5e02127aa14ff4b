"""What is done of a mission, recorded on its plannable form, and the live view it leaves.

:class:`Progress` holds the compiled mission for the mission's life and the progress made on it:
reached slots (and the ``|`` branches they committed), failed robots. From those it answers the
structural questions of the planner: the live part of the mission (:meth:`Progress.live`), and
whether a visit may complete now (:meth:`Progress.can_complete`). Nothing here looks at costs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from grammps.mission.plannable import Component, PAnd, Plannable, PNode, POr, PThen, SlotRef
from grammps.planner import gtsp as choice_solvers
from grammps.planner.live import LComp, LGroup, LNode, complete, refs, robots_of

__all__ = ["Progress"]


class Progress:
    """The progress of a mission on its plannable form.

    Parameters
    ----------
    plannable
        The compiled mission, kept (never recompiled) for the mission's life.
    """

    def __init__(self, plannable: Plannable) -> None:
        self.plannable = plannable
        #: reached slots: who reached them and when
        self.done: dict[SlotRef, tuple[str, float | None]] = {}
        #: robots out of the mission
        self.failed: set[str] = set()
        self._committed: dict[int, int] = {}  # id(POr node) -> chosen branch index
        self._or_path: dict[int, list[tuple[POr, int]]] = {}
        self._then_path: dict[int, list[tuple[PThen, int]]] = {}
        self._edges_into: dict[SlotRef, list[SlotRef]] = {}
        self._index(plannable.root, [], [])

    def _index(self, n: PNode, ors: list[tuple[POr, int]], thens: list[tuple[PThen, int]]) -> None:
        if isinstance(n, Component):
            self._or_path[n.id] = list(ors)
            self._then_path[n.id] = list(thens)
            return
        if isinstance(n, PAnd):
            for e in n.edges:
                self._edges_into.setdefault(e.after, []).append(e.before)
        for i, p in enumerate(n.parts):
            self._index(
                p,
                [*ors, (n, i)] if isinstance(n, POr) else ors,
                [*thens, (n, i)] if isinstance(n, PThen) else thens,
            )

    def goal(self, ref: SlotRef) -> str:
        """The goal of slot ``ref``."""
        return self.plannable.components[ref[0]].slots[ref[1]].goal

    def clause(self, ref: SlotRef) -> str:
        """The mission text of the component of slot ``ref``."""
        return self.plannable.components[ref[0]].text()

    def robots_left(self, ref: SlotRef) -> list[str]:
        """The robots of slot ``ref`` that have not failed."""
        comp = self.plannable.components[ref[0]]
        return [r for r in comp.slots[ref[1]].robots if r not in self.failed]

    def live(self, n: PNode | None = None) -> LNode | None:
        """The part of ``n`` (default: the whole mission) still to do (None when all done)."""
        if n is None:
            n = self.plannable.root
        if isinstance(n, Component):
            if n.one_of and any((n.id, i) in self.done for i in range(len(n.slots))):
                return None
            pending, groups, _ = choice_solvers.live_choices(
                n.groups, len(n.slots), lambda i: (n.id, i) in self.done
            )
            if not pending:
                return None
            pos = {i: k for k, i in enumerate(pending)}
            return LComp(
                n,
                pending,
                [[r for r in n.slots[i].robots if r not in self.failed] for i in pending],
                [(pos[a], pos[b]) for a, b in n.before if a in pos and b in pos],
                n.one_of,
                [[[pos[i] for i in o] for o in grp] for grp in groups],
            )
        if isinstance(n, POr) and id(n) in self._committed:
            return self.live(n.parts[self._committed[id(n)]])
        parts = [q for q in (self.live(p) for p in n.parts) if q is not None]
        if len(parts) <= 1:
            return parts[0] if parts else None
        op = "and" if isinstance(n, PAnd) else "or" if isinstance(n, POr) else "then"
        edges = []
        if isinstance(n, PAnd):
            edges = [(e.before, e.after) for e in n.edges if e.before not in self.done]
        return LGroup(op, parts, n, edges)

    @property
    def finished(self) -> bool:
        """True when nothing of the mission is left to do."""
        return self.live() is None

    def can_complete(self, ref: SlotRef) -> bool:
        """True when every visit that must precede slot ``ref`` is done."""
        cid, i = ref
        comp = self.plannable.components[cid]
        # a visit of an option not taken never comes (an undecided group still must)
        _, _, dropped = choice_solvers.live_choices(
            comp.groups, len(comp.slots), lambda j: (cid, j) in self.done
        )
        if any(b == i and (cid, a) not in self.done and a not in dropped for a, b in comp.before):
            return False
        if any(p not in self.done for p in self._edges_into.get(ref, [])):
            return False
        for then, k in self._then_path[cid]:
            if any(self.live(p) is not None for p in then.parts[:k]):
                return False
        return True

    def mark_done(self, ref: SlotRef, robot: str, time_: float | None) -> None:
        """Record slot ``ref`` reached, committing every ``|`` branch it lies in."""
        self.done[ref] = (robot, time_)
        for por, k in self._or_path[ref[0]]:
            self._committed.setdefault(id(por), k)

    def match(
        self,
        routes: Mapping[str, Sequence[str]],
        hints: Sequence[Mapping[str, Sequence[SlotRef]]] = (),
    ) -> dict[str, list[SlotRef]] | None:
        """The pending visits that goal routes make (robot -> slots in order), or None.

        Each goal of a robot's route is matched to a pending slot of that goal open to the
        robot. A route that is, goal for goal, a hint's slots of that robot (its visits not
        done yet, in order) takes those slots; otherwise each goal takes the first unmatched
        slot of that goal in the mission's order. None when a goal has no such slot, when a
        robot is not in the mission or has failed (and has a route), or when the visits are
        not exactly one complete choice of what is left (every visit outside the choices, one
        branch of each ``|``, one goal of each choice of goal, one option of each group).
        """
        live = self.live()
        if live is None:
            return {} if not any(routes.values()) else None
        open_to = robots_of(live)
        by_goal: dict[str, list[SlotRef]] = {}
        for ref in refs(live):
            by_goal.setdefault(self.goal(ref), []).append(ref)
        used: set[SlotRef] = set()
        out: dict[str, list[SlotRef]] = {}
        for r, rt in routes.items():
            goals = list(rt)
            mine: list[SlotRef] | None = None
            for hint in hints:
                cand = [s for s in hint.get(r, []) if s not in self.done]
                if [self.goal(s) for s in cand] == goals and all(
                    s in open_to and r in open_to[s] and s not in used for s in cand
                ):
                    mine = cand
                    break
            if mine is None:
                mine = []
                for g in goals:
                    s = next(
                        (s for s in by_goal.get(g, []) if s not in used and r in open_to[s]), None
                    )
                    if s is None:
                        return None
                    used.add(s)
                    mine.append(s)
            used.update(mine)
            out[r] = mine
        if len(used) != sum(len(rt) for rt in out.values()) or not complete(live, used):
            return None
        return out
