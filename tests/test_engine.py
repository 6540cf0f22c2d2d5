"""The whole engine on short studio sequences: images in, poses out, scored against the
studio's truth (which the engine never sees)."""

import os

import numpy as np
import pytest

from mocap.engine import Engine, EngineParams
from mocap.engine.workers import FeatureShare
from mocap.errors import InputError
from mocap.fusion import selection
from mocap.metrics import facing_from_shoulders, landmark_errors
from mocap.model import JOINTS, Body, J, Rig


def run_studio(program, frames, params=None, drop=None):
    from app.studio import Studio

    rig, body = Rig.load("configs/studio.yaml"), Body.default()
    with Studio(rig, body, program=program, seed=3) as st:
        engine = Engine(rig, body, st.backgrounds(), params)
        est, truth, diags = [], [], []
        for _ in range(frames):
            imgs = st.next_frames()
            if drop is not None:
                imgs[drop] = None
            est.append(engine.process(imgs).positions)
            truth.append(st.truth.positions.copy())
            diags.append(engine.diagnostics)
    return np.array(est), np.array(truth), diags


@pytest.fixture(scope="module")
def kick():
    return run_studio("kick", 36)


def test_kick_start_is_tracked(kick):
    est, truth, diags = kick
    err = landmark_errors(est, truth)
    med = {n: np.nanmedian(err[:, J[n]]) for n in JOINTS}
    for n in ("head", "l_hand", "r_hand", "l_foot", "r_foot"):
        assert med[n] < 60, (n, med[n])
    for n in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
        assert med[n] < 120, (n, med[n])
    assert np.isfinite(est).all(axis=2).mean() > 0.95
    assert not any(d.lost for d in diags)
    # the facing direction (across the hull's shoulder line) follows the truth's
    off = []
    for d, g in zip(diags, truth, strict=True):
        f = facing_from_shoulders(g)
        true_deg = np.degrees(np.arctan2(f[1], f[0]))
        off.append(abs((d.facing_deg - true_deg + 180) % 360 - 180))
    assert np.median(off) < 10 and np.max(off) < 40, off


def test_hand_in_front_of_the_torso_is_seen_by_top_and_side():
    """The paper's test: the left hand swept from the side across the front of the torso
    and back. While it is in front of the torso the front cameras cannot see it on the
    contour; the top camera and the lateral (side) camera still do."""
    est, truth, diags = run_studio("sweep", 62)
    rig = Rig.load("configs/studio.yaml")
    in_front = 0
    for p, g, d in zip(est, truth, diags, strict=True):
        f = facing_from_shoulders(g)
        left = np.cross([0, 0, 1.0], f)
        mid = 0.5 * (g[J["l_shoulder"]] + g[J["r_shoulder"]])
        lateral = (g[J["l_hand"]] - mid) @ left
        if lateral < 0.0:  # the left hand is right of the body's midline: across the torso
            in_front += 1
            assert np.isfinite(p[J["l_hand"]]).all()
            assert np.linalg.norm(p[J["l_hand"]] - g[J["l_hand"]]) < 0.06
            views = d.views["l_hand"]
            # seen by the top camera and by a side camera that sees the body from the side
            lateral_cams = [c.name for c in rig.by_role("side")
                            if abs(selection.horizontal(c.center - mid) @ f) < 0.7]
            assert "top" in views and set(views) & set(lateral_cams), (views, lateral_cams)
            assert d.hand_mode["l_hand"].startswith("top+side")
    assert in_front >= 10


def test_missing_camera_frame_is_fused_from_the_others():
    est, truth, diags = run_studio("kick", 18, drop="h2")
    err = landmark_errors(est, truth)
    assert np.nanmedian(err[:, J["head"]]) < 50
    assert "h2" not in diags[-1].records and np.isfinite(est[-1]).all()


