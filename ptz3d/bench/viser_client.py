"""A WebSocket client that speaks viser 1.1.1's own protocol, so a load test can drive ``ptz3d serve`` without browsers.

:class:`ViserClient` connects as a browser tab does, keeps the GUI state the
server pushes (each component's uuid, label, value and props), moves a slider
or dropdown with the same message a browser sends, counts the traffic, and
disconnects cleanly (:meth:`ViserClient.close`) or abruptly
(:meth:`ViserClient.drop`, a tab that vanishes mid-solve). Its API is
synchronous: a background thread runs the asyncio websocket loop.

The protocol, as read in viser 1.1.1 (``viser/infra/_infra.py``,
``viser/client/src/WebsocketClientWorker.ts``, ``ControlPanel/Generated.tsx``):

* **Handshake.** A plain WebSocket upgrade on the page's own port, offering
  the single subprotocol ``viser-v<version>``. The server accepts any
  ``viser-v*`` subprotocol, then compares the version with its own and, on a
  mismatch, closes at once with code 1002 and the reason ``Version mismatch``.
* **Server to client.** One binary frame per *window* of messages (up to 128
  messages gathered over 1/60 s): ``[8 bytes] msgpack size, [8 bytes] zstd
  size`` (little-endian uint64), the zstd-compressed msgpack of
  ``{"messages": [...], "timestampSec": server perf_counter,
  "binaryBufferLengths": [...]}``, then the numpy buffers raw, each 8-byte
  aligned; a message holds ``{"__binary_index": i, "dtype": "<f4"}`` where an
  array was. Every message is a dict whose ``"type"`` is its class name in
  ``viser/_messages.py``.
* **Client to server.** One binary frame per message: the plain msgpack of the
  message dict, with its ``"type"`` (no header, no compression).
* **Replay.** On connect the server replays its persistent state (scene nodes,
  ``Gui*Message`` creations, later ``GuiUpdateMessage``) and marks the end of
  it with a ``ReplayDoneMessage``: :meth:`ViserClient.wait_ready` waits for it.
* **Registration.** The server counts a client as connected, runs
  ``on_client_connect`` and hands GUI events to ``on_update`` callbacks only
  after the client's first ``ViewerCameraMessage`` (its viewport camera). A
  browser sends one as soon as its canvas mounts; this client sends one on
  connect and again after the replay if the replay moved the initial camera.
  Without it a slider move still changes the server's value and reaches the
  other clients, but no ``on_update`` callback runs.
* **GUI components.** Created by ``GuiSliderMessage``, ``GuiDropdownMessage``
  and their kin: ``{"uuid", "value", "container_uuid", "props": {"label",
  "min", "max", "step", "options", ...}}``. Changed, in both directions, by
  ``GuiUpdateMessage {"uuid", "updates": {"value": v}}`` (``updates`` may also
  hold props). Removed by ``GuiRemoveMessage``.
* **A slider moving.** The browser sends ``GuiUpdateMessage`` with
  ``updates={"value": v}`` and shows ``v`` at once; the server casts ``v`` to
  the component's type, broadcasts it to every *other* client (never back to
  the sender) and runs the ``on_update`` callbacks. The browser throttles
  these sends to one per 50 ms (trailing edge kept); this client sends at
  once, so the caller sets the pace.
* **Keepalive.** The server pings every 20 s and drops a client that does not
  answer within 20 s; the websockets library answers while the loop runs.

Pitfalls: the server coalesces updates of one component that it has not sent
yet (a slow reader sees the latest value, not every value); a frame holds many
messages; ``on_message`` hooks run on the loop thread and must return quickly
(a hook that blocks for 20 s gets the client dropped); websockets' default 1
MiB frame limit is lifted (scene frames carry meshes and point clouds); the
server's ``GetRenderRequestMessage`` is not answered (no canvas), its
``LocalStorageGetItemRequestMessage`` is answered "not stored".

Times are ``time.perf_counter()`` seconds, comparable with the server's
``timestampSec`` when both run on one host.
"""

from __future__ import annotations

import asyncio
import dataclasses
import importlib.metadata
import logging
import math
import threading
import time
from collections import Counter
from typing import Any, Callable, NamedTuple

