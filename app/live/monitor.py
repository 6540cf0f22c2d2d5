"""The cameras' health in a live session: which frames the engine gets, and what went
wrong, said once.

:class:`CameraMonitor` runs :class:`mocap.views.health.ViewHealth` on every camera's
frame of every slot (wrong size, blank, corrupt, frozen, dropped, unplugged, moved,
relit), keeps the scene-wide light level, and — fed the engine's diagnostics — notes
when the person leaves every view and comes back. Each fault is one
:class:`~mocap.views.health.Episode`; ``new_messages()`` words them for the HUD and the
summary ("12.4 s  camera h2 moved: turned by about 2.0 deg: recalibrate").
"""

from __future__ import annotations

import numpy as np

from mocap.views.health import Episode, HealthParams, ViewHealth

WORDS = {
    "drop": "dropped frames",
    "unplug": "stopped delivering",
    "freeze": "froze",
    "corrupt": "delivered a bad frame",
    "moved": "moved",
}


class CameraMonitor:
    """Args: rig: the cameras. plates: their background images. lost_after: frames
    the engine sees nobody before the person counts as gone."""

    def __init__(self, rig, plates: dict[str, np.ndarray], params: HealthParams | None = None,
                 lost_after: int = 3) -> None:
        self.params = params or HealthParams()
        self.views = {c.name: ViewHealth(c.name, plates[c.name], float(c.K[0, 0]),
                                         self.params, phase=i) for i, c in enumerate(rig)}
        self.episodes: list[Episode] = []  # scene-wide: light, leave
        self.gain = 1.0
        self._light: Episode | None = None
        self._lost = 0
        self._lost_since = 0.0
        self._away: Episode | None = None
        self.lost_after = lost_after
        self._seen: set[int] = set()

    def __call__(self, frames: dict, t: float) -> dict:
        """The frames the engine should use (None for a camera not fit now)."""
        out = {name: view.check(frames.get(name), t) for name, view in self.views.items()}
        gains = [v.gain for n, v in self.views.items() if out[n] is not None]
        if gains:
            self.gain = float(np.median(gains))
        change = abs(self.gain - 1.0)
        if self._light is None and change > self.params.light:
            self._light = Episode("light", None, t, f"light {self.gain - 1.0:+.0%}: the "
                                  f"frames are scaled back")
            self.episodes.append(self._light)
        elif self._light is not None and change < self.params.light / 2:
            self._light.until, self._light = t, None
        return out

    def person(self, seen: bool, t: float) -> None:
        """After the engine: was anyone tracked in this slot?"""
        if not seen:
            if self._lost == 0:
                self._lost_since = t
            self._lost += 1
            if self._lost == self.lost_after and self._away is None:
                self._away = Episode("leave", None, self._lost_since, "nobody in view")
                self.episodes.append(self._away)
            return
        self._lost = 0
        if self._away is not None:
            self._away.until, self._away = t, None

    def status(self, name: str) -> str:
        """What is wrong with a camera now ("" when nothing)."""
        v = self.views[name]
        return "moved" if v.moved is not None else (v.faults_now() or [""])[0]

    def all_episodes(self) -> list[Episode]:
        eps = list(self.episodes)
        for v in self.views.values():
            eps.extend(v.episodes)
        return sorted(eps, key=lambda e: e.t)

    def new_messages(self) -> list[str]:
        """Messages of the episodes begun since the last call, each said once."""
        eps = self.all_episodes()
        fresh = [e for e in eps if id(e) not in self._seen]
        self._seen = {id(e) for e in eps}
        return [message(e) for e in fresh]


def message(e: Episode) -> str:
    if e.camera is None:
        what = {"leave": "the person left every view", "light": "the light changed"}[e.type]
        return f"{e.t:6.1f} s  {what}" + (f" ({e.detail})" if e.detail else "")
    return f"{e.t:6.1f} s  camera {e.camera} {WORDS[e.type]}" + (
        f": {e.detail}" if e.detail else "")
