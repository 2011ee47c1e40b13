"""Learning about the person (paper section 3.3): constraints, their inference, relaxation and
confidence (``constraints``), and pose selection from the feasible set (``selection``)."""
