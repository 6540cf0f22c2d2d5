"""Live capture and the 15 fps loop: capture sources (live cameras, take directories,
the virtual studio: ``capture``), the fixed-rate clock with its named hooks
(``loop``), one capture-to-physics session with its HUD and outputs (``session``:
what ``kickcap demo`` and ``kickcap play`` run), and per-camera analysis in separate
processes talking to the fusion (``distributed``).
"""
