"""The web tool's move queue: a flood of slider events is merged into a few moves, the latest value wins."""

from __future__ import annotations

import threading
import time

from ptz3d.serve.moves import MoveQueue


def test_a_flood_is_merged_and_the_latest_value_of_each_key_wins():
    # Each apply takes 20 ms; 1,000 requests arrive as fast as a loop sends them (well under 20 ms in all
    # on any machine this runs on, at most a few moves' time). They cannot each get a move: the first is
    # applied alone, the rest merge into a handful, and the last values asked for are the ones applied.
    applied: list[dict] = []

    def apply(values):
        applied.append(dict(values))
        time.sleep(0.02)

    queue = MoveQueue(apply)
    try:
        for k in range(1000):
            queue.submit(pan=float(k))
            if k % 10 == 0:
                queue.submit(tilt=float(-k))
        assert queue.wait_idle(5.0)
        assert queue.requests == 1100 and len(queue.latencies) == 1100
        assert queue.moves == len(applied) < 100
        merged: dict = {}
        for values in applied:
            merged.update(values)
        assert merged == {"pan": 999.0, "tilt": -990.0}
        assert applied[-1]["pan"] == 999.0
        assert max(queue.latencies) < 5.0 and min(queue.latencies) >= 0.0
    finally:
        queue.close()


def test_requests_while_a_move_runs_wait_for_it_and_then_share_one_move():
    started, release = threading.Event(), threading.Event()
    applied: list[dict] = []

    def apply(values):
        applied.append(dict(values))
        started.set()
        release.wait(5.0)

    queue = MoveQueue(apply)
    try:
        queue.submit(pan=1.0)
        assert started.wait(5.0)
        queue.submit(pan=2.0)
        queue.submit(zoom=3.0)
        assert not queue.wait_idle(0.05)            # the first move still runs
        release.set()
        assert queue.wait_idle(5.0)
        assert applied == [{"pan": 1.0}, {"pan": 2.0, "zoom": 3.0}]
        assert queue.moves == 2 and len(queue.latencies) == 3
    finally:
        queue.close()


def test_close_applies_what_is_pending():
    applied: list[dict] = []
    queue = MoveQueue(lambda values: applied.append(dict(values)))
    queue.submit(pan=5.0)
    queue.close()
    assert applied and applied[-1] == {"pan": 5.0}


def test_on_idle_runs_after_the_moves_settle_and_not_while_requests_wait():
    # While requests keep arriving during each 10 ms apply, the worker is never idle between them; once the
    # flood stops, on_idle runs after the last move (the page then sends every client the settled sliders).
    events: list[str] = []

    def apply(values):
        events.append("move")
        time.sleep(0.01)

    queue = MoveQueue(apply, on_idle=lambda: events.append("idle"))
    try:
        for k in range(300):
            queue.submit(pan=float(k))
            time.sleep(0.0005)
        assert queue.wait_idle(5.0)
        assert events[-1] == "idle" and events[-2] == "move"
        assert events.count("idle") < events.count("move")
    finally:
        queue.close()


def test_the_event_throttle_passes_one_event_per_gap_and_always_the_last():
    # 200 events of one client on one slider, 1 ms apart, against a 20 ms gap: about one in 20 passes (the
    # first at once, then one per gap, each the latest held), and the very last value is passed after the gap.
    # Another client's event is not held behind them.
    import asyncio
    from types import SimpleNamespace

    from ptz3d.serve.moves import EventThrottle

    seen: list[tuple[str, float]] = []

    async def handler(client, message):
        seen.append((client, message.value))

    async def flood():
        throttle = EventThrottle(handler, gap=0.02)
        for k in range(200):
            await throttle.handle("A", SimpleNamespace(uuid="pan", value=float(k)))
            if k == 100:
                await throttle.handle("B", SimpleNamespace(uuid="pan", value=-1.0))
            await asyncio.sleep(0.001)
        await asyncio.sleep(0.05)
        return throttle

    throttle = asyncio.run(flood())
    from_a = [v for c, v in seen if c == "A"]
    assert ("B", -1.0) in seen
    assert from_a[0] == 0.0 and from_a[-1] == 199.0
    assert 3 <= len(from_a) <= 40 and throttle.passed == len(seen) and throttle.held >= 150
    assert from_a == sorted(from_a)
