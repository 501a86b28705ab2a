"""Adaptive navigation (paper 3.5): vector vs. topological navigation, RPE, edge removal, fallback.

One :class:`AdaptivePlanner` per agent and trial. It knows only the agent's cognitive map of the
*training* layout (subgoals, ARR, graph: :class:`~snap_behav.cognition.cogmap.CognitiveMap`) and
what the BVCs sense now; it never plans on the test-time layout. It chooses the controller's target
each step; the heading always comes from the PPO policy.

- **Vector navigation**: while the BVCs report no boundary near in the heading of the goal (within
  the goal's distance), the target is the goal itself.
- **Topological navigation**: otherwise the target is the first node of a Dijkstra route through
  the subgoal graph (:class:`~snap_behav.cognition.topograph.TopologicalGraph`'s nodes, edges and
  edge rule). Reaching a subgoal triggers a replan from it. *Route aim* (ours): the controller
  is conditioned on the farthest point of the remembered route to that subgoal in sight in the
  training map (:mod:`~snap_behav.agent.route`), the subgoal itself once it is in sight.
- **Reward-prediction error**: on a leg towards a target the ARR predicts progress (its distance
  to the target shrinking by ``rpe_efficiency * step_length`` per step); the RPE is the predicted
  minus the actual cumulative progress. Past ``rpe_threshold`` metres while the BVCs report a
  boundary in the target's heading (or after ``leg_step_factor`` x the predicted steps), the edge
  towards the current target is removed and the route replanned from where the agent stands.
- **Route memory** (ours): the boundary the BVC ray met on a removal is remembered; if it is free
  space in the training map (a new boundary), every edge and hop whose training-ARR route runs
  through it is removed too (``route_slack``).
- **Open-line retry** (ours): vector navigation is retried, every step, while the BVC ray in the
  goal heading sees no boundary in range and past every earlier vector failure near that line
  (``retry_clear``): an opened door on the straight line to the goal is taken. Off by default
  since 2026-12-17 (session 9): on the dev suite it no longer earned its place.
- **Fallback** (3.3): with no path, subgoals in descending ARR-sum order, then the goal.

Edges between the temporary start / goal nodes and subgoals are removed per trial in the same way
(a ban list), since the graph only stores subgoal-subgoal edges.
"""

from __future__ import annotations

import logging
import math
import weakref
from dataclasses import dataclass

import numpy as np

from snap_behav.agent.route import revalued_route_aim, route_aim_for
from snap_behav.cognition.cogmap import CognitiveMap
from snap_behav.cognition.topograph import (
    TopologicalGraph,
    bridge_components,
    dijkstra_path,
    spanner_edges,
)

__all__ = ["PlannerConfig", "AdaptivePlanner", "Extension", "EXTENSIONS", "KEPT", "VECTOR",
           "TOPOLOGICAL"]

log = logging.getLogger(__name__)

VECTOR = "vector"
TOPOLOGICAL = "topological"
PROBE = "probe"  # opening_probe: walking to newly seen free space (recorded as topological)
_GOAL = -2


