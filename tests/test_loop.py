import numpy as np
import pytest

from app.live.loop import Loop, ManualClock


def make_loop(cost_ms, frames_seen, realtime=True):
    clock = ManualClock()

    def capture(state):
        frames_seen.append(state.index)
        return {"i": state.index}

    def engine(state):
        clock.advance(cost_ms(state.index) / 1000)

    return Loop(15, clock, capture, engine=engine, realtime=realtime), clock


def test_on_budget_runs_every_frame_on_the_grid():
    seen = []
    loop, clock = make_loop(lambda i: 20.0, seen)
    stats = loop.run(frames=30)
    assert seen == list(range(30)) and stats.dropped == 0
    assert clock.now() == pytest.approx(29 / 15 + 0.020)
    np.testing.assert_allclose(stats.stage_ms["engine"], 20.0)


def test_slow_stage_drops_frames_and_keeps_the_clock():
    seen = []
    # every 10th frame takes 150 ms (more than two 66.7 ms slots)
    loop, clock = make_loop(lambda i: 150.0 if i % 10 == 0 else 10.0, seen)
    order = []
    loop.add_hook("before_frame", lambda s: order.append(("before", s.index)))
    loop.add_hook("after_engine", lambda s: order.append(("engine", s.index)))
    stats = loop.run(frames=60)
    assert stats.dropped > 0 and stats.frames + stats.dropped == 60
    assert 60 not in seen and all(b > a for a, b in zip(seen, seen[1:], strict=False))
    # no drift: the run ends within one frame of 60 slots, not 60 slots + the overruns
    assert clock.now() < 60 / 15 + 0.15
    assert stats.dropped == 6  # 150 ms ends inside the 3rd slot: one slot is skipped
    assert order[:2] == [("before", 0), ("engine", 0)]


def test_offline_never_drops():
    seen = []
    loop, _ = make_loop(lambda i: 150.0, seen, realtime=False)
    stats = loop.run(frames=10)
    assert seen == list(range(10)) and stats.dropped == 0


def test_unknown_hook_is_an_error():
    loop, _ = make_loop(lambda i: 1.0, [])
    with pytest.raises(ValueError, match="unknown hook"):
        loop.add_hook("after_render", print)