import msgspec.msgpack
import numpy as np
import websockets.asyncio.client
import websockets.exceptions
import zstandard

log = logging.getLogger(__name__)

SUBPROTOCOL_PREFIX = "viser-v"      # the handshake's subprotocol is this and the viser version
HEADER_BYTES = 16                   # two little-endian uint64 sizes before the zstd payload
BUFFER_ALIGNMENT = 8                # bytes: each binary buffer's offset in a frame is a multiple of this
VERSION_MISMATCH_CODE = 1002        # the close code of a rejected version
CAMERA_IMAGE_SIZE = (1280, 720)     # pixels (width, height) of the viewport this client reports

# viser's InitialCameraConfig defaults: world frame (z up), metres and radians.
DEFAULT_CAMERA: dict[str, Any] = {
    "position": (3.0, 3.0, 3.0), "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0),
    "fov": 75.0 * math.pi / 180.0, "near": 0.01, "far": 1000.0,
}
# The server's camera messages, each setting one field of the initial camera: type -> (message field, camera field).
_CAMERA_MESSAGES = {
    "SetCameraPositionMessage": ("position", "position"),
    "SetCameraLookAtMessage": ("look_at", "look_at"),
    "SetCameraUpDirectionMessage": ("position", "up_direction"),  # sic: viser names the up vector "position"
    "SetCameraFovMessage": ("fov", "fov"),
    "SetCameraNearMessage": ("near", "near"),
    "SetCameraFarMessage": ("far", "far"),
}


class Frame(NamedTuple):
    """One server frame, decoded."""

    messages: list[dict[str, Any]]  # in the server's order, each with its "type"; arrays as flat numpy views
    server_time: float  # the server's perf_counter when it encoded the frame, seconds


@dataclasses.dataclass(frozen=True)
class Traffic:
    """What one client received and sent so far, for a load report."""

    frames_received: int
    messages_received: int
    bytes_received: int  # whole frames, as they came off the socket (headers and binary buffers included)
    messages_sent: int
    bytes_sent: int
    received_by_type: dict[str, int]  # message type -> how many


