"""The person measures themself: the body from a take's first second (kickcap measure,
and track without a body file)."""

import json

import numpy as np
import pytest

from app.cli import main
from mocap.engine.measure import HEIGHTS, MeasureError, height_from_poses
from mocap.model import Body, Recording
from mocap.model.pose import JOINTS, J, Pose

FRAMES = 20


@pytest.fixture(scope="module")
def tall(tmp_path_factory):
    """A studio take of a 1.86 m person whose proportions are not the default's (a
    variety's draw), without a body.yaml: what a user's own recording looks like."""
    from app.studio import Studio, write_take
    from app.studio.variety import draw_body
    from mocap.model import Rig

    rng = np.random.default_rng(7)
    body = None
    while body is None or not 1.80 <= body.height <= 1.92:
        body, _ = draw_body(rng)
    out = tmp_path_factory.mktemp("tall")
    with Studio(Rig.load("configs/studio.yaml"), body, program="walk", seed=3) as st:
        write_take(out, st, seconds=FRAMES / 15, progress=False)
    (out / "body.yaml").rename(out / "truth_body.yaml")
    return out, body


def test_track_without_a_body_file_measures_the_person(tall, tmp_path, capsys):
    take, truth = tall
    out = tmp_path / "poses.jsonl"
    assert main(["track", str(take), "--out", str(out), "--quiet"]) == 0
    assert "measured the person" in capsys.readouterr().err
    header = Recording.load(out).header
    measured = header["body_measured"]
    assert abs(measured["height"] - truth.height) < 0.015
    assert measured["frames"] >= 12 and measured["of"] == 15
    body = Body.from_dict(header["body"])
    assert body.height == pytest.approx(measured["height"], abs=1e-3)
    # the other lengths keep the default body's shares of the height
    ratio = Body.default().thigh / Body.default().height
    assert body.thigh == pytest.approx(ratio * body.height, abs=1e-3)


def test_measure_writes_a_body_file_and_compares_with_the_takes(tall, tmp_path, capsys):
    take, truth = tall
    path = tmp_path / "body.yaml"
    assert main(["measure", str(take), "--out", str(path)]) == 0
    body = Body.load(path)
    assert abs(body.height - truth.height) < 0.015
    # with a body.yaml in the take, --json gives each length's error against it
    truth.save(take / "body.yaml")
    try:
        capsys.readouterr()
        assert main(["measure", str(take), "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
    finally:
        (take / "body.yaml").unlink()
    assert set(out["error_mm"]) == set(truth.to_dict())
    assert abs(out["error_mm"]["height"]) < 15
    assert len(out["body_measured"]["passes"]) == 2


def _poses(head_z):
    out = []
    for i, z in enumerate(head_z):
        p = np.zeros((len(JOINTS), 3))
        p[J["head"], 2] = z
        out.append(Pose(p, np.ones(len(JOINTS)), t=i / 15, frame=i))
    return out


def test_height_is_the_median_head_top():
    z = [1.80, 1.81, 1.79, np.nan, 1.80, 1.95]
    height, spread, frames, n = height_from_poses(_poses(z))
    assert (height, frames, n) == (1.80, 5, 6) and spread == pytest.approx(0.01)


@pytest.mark.parametrize("z, expected", [
    ([np.nan] * 10 + [1.8] * 4, "the head was seen on 4 of the first 14 frames"),
    ([1.2, 1.9] * 6, "the head top moved"),
    ([HEIGHTS[1] + 0.2] * 10, "measured a standing height of 2.40 m"),
])
def test_a_measurement_that_cannot_be_trusted_is_refused(z, expected):
    with pytest.raises(MeasureError, match=expected) as e:
        height_from_poses(_poses(z), "take7")
    assert str(e.value).startswith("take7: ") and "--body" in str(e.value)


def test_scaled_body_keeps_the_proportions():
    base = Body.default()
    tall = base.scaled(1.87)
    assert tall.height == 1.87
    assert tall.shank / tall.height == pytest.approx(base.shank / base.height, abs=1e-3)
    with pytest.raises(ValueError, match="field 'height'"):
        base.scaled(float("nan"))
