"""The therapist's workspace page: a user's limits (table, edits with reasons, the body with
its limit planes), their record, their history and plots. Thin: it calls
:mod:`app.workspace.service` and draws what it returns."""
