"""``ptz3d serve``: the coverage-control tool as a web app (the 2026 paper's client-server tool, section 4.3).

:mod:`ptz3d.serve.state` is the server's state: one site in memory, the
cameras' pointing and their coverage, recomputed one moved camera at a time,
with undo, reset and save. Every client sees that one state.
"""
