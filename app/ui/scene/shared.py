"""The live scene, drawn only into the browsers that may see it.

viser's ``server.scene`` goes to every websocket connection, and its persistent backlog to
every new one before any login: the person's skeleton and body (health data) would reach
anyone who can reach the port. So the live scene is drawn through :class:`SharedScene`, the
part of viser's ``SceneApi`` the live drawing uses (:class:`~app.ui.scene.view.SceneView`,
``ViserUrdf``, :class:`~app.ui.scene.clearance.ClearanceFigure`), which draws into each
member browser's own ``client.scene``:

- every ``add_*`` is made in each member's scene, and recorded (the call's arguments);
- the handle it returns (:class:`SharedHandle`) forwards an attribute set (a joint's pose,
  moved skeleton points, a toggle) to every member's handle, and records the new value;
- a browser that joins (:meth:`SharedScene.join`, once logged in) gets the record replayed:
  the whole current scene at once, as it is now;
- a browser that leaves (:meth:`SharedScene.leave`: logged out, timed out, closed) gets no
  more of it, and what it was sent is removed from its scene.

Every permitted browser sees the same live session; one lock orders drawing, joins and
leaves, so a joining browser never sees half a draw. Only viser's public API is used.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import trimesh
import viser

# A member browser that closes is left (SharedScene.leave) by the gate's disconnect callback, which
# viser calls after the connection closed: what was drawn in between is for a closed connection,
# and viser warns of each such message. Expected and harmless: not printed in the operator's terminal.
warnings.filterwarnings("ignore", r"Queued a \w+ on a closed connection", UserWarning)

INTERACTIVE = frozenset({"add_transform_controls", "add_3d_gui_container", "add_mesh_skinned"})
"""Not drawn through the live scene: their callbacks, GUI or bones belong to one browser."""
NODE_METHODS = frozenset(
    name
    for name, _ in inspect.getmembers(viser.SceneApi, inspect.isfunction)
    if name.startswith("add_") and name not in INTERACTIVE and name != "add_mesh_trimesh"
)
"""The ``SceneApi.add_*`` methods that make one named node with what the add call gives it."""
SCENE_METHODS = (
    "set_up_direction",
    "configure_default_lights",
    "configure_environment_map",
    "configure_fog",
    "set_background_image",
)
"""Scene-wide settings the live drawing makes (the last call of each is what a joiner gets)."""
_SIGNATURES = {m: inspect.signature(getattr(viser.SceneApi, m)) for m in (*NODE_METHODS, *SCENE_METHODS)}


def _normal(name: str) -> str:
    """viser's node name for ``name`` ("/a/b"; "a/b/" -> "/a/b")."""
    name = name.rstrip("/")
    return name if name.startswith("/") else "/" + name


def _kept(value: object) -> object:
    """A value as recorded: arrays copied (a caller may reuse its buffer, as viser assumes)."""
    return value.copy() if isinstance(value, np.ndarray) else value


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        return x.shape == y.shape and bool(np.array_equal(x, y))
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


@dataclass
class _Node:
    method: str
    kwargs: dict[str, Any]
    """The add call's arguments but the name, by parameter name; updated by attribute sets."""
    handle: SharedHandle
    extra: dict[str, Any] = field(default_factory=dict)
    """Attributes set on the handle that are no parameter of the add call (set after a replay)."""


class SharedHandle:
    """The live scene's handle of one node: what is set on it goes to every member's node.

    Reading an attribute gives the value last set or passed to the add call.
    """

    def __init__(self, scene: SharedScene, name: str, method: str) -> None:
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "_method", method)
        object.__setattr__(self, "_members", {})  # client id -> that browser's viser handle
        object.__setattr__(self, "removed", False)

    def __setattr__(self, attr: str, value: object) -> None:
        self._scene._set(self, attr, value)

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("_"):
            raise AttributeError(attr)
        return self._scene._get(self, attr)

    def remove(self) -> None:
        self._scene.remove_by_name(self.name)


