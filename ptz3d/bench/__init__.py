"""The benchmarks behind ``ptz3d bench``, one module per kind.

* :mod:`ptz3d.bench.core`: visibility, one evaluation and a controller on a protocol scene; ALUL and acquisition;
* :mod:`ptz3d.bench.render`: mesh loading, rendering and panorama extraction (``--render``);
* :mod:`ptz3d.bench.scale`: box cities up to 2 km, evaluated and solved, tiled too (``--scale``);
* :mod:`ptz3d.bench.serve`: the web tool's server-side moves and views (``--serve``);
* :mod:`ptz3d.bench.serve_load`: the web tool with many clients at once (``--serve-load``), through
  :mod:`ptz3d.bench.viser_client`, a client of viser's own websocket protocol.
"""
