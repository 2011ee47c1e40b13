"""Who may use the app: roles and what each may do (:mod:`~app.auth.policy`), logins with
idle expiry and lock-out (:mod:`~app.auth.service`), the decision to listen beyond
loopback (:mod:`~app.auth.binding`) and ``python -m app accounts`` (:mod:`~app.auth.cli`).

No viser here: the pages ask these modules and show what they answer.
"""
