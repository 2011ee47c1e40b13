"""feasiblePosition by the request plan (Algorithm 1 lines 6-7 together): the placement that asks least.

The paper samples a new placement from P among those that satisfy the active
constraints (each constraint active with probability conf: the caller draws
them, ``ConstraintModel.active``). The fewest-requests policy chooses among
the same placements the one whose request plan (``plan_interactions``) is
shortest *from where the person is*, counting what the person will read on
Baxter's screen: x and y beyond ``skip_m``, the turn beyond ``skip_rad`` (the
plan's thresholds), and the heights the task's posture asks (an arm lifted,
both arms as one request) and a head lowering; :func:`plan_counts` equals the
number of requests ``plan_interactions`` makes to each placement (a test
checks it).

Options: a template with goals on the head (the hat) is served at the
person's height by P, and with the head lowered by d by the P of the smaller
size the same frames give (``app.interaction.head_height``). Where both
offer a placement, their plans are weighed alike, the lowering counted as one
request: a person who would have to come closer, step sideways and turn is
asked to lower the head instead when that is one request less (ties: no
lowering).

Ranking: fewest requests first; then how many of the placement's six lattice
neighbours are feasible (a person who stops a few cm or degrees off the spot
is still served: the planner fails there otherwise, and every failure asks a
new placement), then the least travel. Placements with fewer than
``min_neighbours`` feasible neighbours, or closer than the margin to an
active constraint's bound, are used only when nothing else is left. (Until
now only placements with all six neighbours feasible ranked first: the
1.83 m seated person's sleeve has none facing the robot and none at y = 0,
so a person in front of the robot was asked to move sideways too, 4
requests where 3 do; with five neighbours of six there are.)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from app.body.parts import BodyState
from app.feasible.placements import BodySize, FeasibleSet, neighbour_counts
from app.interaction.head_height import STEPS_M, body_size_of, head_floor
from app.interaction.planner import InteractionSettings, current_placement, plan_interactions
from app.interaction.posture import posture_targets
from app.learning.constraints import Constraint
from app.learning.selection import SelectionSettings, constraint_mask, near_any, request_count
from app.skeleton import SkeletonFrame
from app.tasks.template import Template

MIN_NEIGHBOURS = 5  # of 6: feasible lattice neighbours of a placement ranked first
PLAN_SETTINGS = InteractionSettings()
SELECTION_SETTINGS = SelectionSettings()


@dataclass(frozen=True)
class Option:
    """One way to serve the task: a feasible set, the heights its posture asks, a head lowering."""

    P: FeasibleSet
    heights: int = 0
    """Requests the task's posture asks whatever the placement (up/down on the arms)."""
    head_z: float | None = None
    """Head height [m] to ask for first (one request more), or None: the head as it is."""

    @property
    def fixed_requests(self) -> int:
        return self.heights + (self.head_z is not None)


@dataclass(frozen=True)
class Choice:
    """The placement chosen and why."""

    placement: tuple[float, float, float] | None
    """[x, y, yaw], or None when no option has a placement satisfying the active constraints."""
    candidates: int
    """Placements of the chosen option's P that satisfy the active constraints."""
    requests: int = 0
    """Requests of the plan to it, the posture and a head lowering included."""
    option: Option | None = None
    neighbours: int = 0
    """Feasible lattice neighbours of the placement (of 6)."""
    travel: float = 0.0
    notes: tuple[str, ...] = field(default_factory=tuple)


def feasible_neighbours(P: FeasibleSet) -> np.ndarray:
    """(N,) how many of each candidate's six lattice neighbours (x, y, yaw) are feasible.

    A set that is not a whole lattice (a hand-made one) has no neighbours to count: its robust
    placements count six, the others none."""
    p = P.params
    if len(P.placements) != p.n_candidates:
        return np.where(P.robust, 6, 0)
    return neighbour_counts(P.feasible, p)


