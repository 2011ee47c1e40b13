"""Personalized robot-assisted dressing with Baxter (Klee et al., 2015).

The core (vision, templates, constraints, planning, the episode engine, the
simulated user, storage) never imports viser; only ``app.ui`` does.
"""

__version__ = "0.1.0"