def test_absent_person_gives_nan_and_then_reacquires():
    from app.studio import Studio

    rig, body = Rig.load("configs/studio.yaml"), Body.default()
    with Studio(rig, body, program="kick", seed=1) as st:
        plates = st.backgrounds()
        engine = Engine(rig, body, plates)
        for _ in range(3):
            pose = engine.process({k: v.copy() for k, v in plates.items()})
            assert np.isnan(pose.positions).all() and engine.diagnostics.lost
        for _ in range(4):
            pose = engine.process(st.next_frames())
        assert not engine.diagnostics.lost
        assert np.linalg.norm(pose["head"] - st.truth["head"]) < 0.05


def test_limb_methods_are_selectable_and_ik_is_the_baseline():
    with pytest.raises(ValueError, match="limb_method"):
        EngineParams(limb_method="magic")
    est, truth, diags = run_studio("kick", 12, EngineParams(limb_method="ik"))
    # the IK baseline is what the diagnostics carry as 'ik' too
    np.testing.assert_allclose(est[-1, J["l_elbow"]], diags[-1].ik[0])


def test_no_toe_tip_is_placed_below_the_floor():
    """``toe_floor`` holds the finished toe tips at or above it: on the studio's walk a
    toe tip triangulated below it without the hold (the case exists) is at it with the
    hold; the frames before that one are the same either way."""
    floor = EngineParams().toe_floor
    assert floor is not None and 0.0 <= floor <= 0.02
    with pytest.raises(InputError, match="toe_floor"):
        EngineParams(toe_floor=float("nan"))
    free, free_truth, _ = run_studio("walk", 30, EngineParams(toe_floor=None))
    held, _, _ = run_studio("walk", 30)
    feet = [J["l_foot"], J["r_foot"]]
    below = np.argwhere(free[:, feet, 2] < floor)
    assert len(below), "the walk's toe tips all stayed above the floor: no case to hold"
    assert np.nanmin(held[:, feet, 2]) >= floor
    first, foot = below[0]
    np.testing.assert_array_equal(held[:first], free[:first])
    assert held[first, feet[foot], 2] == floor
    np.testing.assert_array_equal(held[first, feet[foot], :2], free[first, feet[foot], :2])
    # (and nearer the truth's toe tip for it)
    truth_z = free_truth[first, feet[foot], 2]
    assert abs(held[first, feet[foot], 2] - truth_z) < abs(free[first, feet[foot], 2] - truth_z)


def test_trunk_from_the_hull_beats_the_papers_trunk():
    """The hull's trunk (default) against the paper's (centroids + top view), both on
    the same kick frames, the kick itself included (standing, both are as good):
    mid-shoulder and mid-hip nearer the truth."""
    with pytest.raises(ValueError, match="trunk"):
        EngineParams(trunk="magic")
    kick = run_studio("kick", 60)
    paper = run_studio("kick", 60, EngineParams(trunk="paper"))

    def trunk_error(run):
        est, truth, _ = run
        mid = lambda p, a, b: 0.5 * (p[:, J[a]] + p[:, J[b]])  # noqa: E731
        e = [np.linalg.norm(mid(est, f"l_{s}", f"r_{s}") - mid(truth, f"l_{s}", f"r_{s}"),
                            axis=1) for s in ("shoulder", "hip")]
        return np.nanmedian(np.concatenate(e))

    hull_err, paper_err = trunk_error(kick), trunk_error(paper)
    assert np.isfinite(paper[0]).all(axis=2).mean() > 0.9
    assert hull_err < 0.05 and hull_err < paper_err, (hull_err, paper_err)


