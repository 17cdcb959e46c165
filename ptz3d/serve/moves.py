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
