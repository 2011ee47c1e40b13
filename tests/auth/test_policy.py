"""The role policy: operators run episodes and read limits, therapists edit, admins manage accounts."""

import pytest

from app.auth.policy import ACTIONS, OPEN, POLICY, Principal, allowed, require, roles_for
from app.errors import PermissionDeniedError, UnknownNameError


def test_who_may_do_what():
    assert allowed("operator", "run_episodes") and allowed("operator", "view_limits")
    assert not allowed("operator", "edit_limits") and not allowed("operator", "edit_users")
    assert allowed("therapist", "edit_limits") and allowed("therapist", "edit_users")
    assert not allowed("therapist", "manage_accounts") and not allowed("operator", "manage_accounts")
    assert all(allowed("admin", a) for a in ACTIONS)
    assert all(allowed(r, "stop_robot") for r in ("operator", "therapist", "admin"))
    assert roles_for("replay_episodes") == ("operator", "therapist", "admin")  # every logged-in role
    assert all(allowed(OPEN, a) for a in ACTIONS)  # the open app on loopback, no accounts
    assert roles_for("manage_accounts") == ("admin",)
    assert set(POLICY) == set(ACTIONS)


def test_a_refusal_names_who_what_and_which_roles_may():
    with pytest.raises(
        PermissionDeniedError, match=r"ann \(operator\) may not change a user's limits.*therapist or admin"
    ):
        require(Principal("ann", "operator"), "edit_limits")
    require(Principal("dr_lee", "therapist"), "edit_limits")


def test_unknown_roles_and_actions_list_the_valid_ones():
    with pytest.raises(UnknownNameError, match="valid: operator, therapist, admin"):
        Principal("x", "root")
    with pytest.raises(UnknownNameError, match="edit_limits"):
        allowed("admin", "fly")