def test_a_head_above_a_hull_that_lost_the_shirt_lifts_the_trunk(tmp_path):
    """Studio variety 12 (a tuning variety): a yellow shirt before a yellow wall. In
    the initial pose half the eight side views lose the shirt, the head and the arms,
    so the hull's trunk is the shorts, 0.4 m low, and the head is looked for (and not
    found) above it. The views that see the head agree on it well above the hull's
    top, where the views that lost it see background: the trunk goes up to it."""
    from app.matrix import Cell, render_cell
    from app.take import Take
    from mocap.model import Recording

    path = render_cell(Cell(12, "kick", 0.3, 0), tmp_path)  # as the matrix renders it
    take = Take.open(path)
    frames = list(take.frames())[:4]
    truth = [p.positions for p in Recording.load(path / "truth.jsonl").poses][:4]
    err = {}
    for above in (0.0, EngineParams().head_above):
        engine = Engine(take.rig, take.body, take.backgrounds,
                        EngineParams(head_above=above, processes=1))
        est = np.array([engine.process(f).positions for f in frames])
        e = np.linalg.norm(est - np.array(truth), axis=2)
        head = e[np.isfinite(e[:, J["head"]]), J["head"]]
        err[above] = (np.nanmedian(e[:, J["torso"]]),
                      np.median(head) if len(head) else np.inf, len(head) / len(e))
    # the failure class is there without it: the torso 0.43 m off, no head
    assert err[0.0][0] > 0.3 and err[0.0][2] < 0.5, err
    assert err[EngineParams().head_above][0] < 0.05, err  # (0.01)
    assert err[EngineParams().head_above][1] < 0.05, err  # (0.01)


def test_head_and_shoulders_stacked_over_a_lost_shirt_join_the_legs(tmp_path):
    """Studio variety 110 (a tuning variety): a grey-blue shirt before a wall of its
    colour, four side views and a top one. In two side views the shirt's lower half is
    lost and the head, shoulders and arms are a region of their own above the legs',
    too far for the near join: the largest region alone is the legs, and the hull's
    trunk the hips, 0.5-0.7 m off. Stacked over the legs across the band, the regions
    join and the initial pose's trunk is where it is."""
    from app.matrix import Cell, render_cell
    from app.take import Take
    from mocap.model import Recording
    from mocap.views import SilhouetteParams

    path = render_cell(Cell(110, "kick", 0.3, 0), tmp_path)  # as the matrix renders it
    take = Take.open(path)
    frames = list(take.frames())[:4]
    truth = np.array([p.positions for p in Recording.load(path / "truth.jsonl").poses][:4])
    torso = {}
    for gap in (0.0, SilhouetteParams().stack_gap):
        engine = Engine(take.rig, take.body, take.backgrounds, EngineParams(processes=1),
                        silhouette_params=SilhouetteParams(stack_gap=gap))
        est = np.array([engine.process(f).positions for f in frames])
        torso[gap] = np.linalg.norm(est - truth, axis=2)[:, J["torso"]]
        joined = [n for n, r in engine.diagnostics.records.items() if r.own_top is not None]
        assert bool(joined) == (gap > 0), (gap, joined)
    stacked = torso[SilhouetteParams().stack_gap]
    assert torso[0.0][0] > 0.3 and stacked[0] < 0.05, torso  # (0.65 -> 0.02)
    # (the next frames' trunk slides down the hull again: 0.19-0.27 against 0.47-0.68)
    assert np.median(stacked) < 0.5 * np.median(torso[0.0]), torso


def kick_frames(n):
    """The studio rig, body, plates and ``n`` kick frame sets, camera h2 missing in the
    seventh."""
    from app.studio import Studio

    rig, body = Rig.load("configs/studio.yaml"), Body.default()
    with Studio(rig, body, program="kick", seed=3) as st:
        bgs = st.backgrounds()
        frames = [st.next_frames() for _ in range(n)]
    frames[6] = {k: (None if k == "h2" else img) for k, img in frames[6].items()}
    return rig, body, bgs, frames


