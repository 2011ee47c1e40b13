"""The therapist's workspace in one browser: pick a user, see and change their limits (each
change with a reason), their body with the limit planes, their record and their history.

Thin: every action calls :class:`~app.workspace.service.Workspace` with the principal
logged in at this browser and shows what it answers: a stale edit shows the current value,
a refused one (an operator, an expired session) says why, and the refusal is audited by the
core. Callbacks run on viser's threads; one lock keeps this browser's state consistent.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable

import numpy as np
import viser
import viser.uplot

from app.auth.policy import Principal
from app.body.parts import BODY_PARTS
from app.engine.episode import EpisodeSettings
from app.errors import DressingError, PermissionDeniedError
from app.learning.constraints import Constraint
from app.requests import ACTIONS
from app.storage.repository import ConstraintConflictError
from app.storage.user_settings import TOLERANCE_RANGE_M
from app.ui.therapist.stand import Stand
from app.ui.therapist.tables import constraint_label, constraints_html, history_html
from app.ui.widgets.inputs import set_value
from app.workspace.limits import PHRASES, PlainLimit, from_display, to_display, unit_of
from app.workspace.service import ConstraintView, UserView, Workspace

NONE = "(none)"
DIRECTION_WORDS = {f"{a}: {PHRASES[a].replace('cannot ', '')}": a for a in ACTIONS}
DEFAULT_STILL_MM = round(EpisodeSettings().still_m * 1000, 1)  # the engine's default tolerance
Signature = tuple[tuple[str, int, int, int], ...]
"""Each limit's (uid, version, Ns, Nf): what a redraw follows."""
COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


