"""Slider moves merged while one is applied, so that a flood of events costs what the last of them costs.

viser runs each slider event's callback in its thread pool as it arrives. A
move recomputes a camera and redraws it (tens of milliseconds); a browser
dragging a slider sends far more events than that, and a client may send a
thousand a second. Applied one by one they queue, and every other client's
move waits behind them. :class:`MoveQueue` instead keeps the latest value of
each slider asked for since the last move began, and one worker thread
applies them together: the queue is never longer than one move, whoever
floods it. It also keeps how long each request waited until the move that
included it was drawn (``ptz3d bench --serve-load`` reports them).
:class:`EventThrottle` paces each client's events before viser handles them,
as a browser paces its own, so a flood does not cost a decode, a broadcast
and a callback per event either.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Callable


class MoveQueue:
    """The latest value of each key asked for, applied together by one worker thread.

    ``apply(values)`` : applies ``{key: value}`` (a camera's pan, tilt or zoom); it runs in the
    worker thread, one call at a time, and must not raise (it is told every request merged in it).
    ``on_idle()`` : called in the worker after a move when no request is left (the moves have settled).
    ``history`` : how many request latencies to keep.
    """

    def __init__(self, apply: Callable[[dict], None], name: str = "ptz3d-moves", history: int = 100_000,
                 on_idle: Callable[[], None] | None = None):
        self._apply = apply
        self._on_idle = on_idle
        self._pending: dict = {}
        self._arrived: list[float] = []
        self._cond = threading.Condition()
        self._busy = False
        self._closing = False
        self.requests = 0                                     # requests submitted
        self.moves = 0                                        # applies made (each merged one or more requests)
        self.latencies: collections.deque[float] = collections.deque(maxlen=history)  # seconds, arrival to drawn
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, **values) -> None:
        """Ask for ``values``; merged with the others not applied yet (the latest of each key wins)."""
        with self._cond:
            self._pending.update(values)
            self._arrived.append(time.perf_counter())
            self.requests += 1
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._pending and not self._closing:
                    self._cond.wait()
                if not self._pending:
                    return
                values, arrived = self._pending, self._arrived
                self._pending, self._arrived, self._busy = {}, [], True
            try:
                self._apply(values)
                with self._cond:
                    settled = not self._pending
                if settled and self._on_idle is not None:
                    self._on_idle()
            finally:
                done = time.perf_counter()
                with self._cond:
                    self.latencies.extend(done - t for t in arrived)
                    self.moves += 1
                    self._busy = False
                    self._cond.notify_all()

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until every request submitted so far is applied; whether it was within ``timeout`` seconds."""
        end = time.monotonic() + timeout
        with self._cond:
            while self._pending or self._busy:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def close(self) -> None:
        """Apply what is pending, then stop the worker."""
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        self._thread.join(timeout=30.0)


class EventThrottle:
    """At most one GUI event per client and component every ``gap`` seconds, the latest kept (a browser's pace).

    A browser sends a slider's moves at most every 50 ms; a client that sends
    more is not a browser, and each of its events would cost the server a
    decode, a broadcast to every other page and a callback. ``handle(client,
    message)`` replaces viser's handler of ``GuiUpdateMessage``: an event
    within ``gap`` of the last one passed for its (client, component) waits,
    and a later one replaces it; the one left is passed when the gap is over
    (trailing edge), so the last value always arrives. ``passed`` and
    ``held`` count them (a held event that is then passed counts in both).
    """

    def __init__(self, handler, gap: float = 0.02):
        import asyncio

        self._handler, self._gap = handler, gap
        self._asyncio = asyncio
        self._last: dict[tuple, float] = {}
        self._waiting: dict[tuple, object] = {}
        self.passed = 0
        self.held = 0

    async def handle(self, client_id, message) -> None:
        key = (client_id, message.uuid)
        now = time.monotonic()
        if key in self._waiting or now - self._last.get(key, -1e9) < self._gap:
            if key not in self._waiting:
                self._asyncio.get_running_loop().call_later(self._last[key] + self._gap - now, self._release, key)
            self._waiting[key] = message                  # the latest wins; an earlier held one is dropped
            self.held += 1
            return
        self._last[key] = now
        self.passed += 1
        await self._handler(client_id, message)

    def _release(self, key) -> None:
        message = self._waiting.pop(key, None)
        if message is not None:
            self._last[key] = time.monotonic()
            self.passed += 1
            self._asyncio.get_running_loop().create_task(self._handler(key[0], message))

    def forget(self, client_id) -> None:
        """Drop a disconnected client's state."""
        for key in [k for k in self._last if k[0] == client_id]:
            self._last.pop(key, None)
            self._waiting.pop(key, None)
