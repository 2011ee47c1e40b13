"""Motion planning for one Baxter arm: IK, RRT-Connect, shortcutting, dense re-check, timing.

``Planner`` plans in-process; ``PlannerWorker`` runs it in a separate process
behind the same typed ``PlanRequest`` -> ``PlanResult`` (a UI must stay
responsive). Only ``ompl_rrt`` imports OMPL.
"""