def plan_counts(
    P: FeasibleSet,
    current: Sequence[float],
    fixed: int = 0,
    settings: InteractionSettings = PLAN_SETTINGS,
) -> np.ndarray:
    """(N,) requests ``plan_interactions`` makes from ``current`` (x, y, yaw) to each placement,
    plus ``fixed`` (the heights and a head lowering, the same for every placement)."""
    d = P.placements - np.asarray(current, dtype=float)
    dyaw = np.abs((d[:, 2] + np.pi) % (2 * np.pi) - np.pi)
    moves = (np.abs(d[:, 0]) > settings.skip_m).astype(int) + (np.abs(d[:, 1]) > settings.skip_m)
    out: np.ndarray = moves + (dyaw > settings.skip_rad) + fixed
    return out


def choose_placement(
    options: Sequence[Option],
    current: Sequence[float],
    active: Sequence[Constraint],
    settings: SelectionSettings = SELECTION_SETTINGS,
    excluded: Sequence[Sequence[float]] = (),
    interaction: InteractionSettings = PLAN_SETTINGS,
    min_neighbours: int = MIN_NEIGHBOURS,
) -> Choice:
    """The placement of the option whose plan asks the fewest requests (the module docstring);
    ``excluded`` placements (where this episode's planner failed) and those within the request
    tolerance of them are not chosen."""
    cur = np.asarray(current, dtype=float)
    best: tuple[tuple[float, ...], Choice] | None = None
    for k, opt in enumerate(options):
        P = opt.P
        sat = P.feasible & constraint_mask(P, active, False, settings) & ~near_any(P, excluded, settings)
        if not sat.any():
            continue
        nb = feasible_neighbours(P)
        n = plan_counts(P, current, opt.fixed_requests, interaction)
        travel = request_count(P, cur, settings)[1]  # the paper policy's travel
        steady = nb >= min_neighbours
        tiers = (
            (sat & steady & constraint_mask(P, active, True, settings), ()),
            (sat & steady, ("no steady placement keeps the margin from the constraints: margin dropped",)),
            (sat, (f"no placement with {min_neighbours} feasible neighbours: using any feasible one",)),
        )
        tier = next(t for t, (pool, _) in enumerate(tiers) if pool.any())  # the last is sat: not empty
        pool, notes = tiers[tier]
        idx = np.flatnonzero(pool)
        i = int(idx[np.lexsort((travel[idx], -nb[idx], n[idx]))[0]])
        lowering = 0.0 if opt.head_z is None else 1.0 + k  # options come least lowering first
        key = (float(tier), float(n[i]), lowering, float(-nb[i]), float(travel[i]))
        x, y, yaw = map(float, P.placements[i])
        choice = Choice((x, y, yaw), int(sat.sum()), int(n[i]), opt, int(nb[i]), float(travel[i]), notes)
        if best is None or key < best[0]:
            best = (key, choice)
    if best is None:
        return Choice(None, 0, notes=("no placement of P satisfies the active constraints",))
    return best[1]


def height_requests(body: BodyState, z_targets: Mapping[str, float], settings: InteractionSettings) -> int:
    """Requests ``plan_interactions`` makes for the heights alone (both arms lifted alike: one)."""
    return len(plan_interactions(body, current_placement(body), settings=settings, z_targets=z_targets))


def task_options(
    template: Template,
    feasible_sets: Callable[[str, BodySize], FeasibleSet],  # the engine's FeasibleSets port
    size: BodySize,
    frames: Sequence[SkeletonFrame],
    body: BodyState,
    constraints: Iterable[Constraint] = (),
    settings: InteractionSettings = PLAN_SETTINGS,
) -> list[Option]:
    """The options for this person now: P of their size with the task's posture, and for a
    template with goals on the head, P with the head lowered by each of ``STEPS_M`` (not below a
    known ``head.z >`` limit, as ``head_target``) where that P is not empty."""
    P = feasible_sets(template.name, size)
    out = [Option(P, height_requests(body, posture_targets(template, P, body, size.seated), settings))]
    if not any(g.part == "head" for g in template.goals):
        return out
    z = body.value("head", "z")
    floor = max((c.bound for c in constraints if head_floor(c)), default=float("-inf"))
    for d in STEPS_M:
        lowered = body_size_of(frames, -d)
        if z - d < floor:
            break
        if lowered == size:
            continue  # the same set: lowering would change nothing the robot can use
        Pd = feasible_sets(template.name, lowered)
        if len(Pd):
            heights = height_requests(body, posture_targets(template, Pd, body, lowered.seated), settings)
            out.append(Option(Pd, heights, z - d))
    return out
