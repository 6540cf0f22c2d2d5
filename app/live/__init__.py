"""Live capture and the 15 fps loop: capture sources (live cameras, take directories,
the virtual studio: ``capture``), the fixed-rate clock with its named hooks
(``loop``), one capture-to-physics session with its HUD and outputs (``session``:
what ``kickcap demo`` and ``kickcap play`` run). The camera cluster (one process per
camera, on any machine) is :mod:`app.nodes`.
"""
