"""ptz3d.bench.viser_client against a real viser server on a loopback port: two clients, a slider and a dropdown.

Waits are on conditions (a value arrived, a callback ran), each bounded; the
only fixed bound is the 1 s a second client may take to see a move.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

viser = pytest.importorskip("viser")

from ptz3d.bench.viser_client import (  # noqa: E402
    Traffic,
    ViserClient,
    browser_value,
    camera_message,
    decode_frame,
    encode_message,
)

PAN = "Pan (deg)"
METHOD = "Method"
SOLVE = "Solve"
ECHO_S = 1.0  # seconds: the most a move may take to reach the other client


@pytest.fixture
def server():
    """A viser server with a pan slider and a method dropdown; ``server.moves`` collects what ``on_update`` saw."""
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    srv.moves = []
    srv.moved = threading.Condition()
    srv.pan = srv.gui.add_slider(PAN, min=-180.0, max=180.0, step=0.5, initial_value=10.0)
    srv.method = srv.gui.add_dropdown(METHOD, options=("greedy", "milp"), initial_value="greedy")
    srv.solve = srv.gui.add_button(SOLVE)

    def record(event) -> None:
        with srv.moved:
            srv.moves.append((event.target.label, event.target.value, event.client_id))
            srv.moved.notify_all()

    srv.pan.on_update(record)
    srv.method.on_update(record)
    srv.solve.on_click(record)
    srv.url = f"ws://127.0.0.1:{srv.get_port()}"
    yield srv
    srv.stop()


def wait_move(srv, label: str, value, timeout: float = 5.0) -> tuple:
    """The first (label, value, client_id) ``on_update`` saw with this label and value, waiting at most ``timeout``."""
    def seen():
        return next((m for m in srv.moves if m[0] == label and m[1] == value), None)

    with srv.moved:
        assert srv.moved.wait_for(seen, timeout), f"on_update never saw {label} = {value}: {srv.moves}"
        return seen()


@pytest.fixture
def clients(server):
    a, b = ViserClient(server.url, timeout=10.0), ViserClient(server.url, timeout=10.0)
    yield a, b
    a.close()
    b.close()


def test_both_clients_see_the_initial_gui(clients):
    for c in clients:
        c.wait_ready(5.0)
        gui = c.gui()
        assert gui[PAN]["type"] == "GuiSliderMessage" and gui[PAN]["value"] == 10.0
        assert (gui[PAN]["props"]["min"], gui[PAN]["props"]["max"]) == (-180.0, 180.0)
        assert gui[METHOD]["type"] == "GuiDropdownMessage" and gui[METHOD]["value"] == "greedy"
        assert tuple(gui[METHOD]["props"]["options"]) == ("greedy", "milp")


def test_a_slider_move_reaches_the_server_callback_and_the_other_client(server, clients):
    a, b = clients
    a.wait_ready(5.0)
    b.wait_ready(5.0)
    sent = a.set_value(PAN, 42.5)
    arrived = b.wait_update(PAN, after=sent, timeout=ECHO_S)
    assert b.value(PAN) == 42.5 and 0.0 < arrived - sent < ECHO_S
    label, value, client_id = wait_move(server, PAN, 42.5)
    assert isinstance(value, float) and server.pan.value == 42.5
    assert a.value(PAN) == 42.5  # the sender shows its own move; the server does not echo it back
    assert a.last_update_time(PAN) < sent


def test_a_whole_number_goes_as_a_browser_sends_it_and_the_server_casts_it(server, clients):
    a, b = clients
    a.wait_ready(5.0)
    b.wait_ready(5.0)
    sent = a.set_value(PAN, 30.0)  # on the wire as the integer 30, as a browser's msgpack writes it
    b.wait_update(PAN, after=sent, timeout=ECHO_S)
    assert wait_move(server, PAN, 30.0)[1] == 30.0 and isinstance(server.pan.value, float)


def test_a_dropdown_move_reaches_the_server_and_the_other_client(server, clients):
    a, b = clients
    a.wait_ready(5.0)
    b.wait_ready(5.0)
    sent = b.set_value(METHOD, "milp")
    a.wait_update(METHOD, after=sent, timeout=ECHO_S)
    assert a.value(METHOD) == "milp"
    assert wait_move(server, METHOD, "milp")[1] == "milp"


def test_a_click_reaches_the_button_callback(server, clients):
    a, _ = clients
    a.wait_ready(5.0)
    a.click(SOLVE)
    assert wait_move(server, SOLVE, True)[0] == SOLVE
    with pytest.raises(ValueError, match="not a button"):
        a.click(PAN)


def test_a_value_set_on_the_server_reaches_both_clients(server, clients):
    a, b = clients
    a.wait_ready(5.0)
    b.wait_ready(5.0)
    before = time.perf_counter()
    server.pan.value = -90.0
    for c in clients:
        c.wait_update(PAN, after=before, timeout=ECHO_S)
        assert c.value(PAN) == -90.0


def test_traffic_is_counted_and_every_message_reaches_the_hook(server):
    seen = []
    with ViserClient(server.url, timeout=10.0) as c:
        c.on_message(lambda kind, message: seen.append(kind))
        c.wait_ready(5.0)
        before = time.perf_counter()
        server.pan.value = 5.0
        c.wait_update(PAN, after=before, timeout=ECHO_S)
        t = c.traffic()
    assert isinstance(t, Traffic)
    assert t.frames_received >= 1 and t.bytes_received > 0 and t.messages_received >= 4
    assert t.received_by_type["GuiSliderMessage"] == 1 and t.received_by_type["ReplayDoneMessage"] == 1
    assert t.messages_sent >= 1 and t.bytes_sent > 0  # the viewport camera
    assert "GuiUpdateMessage" in seen  # a hook added after connect sees what comes later


def test_a_client_counts_as_connected_once_it_has_sent_its_camera(server):
    with ViserClient(server.url, timeout=10.0) as c:
        c.wait_ready(5.0)
        deadline = time.monotonic() + 5.0
        while not server.get_clients() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert len(server.get_clients()) == 1
        camera = next(iter(server.get_clients().values())).camera
        assert np.allclose(camera.position, (3.0, 3.0, 3.0))


def test_close_and_drop_end_the_connection_and_the_server_lets_go(server):
    left = threading.Event()
    gone: list[int] = []
    server.on_client_disconnect(lambda client: (gone.append(client.client_id), left.set()))
    clean, abrupt = ViserClient(server.url, timeout=10.0), ViserClient(server.url, timeout=10.0)
    clean.wait_ready(5.0)
    abrupt.wait_ready(5.0)
    clean.close()
    assert clean.closed and clean.close_code == 1000
    abrupt.drop()
    assert abrupt.closed and abrupt.close_code == 1006
    deadline = time.monotonic() + 5.0
    while len(gone) < 2 and time.monotonic() < deadline:
        left.wait(0.05)
    assert len(gone) == 2
    with pytest.raises(ConnectionError, match="closed"):
        clean.set_value(PAN, 1.0)
    clean.close()  # a second close does nothing


def test_a_wrong_version_is_refused_and_says_so(server):
    c = ViserClient(server.url, timeout=10.0, version="0.0.0")
    try:
        with pytest.raises(ConnectionError, match="Version mismatch"):
            c.wait_ready(5.0)
        assert c.close_code == 1002
    finally:
        c.close()


def test_an_unknown_label_names_the_labels_known(clients):
    a, _ = clients
    a.wait_ready(5.0)
    with pytest.raises(KeyError, match="Pan"):
        a.set_value("Zoom", 2.0)


def test_a_frame_round_trips_with_its_binary_buffers():
    import msgspec
    import zstandard

    points = np.arange(12, dtype=np.float32)
    inner = msgspec.msgpack.encode({"messages": [{"type": "PointCloudMessage", "points": {"__binary_index": 0, "dtype": "<f4"}}],
                                    "timestampSec": 1.5, "binaryBufferLengths": [points.nbytes]})
    packed = zstandard.ZstdCompressor(level=1).compress(inner)
    head = len(inner).to_bytes(8, "little") + len(packed).to_bytes(8, "little") + packed
    frame = head + b"\0" * (-len(head) % 8) + points.tobytes()
    decoded = decode_frame(frame)
    assert decoded.server_time == 1.5
    assert np.array_equal(decoded.messages[0]["points"], points)


def test_browser_values_and_messages():
    assert browser_value(30.0) == 30 and isinstance(browser_value(30.0), int)
    assert browser_value(np.float32(2.5)) == 2.5 and browser_value((1.0, 2.5)) == [1, 2.5]
    assert browser_value(True) is True and browser_value("milp") == "milp"
    with pytest.raises(ValueError, match="type"):
        encode_message({"uuid": "x"})


def test_the_camera_quaternion_turns_the_optical_axis_onto_the_look_at():
    m = camera_message(position=(0.0, -10.0, 0.0), look_at=(0.0, 0.0, 0.0))  # looking north, z up
    w, x, y, z = m["wxyz"]
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    assert np.allclose(rotation @ [0, 0, 1], [0, 1, 0], atol=1e-12)  # camera z forward -> world north
    assert np.allclose(rotation @ [1, 0, 0], [1, 0, 0], atol=1e-12)  # camera x right -> world east
    assert np.allclose(rotation @ [0, 1, 0], [0, 0, -1], atol=1e-12)  # camera y down -> world down
    with pytest.raises(ValueError, match="coincide"):
        camera_message(position=(1.0, 1.0, 1.0), look_at=(1.0, 1.0, 1.0))