class TherapistPage:
    """One browser's workspace (``client.gui`` and ``client.scene``)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        workspace: Workspace,
        principal: Callable[[], Principal | None],
        on_logout: Callable[[], None] | None = None,
    ) -> None:
        self.client, self.ws, self._principal = client, workspace, principal
        self._lock = threading.RLock()
        self.user_id: int | None = None
        self.views: list[ConstraintView] = []
        self.selected: str | None = None
        self._users: dict[str, UserView] = {}
        self._plots: list[viser.GuiUplotHandle | viser.GuiMarkdownHandle] = []
        self._seen: Signature = ()
        self.closed = False
        gui = client.gui
        gui.configure_theme(control_width="large")
        p = self._viewer = principal()
        self.header = gui.add_markdown("### Therapist workspace")
        if p is not None and not p.may("edit_limits"):
            gui.add_markdown(f"**Read only:** {p.role} accounts may not change limits.")
        self.user = gui.add_dropdown("User", (NONE,), initial_value=NONE)
        self.user.on_update(self._picked(self._pick_user))
        self.message = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Limits"):
            self.table = gui.add_html("")
            with gui.add_folder("Change a limit"):
                self.which = gui.add_dropdown("Limit", (NONE,), initial_value=NONE)
                self.which.on_update(self._picked(self._pick_limit))
                self.bound = gui.add_number("New bound", 0.0, step=0.5)
                self.bound.on_update(self._bound_typed)
                self.reason = gui.add_text("Reason", "", hint="why: stored with the change")
                self.save = gui.add_button("Save bound", color="green")
                self.save.on_click(lambda _: self._guard(self._save_bound))
                self.lock = gui.add_button("Lock / unlock")
                self.lock.on_click(lambda _: self._guard(self._toggle_lock))
                self.delete = gui.add_button("Delete limit", color="red")
                self.delete.on_click(lambda _: self._guard(self._delete))
            with gui.add_folder("Add a limit", expand_by_default=False):
                self.add_part = gui.add_dropdown("Body part", BODY_PARTS, initial_value="head")
                words = tuple(DIRECTION_WORDS)
                self.add_dir = gui.add_dropdown("Cannot go", words, initial_value=words[0])
                self.add_value = gui.add_number("Than [cm or deg]", 90.0, step=1.0)
                self.add_conf = gui.add_number("Starting confidence", 1.0, min=0.0, max=1.0, step=0.05)
                self.add_locked = gui.add_checkbox("Locked", False)
                self.add_reason = gui.add_text("Why this limit", "", hint="stored with the limit")
                self.add = gui.add_button("Add limit", color="green")
                self.add.on_click(lambda _: self._guard(self._add))
            with gui.add_folder("Stillness tolerance", expand_by_default=False):
                self.still_state = gui.add_markdown("")
                lo, hi = (round(v * 1000) for v in TOLERANCE_RANGE_M)
                self.still_mm = gui.add_number("Tolerance [mm]", DEFAULT_STILL_MM, min=lo, max=hi, step=1.0)
                self.still_reason = gui.add_text("Why (tremor?)", "", hint="stored with the change")
                self.still_save = gui.add_button("Save tolerance", color="green")
                self.still_save.on_click(lambda _: self._guard(self._save_stillness))
        with tabs.add_tab("Record"):
            self.rec_name = gui.add_text("Name or code", "")
            self.rec_height = gui.add_number("Height [m]", 1.7, min=0.5, max=2.5, step=0.01)
            self.rec_seated = gui.add_checkbox("Seated (wheelchair)", False)
            self.rec_notes = gui.add_text("Notes", "", multiline=True)
            self.rec_state = gui.add_markdown("")
            self.rec_reason = gui.add_text("Why the change", "", hint="stored with the change")
            gui.add_button("Save record", color="green").on_click(lambda _: self._guard(self._save_record))
            gui.add_button("Deactivate user", color="red").on_click(lambda _: self._guard(self._deactivate))
            self.new_name = gui.add_text("New user", "", hint="name or code of a new user record")
            gui.add_button("Add user").on_click(lambda _: self._guard(self._add_user))
        with tabs.add_tab("History") as self.history_tab:
            gui.add_button("Export CSV").on_click(lambda _: self._guard(self._export))
            self.history = gui.add_html("", order=1000.0)
        self.stand = Stand(client.scene, self._dragged, root=f"/therapist_{client.client_id}")
        client.camera.position = self.stand.camera
        client.camera.look_at = self.stand.look_at
        self._guard(self._load_users)

    # ----------------------------------------------------------------------- plumbing
    def _guard(self, fn: Callable[[], None]) -> None:
        """Run an action; show what went wrong (refusals, stale edits, bad input) in the page."""
        with self._lock:
            try:
                fn()
            except ConstraintConflictError as e:
                now = e.current
                if now is None:
                    self._say("**Not saved:** someone removed this limit meanwhile.")
                else:
                    shown = _text(now, now.bound)
                    self._say(
                        f"**Not saved:** someone changed this limit first. It is now **{shown}** "
                        f"(version {now.version}{', locked' if now.locked else ''}). Check it and try again."
                    )
                self._reload(keep_selection=True)
            except PermissionDeniedError as e:
                self._say(f"**Refused:** {e}")
                self.client.add_notification("Refused", str(e), color="red", auto_close_seconds=8.0)
                me = self._me()  # None once the session ended: the gate shows the login within a second
                if me is not None and me.may("view_limits"):
                    self._reload(keep_selection=True)  # the planes back where the stored limits are
            except DressingError as e:
                self._say(f"**Not saved:** {e}")

    def _picked(
        self, fn: Callable[[], None]
    ) -> Callable[[viser.GuiEvent[viser.GuiDropdownHandle[str]]], None]:
        """A dropdown's callback: ``fn``, guarded, when the browser picked (not when the page set it)."""

        def picked(event: viser.GuiEvent[viser.GuiDropdownHandle[str]]) -> None:
            if event.client is not None:
                self._guard(fn)

        return picked

    def _say(self, text: str) -> None:
        self.message.content = text

    def _me(self) -> Principal | None:
        return self._principal()

    # -------------------------------------------------------------------------- users
    def _load_users(self, prefer: str | None = None) -> None:
        users = self.ws.users(self._me())
        names = tuple(f"{u.name}{'' if u.active else ' (inactive)'}" for u in users) or (NONE,)
        self._users = {n: u for n, u in zip(names, users, strict=False)}
        current = next((n for n in (prefer, self.user.value) if n in names), names[0])
        self.user.options = names
        set_value(self.user, current)
        self._pick_user()

    def _pick_user(self) -> None:
        u: UserView | None = self._users.get(self.user.value)
        self.user_id = None if u is None else u.id
        self.selected = None
        if u is not None:
            set_value(self.rec_name, u.name)
            set_value(self.rec_seated, u.seated)
            set_value(self.rec_notes, u.notes)
            set_value(self.rec_height, u.height_m or 1.7)
            self.rec_state.content = "Active" if u.active else "**Inactive** (kept with the history)"
            self.stand.set_body(u.height_m, u.seated)
        self._show_stillness()
        self._reload()

    def _reload(self, keep_selection: bool = False) -> None:
        if self.user_id is None:
            self.views = []
        else:
            self.views = self.ws.constraints(self._me(), self.user_id)
        self._seen = self._signature()
        labels = tuple(constraint_label(i, v) for i, v in enumerate(self.views)) or (NONE,)
        uids = [v.constraint.uid for v in self.views]
        if not (keep_selection and self.selected in uids):
            self.selected = uids[0] if uids else None
        self.which.options = labels
        set_value(self.which, labels[uids.index(self.selected)] if self.selected in uids else NONE)
        self._show_selected()
        self.stand.set_limits(self.views, self.selected)
        self._draw_history()

    def _signature(self) -> Signature:
        return tuple(
            (v.constraint.uid, v.constraint.version, v.constraint.ns, v.constraint.nf) for v in self.views
        )

    def poll(self) -> None:
        """Called about once a second: redraw when someone else changed this user's limits."""
        with self._lock:
            if self.closed or self.user_id is None or self._viewer is None:
                return
            try:  # as the viewer who opened the page: polling is not a use of the session
                now = self.ws.constraints(self._viewer, self.user_id)
            except DressingError:
                return
            sig = tuple(
                (v.constraint.uid, v.constraint.version, v.constraint.ns, v.constraint.nf) for v in now
            )
            if sig != self._seen:
                self._reload(keep_selection=True)

    # ------------------------------------------------------------------------- limits
    def _selected_view(self) -> ConstraintView | None:
        return next((v for v in self.views if v.constraint.uid == self.selected), None)

    def _pick_limit(self) -> None:
        labels = [constraint_label(i, v) for i, v in enumerate(self.views)]
        if self.which.value in labels:
            self.selected = self.views[labels.index(self.which.value)].constraint.uid
        self._show_selected()
        self.stand.select(self.selected)

    def _show_selected(self) -> None:
        v = self._selected_view()
        self.table.content = constraints_html(self.views, self.selected)
        if v is not None:
            set_value(self.bound, round(v.value, 1))
            self.lock.label = "Unlock" if v.constraint.locked else "Lock"

    def _bound_typed(self, event: viser.GuiEvent[viser.GuiNumberHandle[float]]) -> None:
        if event.client is None:
            return
        v = self._selected_view()
        if v is not None:
            with contextlib.suppress(DressingError):  # out of range: the plane stays until it is valid
                self.stand.preview(v.constraint.uid, from_display(v.constraint.axis, float(self.bound.value)))

    def _dragged(self, uid: str, bound: float) -> None:
        v = next((v for v in self.views if v.constraint.uid == uid), None)
        if v is not None:
            shown = round(to_display(v.constraint.axis, bound), 1)
            set_value(self.bound, shown)
            self._say(f"Dragged to **{shown:.1f} {v.unit}**: give a reason and press Save bound.")

    def _save_bound(self) -> None:
        v = self._need_selected()
        c = self.ws.set_bound(
            self._me(), v.constraint.uid, v.constraint.version, float(self.bound.value), self.reason.value
        )
        set_value(self.reason, "")
        self._say(f"Saved: **{_text(c, c.bound)}**.")
        self._reload(keep_selection=True)

    def _toggle_lock(self) -> None:
        v = self._need_selected()
        c = self.ws.set_locked(
            self._me(), v.constraint.uid, v.constraint.version, not v.constraint.locked, self.reason.value
        )
        set_value(self.reason, "")
        self._say(f"{'Locked' if c.locked else 'Unlocked'}: {c.text}.")
        self._reload(keep_selection=True)

    def _delete(self) -> None:
        v = self._need_selected()
        self.ws.delete(self._me(), v.constraint.uid, v.constraint.version, self.reason.value)
        set_value(self.reason, "")
        self._say(f"Deleted: {v.plain} (kept in the history).")
        self._reload()

    def _need_selected(self) -> ConstraintView:
        v = self._selected_view()
        if v is None:
            raise _nothing("choose a limit first")
        return v

    def _add(self) -> None:
        if self.user_id is None:
            raise _nothing("choose a user first")
        limit = PlainLimit(
            self.add_part.value, DIRECTION_WORDS[self.add_dir.value], float(self.add_value.value)
        )
        c = self.ws.add_limit(
            self._me(),
            self.user_id,
            limit,
            self.add_reason.value,
            conf0=float(self.add_conf.value),
            locked=bool(self.add_locked.value),
        )
        set_value(self.add_reason, "")
        self.selected = c.uid
        self._say(f"Added: **{limit.text}** ({c.text}).")
        self._reload(keep_selection=True)

    # ---------------------------------------------------------------- stillness tolerance
    def _show_stillness(self) -> None:
        if self.user_id is None:
            self.still_state.content = ""
            return
        self._show_tolerance(self.ws.stillness_tolerance_mm(self._me(), self.user_id))

    def _show_tolerance(self, value_mm: float | None) -> None:
        """The user's stillness tolerance [mm] (None: the default)."""
        shown = DEFAULT_STILL_MM if value_mm is None else float(value_mm)
        set_value(self.still_mm, shown)
        self.still_state.content = (
            f"Now **{shown:.0f} mm**{' (the default)' if value_mm is None else ''}: how far this person "
            "may move, beyond the tracker's noise, and still count as still before the arm starts. "
            "Raise it for a tremor."
        )

    def _save_stillness(self) -> None:
        if self.user_id is None:
            raise _nothing("choose a user first")
        value = self.ws.set_stillness_tolerance_mm(
            self._me(), self.user_id, float(self.still_mm.value), self.still_reason.value
        )
        set_value(self.still_reason, "")
        self._say(f"Stillness tolerance saved: **{value:.0f} mm** (used from the next episode).")
        self._show_tolerance(value)

    # ------------------------------------------------------------------------- record
    def _save_record(self) -> None:
        if self.user_id is None:
            raise _nothing("choose a user first")
        u = self.ws.edit_user(
            self._me(),
            self.user_id,
            self.rec_reason.value,
            name=self.rec_name.value.strip(),
            height_m=float(self.rec_height.value),
            seated=bool(self.rec_seated.value),
            notes=self.rec_notes.value,
        )
        set_value(self.rec_reason, "")
        self._say(f"Record of **{u.name}** saved.")
        self._load_users_keep(u)

    def _deactivate(self) -> None:
        if self.user_id is None:
            raise _nothing("choose a user first")
        u = self.ws.deactivate_user(self._me(), self.user_id, self.rec_reason.value)
        set_value(self.rec_reason, "")
        self._say(f"**{u.name}** deactivated: kept with their history, never deleted.")
        self._load_users_keep(u)

    def _add_user(self) -> None:
        u = self.ws.add_user(self._me(), self.new_name.value.strip(), None, False, "", self.rec_reason.value)
        set_value(self.new_name, "")
        set_value(self.rec_reason, "")
        self._say(f"User **{u.name}** added: fill in the record and save it.")
        self._load_users_keep(u)

    def _load_users_keep(self, u: UserView) -> None:
        self._load_users(prefer=f"{u.name}{'' if u.active else ' (inactive)'}")

    # ------------------------------------------------------------------------ history
    def _draw_history(self) -> None:
        for h in self._plots:
            h.remove()
        self._plots = []
        if self.user_id is None:
            self.history.content = ""
            return
        me = self._me()
        rows = self.ws.history(me, self.user_id)
        self.history.content = history_html(rows)
        conf, requests = self.ws.plots(me, self.user_id)
        gui = self.client.gui
        with self.history_tab:
            if not requests.episodes:
                self._plots.append(
                    gui.add_markdown("No episodes yet: the plots start with the first.", order=10.0)
                )
                return
            x = np.asarray(requests.episodes, dtype=float)
            series: list[viser.uplot.Series] = [{"label": "episode"}]
            data = [x]
            for i, s in enumerate(conf[: len(COLOURS)]):
                data.append(np.array([math.nan if v is None else v for v in s.values], dtype=float))
                series.append({"label": s.label, "stroke": COLOURS[i], "width": 2})
            if len(data) > 1:
                self._plots.append(
                    gui.add_uplot(
                        tuple(data),
                        tuple(series),
                        title="Confidence per limit",
                        height=200,
                        order=10.0,
                        scales={"x": {"time": False}, "y": {"auto": False, "range": (0.0, 1.05)}},
                    )
                )
            self._plots.append(
                gui.add_uplot(
                    (x, np.asarray(requests.values, dtype=float)),
                    ({"label": "episode"}, {"label": "requests", "stroke": "#1f77b4", "width": 2}),
                    title="Requests per episode",
                    height=180,
                    scales={"x": {"time": False}},
                    order=11.0,
                )
            )

    def _export(self) -> None:
        if self.user_id is None:
            raise _nothing("choose a user first")
        text = self.ws.history_csv(self._me(), self.user_id)
        name = self.user.value.split(" ")[0]
        self.client.send_file_download(f"history_{name}.csv", text.encode())
        self._say(f"History of {name} exported ({text.count(chr(10)) - 1} changes).")

    def close(self) -> None:
        """Leave the page: its 3D stand goes (the gate clears the GUI)."""
        with self._lock:
            self.closed = True
            self.client.scene.remove_by_name(self.stand.root)


def _text(c: Constraint, bound: float) -> str:
    return f"{c.part}.{c.axis} {c.op} {to_display(c.axis, bound):.1f} {unit_of(c.axis)}"


def _nothing(what: str) -> DressingError:
    from app.errors import InvalidInputError

    return InvalidInputError(what)
