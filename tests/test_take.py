"""Take directories: written by the studio, read back intact, clear errors."""

import shutil

import cv2
import numpy as np
import pytest

from app.cli import main
from app.studio import Studio, write_take
from app.take import Take, TakeError
from mocap.model import Body, Rig

SECONDS = 0.4  # 6 frames at 15 fps


@pytest.fixture(scope="module")
def rig():
    return Rig.load("configs/studio.yaml").subset(["h2", "top"])


@pytest.fixture(scope="module")
def recorded(rig, tmp_path_factory):
    """A PNG take and an MP4 take of the same studio session, plus what was rendered."""
    root = tmp_path_factory.mktemp("takes")
    with Studio(rig, Body.default(), program="sweep", seed=2) as studio:
        write_take(root / "png", studio, SECONDS, frames_png=True, progress=False)
    with Studio(rig, Body.default(), program="sweep", seed=2) as studio:
        plates = studio.backgrounds()
        frames, truth = [], []
        for _ in range(int(SECONDS * rig.fps)):
            frames.append(studio.next_frames())
            truth.append(studio.truth)
        write_take(root / "mp4", studio, SECONDS, frames_png=False, progress=False)
    return root, plates, frames, truth


def test_png_take_reads_back_exactly(recorded, rig):
    root, plates, frames, truth = recorded
    take = Take.open(root / "png")
    assert take.rig.names == rig.names and take.rig.fps == rig.fps
    np.testing.assert_array_equal(take.rig["h2"].K, rig["h2"].K)
    assert take.body == Body.default()
    assert len(take) == len(frames) == 6
    for name in rig.names:
        np.testing.assert_array_equal(take.backgrounds[name], plates[name])
    got = list(take.frames())
    assert len(got) == len(frames)
    for a, b in zip(got, frames, strict=True):
        for name in rig.names:
            np.testing.assert_array_equal(a[name], b[name])
    assert take.truth.header["source"] == "kickcap.studio" and take.truth.fps == rig.fps
    for a, b in zip(take.truth.poses, truth, strict=True):
        assert a.frame == b.frame and a.t == pytest.approx(b.t, abs=1e-6)
        np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)


def test_mp4_take_has_every_frame_at_good_quality(recorded, rig):
    root, _, frames, _ = recorded
    take = Take.open(root / "mp4")
    got = list(take.frames())
    assert len(got) == len(frames)
    for a, b in zip(got, frames, strict=True):
        for name in rig.names:
            assert a[name].shape == b[name].shape
            assert cv2.PSNR(a[name], b[name]) > 28


def test_take_errors_name_the_file_and_field(recorded, tmp_path):
    root = recorded[0]
    bad = tmp_path / "bad"
    shutil.copytree(root / "png", bad)
    small = cv2.resize(cv2.imread(str(bad / "background" / "top.png")), (320, 240))
    cv2.imwrite(str(bad / "background" / "top.png"), small)
    with pytest.raises(
        TakeError,
        match=r"background/top\.png: frame size 320x240 does not "
        r"match rig\.yaml camera 'top' field 'size' \[640, 480\]",
    ):
        Take.open(bad)
    shutil.rmtree(bad / "background")
    shutil.rmtree(bad / "frames" / "top")
    with pytest.raises(TakeError, match="camera 'top' has neither video/top.mp4 nor frames/top/"):
        Take.open(bad)
    # A video whose frames are not the rig's size.
    (bad / "video").mkdir()
    vw = cv2.VideoWriter(
        str(bad / "video" / "top.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 15, (320, 240)
    )
    vw.write(np.zeros((240, 320, 3), np.uint8))
    vw.release()
    with pytest.raises(TakeError, match=r"video/top\.mp4: frame size 320x240 .* field 'size'"):
        Take.open(bad)
    with pytest.raises(TakeError, match="not a take directory"):
        Take.open(tmp_path / "nowhere")


def test_studio_command_writes_a_take_and_a_sheet(tmp_path, rig, capsys):
    rig_path = tmp_path / "rig.yaml"
    rig.subset(["h2"]).save(rig_path)
    out, sheet = tmp_path / "take", tmp_path / "sheet.png"
    argv = [
        "studio",
        "--program",
        "kick,walk",
        "--seconds",
        "0.2",
        "--rig",
        str(rig_path),
        "--out",
        str(out),
        "--frames",
        "--sheet",
        str(sheet),
        "--at",
        "1.0",
        "--quiet",
        "--no-initial-pose",
        "--seed",
        "4",
    ]
    assert main(argv) == 0
    take = Take.open(out)
    assert len(take) == 3 and take.truth.header["program"] == "kick,walk"
    assert take.truth.header["seed"] == 4
    img = cv2.imread(str(sheet))
    assert img.shape == (480, 640, 3)
    assert main(["studio", "--motion", "moonwalk", "--bench", "1", "--rig", str(rig_path)]) == 1
    assert "unknown motion 'moonwalk'" in capsys.readouterr().err


def test_rewriting_a_take_replaces_it(tmp_path, rig):
    one = rig.subset(["h2"])
    with Studio(one, Body.default(), program="kick", noise=False) as studio:
        write_take(tmp_path, studio, 0.4, frames_png=False, progress=False)
        write_take(tmp_path, studio, 0.2, frames_png=True, progress=False)
    take = Take.open(tmp_path)
    assert len(take) == 3 and take.sources["h2"].name == "h2"  # frames/h2, not the old video
    assert len(take.truth) == 3
