"""The feasible set P (paper section 3.3): user placements from which every goal of a template is reachable.

Reachability, not learning: P depends on the robot, the template and the body's size only;
the learned constraints filter it at run time (:mod:`app.learning.selection`).
"""
