"""The therapist workspace in the core (no viser): limits in plain terms
(:mod:`~app.workspace.limits`), a user's history, its CSV and the data of its
plots (:mod:`~app.workspace.history`), and every change a therapist makes,
permission-checked and audited (:mod:`~app.workspace.service`).
"""