@dataclass(frozen=True)
class PlannerConfig:
    """Parameters of adaptive navigation; the paper states none of them (docs/architecture.md).

    The default is section 3.5 plus the nine :data:`EXTENSIONS` that earned their place in the
    ablation on the dev suites (:data:`KEPT`: route_aim, bridge, goal_cone, vector_rpe,
    revaluation, openings, door_subgoal, spanner, opening_probe); the other eleven are off
    (their settings at their off values) and can be switched back on with
    :meth:`with_extensions`.

    Attributes
    ----------
    vector_navigation
        Allow vector navigation (3.5); False = topological only (the ablation of the tests).
    bvc_within
        Only BVCs preferring boundaries at most this far (m) gate vector navigation.
    goal_cone
        A boundary lies towards the goal only when the BVC boundary signal exceeds the
        threshold in every heading within ``goal_cone`` (rad) of the goal's
        (:func:`~snap_behav.agent.navigator.percepts`): an agent in a doorway whose straight
        line to the goal clips the jamb still sees a way through. 0: the goal's heading alone
        (3.5). The ``goal_cone`` extension sets 30 deg, the default since session 10 (dev +
        dev2, 260 tasks: +5.60 points with ``vector_rpe``, 95 % CI +2.35 to +9.01; 20 deg
        +4.83, 45 deg +4.28).
    switch_on, switch_off
        Hysteresis of the BVC boundary signal: switch to topological navigation above
        ``switch_on``, back to vector navigation below ``switch_off``.
    open_line_upper
        Through an open line (``retry_clear``) switch to vector navigation below
        ``switch_on`` instead of ``switch_off``.
    retry_margin
        After vector navigation met a boundary at straight distance ``r`` from the goal, it is
        tried again only closer than ``r - retry_margin`` (m): without it the agent oscillates
        between walking at a wall and backing off along the graph. The ``retry_margin``
        extension sets 1 m: +1.32 points on dev + dev2 on top of the session-10 default
        (-0.58 to +3.27), but with ``revaluation`` on, switching it off gained +2.05 (+0.63 to
        +3.69; shortcuts 71.5 -> 77.3 %), so it is off (session 11).
    retry_elsewhere
        Vector navigation is also retried farther from the goal than where it last failed
        (the ``retry_elsewhere`` extension), while the BVC signal towards the goal is below
        ``switch_off`` and no place where an attempt failed (the point its goal ray met the
        boundary) lies within ``retry_radius`` m of the straight line to the goal: the memory
        of a failure is of a place, and a line that runs elsewhere is another attempt (e.g.
        a corridor leading straight to the goal, reached through a side passage that the
        first attempt could not take). Off: on top of the session-12 default (``openings``
        on), dev + dev2 (39 of the 45 plans, 224 tasks) -15.26 points (-19.96 to -10.89;
        detours 98.4 -> 69.7 %: lines from beside a closed door were retried again and
        again).
    retry_clear
        Vector navigation is also retried (despite ``retry_margin``), checked every step,
        while the BVCs see no boundary along the goal heading over the next ``retry_clear``
        metres (the BVC ray in the goal heading reaches that far, or to the goal; 9 m = the
        rays' range: no boundary sensed at all) and the goal-heading signal is below
        ``switch_off``: e.g. an opened door lies on the straight line to the goal (3.5 "in
        the absence of any obstacles ... move directly towards it"). A wall the agent backed
        away from stays within range (with 8 m the FEP agents oscillated between the goal
        room's outer wall and the graph). Where a vector attempt ended, the point the goal ray
        met the boundary is remembered; a retry through an open line is allowed only if the
        ray now reaches at least ``retry_margin`` past every remembered point lying within
        ``retry_radius`` m of the new line (the BVCs see past the place of the last failure).
        None: off (the default; the ``open_line`` extension sets 9 m).
    open_line_memory
        With ``retry_clear``: a vector attempt begun through an open line that fails (meets a
        boundary) at straight distance ``r`` from the goal ends the open-line retries until the
        agent is closer than ``r``: the clear ray only says no boundary lies within its range,
        and in a long corridor pointing at a far goal the wall beyond it stops every retry at
        the same place (the agents alternated between that wall and the graph). Tried on the
        dev suite with open_line on (2026-12-17): +0.05 points against open_line off (-2.13 to
        +2.56), under the keep line, so off (one wasted excursion per trial still timed out
        the long-corridor tasks).
    retry_radius
        See ``retry_clear`` (3 m: 1 m let the FEP agents retry along lines just beside their
        last failure, T4 0.87 -> 0.70).
    vector_lookahead
        In vector navigation the controller is conditioned on the point this far (m) along the
        straight line to the goal (the goal itself when nearer): the grid code is trained on
        targets within tau and aliases beyond the small modules' scales (3.2).
    rpe_signal
        An edge is removed for its RPE only while the BVC boundary signal towards the target
        exceeds this (the RPE is "sent via BVCs", 3.5).
    rpe_efficiency
        The ARR predicts ``rpe_efficiency * step_length`` metres of progress per step (0.5: a
        controller rounding corners makes ~0.35-0.5 m, a blocked one ~0).
    rpe_threshold
        Cumulative RPE, predicted minus actual ARR progress on the leg (m), that removes an
        edge.
    blocked_cone
        After a removal, hops from the agent's position whose heading lies within this angle
        (rad) of the blocked heading are not planned (the BVCs sensed the boundary there).
    boundary_radius
        On a removal, the boundary the BVC ray met towards the target is remembered for the
        trial; every edge and hop whose straight leg passes within this distance (m) of it is
        removed as well (0: only the edge towards the target, as in 3.5).
    route_slack
        On a removal, if the BVC-located boundary point (taken just behind the wall surface)
        is free space in the training map (a new boundary, not a known wall), every edge
        ``(i, j)`` whose experienced route (training ARR) runs through it,
        ``d(i, b) + d(b, j) <= d(i, j) + route_slack`` (m), is removed too, whatever its
        straight leg (a blocked door cuts every route that used it); so are such hops from the
        agent's position. 1.5 m covers a route through a cell next to ``b`` on the 8-connected
        grid. None: off. ``boundary_radius`` 1 m and ``route_slack`` 1.5 m are the
        ``route_memory`` extension, on from session 6 (+21.1 points on dev then) to session 13,
        when revaluation, spanner and openings did its work: off, it changed no task score on
        dev + dev2 + dev3 (437 tasks) or on test.
    vector_rpe
        The reward-prediction error of 3.5 in vector navigation too: the predicted progress
        towards the goal (``rpe_efficiency * step_length`` per step, straight-line distance
        read from the grid cells) minus the progress made since vector navigation began; above
        ``rpe_threshold`` the attempt fails like one that met a boundary (topological
        navigation, retried only closer to the goal). Without it an agent pressed into a
        corner whose BVC signal stays under ``switch_on`` pushes at the wall until time-out.
        On by default since session 10, with ``goal_cone``: alone it changes almost nothing
        (dev + dev2: 0.00 points; the goal heading's signal ends a stuck attempt first), but
        with the cone an agent can face a wall with an open heading beside the goal's and
        push at it; removing it from the new default costs 2.81 points (docs/architecture.md).
    leg_step_factor, leg_step_slack
        A leg may take at most ``factor * predicted steps + slack`` steps before its edge is
        removed (a stuck controller is an RPE too).
    subgoal_radius
        A subgoal counts as reached within this distance (m).
    dwell_radius, dwell_steps
        ... or, in view (BVC ray clear), after ``dwell_steps`` steps in a row within
        ``dwell_radius`` m of it: the controller circled subgoals next to a wall end 1-2.5 m
        off for tens of steps (fep T4 0.87 -> 0.99 at n = 100); a larger ``subgoal_radius``
        instead cut doorway corners on deepmind (T4 1.00 -> 0.94). None: off.
    route_aim
        In topological navigation, condition the controller on the farthest point of the
        remembered route to the current subgoal that is in line of sight in the training map
        (:class:`~snap_behav.agent.route.RouteAim`) instead of on the subgoal itself: conditioned
        on a subgoal round a corner the controller took an opened door beside the corridor, a
        shortcut without vector navigation (deepmind T5, vector navigation off: 22 % of trials).
    bridge
        Join the graph's components by their shortest ARR links
        (:func:`~snap_behav.cognition.topograph.bridge_components`), and a start or goal that
        no subgoal reaches under the edge rule to its nearest subgoal (ARR): the tau rule left
        2-6 pieces on most dev plans, and agents whose start and goal lay in different pieces
        wandered in the ARR-sum fallback until time-out. After removals leave no path, the
        pieces are joined again, never through a removed edge or a met boundary.
    max_detour
        On top of the tau rule, keep only edges whose ARR distance is at most ``max_detour``
        times their straight distance: a leg may bend around a corner but never goes around a
        wall (3.5: "otherwise there is a risk that an obstacle exists between subgoals"). None:
        the tau rule alone.
    revaluation
        Transition revaluation (the ``revaluation`` extension; on since session 11: dev + dev2,
        260 tasks, +5.06 points against the session-10 default, 95 % CI +2.95 to +7.27,
        detours 86.4 -> 98.0 %): where the BVC
        rays now meet a boundary more than ``revalue_margin`` m nearer than they did at the
        same place in the training layout
        (:func:`~snap_behav.agent.navigator.changed_boundaries`), the training state just
        behind the new boundary is blocked in the agent's own ARR
        (:meth:`~snap_behav.cognition.arr.OptimalARR.revalued`: no route enters it), and so
        is the state behind a boundary an RPE located. Every distance the planner reads
        after that (its edges from where it stands, the goal's edges, the leg's progress, the
        remembered route it aims along) is the revalued one; graph edges whose training
        route ran through a newly blocked state are re-weighted, or removed where the
        revalued route exceeds tau; a topological plan whose leg got longer is replanned.
        The paper (1): BVCs signal "a change in the environment such as the addition of a
        barrier", and the SR alone is insensitive to such transition revaluation.
    revalue_margin
        See ``revaluation`` (m); also the margin of ``openings``.
    openings
        The mirror of ``revaluation`` (the ``openings`` extension): where a BVC ray now
        reaches more than ``revalue_margin`` m farther than it did at the same place in the
        training layout (:func:`~snap_behav.agent.navigator.opened_boundaries`), a boundary
        of the training map is gone. Along that ray, the training state just before the old
        boundary and the first one past it whose training route from it is more than
        ``opening_gain`` m longer than the straight way are joined by a new transition in the
        agent's ARR (:meth:`~snap_behav.cognition.arr.OptimalARR.revalued`, ``opened``).
        Graph and goal edges the new transition shortens are re-weighted, pairs it brings
        within tau get an edge, and a topological plan is made again from where the agent
        stands when its way to the goal got shorter. The paper (1): the SR alone cannot
        revalue a transition; the BVCs sense the change. On since session 12: dev + dev2,
        260 tasks, +4.78 points against the session-11 default (95 % CI +2.62 to +7.27;
        shortcuts taken 77.3 -> 90.8 %, detours unchanged at 98.0 %).
    opening_gain
        See ``openings`` (m).
    opening_sight
        With ``openings`` (the ``opening_sight`` extension; None: off): an opened ray that
        reaches the BVCs' range (9 m) is followed on, up to ``opening_sight`` m from the
        agent, to the boundary it meets in the test-time layout, and ``openings`` looks for
        its first state past the old boundary along all of it. A passage opened through a
        street block (20-25 m in the generator's street grids) has no training state within
        the BVCs' range of its mouth, so openings linked nothing, a narrow passage's walls
        keep the BVC signal above threshold in every heading of the goal cone, and the agent
        took the known streets round the block (dev gen:streets:4005 C1). What the agent
        sees down a straight passage is not limited to the BVCs' distance tuning. Off
        (session 13): dev + dev2 + dev3 shortcut tasks +0.48 points alone (0.00 to +1.06;
        4 tasks better), and nothing on top of ``opening_probe`` (the same 104 task scores:
        walking into the passage reaches its far side anyway).
    opening_probe
        With ``openings`` (the ``opening_probe`` extension; None: off): in topological
        navigation, where an opened ray ends in space that was wall in the training map (no
        training state there, so ``openings`` can link nothing to it) at a point ``q`` at least
        ``opening_probe`` m nearer the goal in straight line than the agent, and the straight
        way through ``q`` (agent to ``q`` to goal) is at least ``opening_probe`` m shorter than
        the agent's known (ARR) way, the agent walks to ``q`` (in sight by construction) and
        looks again: from there the BVCs see past the new space (its far side links, or the
        goal's heading clears for vector navigation). A probe ends at ``q``
        (``subgoal_radius``), on an RPE of the walk (``rpe_efficiency``, ``rpe_threshold``)
        or when a new link shortens the way; a point within 2 m of an earlier probe is not
        probed again. A passage opened beside the start whose axis the agent did not stand on
        (dev gen:corridors:5004 C1) was walked past: no ray ran down it to a training state.
        Only a ray that runs, past the old boundary, through new space alone is probed (one
        through an opened door into a known room is not). On since session 13: dev + dev2 +
        dev3 (75 plans; its 104 shortcut tasks, the only ones where a door opens) shortcuts
        taken 91.9 -> 95.6 %, 11 tasks better, none worse, every trial still reached;
        +1.83 points on those tasks (95 % CI +0.77 to +3.08), +0.44 over all 437 tasks
        (+0.18 to +0.73).
    door_subgoal
        With ``openings``: an opened transition is a way through that the graph's tau rule
        applies to on each side (the ``door_subgoal`` extension), as if the door were a
        subgoal: two subgoals, or the agent's position and a subgoal or the goal, whose
        distances to the two ends of the link are each within tau get an edge through it
        (their distance: both parts plus the link). SR-entropy subgoals lie at doorways
        (3.3); a door that opened after training has none, and with tau on the whole way
        a door with subgoals 8-10 m either side joined nothing. On since session 12: dev +
        dev2 (its 59 shortcut tasks; it changes nothing where no door opened) +1.01 points
        over all 260 tasks against ``openings`` alone (+0.10 to +2.43; shortcuts 90.9 ->
        93.6 %, no task worse).
    stretch
        The ``spanner`` extension (None: off): after ``bridge``, edges are added to the graph
        (:func:`~snap_behav.cognition.topograph.spanner_edges`, once per map) until every
        pair of subgoals is at most ``stretch`` times farther apart through the graph than by
        the ARR: where street blocks or maze corridors are longer than tau, the tau rule
        leaves a graph that is connected only the long way round. On since session 12 (1.5,
        with the revaluation fix of the same merge: an edge with a blocked end is removed):
        dev + dev2, 260 tasks, +1.31 points against the default before it (-0.16 to +2.96;
        dev +1.12, dev2 +1.42; every task reached 100 %, detours 98.0 -> 100 %, shortcuts
        93.6 -> 93.2 %). Stretch 1.25 to 2.0 changed at most 13 of 520 trials on dev maze
        and street plans.
    """

    vector_navigation: bool = True
    bvc_within: float = 4.5
    goal_cone: float = math.radians(30)
    switch_on: float = 0.6
    switch_off: float = 0.6
    open_line_upper: bool = False
    retry_margin: float = 0.0
    retry_elsewhere: bool = False
    retry_clear: float | None = None
    open_line_memory: bool = False
    retry_radius: float = 3.0
    vector_lookahead: float = 1e9
    rpe_signal: float = 0.5
    rpe_efficiency: float = 0.5
    rpe_threshold: float = 2.0
    blocked_cone: float = 0.0
    boundary_radius: float = 0.0
    route_slack: float | None = None
    vector_rpe: bool = True
    leg_step_factor: float = 1e9
    leg_step_slack: int = 10
    subgoal_radius: float = 0.75
    dwell_radius: float | None = None
    dwell_steps: int = 6
    max_detour: float | None = None
    route_aim: bool = True
    bridge: bool = True
    revaluation: bool = True
    revalue_margin: float = 0.5
    openings: bool = True
    opening_gain: float = 1.0
    opening_sight: float | None = None
    opening_probe: float | None = 2.0
    door_subgoal: bool = True
    stretch: float | None = 1.5


    # --- the paper's planner and the named extensions ----------------------------------------
    @classmethod
    def paper(cls) -> PlannerConfig:
        """Section 3.5 as written: vector navigation while the BVCs see no boundary towards
        the goal (one threshold, ``switch_on``), topological navigation through the subgoal
        graph otherwise, RPE on a leg (sent via the BVCs: ``rpe_signal``), removal of that one
        edge past ``rpe_threshold``, replan from where the agent stands, the ARR-sum fallback.
        Every :data:`EXTENSIONS` entry is off."""
        return cls().without(*EXTENSIONS)

    def with_extensions(self, *names: str) -> PlannerConfig:
        """This configuration with the named extensions (:data:`EXTENSIONS`) switched on at
        the values they had before the dev ablation (:attr:`Extension.on`)."""
        return self._switched(names, "on")

    def without(self, *names: str) -> PlannerConfig:
        """This configuration with the named extensions (:data:`EXTENSIONS`) switched off."""
        return self._switched(names, "off")

    def _switched(self, names: tuple[str, ...], state: str) -> PlannerConfig:
        from dataclasses import replace

        over: dict = {}
        for n in names:
            if n not in EXTENSIONS:
                raise ValueError(f"unknown planner extension {n!r}; known: {sorted(EXTENSIONS)}")
            over.update(getattr(EXTENSIONS[n], state))
        return replace(self, **over)

    def extensions_on(self) -> tuple[str, ...]:
        """Names of the :data:`EXTENSIONS` this configuration has on (any setting differs
        from the extension's off value)."""
        return tuple(n for n, e in EXTENSIONS.items()
                     if any(getattr(self, k) != v for k, v in e.off.items()))


@dataclass(frozen=True)
class Extension:
    """A named addition to the paper's planner (3.5): its settings' off values and why it is
    there. Kept only where the ablation on the dev suite shows it is needed
    (``snap-behav evaluate --ablation``; the test-suite table is in docs/architecture.md).

    Attributes
    ----------
    name
        The extension's name.
    off
        :class:`PlannerConfig` field values that switch it off (the paper's behaviour).
    rationale
        One paragraph: what failure it addresses.
    on
        The values that switch it on (those it had when it was ablated).
    """

    name: str
    off: dict
    rationale: str
    on: dict


