"""The therapist page's pieces without a browser: the masked password field, the tables."""

from datetime import UTC, datetime

from app.learning.constraints import Constraint
from app.ui.therapist.tables import constraint_label, constraints_html, history_html
from app.ui.widgets.login import BULLET, fold_password
from app.workspace.history import HistoryRow
from app.workspace.service import ConstraintView


def test_the_password_field_keeps_what_was_typed_behind_bullets():
    assert fold_password("", "s") == "s"
    assert fold_password("s", BULLET + "e") == "se"
    assert fold_password("se", BULLET + BULLET + "cret") == "secret"  # typed fast: several at once
    assert fold_password("secret", BULLET * 5) == "secre"  # backspace
    assert fold_password("secret", "") == ""
    assert fold_password("secret", "pasted") == "pasted"  # replaced (select all, paste)
    assert fold_password("ab", BULLET + "x" + BULLET) == "x"  # typed in the middle: start over


def view(c, **kw):
    return ConstraintView(
        c, c.confidence(), c.bound * 100, "cm", "", datetime(2026, 12, 16, 9, 5, tzinfo=UTC), "dr_lee"
    )


def test_the_constraints_table_shows_every_column_and_the_selected_row():
    a = Constraint.parse("head.x > 0.9", source="therapist", locked=True, ns=3, nf=1)
    b = Constraint.parse("left_arm.z < 1.4")
    html = constraints_html([view(a), view(b)], selected_uid=b.uid)
    for text in (
        "head",
        "nearer Baxter",
        "90.0</b> cm",
        "0.75",
        "locked",
        "therapist",
        "12-16 09:05<br>dr_lee",
    ):
        assert text in html
    assert html.count("class='sel'") == 1 and html.index("class='sel'") > html.index("head")
    assert constraint_label(0, view(a)) == "1: head.x > 90.0 cm (therapist, locked)"
    assert "No limits" in constraints_html([])


def test_the_history_is_newest_first_and_escaped():
    t = datetime(2026, 12, 16, 9, 0, tzinfo=UTC)
    rows = [
        HistoryRow(t, "dr_lee", "head.x > 0.900", "-", "head.x > 0.900 (Ns 0)", "chair"),
        HistoryRow(t.replace(minute=5), "dr_kim", "head.x > 0.950", "a", "b", "<script>x</script>"),
    ]
    html = history_html(rows)
    assert html.index("dr_kim") < html.index("dr_lee")
    assert "<script>" not in html and "&lt;script&gt;" in html
    assert "older changes" in history_html(rows * 20, limit=30)
