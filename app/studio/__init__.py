"""The virtual studio: a rendered actor performs real motion-capture clips in front of
the calibrated virtual cameras of a rig (docs/design.md sections 1 and 8).

``Studio`` is the live source (``next_frames()``, ``backgrounds()``, ``truth``);
``write_take`` records one as a take directory. Modules: ``motion`` (DeepMimic clips),
``scripted`` (initial pose, sweep), ``program`` (clips in a row), ``skeleton`` (FK and
landmarks), ``actor`` and ``shapes`` (the body surface), ``room``, ``render``,
``projection`` and ``shaders`` (moderngl), ``noise``, ``scene`` (``configs/scene.yaml``),
``sheet`` (contact sheets). Importing this package does not open a GL context; a
``Studio`` does.
"""

from app.studio.studio import Studio
from app.take import write_take

__all__ = ["Studio", "write_take"]