#: The planner's additions beyond section 3.5, by name (all of them, kept or not).
EXTENSIONS: dict[str, Extension] = {e.name: e for e in (
    Extension("hysteresis", {"switch_off": 0.6},
              "Two thresholds for the BVC boundary signal (back to vector navigation only below "
              "switch_off): with one, an agent beside a door frame flips mode every step.",
              on={"switch_off": 0.45}),
    Extension("vector_lookahead", {"vector_lookahead": 1e9},
              "In vector navigation the controller is conditioned on a point at most 4 m along "
              "the straight line to the goal: the controller was trained on targets within tau "
              "and the grid-cell read-out aliases beyond its range (40 m).",
              on={"vector_lookahead": 4.0}),
    Extension("retry_margin", {"retry_margin": 0.0},
              "After a vector attempt met a boundary r m from the goal, vector navigation is "
              "retried only closer than r - 1 m: without it the agent oscillates between the "
              "wall and the graph.",
              on={"retry_margin": 1.0}),
    Extension("retry_elsewhere", {"retry_elsewhere": False},
              "Vector navigation is retried from farther than where it failed when no failed "
              "attempt's end lies near the new straight line to the goal: without it an agent "
              "that came out of a side passage into a corridor leading straight to the goal, "
              "a little farther from it than its last failure, kept to the graph's long way "
              "round (dev gen:corridors:2000 C1, session 12).",
              on={"retry_elsewhere": True}),
    Extension("open_line", {"retry_clear": None, "open_line_upper": False},
              "Vector navigation is retried whenever the BVC ray in the goal heading sees no "
              "boundary up to the goal or its range, past earlier failures: a newly opened door "
              "on the straight line to the goal is taken (the paper's shortcut mechanism, "
              "3.5's 'in the absence of any obstacles ... move directly towards it').",
              on={"retry_clear": 9.0, "open_line_upper": True}),
    Extension("blocked_cone", {"blocked_cone": 0.0},
              "After an edge removal, hops from the agent's position within 35 degrees of the "
              "blocked heading are not planned: the BVCs sensed the boundary there.",
              on={"blocked_cone": math.radians(35)}),
    Extension("route_memory", {"boundary_radius": 0.0, "route_slack": None},
              "On a removal, the boundary the BVC ray met is remembered; every edge whose "
              "straight leg or training route runs through it is removed too (a blocked door "
              "cuts every route through it, not just the one edge of 3.5).",
              on={"boundary_radius": 1.0, "route_slack": 1.5}),
    Extension("vector_rpe", {"vector_rpe": False},
              "The RPE of 3.5 also in vector navigation: no progress towards the goal (predicted "
              "minus actual straight-line progress over 2 m) ends the attempt like a boundary: "
              "agents pressed into a corner, the BVC signal under its threshold, pushed at the "
              "wall until time-out.",
              on={"vector_rpe": True}),
    Extension("leg_budget", {"leg_step_factor": 1e9},
              "A leg taking more than 3x its predicted steps (+10) has its edge removed: a "
              "stuck controller is an RPE too, even with no boundary signal.",
              on={"leg_step_factor": 3.0}),
    Extension("dwell", {"dwell_radius": None},
              "A subgoal in view also counts as reached after 6 steps within 2.5 m: the "
              "controller circled subgoals next to wall ends.",
              on={"dwell_radius": 2.5}),
    Extension("max_detour", {"max_detour": None},
              "Edges whose ARR distance exceeds 1.5x their straight distance are dropped: a leg "
              "may bend round a corner but not go round a wall (3.5: 'otherwise there is a "
              "risk that an obstacle exists between subgoals').",
              on={"max_detour": 1.5}),
    Extension("bridge", {"bridge": False},
              "The graph's components are joined by their shortest ARR links, and a start or "
              "goal that no subgoal reaches under the edge rule by its nearest subgoal: the tau "
              "rule leaves mazes, street grids and long corridors in pieces, and an agent "
              "whose start and goal lie in different pieces can only wander (3.3 fallback). "
              "Done again when removals leave no path (never through what was removed).",
              on={"bridge": True}),
    Extension("goal_cone", {"goal_cone": 0.0},
              "A boundary lies towards the goal only when every heading within 30 degrees of "
              "the goal's is blocked: an agent standing in a newly opened doorway whose straight "
              "line to the goal clips the door jamb read 'boundary' and turned back to the "
              "training route (dev2 shortcut tasks with the door beside the start, session 10).",
              on={"goal_cone": math.radians(30)}),
    Extension("revaluation", {"revaluation": False},
              "A boundary the BVC rays sense where the training layout had none (a closed door "
              "seen from down the corridor) blocks the training state behind it in the agent's "
              "ARR: its plans, its edges from where it stands and the route it aims along go "
              "round it. Without it a closed door is learnt only by walking into it, and a start "
              "room whose training exit is closed has no edge out (every route from it ran "
              "through the door): the agent wandered in the ARR-sum fallback.",
              on={"revaluation": True}),
    Extension("openings", {"openings": False},
              "A boundary of the training layout that the BVC rays now see through (an opened "
              "door seen from the corridor) joins the states either side of it by a new "
              "transition in the agent's ARR: its plans, edges and route aims use the new "
              "link. Without it a door beside the training route, outside the goal cone of "
              "vector navigation, was walked past: the training graph has no edge through it "
              "(dev gen:corridors:2000 C1, session 11).",
              on={"openings": True}),
    Extension("opening_sight", {"opening_sight": None},
              "With openings: an opened ray that reaches the BVCs' 9 m range is followed on "
              "through the test-time layout (up to 100 m) to the boundary it meets, and the "
              "new transition joins the states at both ends of what the agent sees: a passage "
              "opened through a street block is longer than the BVCs' range, no training state "
              "lay within it, and the agent took the known streets round the block (dev "
              "gen:streets:4005:random C1, session 13).",
              on={"opening_sight": 100.0}),
    Extension("opening_probe", {"opening_probe": None},
              "With openings: in topological navigation, an opened ray ending in space that "
              "was wall in the training map, at a point 2 m nearer the goal with a straight way "
              "through it 2 m shorter than the known one, is walked to, and the agent looks "
              "again from there: a new passage beside the start whose axis the agent never "
              "stood on showed no training state along any ray, and the agent took the known "
              "way round (dev gen:corridors:5004 C1, session 13).",
              on={"opening_probe": 2.0}),
    Extension("door_subgoal", {"door_subgoal": False},
              "With openings: the tau rule applies on each side of an opened door, as if it "
              "were a subgoal, so subgoals (and the agent, and the goal) within tau of its two "
              "sides are joined through it: with tau on the whole way a door whose nearest "
              "subgoals lay 8-10 m either side joined nothing, and the plan went the long way "
              "round (dev gen:hall:2002:random C1, session 12).",
              on={"door_subgoal": True}),
    Extension("spanner", {"stretch": None},
              "Edges are added to the subgoal graph until no two subgoals are more than 1.5x "
              "farther apart through it than by the ARR (a greedy spanner, after bridge): "
              "where street blocks and maze corridors are longer than tau, the graph is "
              "connected only the long way round, and agents whose way ahead was closed "
              "planned round the wrong block and timed out (dev gen:streets:4001 D1).",
              on={"stretch": 1.5}),
    Extension("route_aim", {"route_aim": False},
              "In topological navigation the controller aims at the farthest point of the "
              "remembered route to the subgoal in sight (training map) instead of the subgoal "
              "round a corner.",
              on={"route_aim": True}),
)}

#: The extensions on by default: those whose removal cost the full agent at least one point of
#: the ablation score on the dev suite (``snap-behav evaluate --suite dev --ablation``,
#: 2026-12-17, 15 plans, 89 tasks, 5 agents each; :func:`snap_behav.study.evaluate.ablation_table`):
#: route_memory +21.1 points (95 % CI 14.0-28.0), route_aim +5.5 (-0.6-12.0), bridge +4.0
#: (-0.2-9.5). Dropped: retry_margin +0.7, hysteresis +0.5, vector_lookahead +0.4, dwell 0.0,
#: leg_budget 0.0, blocked_cone -0.6, max_detour -1.2; open_line (+6.0 then) was dropped on
#: 2026-12-17 after the controller's frame and the 0.25 m BVC rays: removing it then gained
#: +2.03 points on dev (-1.46-5.86; long corridors pointing at a far goal made agents alternate
#: between a vector attempt and the graph until time-out; docs/architecture.md, session 9).
#: goal_cone and vector_rpe joined on 2026-12-18 (session 10; dev + dev2, 45 plans, 260 tasks,
#: 5 agents each, against the previous default): both +5.60 points (+2.35 to +9.01); without
#: goal_cone 0.00 (vector_rpe alone changes almost nothing), without vector_rpe +2.79 (-1.08 to
#: +6.56): each costs at least a point when removed (goal_cone 5.60, vector_rpe 2.81).
#: revaluation joined in session 11 (dev + dev2, 45 plans, 260 tasks, 5 agents each): +5.06
#: points against the session-10 default (+2.95 to +7.27; detours 86.4 -> 98.0 %, shortcuts
#: 77.6 -> 77.3 %). retry_margin (+1.32 on top of the session-10 default, -0.58 to +3.27) was
#: on for one commit; with revaluation on, removing it gained +2.05 (+0.63 to +3.69), so off.
#: openings joined in session 12 (dev + dev2, 260 tasks, 5 agents each): +4.78 points against
#: the session-11 default (+2.62 to +7.27; dev +5.99, dev2 +4.19; shortcuts 77.3 -> 90.8 %).
#: retry_elsewhere, tried on top of it, lost 15.26 points (224 tasks, -19.96 to -10.89), so off.
#: door_subgoal joined on top of openings: +1.01 points (260 tasks, +0.10 to +2.43). spanner
#: (stretch 1.5) joined last, with the revaluation fix of its merge: +1.31 (-0.16 to +2.96).
#: opening_probe joined in session 13 (dev + dev2 + dev3, 75 plans, judged on the 104 shortcut
#: tasks, the only ones where a door opens and so the only ones it can change): +1.83 points
#: (+0.77 to +3.08; shortcuts 91.9 -> 95.6 %, no task worse), +0.44 over all 437 tasks (+0.18
#: to +0.73): under the one-point line over all tasks, which no mechanism acting on a quarter
#: of the tasks at 92 % can reach, and kept for its interval and its 11-to-0 tasks.
#: opening_sight, tried with it, added nothing (the same 104 task scores), so off.
#: route_memory left in session 13: with revaluation, spanner and openings on it changed no task
#: score on dev + dev2 + dev3 (437 tasks, 0.00; 5 of 2,185 trials changed length) nor on test
#: (0.00; 3 of 1,020 trials).
KEPT: tuple[str, ...] = ("route_aim", "bridge", "goal_cone", "vector_rpe", "revaluation",
                         "openings", "door_subgoal", "spanner", "opening_probe")


