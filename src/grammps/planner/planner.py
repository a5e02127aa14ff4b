"""The central mission planner: optimal plans over the plannable form, and replanning.

The planner holds the compiled mission (:class:`~grammps.mission.plannable.Plannable`) for its
whole life; progress is recorded *on* it (reached slots, committed ``|`` branches, failed
robots), unreachable slots are set aside while they stay unreachable.
Each :meth:`MissionPlanner.plan` traverses the live part of the structure:

* a component is solved by its component solver (direct for go / choices / routes, exact
  dynamic programming or annealing for TSP and MTSP);
* an ``|`` takes its best branch; an ``&`` of independent parts combines its parts' optima
  (max for ``minmax``, sum for ``sum``);
* a part whose components interact through time (``->``, explicit edges, a weighted metric over
  an ``&``) is solved exactly by branch and bound over its executions
  (:func:`grammps.planner.flat.solve_exact`) when that finishes within its share of the time
  limit, and otherwise piece by piece in order, each from the state the previous leaves and
  conditioned on what follows (tails toward each robot's next goals), then improved as a whole
  (:mod:`grammps.planner.improve`: components re-solved between their neighbours' current
  choices, the whole-mission search over the flat execution, choice switches).

The time limit bounds the whole plan and is a budget: one deadline for the plan, and each part
of the tree (the parts of an ``&`` or ``->``, the branches of an ``|``) gets a share of the time
left in proportion to its slots, so whatever a part does not use passes to the next. Heuristics
run to their share unless they prove their answer (a lower bound) or the stopping rule
(:mod:`grammps.planner.stop`) says more search will not pay; exact dynamic programs run only
when the calibration predicts they fit, the branch and bound stops at its deadline, and an
``|`` whose time is up keeps the best branch so far (the plan is then not optimal). Compiling
or loading the kernels before the first plan of a process is not plan time.

Component solutions are cached by their costs: a replan re-optimizes only the components whose
costs changed, warm-started. Every plan's cost is the spec's timeline of its routes, whatever
found it (:meth:`MissionPlanner.evaluate` prices any routes the same way); ``optimal`` is true
only when every part of the search was exact or met a lower bound.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

from grammps.mission.ast import Mission
from grammps.mission.compile import compile_mission
from grammps.mission.metric import Metric, TravelCosts
from grammps.mission.plannable import Plannable, SlotRef
from grammps.planner import amend as amendments
from grammps.planner import events
from grammps.planner.amend import Point
from grammps.planner.live import robots_of
from grammps.planner.params import PlannerParams
from grammps.planner.result import Event, Plan
from grammps.planner.search import FOLLOW_GOALS

__all__ = ["FOLLOW_GOALS", "MissionPlanner", "PlannerParams"]


class MissionPlanner:
    """Plans a mission for a team of robots, and keeps planning as it executes.

    Parameters
    ----------
    mission
        The mission (compiled on the spot) or its plannable form.
    robots
        Every robot of the team (idle ones included), in a fixed order.
    costs
        Travel costs from each robot's *current* position, between goals, and robot speeds.
    metric
        ``Metric()`` is min-max.
    goals
        The goals an amendment may name, with their positions (None: not known); default: the
        cost provider's ``goals`` where it has them, and the mission's goals.

    Examples
    --------
    >>> from grammps.mission.costs import TableCosts
    >>> from grammps.mission.ast import And, Goal, Robot, Task
    >>> costs = TableCosts({"R1": {"G1": 2.0, "G2": 5.0}}, {"G1": {"G2": 1.0}}, symmetric=True)
    >>> planner = MissionPlanner(Task(Robot("R1"), And((Goal("G1"), Goal("G2")))), ["R1"], costs)
    >>> plan = planner.plan()
    >>> plan.routes, plan.cost, plan.optimal
    ({'R1': ['G1', 'G2']}, 3.0, True)
    """

    def __init__(
        self,
        mission: Mission | Plannable,
        robots: Sequence[str],
        costs: TravelCosts,
        metric: Metric | None = None,
        params: PlannerParams | None = None,
        goals: Mapping[str, Point | None] | None = None,
    ) -> None:
        self.plannable = mission if isinstance(mission, Plannable) else compile_mission(mission)
        self.robots = list(dict.fromkeys(robots))
        self.metric = metric or Metric()
        self.params = params or PlannerParams()
        state = amendments.build(self.plannable, self.robots, costs, self.metric, self.params)
        self._progress, self._memo, self._cache, self._reporter, self._search = state
        #: the goals an amendment may name (name -> position, None where not known)
        self.goals = amendments.known_goals(costs, self.plannable, goals)
        self._before: list[tuple[str, str, float | None]] = []  # visits before the amendments
        self._last: Plan | None = None
        self._adopted: Plan | None = None

    @property
    def costs(self) -> TravelCosts:
        """The cost provider the planner asks."""
        return self._memo.costs

    @property
    def done(self) -> dict[SlotRef, tuple[str, float | None]]:
        """Reached slots: who reached each, and when."""
        return self._progress.done

    @property
    def visits(self) -> list[tuple[str, str, float | None]]:
        """Every visit completed since the mission began, amendments included: ``(robot,
        goal, time)`` in the order they completed."""
        pg = self._progress
        return self._before + [(r, pg.goal(s), t) for s, (r, t) in pg.done.items()]

    @property
    def failed(self) -> set[str]:
        """Robots out of the mission."""
        return self._progress.failed

    def update_costs(self, costs: TravelCosts | None = None) -> None:
        """The costs have changed (robots moved, the map changed): forget the fetched ones.

        Component solutions stay cached; the next :meth:`plan` re-solves only the components
        whose cost matrices differ.
        """
        self._memo.clear(costs)

    def plan(self) -> Plan:
        """Plan the rest of the mission from the robots' current positions.

        The whole call takes about ``params.time_limit`` at most (each part gets a share of
        the time left), plus, on a process's first plan that needs them, the time to compile
        or load the kernels and, with ``calibration="machine"``, to measure this machine.
        """
        self._last = self._search.plan()
        self._adopted = self._last
        return self._last

    def replan(self) -> Plan:
        """Plan again with the current costs (cached components are reused where unchanged)."""
        self.update_costs()
        return self.plan()

    @property
    def last_plan(self) -> Plan | None:
        """The most recent plan, if any."""
        return self._last

    @property
    def adopted_plan(self) -> Plan | None:
        """The plan the robots drive: the newest, unless :meth:`adopt` chose another since."""
        return self._adopted

    def adopt(self, plan: Plan) -> None:
        """The robots now drive ``plan`` (e.g. an earlier plan kept instead of the newest).

        :meth:`goal_reached`, :meth:`robot_failed` and :meth:`assignments` follow ``plan``
        until the next :meth:`plan` (which adopts its own result) or another call; a plan
        built outside the planner (no ``slots``) is matched to the pending visits goal by
        goal, as :meth:`evaluate` does. Raises ``ValueError`` when ``plan`` routes a robot
        not in the team. The next plan still warm-starts from the planner's own solutions.
        """
        unknown = [r for r, rt in plan.routes.items() if rt and r not in self.robots]
        if unknown:
            raise ValueError(f"the plan routes robots not in the team: {unknown}")
        if any(rt and not plan.slots.get(r) for r, rt in plan.routes.items()):
            slots = self._progress.match(plan.routes, [p.slots for p in (self._last,) if p])
            plan = plan if slots is None else replace(plan, slots=slots)
        self._adopted = plan

    def evaluate(self, routes: Mapping[str, Sequence[str]]) -> float | None:
        """The cost of driving goal ``routes`` (robot -> goals in order) for what is left.

        Every robot starts now (t = 0) from its current position, by the current costs (call
        :meth:`update_costs` first when they changed), under the timeline that prices every
        plan: for a plan's own routes this is its ``cost``. Each goal is matched to a pending
        visit of that goal open to the robot (the adopted or newest plan's visit when the
        route is that plan's, else the first in the mission's order). None when the routes
        are not exactly one complete choice of what is left (a goal missing, repeated, done,
        not open to its robot; a failed robot), a leg is unreachable, or robots would wait on
        each other in a circle.
        """
        hints = [p.slots for p in (self._adopted, self._last) if p is not None]
        slots, live = self._progress.match(routes, hints), self._progress.live()
        if slots is None or live is None:
            return None if slots is None else 0.0
        ev = self._search.evaluate(live, slots)
        return None if ev is None else ev.cost

    @property
    def finished(self) -> bool:
        """True when nothing of the mission is left to do."""
        return self._progress.finished

    def assignments(self) -> dict[str, str | None]:
        """Each robot's next goal in the current plan (None: nothing to do)."""
        if self._adopted is None:
            self.plan()
        assert self._adopted is not None
        nxt = self._adopted.next_goals()
        return {r: (None if r in self.failed else g) for r, g in nxt.items()}

    def unreachable_events(self, plan: Plan) -> list[Event]:
        """Events for visits newly unreachable, or reachable again, since the last call."""
        return self._reporter.changes(plan)

    def goal_reached(self, robot: str, goal: str, time_: float | None = None) -> list[Event]:
        """``robot`` stands on ``goal``: mark the visit done (if it may complete now).

        The visit is the first slot with that goal of the robot's route in the plan the robots
        drive (:meth:`adopt`; by default the newest), else any pending slot of that goal open
        to the robot. Returns the events (``goal_reached``, or ``waiting`` when it must wait).
        """
        if self._adopted is None:
            self.plan()
        assert self._adopted is not None
        pg = self._progress
        cands = [s for s in self._adopted.slots.get(robot, []) if pg.goal(s) == goal]
        live = pg.live()
        if not cands and live is not None:
            cands = [s for s, rs in robots_of(live).items() if pg.goal(s) == goal and robot in rs]
        for ref in cands:
            if ref in pg.done:
                continue
            if not pg.can_complete(ref):
                return [events.waiting(robot, goal, time_)]
            pg.mark_done(ref, robot, time_)
            out = [events.goal_reached(robot, goal, time_)]
            if pg.finished:
                out.append(events.mission_complete(time_))
            return out
        return []

    def robot_failed(self, robot: str, time_: float | None = None) -> list[Event]:
        """``robot`` is out: its unfinished visits go to the others (the next plan says how)."""
        if robot in self.failed:
            return []
        a = self._adopted
        slots = a.slots.get(robot) if a is not None else None
        taken = list(a.routes.get(robot, [])) if a is not None and not slots else []
        taken = [self._progress.goal(s) for s in slots if s not in self.done] if slots else taken
        self.failed.add(robot)
        self._cache.clear()
        return [events.robot_failed(robot, time_, taken)]

    def remaining_mission(self) -> str | None:
        """What is left of the mission, as mission text (None: nothing is left).

        The compiled form with completed visits pruned, committed ``|`` branches resolved and
        failed robots struck (:func:`grammps.planner.amend.remaining`): the text to start an
        amendment from; amending with it unchanged changes nothing.
        """
        return amendments.remaining(self._progress)

    def amend(
        self,
        text: str,
        goals: Mapping[str, Sequence[float]] | None = None,
        costs: TravelCosts | None = None,
        time_: float | None = None,
        *,
        source: str = "<mission>",
    ) -> list[Event]:
        """Replace what is left of the mission by the mission ``text`` (an amendment).

        It is planned from each robot's present position and clock (the next :meth:`plan`);
        visits completed before it stay in :attr:`visits`, failed robots stay failed. ``goals``
        are new goals (name -> position); ``costs`` the provider to use from now on, which must
        price them (straight-line costs are extended on their own; any other provider without
        ``costs`` is a ``ValueError``). Raises
        :class:`~grammps.errors.InputError` with the command line's message when the text does
        not parse, names an unknown or failed robot or an unknown goal, or moves a known goal:
        the planner is then untouched. Returns the ``amended`` event.
        """
        before = self.remaining_mission()
        mission, known = amendments.check(
            text, self.robots, self.failed, self.goals, goals or {}, source
        )
        new = {g: known[g] for g in goals or {}}
        costs = costs if costs is not None else amendments.costs_with(self.costs, new)
        plannable = compile_mission(mission)
        state = amendments.build(
            plannable, self.robots, costs, self.metric, self.params, self.failed
        )
        self._before = self.visits
        self.plannable, self.goals = plannable, known
        self._progress, self._memo, self._cache, self._reporter, self._search = state
        self._last = self._adopted = None
        return [events.amended(text, before, new, time_)]
