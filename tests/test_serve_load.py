"""The web tool with 20 websocket clients (viser's own protocol), one flooding, one leaving mid-solve, Save under load.

The timing goals (a move's 95th percentile, convergence within 1 s) are `ptz3d bench --serve-load`'s,
measured in one run; this test checks what must hold whatever the machine: every client ends with the same
sliders, the flood is paced and merged, the solve a leaving client started finishes and
reaches the others, Save under load writes one complete set, and the server's memory does not run away.
"""

from __future__ import annotations

import pytest

from ptz3d.bench.serve_load import SLIDERS, run_serve_load


@pytest.mark.slow
def test_twenty_clients_a_flood_a_client_leaving_mid_solve_and_save_under_load(tmp_path):
    res = run_serve_load(out=tmp_path, clients=20, duration=6.0, flood_s=3.0, views=False, progress=lambda text: None)
    load, flood = res["load"], res["flood"]
    # The clients sent their pace; the server took most of it (a client whose thread fell behind catches up in a
    # burst, which the throttle paces: the last value of each burst is taken, as the convergence shows).
    assert load["sent"] >= 20 * 10 * 6 * 0.8 and load["requests"] >= load["sent"] * 0.5
    assert load["converged_s"] is not None and flood["converged_s"] is not None              # within 10 s at worst
    assert flood["flood_sent"] >= 1000                                                       # the flood did flood
    # The flood was paced (at most one event per slider every 20 ms from the flooder, 20 % slack) and merged.
    assert flood["requests"] <= flood["sent"] + 1.2 * len(SLIDERS) / 0.02 * 3.0
    assert flood["moves"] < flood["requests"]
    assert res["solve"]["finished"] and res["solve"]["others_saw_it"], res["solve"]
    assert res["save"]["complete"] and res["save"]["cameras"] == 4, res["save"]
    assert res["server_growth_mb"] < 100.0