def _straight_enough(a_xy, b_xy, d: float, max_detour: float | None) -> bool:
    if max_detour is None:
        return True
    return d <= max_detour * float(np.hypot(*(np.asarray(b_xy) - np.asarray(a_xy)))) + 1e-9


#: Disk-cache kind of the edges :func:`copy_graph` adds (bridge, spanner) on large plans.
LINKS_KIND = "graph-links"
#: Training states from which :func:`copy_graph` keeps its added edges in the disk cache (the
#: large-plan rule's size: bridging a 160,000-cell map's pieces costs ~6 CPU-s per map).
LINKS_CACHE_STATES = 6000


def copy_graph(graph: TopologicalGraph, max_detour: float | None = None,
               bridge: bool = False, stretch: float | None = None,
               cache: bool = True) -> TopologicalGraph:
    """A copy whose edges can be removed without touching ``graph`` (shares grid and ARR).

    With ``max_detour``, edges longer than ``max_detour`` x their straight distance are left out;
    with ``bridge``, the components left are then joined by their shortest ARR links
    (:func:`~snap_behav.cognition.topograph.bridge_components`); with ``stretch``, edges are
    then added until no pair is more than ``stretch`` times farther apart through the graph
    than by the ARR (:func:`~snap_behav.cognition.topograph.spanner_edges`).

    On plans of at least :data:`LINKS_CACHE_STATES` states with the optimal ARR, the edges
    bridge and spanner add are kept in the disk cache (:mod:`snap_behav.cache`, ``cache``),
    keyed by the pruned graph, its ARR and the code, and replayed in the order they were added:
    the same graph, without the distance fields (issue 18: a second run builds nothing).
    """
    g = graph.copy()
    for i, j, w in graph.edges:
        if not _straight_enough(graph.xy[i], graph.xy[j], w, max_detour):
            g.remove_edge(i, j)
    if not bridge and stretch is None:
        return g
    from snap_behav import cache as disk

    key = _links_key(g, bridge, stretch) if cache else None
    if key is not None:
        hit = disk.load(LINKS_KIND, key)
        if hit is not None:
            a, _ = hit
            try:
                links = list(zip(a["i"].tolist(), a["j"].tolist(), a["w"].tolist(),
                                 strict=True))
            except (KeyError, ValueError) as exc:
                log.warning("cache: graph-links entry %s unusable (%s); rebuilding", key[:12],
                            exc)
            else:
                for i, j, w in links:
                    g.add_edge(i, j, w)
                return g
    added = []
    if bridge:
        added += bridge_components(g)
    if stretch is not None:
        added += spanner_edges(g, stretch)
    if key is not None:
        disk.save(LINKS_KIND, key, {"i": np.array([e[0] for e in added], dtype=np.int64),
                                    "j": np.array([e[1] for e in added], dtype=np.int64),
                                    "w": np.array([e[2] for e in added], dtype=float)},
                  {"k": g.k, "n_states": g.grid.n_free, "added": len(added)})
    return g


def _links_key(g: TopologicalGraph, bridge: bool, stretch: float | None) -> str | None:
    """Disk-cache key of the edges :func:`copy_graph` adds to the pruned graph ``g``, or None
    where they are not kept (a small plan, a learnt ARR, the cache off)."""
    from snap_behav import cache as disk
    from snap_behav.cognition.arr import OptimalARR
    from snap_behav.cognition.cogmap import grid_fingerprint

    if (g.grid.n_free < LINKS_CACHE_STATES or type(g.arr) is not OptimalARR
            or disk.cache_dir() is None):
        return None
    adj = g.arr.adjacency
    edges = sorted(g.edges)
    return disk.content_key(
        LINKS_KIND, grid_fingerprint(g.grid), np.asarray(g.states, dtype=np.int64),
        np.array([(i, j) for i, j, _ in edges], dtype=np.int64).reshape(-1, 2),
        np.array([w for _, _, w in edges], dtype=float), str(g.tau), float(g.arr.lam),
        adj.data, adj.indices, adj.indptr, bool(bridge),
        None if stretch is None else float(stretch),
        disk.source_key("cognition/topograph.py", "cognition/arr.py", "agent/planner.py"))


#: per map graph, its pruned copy per ``max_detour`` (every agent of a map starts from it)
_PRUNED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _pruned_copy(graph: TopologicalGraph, max_detour: float | None,
                 bridge: bool, stretch: float | None = None) -> TopologicalGraph:
    """:func:`copy_graph` of ``graph``, pruned once per graph and copied for each planner (a map's
    graph is never changed in place: planners remove edges from their own copies)."""
    per = _PRUNED.setdefault(graph, {})
    key = (max_detour, bridge) if stretch is None else (max_detour, bridge, stretch)
    if key not in per:
        per[key] = copy_graph(graph, max_detour, bridge, stretch)
    return per[key].copy()


#: per grid, its states' cell centres (the openings' sampling reads them)
_CENTRES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _centres(grid) -> np.ndarray:
    """``(n_free, 2)`` cell centres of ``grid``'s states, computed once per grid."""
    c = _CENTRES.get(grid)
    if c is None:
        c = _CENTRES[grid] = grid.xy_of_state(np.arange(grid.n_free))
    return c


#: Off-map points x training states up to which :meth:`AdaptivePlanner._states` searches the
#: whole plan for all points at once (beyond: square windows per point, :func:`_nearest_state`).
_NEAREST_TOGETHER = 1 << 16


def _nearest_state(grid, index: np.ndarray, xy: np.ndarray, r: int, c: int) -> int:
    """The state whose centre is nearest ``xy`` (in cell ``(r, c)``, maybe off the grid):
    ``argmin(hypot(centres - xy))`` over all states, the lowest state on a tie.

    Searched in square windows of the grid around the cell, widened until the nearest centre
    in the window is nearer than any centre outside it can be (those lie at least the
    window's half-width in cells away): the same hypot values of the same states, so the
    same argmin as over the whole plan, at a window's cost (issue 18)."""
    rows, cols = index.shape
    cell = float(grid.cell_size)
    centres = _centres(grid)
    half = 2
    while True:
        r0, r1 = max(r - half, 0), min(r + half + 1, rows)
        c0, c1 = max(c - half, 0), min(c + half + 1, cols)
        whole = r0 == 0 and c0 == 0 and r1 == rows and c1 == cols
        if r0 < r1 and c0 < c1:
            w = index[r0:r1, c0:c1].ravel()
            w = np.sort(w[w >= 0])
            if len(w):
                d = np.hypot(*(centres[w] - xy).T)
                k = int(np.argmin(d))
                if whole or d[k] < half * cell * (1.0 - 1e-9):
                    return int(w[k])
        if whole:
            return int(np.argmin(np.hypot(*(centres - xy).T)))
        half *= 2


def _sample_counts(seg: np.ndarray) -> np.ndarray:
    """``max(ceil(|q1 - q0| / 0.25), 1)`` per segment ``(m, 2, 2)``, the lengths as
    ``math.hypot`` gives them: numpy's hypot for all, ``math.hypot`` again where the quotient
    lies within 1e-6 of a whole number (where the two could round to different counts)."""
    d = seg[:, 1] - seg[:, 0]
    q = np.hypot(d[:, 0], d[:, 1]) / 0.25
    ns = np.ceil(q)
    for m in np.flatnonzero(np.abs(q - np.rint(q)) < 1e-6).tolist():
        ns[m] = math.ceil(math.hypot(*d[m]) / 0.25)
    return np.maximum(ns, 1).astype(np.int64)