class SharedScene:
    """The live scene over its member browsers (see the module's docstring).

    Used as SceneView's target (it has ``scene``, itself, and ``atomic()``); the node methods
    are those of :data:`NODE_METHODS` (``add_mesh_trimesh`` too, encoded once for all); the
    interactive ones (:data:`INTERACTIVE`) are an AttributeError.
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._members: dict[int, viser.ClientHandle] = {}
        self._nodes: dict[str, _Node] = {}  # in the order they were added: parents first
        self._settings: dict[str, dict[str, Any]] = {}
        self.scene = self

    def target(self) -> viser.ViserServer:
        """This scene as SceneView, ViserUrdf and OperatorView take a server (its ``scene`` and
        ``atomic()``; they call only what this class has: anything else is an AttributeError)."""
        return cast(viser.ViserServer, self)

    # --- members ---------------------------------------------------------------------------

    @property
    def member_ids(self) -> frozenset[int]:
        with self._lock:
            return frozenset(self._members)

    def join(self, client: viser.ClientHandle) -> None:
        """Draw the whole current scene into this browser's scene, and every change from now on."""
        with self._lock:
            if client.client_id in self._members:
                return
            with client.atomic():
                for method, kwargs in self._settings.items():
                    getattr(client.scene, method)(**kwargs)
                for name, node in self._nodes.items():
                    h = getattr(client.scene, node.method)(name, **node.kwargs)
                    for attr, value in node.extra.items():
                        setattr(h, attr, value)
                    node.handle._members[client.client_id] = h
            self._members[client.client_id] = client

    def leave(self, client_id: int) -> None:
        """Send this browser no more of the scene, and remove what it was sent from its scene."""
        with self._lock:
            client = self._members.pop(client_id, None)
            if client is None:
                return
            for node in self._nodes.values():
                node.handle._members.pop(client_id, None)
            tops = dict.fromkeys("/" + name.split("/")[1] for name in self._nodes)
            with client.atomic():
                for top in tops:  # a top node goes with its subtree (and viser's anchors in it)
                    client.scene.remove_by_name(top)

    # --- the SceneApi part the live drawing uses ---------------------------------------------

    @contextlib.contextmanager
    def atomic(self) -> Iterator[None]:
        """What is drawn inside reaches each member at once, and no join or leave comes between."""
        with self._lock, contextlib.ExitStack() as stack:
            for client in self._members.values():
                stack.enter_context(client.atomic())
            yield

    def __getattr__(self, attr: str) -> Callable[..., Any]:
        if attr in NODE_METHODS:
            return lambda name, *args, **kwargs: self._add(attr, name, args, kwargs)
        if attr in SCENE_METHODS:
            return lambda *args, **kwargs: self._setting(attr, args, kwargs)
        raise AttributeError(
            f"the live scene has no {attr!r} (it has {sorted(NODE_METHODS)} and {list(SCENE_METHODS)})"
        )

    def add_mesh_trimesh(self, name: str, mesh: trimesh.Trimesh, **kwargs: Any) -> SharedHandle:
        """As viser's (a GLB of the mesh), with the GLB encoded once for every member."""
        with io.BytesIO() as buffer:
            mesh.export(buffer, file_type="glb")
            return self._add("add_glb", name, (), {"glb_data": buffer.getvalue(), **kwargs})

    def get_handle_by_name(self, name: str) -> SharedHandle | None:
        with self._lock:
            node = self._nodes.get(_normal(name))
            return None if node is None else node.handle

    def remove_by_name(self, name: str) -> None:
        """Remove the node and its subtree from every member's scene (nothing if none such)."""
        name = _normal(name)
        with self._lock:
            gone = [n for n in self._nodes if n == name or n.startswith(name + "/")]
            for n in gone:
                object.__setattr__(self._nodes.pop(n).handle, "removed", True)
            for client in self._members.values():
                client.scene.remove_by_name(name)

    # --- recording and forwarding ------------------------------------------------------------

    def _bound(self, method: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> dict[str, Any]:
        bound = _SIGNATURES[method].bind(None, *args, **kwargs)  # None: the SceneApi's self
        out = dict(bound.arguments)
        out.pop("self", None)
        out.update(out.pop("_deprecated_kwargs", None) or {})
        return {k: _kept(v) for k, v in out.items()}

    def _setting(self, method: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
        with self._lock:
            self._settings[method] = recorded = self._bound(method, args, kwargs)
            for client in self._members.values():
                getattr(client.scene, method)(**recorded)

    def _add(self, method: str, name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> SharedHandle:
        name = _normal(name)
        with self._lock:
            recorded = self._bound(method, (name, *args), kwargs)
            recorded.pop("name")
            old = self._nodes.get(name)
            if old is not None:  # a same-name add replaces the node (viser's rule); its children stay
                object.__setattr__(old.handle, "removed", True)
            handle = SharedHandle(self, name, method)
            self._nodes[name] = _Node(method, recorded, handle)
            for cid, client in self._members.items():
                handle._members[cid] = getattr(client.scene, method)(name, **recorded)
            return handle

    def _set(self, handle: SharedHandle, attr: str, value: object) -> None:
        with self._lock:
            if handle.removed:
                raise RuntimeError(f"cannot set {attr!r} of the removed live node {handle.name!r}")
            node = self._nodes[handle.name]
            params = _SIGNATURES[node.method].parameters
            stored = node.kwargs if attr in params else node.extra
            if attr in stored and _same(stored[attr], value):
                return  # unchanged: nothing to send (viser would compare once per member)
            stored[attr] = _kept(value)
            for h in handle._members.values():
                setattr(h, attr, value)

    def _get(self, handle: SharedHandle, attr: str) -> Any:
        with self._lock:
            node = self._nodes.get(handle.name)
            if node is None or node.handle is not handle:
                raise AttributeError(f"the live node {handle.name!r} was removed")
            if attr in node.extra:
                return node.extra[attr]
            if attr in node.kwargs:
                return node.kwargs[attr]
            param = _SIGNATURES[node.method].parameters.get(attr)
            if param is not None and param.default is not inspect.Parameter.empty:
                return param.default
            raise AttributeError(f"the live node {handle.name!r} has no {attr!r}")
