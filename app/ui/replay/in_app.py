"""The episode browser and replay as a page of the logged-in app (DESIGN 5a: pages over one viser server).

The gate (:mod:`app.ui.gate`) opens it for the roles the policy lets replay
episodes (``replay_episodes`` in :mod:`app.auth.policy`). The live console
draws into the server's shared scene, so one browser's replay draws into its
own ``client.scene`` under a root of its own placed beside the live scene
(``REPLAY_ORIGIN``), and turns that browser's camera to it: the live robot and
the replayed one never sit in the same place, and other browsers see neither
this replay nor its timeline.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, cast

import numpy as np
import viser

from app.replay.catalog import EpisodeCatalog
from app.ui.replay.page import CAMERA_LOOK_AT, CAMERA_POSITION
from app.ui.replay.player import ReplayPlayer

if TYPE_CHECKING:
    from sqlalchemy import Engine

    from app.auth.policy import Principal
    from app.ui.gate import PageFactory

ACTION = "replay_episodes"
TITLE = "Episodes and replay"
REPLAY_ORIGIN = (0.0, -8.0, 0.0)  # [m] in world: beside the live scene (the therapist's stand is at +4 m)


class _PrefixedScene:
    """One client's scene with every node under ``root`` (what SceneView and ViserUrdf draw into)."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        self._scene, self.root = scene, root

    def _name(self, name: str) -> str:
        if name == self.root or name.startswith(self.root + "/"):
            return name
        return self.root + (name if name.startswith("/") else "/" + name)

    def __getattr__(self, attr: str) -> object:
        fn = getattr(self._scene, attr)
        if attr.startswith("add_light_"):  # lights light the whole scene: the console's, not a second one
            return fn
        if not (attr.startswith("add_") or attr in ("remove_by_name", "get_handle_by_name")):
            return fn

        def named(name: str, *args: object, **kw: object) -> object:
            return fn(self._name(name), *args, **kw)

        return named


class _Offstage:
    """A client whose scene is prefixed (``scene``); everything else is the client's."""

    def __init__(self, client: viser.ClientHandle, root: str) -> None:
        self._client = client
        self.scene = _PrefixedScene(client.scene, root)

    def __getattr__(self, attr: str) -> object:
        return getattr(self._client, attr)


class ReplayPage:
    """One browser's episode browser and replay, inside the app (``close`` when the gate leaves it)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        catalog: EpisodeCatalog,
        principal: Callable[[], Principal | None] | None = None,
    ) -> None:
        self.client = client
        self.root = f"/replay_{client.client_id}"
        client.scene.add_frame(self.root, show_axes=False, position=REPLAY_ORIGIN)
        origin = np.array(REPLAY_ORIGIN)
        client.camera.position = tuple(np.array(CAMERA_POSITION) + origin)
        client.camera.look_at = tuple(np.array(CAMERA_LOOK_AT) + origin)
        # The client in all but its scene, whose every node is under the root: as a ClientHandle
        offstage = cast(viser.ClientHandle, _Offstage(client, self.root))
        self.player = ReplayPlayer(client, catalog, scene_target=offstage, allowed=principal)

    def close(self) -> None:
        self.player.close()
        self.client.scene.remove_by_name(self.root)


def page_factory(engine: Engine) -> PageFactory:
    """The gate's factory (client, principal, logout) -> ReplayPage over the app's database."""
    catalog = EpisodeCatalog(engine)
    return lambda client, principal, logout: ReplayPage(client, catalog, principal)