def _seg_dists(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from point(s) ``p`` to segment(s) ``a``-``b`` (``(2,)`` or ``(m, 2)`` arrays,
    broadcast against each other)."""
    p, a, b = (np.asarray(v, float) for v in (p, a, b))
    ab = b - a
    den = (ab * ab).sum(axis=-1)
    t = np.clip(((p - a) * ab).sum(axis=-1) / np.where(den == 0, 1.0, den), 0.0, 1.0)
    t = np.where(den == 0, 0.0, t)
    q = p - a - t[..., None] * ab
    return np.hypot(q[..., 0], q[..., 1])


class AdaptivePlanner:
    """The high-level planner of one agent in one trial.

    Parameters
    ----------
    cmap
        The agent's cognitive map, built from the TRAINING layout.
    goal_xy
        The task's goal.
    config
        :class:`PlannerConfig`.
    step_length
        Metres per step (the ARR's predicted progress per step).
    """

    #: Routes shared by planners of one map, goal and configuration whose graphs are untouched
    #: (:meth:`_shared_key`; set by the batched rollouts, :class:`~snap_behav.agent.batch.
    #: BatchPlanner`, issue 18); None: every plan searched.
    shared_plans: dict | None = None

    def __init__(self, cmap: CognitiveMap, goal_xy, config: PlannerConfig | None = None,
                 step_length: float = 0.5) -> None:
        self.cmap = cmap
        self.config = config or PlannerConfig()
        self.graph = _pruned_copy(cmap.graph, self.config.max_detour, self.config.bridge,
                                  self.config.stretch)
        self.arr = cmap.arr  # the agent's ARR: the training one, revalued (``revaluation``)
        self._train_arr = cmap.arr
        self.blocked: set[int] = set()  # training states the agent sensed as blocked
        self.opened: set[tuple[int, int, float]] = set()  # transitions it sensed as opened
        self._open_seen: set[tuple[int, int]] = set()  # (a, b) pairs already judged
        self.probe: np.ndarray | None = None  # opening_probe: the point walked to
        self.probed: list[np.ndarray] = []  # points probed (or given up) in this trial
        self._probe_r0 = 0.0
        self._probe_steps = 0
        self.grid = cmap.grid
        self._goal_edges: dict[int, float] | None = None
        self._all = np.arange(self.grid.n_free)
        self._index = self.grid.state_index
        self.L = float(step_length)
        self.goal = np.asarray(goal_xy, dtype=float)
        self.goal_state = int(self.grid.state_of_xy(self.goal[None])[0])
        self.mode: str | None = None
        self.origin = -1  # last subgoal reached on the current route (-1: a free position)
        self.leg_bans: set[int] = set()  # next hops banned from the current free position
        self.goal_bans: set[int] = set()  # subgoals whose edge to the goal was removed
        self.route: list[int] = []  # remaining nodes (subgoal ids, _GOAL last)
        self.fallback = False
        self.visited: set[int] = set()
        self.target_node = _GOAL
        self.target = self.goal.copy()
        self.aim = self.goal.copy()  # the point last returned to the controller
        self._route = route_aim_for(cmap) if self.config.route_aim else None
        self._target_row: np.ndarray | None = None
        self._prev_d = math.inf
        self.rpe = 0.0
        self.leg_steps = 0
        self.leg_budget = math.inf
        self._rebridged_for: tuple[int, int, int] | None = None  # (removals, boundaries,
        # blocked states) at the last try
        self.vector_fail_distance = math.inf
        self.vector_fail_points: list[np.ndarray] = []
        self.open_fail_distance = math.inf  # open_line_memory: where an open-line attempt failed
        self._via_open_line = False  # the current vector attempt began through an open line
        self._vector_r0 = math.inf  # distance to the goal when vector navigation began
        self._vector_since = 0  # vector_steps before that
        self.blocked_headings: list[float] = []
        self._heading_to_target = 0.0
        self._boundary_xy: np.ndarray | None = None
        self.boundaries: list[np.ndarray] = []
        self._boundary_rows: list[np.ndarray] = []  # training-ARR distances from boundaries
        # trial statistics
        self.mode_switches = 0
        self.replans = 0
        self.plans = 0
        self.edges_removed = 0
        self.first_replan_step: int | None = None
        self.first_removal_step: int | None = None
        self.vector_steps = 0
        self.topological_steps = 0
        self.revaluations = 0
        self.probes = 0

    # --- knowledge lookups (training ARR) ----------------------------------------------------
    def _state(self, xy: np.ndarray) -> int:
        g = self.grid
        r = int(math.floor((xy[1] - g.origin[1]) / g.cell_size))
        c = int(math.floor((xy[0] - g.origin[0]) / g.cell_size))
        rows, cols = g.shape
        s = int(self._index[r, c]) if 0 <= r < rows and 0 <= c < cols else -1
        if s < 0:  # a test-time door cell unknown to the training map: nearest known state
            s = _nearest_state(g, self._index, xy, r, c)
        return s

    def _states(self, xy: np.ndarray) -> np.ndarray:
        """:meth:`_state` of each point ``(m, 2)``: the same states (the nearest known one
        off the training map), the off-map ones searched together on small plans."""
        g = self.grid
        s = g.state_of_xy(xy)
        off = np.flatnonzero(s < 0)
        if len(off) > 1 and g.n_free * len(off) <= _NEAREST_TOGETHER:
            centres = _centres(g)  # as _nearest_state's whole-plan search, all rows at once
            q = xy[off]
            d = np.hypot(centres[None, :, 0] - q[:, None, 0], centres[None, :, 1] - q[:, None, 1])
            s[off] = np.argmin(d, axis=1)
        else:
            for k, (r, c) in zip(off.tolist(), g.world_to_cell(xy[off]).tolist(), strict=True):
                s[k] = _nearest_state(g, self._index, xy[k], r, c)
        return s

    def _arr_row(self, state: int, training: bool = False) -> np.ndarray:
        arr = self._train_arr if training else self.arr
        return np.asarray(arr.distance([state], self._all)).ravel()

    # --- planning ----------------------------------------------------------------------------
    def _plan(self, xy: np.ndarray, step: int, replan: bool) -> None:
        if self._goal_edges is None:
            self._goal_edges = self._initial_goal_edges()
        key = self._shared_key(xy)
        path = None if key is None else self.shared_plans.get(key)
        if path is None:
            path = self._search(xy)
            if key is not None and path is not None:
                self.shared_plans[key] = path
        self.plans += 1
        if replan or self.plans > 1:
            self.replans += 1
            if self.first_replan_step is None:
                self.first_replan_step = step
        if path is not None:
            self.route = path[1:]
            self.fallback = False
        else:  # 3.3: subgoals in descending ARR sum, then the goal
            g = self.graph
            sums = np.asarray(self.arr.sums(g.states), dtype=float) if g.k else np.zeros(0)
            order = [int(i) for i in np.argsort(-sums, kind="stable")
                     if int(i) not in self.visited and int(i) != self.origin]
            self.route = order + [_GOAL]
            self.fallback = True
        self._set_target(self.route[0], xy)

    def _initial_goal_edges(self) -> dict[int, float]:
        """The goal's edges to the subgoals under the edge rule (before any removal)."""
        g = self.graph
        k = g.k
        dgoal = np.asarray(self.arr.distance([self.goal_state], g.states)).ravel()
        out = {i: float(dgoal[i]) for i in range(k)
               if g.edge_rule(self.goal, g.xy[i], dgoal[i])
               and _straight_enough(self.goal, g.xy[i], dgoal[i], self.config.max_detour)}
        if self.config.bridge and k and not out and np.isfinite(dgoal).any():
            i = int(np.argmin(dgoal))  # no subgoal within the rule: the nearest
            out = {i: float(dgoal[i])}
        return out

    def _shared_key(self, xy: np.ndarray) -> tuple | None:
        """Key of this plan in :attr:`shared_plans`, or None where the route may depend on
        more than it: a planner that removed and blocked nothing (its graph, goal edges, bans
        and ARR as its map's) plans from a subgoal by that subgoal alone, and from a free
        position, with no leg bans and an edge rule of ARR distances only (numeric or "auto"
        tau, no ``max_detour``), by its training state alone."""
        if (self.shared_plans is None or self.edges_removed or self.goal_bans or self.blocked
                or self.opened):
            return None
        if self.origin >= 0:
            return ("subgoal", self.origin)
        if self.leg_bans or self.config.max_detour is not None or self.graph.tau == "los":
            return None
        return ("state", self._state(xy))

    def _search(self, xy: np.ndarray) -> list[int] | None:
        """Dijkstra's route (nodes from the start, ``_GOAL`` last) or None (section 3.5)."""
        g = self.graph
        k = g.k
        adj: dict[int, dict[int, float]] = {}
        S = -1
        if self.origin >= 0:
            src = self.origin
        else:
            src = S
            s = self._state(xy)
            md = self.config.max_detour
            # a numeric tau: only distances up to tau can make an edge, so the search from here
            # stops at tau (the same values below it; issue 18); the whole field only where
            # the bridge needs the nearest subgoal beyond tau
            within = getattr(self.arr, "distance_within", None)
            bounded = within is not None and k > 0 and g.tau not in ("auto", "los")
            if bounded:
                tau = float(g.tau)
                d = np.asarray(within(s, g.states, tau), dtype=float)
            else:
                d = np.asarray(self.arr.distance([s], g.states)).ravel() if k else np.zeros(0)
            if md is None and g.tau != "los":  # the rule of ARR distances, as an array
                rule = np.isfinite(d) & (True if g.tau == "auto" else d <= float(g.tau))
            else:
                rule = np.array([g.edge_rule(xy, g.xy[i], d[i]) and _straight_enough(
                    xy, g.xy[i], d[i], md) for i in range(k)], dtype=bool)
            if bounded and self.config.bridge and not rule.any():
                bounded = False  # the nearest subgoal may lie beyond tau: the whole field
                d = np.asarray(self.arr.distance([s], g.states)).ravel()
            blocked = self._towards_blocked_all(xy, g.xy) if k else np.zeros(0, bool)
            via = self._via_boundary(s, g.states, d) if k else np.zeros(0, bool)
            blocked = blocked | via
            if self.config.bridge and k and not rule.any() and np.isfinite(d).any():
                rule[int(np.argmin(d))] = True  # no subgoal within the rule: the nearest
            adj[S] = {i: float(d[i]) for i in range(k)
                      if i not in self.leg_bans and not blocked[i] and rule[i]}
            dg = (float(within(s, [self.goal_state], float(g.tau))[0]) if bounded else
                  float(np.asarray(self.arr.distance([s], [self.goal_state])).ravel()[0]))
            door_goal = math.inf
            if self.opened and self.config.door_subgoal and g.tau not in ("auto", "los"):
                hops, door_goal = self._door_hops(s)
                for i, w in hops.items():
                    if i not in self.leg_bans and not blocked[i] and w < adj[S].get(i, math.inf):
                        adj[S][i] = w
            if (_GOAL not in self.leg_bans and g.edge_rule(xy, self.goal, dg)
                    and _straight_enough(xy, self.goal, dg, md)
                    and not self._towards_blocked(xy, self.goal)
                    and not self._via_boundary(s, [self.goal_state], [dg])[0]):
                adj[S][_GOAL] = dg
            if (math.isfinite(door_goal) and _GOAL not in self.leg_bans
                    and not self._towards_blocked(xy, self.goal)
                    and door_goal < adj[S].get(_GOAL, math.inf)):
                adj[S][_GOAL] = door_goal
        goal_edges = {i: w for i, w in self._goal_edges.items() if i not in self.goal_bans}

        def neighbours(u: int) -> dict[int, float]:
            if u == S:
                return adj[S]
            nbrs = g.neighbours(u)
            return {**nbrs, _GOAL: goal_edges[u]} if u in goal_edges else nbrs

        path, _ = dijkstra_path(neighbours, src, _GOAL)
        if (path is None and self.config.bridge and (self.edges_removed or self.blocked)
                and self._rebridge()):
            path, _ = dijkstra_path(neighbours, src, _GOAL)
        return path

    def _rebridge(self) -> bool:
        """``bridge`` after removals: the pieces the removals left are joined again by their
        shortest ARR links, except links the agent removed and links whose training route runs
        through a boundary it met (route memory). Returns whether an edge was added."""
        g = self.graph
        k = g.k
        state = (len(g.removed), len(self._boundary_rows), len(self.blocked))
        if k < 2 or state == self._rebridged_for:
            return False  # nothing learnt since the last try: it would find the same
        self._rebridged_for = state
        forbid = np.zeros((k, k), dtype=bool)
        for i, j in g.removed:
            forbid[i, j] = forbid[j, i] = True
        slack = self.config.route_slack
        if slack is not None and self._boundary_rows:
            st = g.states
            d = g.distances  # inf where unknown (large plans beyond tau): not forbidden
            known = np.isfinite(d)
            for row in self._boundary_rows:
                rb = row[st]
                forbid |= known & (rb[:, None] + rb[None, :] <= np.where(known, d, 0.0) + slack)
        np.fill_diagonal(forbid, True)
        revalued = None
        if self.blocked or self.opened:  # link by the routes the agent now knows
            revalued = np.asarray(self.arr.pair_distances(g.states, g.states), dtype=float)
            revalued = np.maximum(revalued, revalued.T)  # into a blocked subgoal: no link
        return bool(bridge_components(g, forbid, revalued))

    def _set_target(self, node: int, xy: np.ndarray) -> None:
        self.target_node = node
        self.target = self.goal.copy() if node == _GOAL else self.graph.xy[node].copy()
        ts = self.goal_state if node == _GOAL else int(self.graph.states[node])
        self._target_row = self._arr_row(ts)
        d0 = float(self._target_row[self._state(xy)])
        self._prev_d = d0
        self._leg_d0 = d0 if math.isfinite(d0) else 0.0
        self.rpe = 0.0
        self.leg_steps = 0
        self._dwell = 0
        self.leg_budget = (self.config.leg_step_factor * d0 / self.L
                           + self.config.leg_step_slack) if math.isfinite(d0) else math.inf

    def _via_boundary(self, s: int, to_states, d, near: float = 2.0) -> np.ndarray:
        """Whether the training route from state ``s`` to each of ``to_states`` (ARR distances
        ``d``) runs through a remembered boundary (within ``near`` m of it, with a slack of
        at most 0.5 m)."""
        to_states = np.asarray(to_states, dtype=np.int64)
        out = np.zeros(len(to_states), dtype=bool)
        slack = self.config.route_slack
        if slack is None or self.config.revaluation:  # revalued distances go round them
            return out
        d = np.asarray(d, dtype=float)
        for row in self._boundary_rows:
            # next to the boundary, a cell beside it would look "on the route" to every hop
            # along the wall: there only routes truly through it (beyond it) count
            sl = slack if row[s] > near else min(slack, 0.5)
            out |= row[s] + row[to_states] <= d + sl
        return out

    def _towards_blocked_all(self, xy: np.ndarray, to_xy: np.ndarray) -> np.ndarray:
        """Per target ``(m, 2)``: does the line from ``xy`` pass within ``boundary_radius`` of
        a remembered boundary (one at least ``2 * boundary_radius`` away), or head within
        ``blocked_cone`` of a blocked heading?"""
        out = np.zeros(len(to_xy), dtype=bool)
        d = to_xy - xy
        if self.blocked_headings:
            h = np.arctan2(d[:, 1], d[:, 0])
            diff = (np.asarray(self.blocked_headings)[:, None] - h + math.pi) % (2 * math.pi)
            out |= (np.abs(diff - math.pi) < self.config.blocked_cone).any(axis=0)
        r = self.config.boundary_radius
        for b in self.boundaries:
            if math.hypot(*(b - xy)) < 2 * r:
                continue  # next to it every leg passes it: the heading cone decides
            out |= _seg_dists(b, xy, to_xy) < r
        return out

    def _towards_blocked(self, xy: np.ndarray, to_xy: np.ndarray) -> bool:
        """Does the straight line to ``to_xy`` pass a remembered boundary or head into a
        blocked heading? (:meth:`_towards_blocked_all` for one target.)"""
        return bool(self._towards_blocked_all(xy, np.asarray(to_xy, float)[None])[0])

    def _edge_spared(self, node: int) -> bool:
        """The RPE met a NEW boundary (free in the training map) that the current edge's
        training route does not pass: the controller strayed into it; the edge keeps its value
        (the hop from here is still banned and the routes through the boundary go)."""
        slack = self.config.route_slack
        if slack is None or self._boundary_xy is None or self.origin < 0:
            return False
        h = self._heading_to_target
        inner = self._boundary_xy + 0.25 * np.array([math.cos(h), math.sin(h)])
        bs = int(self.grid.state_of_xy(inner[None])[0])
        if bs < 0:
            return False
        row = self._arr_row(bs, training=True)
        a = int(self.graph.states[self.origin])
        b = self.goal_state if node == _GOAL else int(self.graph.states[node])
        d = float(np.asarray(self._train_arr.distance([a], [b])).ravel()[0])
        return bool(row[a] + row[b] > d + slack)

    def _remove_current_edge(self, step: int) -> None:
        c_rev = self.config.revaluation
        node = self.target_node
        if self.origin >= 0 and not self._edge_spared(node):
            if node >= 0:
                self.graph.remove_edge(self.origin, node)
            elif node == _GOAL:
                self.goal_bans.add(self.origin)
        # the BVCs located the new boundary: every edge whose leg runs through it goes too
        if self._boundary_xy is not None and self.config.boundary_radius > 0:
            b = self._boundary_xy
            self.boundaries.append(b)
            g = self.graph
            edges = g.edges
            if edges:
                ij = np.array([(i, j) for i, j, _ in edges], dtype=np.int64)
                near = _seg_dists(b, g.xy[ij[:, 0]], g.xy[ij[:, 1]]) < self.config.boundary_radius
                for i, j in ij[near]:
                    g.remove_edge(int(i), int(j))
            ge = self._goal_edges or {}
            if ge:
                nodes = np.fromiter(ge, dtype=np.int64, count=len(ge))
                far = _seg_dists(b, np.broadcast_to(self.goal, (len(nodes), 2)), g.xy[nodes])
                ge = {int(i): ge[int(i)] for i in nodes[far >= self.config.boundary_radius]}
            self._goal_edges = ge
            slack = self.config.route_slack
            if slack is not None:
                # the training ARR: every edge whose experienced route ran through the boundary
                # (just behind the wall surface the ray met) loses its value
                inner = b + 0.25 * np.array([math.cos(self._heading_to_target),
                                             math.sin(self._heading_to_target)])
                bs = int(self.grid.state_of_xy(inner[None])[0])
                if bs >= 0:  # free in the training map: a new boundary, not a known wall
                    if c_rev:
                        self._block([bs])
                    row = self._arr_row(bs, training=True)
                    self._boundary_rows.append(row)
                    st = g.states
                    edges = g.edges
                    if edges:
                        e = np.array(edges, dtype=float)
                        i_, j_ = e[:, 0].astype(np.int64), e[:, 1].astype(np.int64)
                        cut = row[st[i_]] + row[st[j_]] <= e[:, 2] + slack
                        for i, j in zip(i_[cut], j_[cut], strict=True):
                            g.remove_edge(int(i), int(j))
                    rg = row[self.goal_state]
                    self._goal_edges = {i: w for i, w in self._goal_edges.items()
                                        if not rg + row[st[i]] <= w + slack}
        # replan from where the agent stands, without the blocked hop; the BVCs located the
        # boundary: hops from here in (about) the same heading are blocked too
        self.leg_bans = ({node} | self.leg_bans) if self.origin < 0 else {node}
        if self.origin >= 0:
            self.blocked_headings = []
        self.blocked_headings.append(self._heading_to_target)
        self.origin = -1
        if self.fallback and node >= 0:
            self.visited.add(node)  # give up on this fallback subgoal
        self.edges_removed += 1
        if self.first_removal_step is None:
            self.first_removal_step = step

    # --- transition revaluation (the ``revaluation`` extension) -------------------------------
    def sense(self, xy: np.ndarray, points: np.ndarray, step: int,
              openings: np.ndarray | None = None) -> None:
        """What the BVCs sensed changed since training, at ``xy``.

        ``points``: where the rays met a boundary the training layout did not have
        (:func:`~snap_behav.agent.navigator.changed_boundaries`, ``(m, 2)``, just behind each
        boundary): their training states are blocked in the agent's ARR (:meth:`_block`) and
        a topological plan whose leg got longer is made again from ``xy`` (``revaluation``).
        ``openings``: ray segments past a boundary the training layout had
        (:func:`~snap_behav.agent.navigator.opened_boundaries`, ``(h, 2, 2)``): new
        transitions (:meth:`_open`; ``openings``). A no-op for what the configuration does
        not sense, and for what the agent already knows.
        """
        if self.config.revaluation and len(points):
            self._sense_closer(np.asarray(xy, dtype=float), points, step)
        if self.config.openings and openings is not None and len(openings):
            self._sense_opened(np.asarray(xy, dtype=float), openings, step)

    def _sense_closer(self, xy: np.ndarray, points: np.ndarray, step: int) -> None:
        st = np.unique(np.asarray(self.grid.state_of_xy(np.asarray(points, float)), np.int64))
        new = [int(s) for s in st if s >= 0 and int(s) not in self.blocked]
        if not new:
            return
        before = (float(self._target_row[self._state(xy)])
                  if self.mode == TOPOLOGICAL and self._target_row is not None else None)
        route_changed = self._block(new)
        if self.mode != TOPOLOGICAL:
            return
        ts = self.goal_state if self.target_node == _GOAL else int(
            self.graph.states[self.target_node])
        after = float(self._arr_row(ts)[self._state(xy)])
        if route_changed or before is None or not after <= before + 1e-6:
            self._plan(xy, step, replan=True)

    def _revalue(self) -> None:
        """The agent's ARR from the training one, its blocked states and opened transitions
        (and the route aims that descend it)."""
        self.arr = self._train_arr.revalued(np.fromiter(sorted(self.blocked), np.int64),
                                            sorted(self.opened))
        if self.config.route_aim:  # one RouteAim per revalued ARR, shared like the ARR
            self._route = revalued_route_aim(self.grid, self.arr)

    # --- new openings (the ``openings`` extension) --------------------------------------------
    def _sense_opened(self, xy: np.ndarray, segments: np.ndarray, step: int) -> None:
        seg = np.asarray(segments, dtype=float)
        samples = self._ray_samples(seg)
        links = self._links_along(seg, samples)
        if links:
            s = self._state(xy)
            before = float(self.arr.distance([s], [self.goal_state])[0, 0])
            self._open(links)
            after = float(self.arr.distance([s], [self.goal_state])[0, 0])
            if after < before - 1e-6:
                if self.mode == PROBE:  # what the probe looked for: plan at the next step
                    self._end_probe()
                elif self.mode == TOPOLOGICAL:
                    # a shorter way from here: plan from where the agent stands
                    self.origin = -1
                    self.leg_bans = set()
                    self._plan(xy, step, replan=True)
                return
        if self.config.opening_probe is not None and self.mode == TOPOLOGICAL:
            self._start_probe(xy, seg, samples)

    def _ray_samples(self, seg: np.ndarray):
        """Every ray segment sampled every 0.25 m (at least its two ends), in one state
        look-up: ``(ns, first, pts, states)``, segment ``m``'s samples being
        ``pts[first[m]:first[m] + ns[m] + 1]`` (``ns[m]`` steps) and their training states."""
        ns = _sample_counts(seg)
        which = np.repeat(np.arange(len(seg)), ns + 1)
        first = np.concatenate([[0], np.cumsum(ns + 1)[:-1]]).astype(np.int64)
        k = np.arange(len(which)) - first[which]
        d = seg[:, 1] - seg[:, 0]
        pts = seg[which, 0] + d[which] * (k / ns[which])[:, None]
        return ns, first, pts, np.asarray(self.grid.state_of_xy(pts), dtype=np.int64)

    # --- walking to new space (the ``opening_probe`` extension) --------------------------------
    def _start_probe(self, xy: np.ndarray, seg: np.ndarray, samples) -> None:
        """Walk to the end of an opened ray in space the training map had as wall, where the
        straight way through it beats the known one (``opening_probe``); ``samples``: the
        segments' :meth:`_ray_samples`."""
        gain = float(self.config.opening_probe)
        q = self._new_space_ends(seg, samples)
        if not len(q):
            return
        dg = np.hypot(*(q - self.goal).T)
        da = np.hypot(*(q - xy).T)
        r_goal = math.hypot(*(self.goal - xy))
        known = float(self.arr.distance([self._state(xy)], [self.goal_state])[0, 0])
        ok = (dg <= r_goal - gain) & (da + dg <= known - gain)
        for p in self.probed:
            ok &= np.hypot(*(q - p).T) > 2.0
        if not ok.any():
            return
        k = int(np.flatnonzero(ok)[np.argmin((da + dg)[ok])])
        self.probe = q[k].copy()
        self._probe_r0 = float(da[k])
        self._probe_steps = 0
        self.probes += 1
        self.mode_switches += 1
        self.mode = PROBE

    def _new_space_ends(self, seg: np.ndarray, samples) -> np.ndarray:
        """Per opened ray segment that runs, past the old boundary, through space the
        training map had as wall only (its :meth:`_ray_samples`: no training state after the
        first that is none): its last sample at least 0.5 m short of where it stops,
        ``(h, 2)``. A ray that passes an opened door into a known room is not new space."""
        ns, first, pts, states = samples
        out = []
        for m, (q0, q1) in enumerate(seg):
            st = states[first[m]:first[m] + ns[m] + 1]
            off = np.flatnonzero(st < 0)
            if not len(off) or (st[off[0]:] >= 0).any():
                continue
            length = math.hypot(*(q1 - q0))
            far = np.flatnonzero(np.arange(ns[m] + 1) / ns[m] * length <= length - 0.5)
            if len(far) and far[-1] >= off[0]:
                out.append(pts[first[m] + far[-1]])
        return np.asarray(out, dtype=float).reshape(-1, 2)

    def _end_probe(self) -> None:
        self.probed.append(self.probe)
        self.probe = None

    def _probe_step(self, xy: np.ndarray) -> np.ndarray | None:
        """This step's target while probing, or None where the probe ends (the step then
        decides afresh, as after any mode)."""
        c = self.config
        r = math.hypot(*(self.probe - xy))
        self._probe_steps += 1
        rpe = c.rpe_efficiency * self.L * self._probe_steps - (self._probe_r0 - r)
        if r <= c.subgoal_radius or rpe > c.rpe_threshold:
            self._end_probe()
            return None
        self.topological_steps += 1
        self.target = self.probe.copy()
        self.aim = self.target
        return self.target

    def _links_along(self, segments: np.ndarray, samples=None) -> list[tuple[int, int, float]]:
        """The new transitions along ray segments past old boundaries: per segment, from the
        training state at its start (the nearest one where the start is no training state,
        e.g. in an opened doorway) to the first state along it (0.25 m samples,
        :meth:`_ray_samples`, given or computed) whose training route from there exceeds the
        straight way by more than ``opening_gain``."""
        g = self.grid
        out: list[tuple[int, int, float]] = []
        known = {(a, b) for a, b, _ in self.opened}
        seg = np.asarray(segments, dtype=float)
        if len(seg) == 0:
            return out
        ns, first, _, states = samples if samples is not None else self._ray_samples(seg)
        centres = _centres(g)
        # each segment's start state (the nearest one in a doorway), then the states along
        # every segment after its start, each once per segment in ray order (one unique over
        # all segments: segment x state keys, first occurrences in sample order)
        starts = states[first].copy()
        off = np.flatnonzero(starts < 0)
        if len(off):
            starts[off] = self._states(seg[off, 0])
        which = np.repeat(np.arange(len(seg)), ns + 1)
        keep = states >= 0
        keep[first] = False
        keep &= states != starts[which]
        mk = which[keep] * np.int64(g.n_free) + states[keep]
        _, once = np.unique(mk, return_index=True)
        once.sort()
        seg_of = which[keep][once]
        bs = states[keep][once]
        ends = starts[seg_of]
        a_of = starts.tolist()
        # each pair as (lower state, higher state), the key of the known and seen openings
        ordered = list(zip(bs.tolist(), np.minimum(ends, bs).tolist(),
                           np.maximum(ends, bs).tolist(), strict=True))
        bounds = np.searchsorted(seg_of, np.arange(len(seg) + 1)).tolist()
        for m in range(len(seg)):
            a = a_of[m]
            ca = centres[a]
            for b, lo, hi in ordered[bounds[m]:bounds[m + 1]]:
                key = (lo, hi)
                if key in known:
                    break  # this opening is known already
                if key in self._open_seen:
                    continue
                self._open_seen.add(key)
                cb = centres[b]
                w = float(math.hypot(*(cb - ca)))
                dab = float(self._train_arr.distance([a], [b])[0, 0])
                if dab > w + self.config.opening_gain:
                    out.append((key[0], key[1], w))
                    known.add(key)
                    break
        return out

    def _open(self, links: list[tuple[int, int, float]]) -> None:
        """Add opened transitions to the agent's ARR; graph and goal edges they shorten are
        re-weighted and subgoal pairs they bring within tau get an edge (unless removed)."""
        self.opened.update(links)
        self.revaluations += 1
        self._revalue()
        g = self.graph
        k = g.k
        if k == 0:
            return
        st = g.states
        tau = float(g.tau) if g.tau not in ("auto", "los") else math.inf
        ends, rows = self._end_fields(links)  # distances from the links' ends
        dsub = rows[:, st]
        lim = max([tau if math.isfinite(tau) else 0.0] + [w for _, _, w in g.edges])
        near = np.flatnonzero((dsub <= lim).any(axis=0))
        if len(near):
            sub = dsub[:, near]
            via = (sub[:, :, None] + sub[:, None, :]).min(axis=0)  # through a link's end
            self._open_pairs(near, via)
        if self._goal_edges is not None:
            via_goal = (dsub + rows[:, [self.goal_state]]).min(axis=0)
            ge = dict(self._goal_edges)
            for i in range(k):
                d = float(via_goal[i])
                if i in ge:
                    ge[i] = min(ge[i], d)
                elif (i not in self.goal_bans and g.tau != "auto"
                      and g.edge_rule(self.goal, g.xy[i], d)):
                    ge[i] = d
            self._goal_edges = ge
        if self.config.door_subgoal and math.isfinite(tau):
            self._door_edges(links, tau, (ends, rows))

    def _open_pairs(self, near: np.ndarray, via: np.ndarray) -> None:
        """:meth:`_open`'s edges between the subgoals ``near`` (ascending) through the new
        links' ends (``via``: their distances that way): an edge the way shortens is
        re-weighted, a pair with none gets one where the tau rule allows (never one removed).
        The pairs in row order, as a loop over them would add them (each pair once: no pair's
        test reads an edge an earlier pair added)."""
        g = self.graph
        m = len(near)
        nodes = near.tolist()
        w = np.full((m, m), np.nan)  # the current edges among them (nan: none)
        pos = {j: y for y, j in enumerate(nodes)}
        for x, i in enumerate(nodes):
            for j, wj in g.neighbours(i).items():
                y = pos.get(j)
                if y is not None:
                    w[x, y] = wj
        upper = np.triu(np.ones((m, m), dtype=bool), 1)
        has = ~np.isnan(w)
        with np.errstate(invalid="ignore"):
            shorter = has & (via < w - 1e-9)
        new = ~has & upper
        if g.tau == "auto":
            new[:] = False
        elif g.tau == "los":
            for x, y in zip(*np.nonzero(new), strict=True):
                new[x, y] = g.edge_rule(g.xy[nodes[x]], g.xy[nodes[y]], float(via[x, y]))
        else:  # a numeric tau: edge_rule is a finite distance up to tau
            new &= np.isfinite(via) & (via <= float(g.tau))
        removed = g.removed
        for x, y in zip(*np.nonzero((shorter & upper) | new), strict=True):
            i, j = nodes[x], nodes[y]
            if has[x, y] or (i, j) not in removed:
                g.add_edge(i, j, float(via[x, y]))

    def _door_sides(self, links, fields=None):
        """Per opened link and direction ``(p, q, w)``: the ARR distances from ``p`` and
        from ``q`` to every state (``door_subgoal``: the tau rule on each side).
        ``fields``: ``(ends, rows)``, those distances already read for the links' ends."""
        ends, rows = fields if fields is not None else self._end_fields(links)
        at = {e: r for r, e in enumerate(ends)}
        for a, b, w in sorted(links):
            yield rows[at[a]], rows[at[b]], w
            yield rows[at[b]], rows[at[a]], w

    def _end_fields(self, links) -> tuple[list[int], np.ndarray]:
        """The links' end states (sorted) and the agent's ARR distances from each."""
        ends = sorted({a for a, _, _ in links} | {b for _, b, _ in links})
        return ends, np.asarray(self.arr.distance(ends), dtype=float)

    def _door_edges(self, links, tau: float, fields=None) -> None:
        """Edges through the new ``links`` between subgoals (and from subgoals to the goal)
        within tau of either side (``door_subgoal``); never one the agent removed."""
        g = self.graph
        st = g.states
        removed = g.removed
        ge = self._goal_edges
        for dp, dq, w in self._door_sides(links, fields):
            sp, sq = dp[st], dq[st]
            xs = np.flatnonzero(sp <= tau).tolist()
            ys = np.flatnonzero(sq <= tau).tolist()
            for x in xs:
                nb = g.neighbours(x)
                for y in ys:
                    if x == y or (min(x, y), max(x, y)) in removed:
                        continue
                    d = float(sp[x] + w + sq[y])
                    if d < nb.get(y, math.inf) - 1e-9:
                        g.add_edge(x, y, d)
                        nb[y] = d
            dg = float(dq[self.goal_state])
            if ge is not None and dg <= tau:
                for x in xs:
                    if x not in self.goal_bans:
                        ge[x] = min(ge.get(x, math.inf), float(sp[x] + w + dg))

    def _door_hops(self, s: int) -> tuple[dict[int, float], float]:
        """From state ``s`` (the agent's free position): the subgoals within tau of the far
        side of an opened link whose near side lies within tau of ``s``, with the distance
        through it, and the goal's distance that way (inf where none)."""
        g = self.graph
        tau = float(g.tau)
        st = g.states
        hops: dict[int, float] = {}
        goal = math.inf
        for dp, dq, w in self._door_sides(self.opened):
            ds = float(dp[s])
            if ds > tau:
                continue
            sq = dq[st]
            for y in np.flatnonzero(sq <= tau).tolist():
                hops[y] = min(hops.get(y, math.inf), ds + w + float(sq[y]))
            if dq[self.goal_state] <= tau:
                goal = min(goal, ds + w + float(dq[self.goal_state]))
        return hops, goal

    def _block(self, states: list[int]) -> bool:
        """Block training ``states`` in the agent's ARR (transition revaluation). Graph and
        goal edges whose training route ran through one of them (within a cell) are
        re-weighted by the revalued ARR, or removed where its route is longer than
        ``max(tau, weight)``. Returns whether an edge of the current route changed."""
        new = [s for s in states if s not in self.blocked]
        if not new:
            return False
        self.blocked.update(new)
        self.revaluations += 1
        self._revalue()
        g = self.graph
        st = g.states
        tau = float(g.tau) if g.tau not in ("auto", "los") else math.inf
        rows = np.atleast_2d(np.asarray(self._train_arr.distance(new), dtype=float))
        on_route = set(zip([self.origin] + self.route[:-1], self.route, strict=False))
        changed = False
        edges = g.edges
        if edges:
            e = np.array(edges, dtype=float)
            i_, j_ = e[:, 0].astype(np.int64), e[:, 1].astype(np.int64)
            through = ((rows[:, st[i_]] + rows[:, st[j_]]) <= e[:, 2] + 1.0).any(axis=0)
            for i, j, w in zip(i_[through], j_[through], e[through, 2], strict=True):
                lim = max(tau, float(w))
                # the revalued ARR never enters a blocked state but leaves it: an edge with a
                # blocked end (a subgoal in the closed doorway) cannot be walked either way
                # the bounded field is kept (the agents of a map that sensed the same change
                # share one revalued ARR and ask for the same edges: issue 18)
                d = (math.inf if int(st[i]) in self.blocked or int(st[j]) in self.blocked else
                     float(self.arr.distance_within(int(st[i]), [int(st[j])], lim)[0]))
                if d <= w + 1e-9:
                    continue
                if math.isfinite(d):
                    g.add_edge(int(i), int(j), d)
                else:
                    g.remove_edge(int(i), int(j))
                changed |= (int(i), int(j)) in on_route or (int(j), int(i)) in on_route
        ge = self._goal_edges
        if ge:
            dgoal = np.asarray(self.arr.distance([self.goal_state], st), dtype=float).ravel()
            out = {}
            for i, w in ge.items():
                d = float(dgoal[i])
                if d <= max(tau, w):
                    out[i] = max(w, d)
                changed |= bool(d > w + 1e-9 and self.route and self.route[-1] == _GOAL
                                and len(self.route) >= 2 and self.route[-2] == i)
            self._goal_edges = out
        return changed

    def _failures_near_line(self, xy: np.ndarray, r_goal: float) -> np.ndarray:
        """How far along the straight line to the goal each remembered vector-failure point
        lies that is within ``retry_radius`` of it (ahead of the agent, up to 1 m past the
        goal)."""
        u = (self.goal - xy) / max(r_goal, 1e-9)
        f = np.asarray(self.vector_fail_points) - xy
        along = f @ u
        perp = np.abs(f[:, 0] * u[1] - f[:, 1] * u[0])
        return along[(perp < self.config.retry_radius) & (along > 0) & (along < r_goal + 1.0)]

    def _sees_past_failures(self, xy: np.ndarray, r_goal: float, goal_ray: float) -> bool:
        """The goal ray reaches ``retry_margin`` past every remembered vector-failure point
        near the straight line to the goal."""
        if not self.vector_fail_points:
            return True
        near = self._failures_near_line(xy, r_goal)
        return bool(np.all(near <= goal_ray - self.config.retry_margin))

    def _line_clear_of_failures(self, xy: np.ndarray, r_goal: float) -> bool:
        """No remembered vector-failure point lies near the straight line to the goal
        (:meth:`_failures_near_line`): ``retry_elsewhere``."""
        return not self.vector_fail_points or len(self._failures_near_line(xy, r_goal)) == 0

    # --- the step ----------------------------------------------------------------------------
    def step(self, xy: np.ndarray, goal_signal: float, target_signal: float, step: int,
             target_clear: bool = True, target_ray: float = math.inf,
             goal_ray: float = 0.0) -> np.ndarray:
        """Choose this step's target for the controller.

        Parameters
        ----------
        xy
            The agent's position now.
        goal_signal
            BVC boundary signal in the heading of the goal (within the goal's distance).
        target_signal
            BVC boundary signal in the heading of the previous step's target.
        step
            Step index in the trial.
        target_clear
            The BVC ray towards the previous target reaches it (no wall in between): a subgoal
            counts as reached only then (not through a closed door).
        target_ray
            Distance (m) to the wall the BVC rays see in the heading of the previous target:
            locates a new boundary when an edge is removed.
        goal_ray
            Distance (m) to the wall the BVC rays see in the heading of the goal (capped at
            their range): ``retry_clear``.

        Returns
        -------
        ndarray
            ``(2,)`` target the controller is conditioned on (through the grid code).
        """
        c = self.config
        xy = np.asarray(xy, dtype=float)
        if self.probe is not None:  # opening_probe
            aim = self._probe_step(xy)
            if aim is not None:
                return aim
        # 1. mode: vector navigation while the BVCs see no boundary towards the goal
        r_goal = math.hypot(*(self.goal - xy))
        if self.mode == VECTOR:
            want_vector = goal_signal < c.switch_on
            if want_vector and c.vector_rpe:  # no progress towards the goal: an RPE
                steps = self.vector_steps - self._vector_since
                rpe = c.rpe_efficiency * self.L * steps - (self._vector_r0 - r_goal)
                want_vector = rpe <= c.rpe_threshold
            if not want_vector:
                self.vector_fail_distance = r_goal
                u = (self.goal - xy) / max(r_goal, 1e-9)
                self.vector_fail_points.append(xy + min(goal_ray, r_goal) * u)
                if self._via_open_line and c.open_line_memory:
                    self.open_fail_distance = min(self.open_fail_distance, r_goal)
        else:
            open_line = (c.retry_clear is not None
                         and goal_ray >= min(c.retry_clear, r_goal - 0.5) - 1e-6
                         and self._sees_past_failures(xy, r_goal, goal_ray)
                         and r_goal < self.open_fail_distance)
            # an open line (the ray sees no boundary up to the goal / its range) switches at
            # the upper threshold: a door frame beside the line raises the signal, not the ray
            by_distance = (goal_signal < c.switch_off
                           and (r_goal < self.vector_fail_distance - c.retry_margin
                                or (c.retry_elsewhere
                                    and self._line_clear_of_failures(xy, r_goal))))
            want_vector = c.vector_navigation and (
                by_distance
                or (open_line and goal_signal < (c.switch_on if c.open_line_upper
                                                 else c.switch_off)))
            self._via_open_line = want_vector and not by_distance
        if want_vector:
            if self.mode != VECTOR:
                if self.mode is not None:
                    self.mode_switches += 1
                self.mode = VECTOR
                self.target_node = _GOAL
                self._vector_r0 = r_goal
                self._vector_since = self.vector_steps
            self.vector_steps += 1
            if r_goal > c.vector_lookahead:
                self.target = xy + (self.goal - xy) * (c.vector_lookahead / r_goal)
            else:
                self.target = self.goal.copy()
            self.aim = self.target
            return self.target
        if self.mode != TOPOLOGICAL:
            if self.mode is not None:
                self.mode_switches += 1
            self.mode = TOPOLOGICAL
            self.origin = -1
            self.leg_bans = set()
            self._plan(xy, step, replan=False)
        else:
            # 2. reached the current subgoal: replan from it (3.5)
            r_t = math.hypot(*(xy - self.target))
            self._dwell = (self._dwell + 1 if c.dwell_radius is not None
                           and r_t <= c.dwell_radius else 0)
            if (self.target_node >= 0 and target_clear
                    and (r_t <= c.subgoal_radius or self._dwell >= c.dwell_steps)):
                self.origin = self.target_node
                self.visited.add(self.target_node)
                self.leg_bans = set()
                self.blocked_headings = []
                self._plan(xy, step, replan=True)
            else:
                # 3. reward-prediction error on the current leg
                # the agent's own ARR may not link this state to the target yet (incremental
                # learning): progress is then measured from the last state it does link
                d = float(self._target_row[self._state(xy)])
                if math.isfinite(d):
                    if not math.isfinite(self._prev_d):
                        self._leg_d0 = d  # the leg's first known distance
                    self._prev_d = d
                self.leg_steps += 1
                dt = self.aim - xy  # the BVC rays were read towards the last aim
                self._heading_to_target = math.atan2(dt[1], dt[0])
                r = min(target_ray, math.hypot(*dt))
                self._boundary_xy = xy + r * np.array([math.cos(self._heading_to_target),
                                                       math.sin(self._heading_to_target)])
                # predicted minus actual progress along the leg (ARR distance, m)
                progress = self._leg_d0 - self._prev_d if math.isfinite(self._prev_d) else 0.0
                self.rpe = c.rpe_efficiency * self.L * self.leg_steps - progress
                blocked = self.rpe > c.rpe_threshold and target_signal > c.rpe_signal
                if blocked or self.leg_steps > self.leg_budget:
                    self._remove_current_edge(step)
                    self._plan(xy, step, replan=True)
        # a route whose first node is where we stand: that subgoal is reached
        guard = 0
        # (within half a cell of a subgoal's cell centre nothing can stand in between)
        while (self.target_node >= 0 and math.hypot(*(xy - self.target)) <= 0.5
               and guard < 4):
            self.origin = self.target_node
            self.visited.add(self.target_node)
            self.leg_bans = set()
            self.blocked_headings = []
            self._plan(xy, step, replan=True)
            guard += 1
        self.topological_steps += 1
        self.aim = self._aim(xy)
        return self.aim

    def _aim(self, xy: np.ndarray) -> np.ndarray:
        """The controller's target on the current leg (``route_aim``): the subgoal, or the
        farthest point of the remembered route to it in sight in the training map."""
        if self._route is None:
            return self.target
        ts = self.goal_state if self.target_node == _GOAL else int(
            self.graph.states[self.target_node])
        return self._route.aim(xy, self._state(xy), ts, self.target)