def test_engine_with_an_analysis_process_gives_the_same_poses():
    """processes=2 analyses every other side camera in a child process: the same poses
    bit for bit, the worker follows resets, and closing stops it."""
    rig, body, bgs, frames = kick_frames(14)
    one = Engine(rig, body, bgs, EngineParams(processes=1))
    with Engine(rig, body, bgs, EngineParams(processes=2)) as two:
        assert set(two.views.analyzers) == {"h1", "h3", "h4"}  # the rest in the child
        known = two.views.known_hull
        shared = []  # frames whose hull came sampled by both processes
        two.views.known_hull = lambda *a: shared.append(known(*a)) or shared[-1]
        for k, f in enumerate(frames):
            if k == 9:  # both forget the track
                one.reset()
                two.reset()
            a, b = one.process(f), two.process(f)
            np.testing.assert_array_equal(a.positions, b.positions)
            assert list(one.diagnostics.records) == list(two.diagnostics.records)
            tops = [e.diagnostics.records["top"] for e in (one, two)]  # the child's view
            np.testing.assert_array_equal(tops[0].mask, tops[1].mask)
            np.testing.assert_array_equal(tops[0].core, tops[1].core)
        assert sum(s is not None and len(s[0]) == 6 for s in shared) >= 10, shared
        worker = two.views.worker
        assert worker is not None
    assert two.views.worker is None and worker._proc is None


@pytest.mark.parametrize("share", [3, 6])
def test_a_sequence_segmented_ahead_gives_the_same_poses(share):
    """Engine.track with the analysis process segments every view of the next frame set
    while it fuses this one: the same poses and records as process() frame by frame
    (a missing camera and a reset included), with the child finding the features of
    the first ``share`` cameras (6: the top view's arm-free region too); a sequence left
    half way and a bad frame set spoil nothing before them, and process() goes on with
    the same process."""
    rig, body, bgs, frames = kick_frames(16)
    one = Engine(rig, body, bgs, EngineParams(processes=1))
    expected = []
    for k, f in enumerate(frames):
        if k == 9:
            one.reset()
        expected.append((one.process(f), one.diagnostics))
    with Engine(rig, body, bgs, EngineParams(processes=2)) as two:
        got, sent = [], []  # what the child sent: (camera, found, maxima, skin blobs)
        finishes = rig.names[:share]  # the cameras whose features the child finds

        def seen(collect):
            def collect_seen():
                records, finished = collect()
                assert finished == finishes
                sent.extend((r.camera, r.found, len(r.maxima), r.skin_blobs)
                            for r in records.values())
                return records, finished
            return collect_seen

        two.start_sequence()
        two.views.share = FeatureShare(len(rig), count=share, settle=10**9)  # held
        for frames_k, pose in two.track(frames[:9]):
            if len(got) == 0:
                two.views.segmenter.collect = seen(two.views.segmenter.collect)
            got.append((pose, two.diagnostics))
            assert frames_k is frames[len(got) - 1]
        # the child did the images' part and the first cameras' maxima and skin blobs;
        # the others' were found here
        assert sum(found for _, found, _, _ in sent) >= 40, sent
        assert all((blobs is not None) == (cam in finishes and found)
                   and (n > 0 or cam not in finishes or not found)
                   for cam, found, n, blobs in sent), sent
        two.reset()
        for _, pose in two.track(frames[9:12]):  # left half way: one set read ahead
            got.append((pose, two.diagnostics))
            if len(got) == 11:
                break
        got.append((two.process(frames[11]), two.diagnostics))
        bad = dict(frames[13], h4=np.zeros((10, 10, 3), np.uint8))
        with pytest.raises(ValueError, match=r"camera 'h4'"):
            for _, pose in two.track([frames[12], bad]):
                got.append((pose, two.diagnostics))
        assert len(got) == 13  # the set before the bad one was fused and given
        assert two.views.worker is None and two.views.segmenter is not None
        for (a, da), (b, db) in zip(expected, got, strict=False):
            np.testing.assert_array_equal(a.positions, b.positions)
            assert a.t == b.t and list(da.records) == list(db.records)
            for name, ra in da.records.items():
                rb = db.records[name]
                np.testing.assert_array_equal(ra.mask, rb.mask)
                assert ra.features.keys() == rb.features.keys()
                np.testing.assert_array_equal(ra.colour_hands, rb.colour_hands)
                for attr in ("core", "core_centroid", "axis"):  # the top view's
                    np.testing.assert_array_equal(getattr(ra, attr), getattr(rb, attr))
                assert rb.skin_blobs is None
            assert da.timings.keys() == db.timings.keys()
        segmenter = two.views.segmenter
    assert two.views.segmenter is None and segmenter._proc is None


