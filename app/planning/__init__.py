"""Motion planning for one Baxter arm: IK, RRT-Connect, shortcutting, dense re-check, timing.

- ``app.planning.types``: ``PlanRequest`` -> ``PlanResult`` (validated, picklable);
- ``app.planning.trajectory``: ``JointTrajectory`` (sample, halt) and ``time_parameterize``;
- ``app.planning.planner``: ``Planner`` (in process) and ``PlannerSettings``;
- ``app.planning.worker``: ``PlannerWorker``, the planner in its own process (what a UI uses);
- ``app.planning.recheck`` / ``simplify`` / ``ompl_rrt``: the steps; only ``ompl_rrt`` imports OMPL.

Nothing is re-exported here on purpose: importing the values (types,
trajectory) must not load OMPL or the robot model into a UI process.
"""