def decode_frame(frame: bytes) -> Frame:
    """The messages of one server frame (the layout is in the module header).

    Each binary placeholder ``{"__binary_index": i, "dtype": d}`` becomes a
    read-only flat numpy view of dtype ``d`` into ``frame`` (viser sends no
    shape; the message's other fields say it).
    """
    if len(frame) < HEADER_BYTES:
        raise ValueError(f"a viser frame starts with a {HEADER_BYTES}-byte header; this one has {len(frame)} bytes")
    size = int.from_bytes(frame[0:8], "little")
    compressed = int.from_bytes(frame[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(frame[HEADER_BYTES:HEADER_BYTES + compressed], max_output_size=size)
    body = msgspec.msgpack.decode(payload)
    messages = body["messages"]
    lengths = body.get("binaryBufferLengths") or ()
    if lengths:
        offsets, offset = [], HEADER_BYTES + compressed
        for length in lengths:
            offset += -offset % BUFFER_ALIGNMENT
            offsets.append(offset)
            offset += length
        messages = [_with_arrays(m, frame, offsets, lengths) for m in messages]
    return Frame(messages, float(body.get("timestampSec", 0.0)))


def _with_arrays(value: Any, frame: bytes, offsets: list[int], lengths: list[int]) -> Any:
    """``value`` with every binary placeholder replaced by its numpy view into ``frame``."""
    if isinstance(value, dict):
        if "__binary_index" in value and "dtype" in value:
            i, dtype = value["__binary_index"], np.dtype(value["dtype"])
            return np.frombuffer(frame, dtype=dtype, count=lengths[i] // dtype.itemsize, offset=offsets[i])
        return {k: _with_arrays(v, frame, offsets, lengths) for k, v in value.items()}
    if isinstance(value, list):
        return [_with_arrays(v, frame, offsets, lengths) for v in value]
    return value


def encode_message(message: dict[str, Any]) -> bytes:
    """One client frame: the msgpack of ``message``, which names its ``"type"``."""
    if "type" not in message:
        raise ValueError(f"a viser message names its class in 'type'; this one has only {sorted(message)}")
    return msgspec.msgpack.encode(message)


def browser_value(value: Any) -> Any:
    """``value`` as a browser's msgpack encoder writes it: a JS number that is whole goes as an integer.

    ``30.0`` goes as ``30``, as a browser sends it; the server casts it back to
    the component's type. Tuples go as lists, numpy scalars as Python ones.
    """
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, (tuple, list, np.ndarray)):
        return [browser_value(v) for v in value]
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def camera_message(position=DEFAULT_CAMERA["position"], look_at=DEFAULT_CAMERA["look_at"],
                   up_direction=DEFAULT_CAMERA["up_direction"], fov: float = DEFAULT_CAMERA["fov"],
                   near: float = DEFAULT_CAMERA["near"], far: float = DEFAULT_CAMERA["far"],
                   image_size: tuple[int, int] = CAMERA_IMAGE_SIZE) -> dict[str, Any]:
    """The ``ViewerCameraMessage`` a browser sends for a viewport camera at ``position`` looking at ``look_at``.

    Parameters
    ----------
    position, look_at : (3,) float
        World frame (viser's, z up by default), metres.
    up_direction : (3,) float
        The world direction that shows as up in the viewport.
    fov : float
        Vertical field of view, radians.
    near, far : float
        Clipping distances, metres.
    image_size : (width, height) int
        The viewport in pixels.

    Returns
    -------
    dict
        The message; ``wxyz`` is the camera-to-world rotation of an OpenCV
        camera (x right, y down, z forward), as viser wants it.
    """
    eye, target, up = (np.asarray(v, dtype=float) for v in (position, look_at, up_direction))
    forward = target - eye
    if not np.linalg.norm(forward) > 0:
        raise ValueError(f"camera position {tuple(eye)} and look_at {tuple(target)} coincide; give a look_at elsewhere")
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:  # looking along the up direction: any right will do
        right = np.cross(forward, [1.0, 0.0, 0.0] if abs(forward[0]) < 0.9 else [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return {
        "type": "ViewerCameraMessage", "wxyz": _quaternion_wxyz(np.column_stack([right, down, forward])),
        "position": [float(v) for v in eye], "fov": float(fov), "near": float(near), "far": float(far),
        "image_height": int(image_size[1]), "image_width": int(image_size[0]),
        "look_at": [float(v) for v in target], "up_direction": [float(v) for v in up],
    }


def _quaternion_wxyz(rotation: np.ndarray) -> list[float]:
    """The unit quaternion (w, x, y, z), w >= 0, of a (3, 3) rotation matrix (viser's order; scipy's is x, y, z, w)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    q = [w, x, y, z] if w >= 0 else [-w, -x, -y, -z]
    return [float(v) for v in q]


class ViserClient:
    """One browser-less client of a viser server: its GUI state, its moves, its traffic.

    Parameters
    ----------
    url : str
        The server's websocket address, ``ws://host:port``, or the page's ``http://host:port/``.
    timeout : float
        Seconds to open the connection, and the default wait of the ``wait_*`` methods and of a send.
    version : str, optional
        The viser version to announce; the installed viser's by default (the server refuses any other).

    Notes
    -----
    Thread-safe: the methods may be called from any thread; the state they
    read is updated by the client's own thread as frames arrive.
    """

    def __init__(self, url: str, timeout: float = 30.0, version: str | None = None):
        """Connect, announce a viewport camera (which registers the client with the server), start receiving.

        ``url`` : the server's ``ws://`` address, or the page's ``http://`` one (the websocket is on its port).
        """
        self.url = "ws" + url[len("http"):] if url.startswith(("http://", "https://")) else url
        self.timeout = timeout
        self.version = version or importlib.metadata.version("viser")
        self._cond = threading.Condition()
        self._components: dict[str, dict[str, Any]] = {}  # uuid -> {"uuid", "type", "label", "input", "value", "props", "time"}
        self._hooks: list[Callable[[str, dict[str, Any]], None]] = []
        self._camera = dict(DEFAULT_CAMERA)
        self._camera_moved = False
        self._ready = False
        self._closed = False
        self._close_code: int | None = None
        self._close_reason = ""
        self._error: BaseException | None = None
        self._frames = self._messages = self._bytes = self._sent = self._sent_bytes = 0
        self._by_type: Counter[str] = Counter()
        self._ws: websockets.asyncio.client.ClientConnection | None = None
        self._receiver: asyncio.Task | None = None
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name=f"viser-client {url}", daemon=True)
        self._thread.start()
        try:
            asyncio.run_coroutine_threadsafe(self._open(), self._loop).result(timeout)
        except BaseException as e:
            self._stop_loop()
            raise ConnectionError(f"could not connect to the viser server at {url}: {e!r}") from e

    # ---- what the server pushed

    def wait_ready(self, timeout: float | None = None, labels: tuple[str, ...] = ()) -> None:
        """Wait until the server's replay of its state has arrived (its ``ReplayDoneMessage``) and each of ``labels`` is known.

        ``labels`` covers a GUI the server builds per client in
        ``on_client_connect``: that arrives on its own, after registration.
        Raises ``TimeoutError``, or ``ConnectionError`` if the connection closed first (a version mismatch included).
        """
        def ready() -> bool:
            known = {c["label"] for c in self._components.values()}
            return self._ready and all(label in known for label in labels)

        self._wait(ready, timeout, f"the server's initial GUI state{' with ' + ', '.join(labels) if labels else ''}")

    def gui(self) -> dict[str, dict[str, Any]]:
        """Each labelled input (slider, dropdown, button, ...): label -> ``{"uuid", "type", "value", "props"}``, as the page shows it.

        ``type`` is the creating message's name (``GuiSliderMessage``,
        ``GuiDropdownMessage``, ...); ``props`` holds ``min``, ``max``,
        ``step``, ``options`` and the like. Folders and tabs, which have no
        value, are left out. Of two inputs with one label, the later one.
        """
        with self._cond:
            return {c["label"]: {"uuid": c["uuid"], "type": c["type"], "value": c["value"], "props": dict(c["props"])}
                    for c in self._components.values() if c["input"] and isinstance(c["label"], str)}

    def value(self, label: str) -> Any:
        """The value component ``label`` (or uuid) shows: the latest the server pushed, or this client's own later move.

        The server never echoes a client's move back to it, so, as in a
        browser, :meth:`set_value` shows the new value at once.
        """
        with self._cond:
            return self._component(label)["value"]

    def last_update_time(self, label: str) -> float:
        """``perf_counter`` when the server's latest value of component ``label`` (or uuid) arrived.

        That is its creation or its latest ``GuiUpdateMessage`` that held a value (an update of props only does not count).
        """
        with self._cond:
            return self._component(label)["time"]

    def wait_update(self, label: str, after: float, timeout: float | None = None) -> float:
        """Wait for a server value of component ``label`` that arrives later than ``after`` (a ``perf_counter``); its arrival time.

        With ``after`` the time :meth:`set_value` returned on another client,
        the difference is the move's round trip through the server.
        """
        self._wait(lambda: self._known(label) and self._component(label)["time"] > after, timeout,
                   f"a value of {label!r} from the server")
        return self.last_update_time(label)

    def on_message(self, callback: Callable[[str, dict[str, Any]], None]) -> Callable[[str, dict[str, Any]], None]:
        """Call ``callback(type_name, message)`` for every message decoded from now on, in order; returns it (a decorator).

        It runs on the client's thread after the GUI state took the message
        in; it must be quick (a hook that blocks stalls the connection). An exception it raises is logged, not raised.
        """
        with self._cond:
            self._hooks.append(callback)
        return callback

    def traffic(self) -> Traffic:
        """What this client received and sent so far."""
        with self._cond:
            return Traffic(self._frames, self._messages, self._bytes, self._sent, self._sent_bytes, dict(self._by_type))

    @property
    def closed(self) -> bool:
        """Whether the connection has ended (closed, dropped, or by the server)."""
        with self._cond:
            return self._closed

    @property
    def close_code(self) -> int | None:
        """The close code the connection ended with (1000 a clean close, 1002 a version mismatch), None while open."""
        with self._cond:
            return self._close_code

    # ---- what the client does

    def set_value(self, label: str, value: Any) -> float:
        """Move component ``label`` (or uuid) to ``value`` as a browser does; the ``perf_counter`` when the message went out.

        The message is ``GuiUpdateMessage {"uuid", "updates": {"value": value}}``.

        Sent at once (a browser throttles to one per 50 ms). The value is not
        checked against the slider's range or the dropdown's options: the
        server takes what a browser would send.
        """
        with self._cond:
            component = self._component(label)
            component["value"] = value
            uuid = component["uuid"]
        return self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": browser_value(value)}})

    def click(self, label: str) -> float:
        """Press button ``label`` (or uuid) as a browser does (a ``GuiUpdateMessage`` of value true); the ``perf_counter`` when it went out."""
        with self._cond:
            component = self._component(label)
            if component["type"] != "GuiButtonMessage":
                raise ValueError(f"{label!r} is a {component['type']}, not a button; move it with set_value")
            uuid = component["uuid"]
        return self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}})

    def send(self, message: dict[str, Any]) -> float:
        """Send any client message (a dict naming its ``"type"``); the ``perf_counter`` when it went out."""
        data = encode_message(message)
        with self._cond:
            if self._closed:
                raise ConnectionError(f"the connection to {self.url} is closed ({self._why_closed()})")
        return asyncio.run_coroutine_threadsafe(self._send(data), self._loop).result(self.timeout)

    def close(self) -> None:
        """Disconnect cleanly (a close handshake, code 1000) and stop the client's thread; a second call does nothing."""
        if self._thread.is_alive():
            try:
                asyncio.run_coroutine_threadsafe(self._close(), self._loop).result(self.timeout)
            finally:
                self._stop_loop()

    def drop(self) -> None:
        """Drop the connection abruptly, as a tab that vanishes: the socket is cut with no close frame (the server sees 1006)."""
        if self._thread.is_alive():
            try:
                asyncio.run_coroutine_threadsafe(self._abort(), self._loop).result(self.timeout)
            finally:
                self._stop_loop()

    def __enter__(self) -> ViserClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- the loop's side

    async def _open(self) -> None:
        self._ws = await websockets.asyncio.client.connect(
            self.url, subprotocols=[websockets.Subprotocol(SUBPROTOCOL_PREFIX + self.version)],
            max_size=None, compression=None, open_timeout=self.timeout)
        try:
            await self._send(encode_message(camera_message(**self._camera)))
        except websockets.exceptions.ConnectionClosed:
            pass  # refused right after the upgrade (a version mismatch): the receiver records why, wait_ready says it
        self._receiver = asyncio.get_running_loop().create_task(self._receive())

    async def _receive(self) -> None:
        assert self._ws is not None
        try:
            async for frame in self._ws:
                arrived = time.perf_counter()
                if isinstance(frame, str):
                    raise ValueError("a viser server sends binary frames; this one was text")
                messages = decode_frame(frame).messages
                self._take(messages, len(frame), arrived)
                for message in messages:
                    await self._answer(message)
        except websockets.exceptions.ConnectionClosed:
            pass
        except Exception as e:  # a frame this client cannot read: stop, and say why in the next wait
            log.exception("viser client %s: cannot read a frame", self.url)
            self._error = e
            self._ws.transport.abort()
        finally:
            with self._cond:
                self._closed = True
                self._close_code = self._ws.close_code
                self._close_reason = self._ws.close_reason or ""
                self._cond.notify_all()

    def _take(self, messages: list[dict[str, Any]], size: int, arrived: float) -> None:
        """Fold one frame's messages into the GUI state and the counts, then call the hooks."""
        with self._cond:
            self._frames += 1
            self._bytes += size
            self._messages += len(messages)
            for message in messages:
                self._apply(message, arrived)
            self._cond.notify_all()
            hooks = tuple(self._hooks)
        for message in messages:
            for hook in hooks:
                try:
                    hook(message["type"], message)
                except Exception:
                    log.exception("viser client %s: on_message hook failed on a %s", self.url, message["type"])

    def _apply(self, message: dict[str, Any], arrived: float) -> None:
        """One server message's effect on the GUI state (the lock held)."""
        kind = message["type"]
        self._by_type[kind] += 1
        if kind == "GuiUpdateMessage":
            component = self._components.get(message["uuid"])
            if component is None:
                return
            updates = message["updates"]
            for key, v in updates.items():
                if key == "value":
                    component["value"] = v
                    component["time"] = arrived
                else:
                    component["props"][key] = v
                    if key == "label":
                        component["label"] = v
        elif kind.startswith("Gui") and "uuid" in message and "container_uuid" in message and "props" in message:
            props = dict(message["props"])
            self._components[message["uuid"]] = {"uuid": message["uuid"], "type": kind, "label": props.get("label"),
                                                 "input": "value" in message, "value": message.get("value"),
                                                 "props": props, "time": arrived}
        elif kind == "GuiRemoveMessage":
            self._components.pop(message["uuid"], None)
        elif kind == "ResetGuiMessage":
            self._components.clear()
        elif kind == "ReplayDoneMessage":
            self._ready = True
        elif kind in _CAMERA_MESSAGES:
            field, key = _CAMERA_MESSAGES[kind]
            self._camera[key] = message[field]
            self._camera_moved = True

    async def _answer(self, message: dict[str, Any]) -> None:
        """What a browser sends back to a server message: the camera after the replay moved it, "not stored" for a local-storage read."""
        kind = message["type"]
        reply = None
        if kind == "ReplayDoneMessage" and self._camera_moved:
            reply = camera_message(**self._camera)
        elif kind == "LocalStorageGetItemRequestMessage":
            reply = {"type": "LocalStorageGetItemResponseMessage", "value": None, "error": None,
                     "request_uuid": message["request_uuid"]}
        if reply is not None:
            await self._send(encode_message(reply))

    async def _send(self, data: bytes) -> float:
        """Send one frame and count it; the ``perf_counter`` just before it went to the socket."""
        assert self._ws is not None
        sent = time.perf_counter()
        await self._ws.send(data)
        with self._cond:
            self._sent += 1
            self._sent_bytes += len(data)
        return sent

    async def _close(self) -> None:
        if self._ws is not None:
            await self._ws.close()
        if self._receiver is not None:
            await self._receiver

    async def _abort(self) -> None:
        if self._ws is not None:
            self._ws.transport.abort()
        if self._receiver is not None:
            await self._receiver

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(self.timeout)
        if not self._thread.is_alive():
            self._loop.close()

    # ---- helpers (the lock held)

    def _known(self, label: str) -> bool:
        return label in self._components or any(c["label"] == label for c in self._components.values())

    def _component(self, label: str) -> dict[str, Any]:
        """The component with uuid or label ``label``, an input before a folder of the same label.

        A KeyError names the labels known, or the uuids to choose from when two inputs share the label.
        """
        if label in self._components:
            return self._components[label]
        found = [c for c in self._components.values() if c["label"] == label]
        if len(found) > 1:
            found = [c for c in found if c["input"]] or found
        if len(found) == 1:
            return found[0]
        if found:
            raise KeyError(f"{len(found)} GUI components are labelled {label!r}; pass one of their uuids: "
                           f"{', '.join(c['uuid'] for c in found)}")
        labels = sorted(c["label"] for c in self._components.values() if isinstance(c["label"], str))
        raise KeyError(f"no GUI component labelled {label!r}; the server has shown {labels or 'none yet (wait_ready first)'}")

    def _wait(self, condition: Callable[[], bool], timeout: float | None, what: str) -> None:
        """Wait for ``condition`` (read under the lock); TimeoutError, or ConnectionError once the connection is closed."""
        timeout = self.timeout if timeout is None else timeout
        with self._cond:
            done = self._cond.wait_for(lambda: condition() or self._closed, timeout)
            if done and condition():
                return
            if self._closed:
                raise ConnectionError(f"the connection to {self.url} closed before {what} came ({self._why_closed()})")
            raise TimeoutError(f"{what} did not come from {self.url} within {timeout:g} s")

    def _why_closed(self) -> str:
        if self._error is not None:
            return f"unreadable frame: {self._error!r}"
        if self._close_code == VERSION_MISMATCH_CODE:
            return f"refused: {self._close_reason}; this client announced viser {self.version}"
        return f"code {self._close_code}{': ' + self._close_reason if self._close_reason else ''}"