def test_the_features_move_to_the_process_that_waits():
    """FeatureShare: the child takes the next camera's features while it waits longer
    for frame sets than they take, gives the last back while the caller waits longer
    on it than those take, and holds between (each decision over ``settle`` sets)."""
    costs = [0.002, 0.001, 0.001, 0.003]
    share = FeatureShare(4, settle=2)
    share.update(0.010, 0.0, costs)
    assert share.count == 0  # one frame set is not enough to judge
    share.update(0.010, 0.0, costs)
    assert share.count == 1
    for _ in range(6):  # the child waits 10 ms: it takes the rest, one by one
        share.update(0.010, 0.0005, costs)
    assert share.count == 4
    for _ in range(2):  # the caller waits 2 ms on it: less than the last one's 3 ms
        share.update(0.0005, 0.002, costs)
    assert share.count == 4
    for _ in range(2):  # 4 ms: the last camera's come back
        share.update(0.0005, 0.004, costs)
    assert share.count == 3
    for _ in range(20):  # the caller waits long: all come back, and no further
        share.update(0.0, 0.05, costs)
    assert share.count == 0


def test_a_frame_of_the_wrong_kind_is_refused_naming_its_camera():
    rig, body = Rig.load("configs/studio.yaml"), Body.default()
    w, h = rig.cameras[0].size
    plates = {c.name: np.full((h, w, 3), 120, np.uint8) for c in rig}
    engine = Engine(rig, body, plates)
    for bad in (np.full((h, w, 3), 120.0), np.full((h, w), 120, np.uint8),
                np.full((h // 2, w, 3), 120, np.uint8)):
        frames = {k: v.copy() for k, v in plates.items()}
        frames["h2"] = bad
        with pytest.raises(ValueError, match=r"camera 'h2'.*uint8"):
            engine.process(frames)
    assert np.isnan(engine.process(plates).positions).all()  # the engine still works


def test_a_script_without_a_main_guard_gets_an_error_not_a_hang(tmp_path):
    """An engine with an analysis process started from a script's top level: Python's
    spawned child imports the script again and fails as it starts. The script ends
    with an error that says what to do (it used to wait for ever), and leaks no
    shared memory."""
    import subprocess
    import sys
    from pathlib import Path

    script = tmp_path / "unguarded.py"
    script.write_text(
        "import numpy as np\n"
        "from mocap.engine import Engine, EngineParams\n"
        "from mocap.model import Body, Rig\n"
        "rig = Rig.load('configs/studio.yaml')\n"
        "bgs = {c.name: np.zeros((c.size[1], c.size[0], 3), np.uint8) for c in rig}\n"
        "Engine(rig, Body.default(), bgs, EngineParams(processes=2)).process(bgs)\n")
    root = Path(__file__).resolve().parents[1]
    run = subprocess.run([sys.executable, str(script)], cwd=root, capture_output=True,
                         text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(root)})
    assert run.returncode != 0
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("RuntimeError: the engine's analysis process exited")
    assert 'if __name__ == "__main__":' in last
    assert "leaked shared_memory" not in run.stderr


@pytest.mark.parametrize("bad", [-0.5, float("nan"), True, "1.4"])
def test_a_bad_trunk_elongation_is_refused_by_name(bad):
    with pytest.raises(InputError, match="trunk_elongation"):
        EngineParams(trunk_elongation=bad)
