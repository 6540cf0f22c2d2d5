"""The studio's varieties: reproducible from their number, different between numbers,
valid files, every dimension drawn, mixed-resolution rigs rendered, and a take's
recorded draw renders the same take again."""

from __future__ import annotations

from collections import Counter

import cv2
import numpy as np
import pytest
import yaml

from app.cli import main
from app.studio.scene import Scene
from app.studio.variety import STUDIO_RIG, draw
from mocap.model import Body, Rig

DRAWS = [draw(n) for n in range(1, 121)]


def _same(a, b) -> bool:
    return (a.scene == b.scene and a.body == b.body and a.summary == b.summary
            and a.rig.to_dict() == b.rig.to_dict())


def test_a_variety_is_a_pure_function_of_its_number():
    assert _same(draw(1017), draw(1017))
    assert _same(DRAWS[4], draw(5))


def test_two_numbers_draw_different_people_rooms_and_rigs():
    a, b = draw(1000), draw(1001)
    assert a.body != b.body
    assert a.scene["actor"] != b.scene["actor"] and a.scene["room"] != b.scene["room"]
    assert a.rig.to_dict() != b.rig.to_dict()
    assert len({yaml.safe_dump(v.scene) for v in DRAWS}) == len(DRAWS)


def test_variety_zero_is_the_studios_own_look():
    v = draw(0)
    assert v.body == Body.default()
    assert v.rig.to_dict() == Rig.load(STUDIO_RIG).to_dict()
    assert Scene.from_dict(v.scene) == Scene.default()


def test_every_draw_gives_valid_files(tmp_path):
    for v in DRAWS:
        path = tmp_path / "body.yaml"
        v.body.save(path)
        body = Body.load(path)  # the body file as a take holds it
        assert body == v.body and 1.50 <= body.height <= 1.95
        assert body.head_top_above_shoulders >= 0.8 * body.head_size
        scene = Scene.from_dict(yaml.safe_load(yaml.safe_dump(v.scene)))
        assert 0.85 <= scene.actor.girth <= 1.35
        rig = Rig.from_dict(yaml.safe_load(yaml.safe_dump(v.rig.to_dict())))
        # every camera sees the whole person standing at the origin
        column = np.array([[0, 0, z] for z in np.linspace(0.0, body.height, 8)])
        px = rig.project(column)
        for cam, p in zip(rig, px, strict=True):
            w, h = cam.size
            assert np.all((p >= 0) & (p < [w, h])), (v.number, cam.name)


def test_every_dimension_is_drawn():
    s = [v.summary for v in DRAWS]
    for key, values in {"sleeves": {"long", "elbow", "short", "none"},
                        "legs": {"trousers", "shorts"},
                        "hair_style": {"none", "short", "long"},
                        "pattern": {"plain", "stripes", "checks"},
                        "lights": {1, 2, 3}, "top_camera": {True, False},
                        "side_cameras": set(range(4, 9)), "doorway": {0, 1}}.items():
        assert set(Counter(d[key] for d in s)) == values, key
    assert any(len(d["sizes"]) > 1 for d in s)  # mixed resolutions in one rig
    assert {x for d in s for x in d["sizes"]} == {"640x480", "800x600", "1280x720"}
    assert min(d["k1"] for d in s) < -0.25 and max(d["k1"] for d in s) == 0.0
    heights = [d["height"] for d in s]
    assert min(heights) < 1.6 and max(heights) > 1.85
    # skin from very light to very dark: sRGB luminance of the albedo
    lum = [np.dot([0.2126, 0.7152, 0.0722], [int(d["skin"][i:i + 2], 16) for i in (1, 3, 5)])
           for d in s]
    assert min(lum) < 60 and max(lum) > 200
    # dark trousers and black shoes are in the wardrobe, and walls near the clothing
    assert sum(np.mean([int(d["trousers"][i:i + 2], 16) for i in (1, 3, 5)]) < 50 for d in s) > 5
    assert sum(np.mean([int(d["shoes"][i:i + 2], 16) for i in (1, 3, 5)]) < 40 for d in s) > 5
    assert min(d["ambient"] for d in s) < 0.3 and max(d["ambient"] for d in s) > 0.65
    # the walls stand beyond every camera
    assert all(DRAWS[i].scene["room"]["size"][0] / 2 > max(
        np.linalg.norm(c.center[:2]) for c in DRAWS[i].rig) for i in range(len(DRAWS)))


def _mixed() -> int:
    """The first variety whose rig mixes all three resolutions, with few cameras."""
    for v in DRAWS:
        if len(v.summary["sizes"]) == 3 and len(v.rig) <= 6:
            return v.number
    raise AssertionError("no mixed rig among the draws")


def test_a_mixed_resolution_rig_renders_each_camera_at_its_size():
    from app.studio import Studio

    v = draw(_mixed())
    with Studio(v.rig, v.body, program="walk", seed=1, scene=v.scene) as st:
        plates = st.backgrounds()
        frames = st.render(20)
        masks = st.masks()
    for cam in v.rig:
        w, h = cam.size
        assert frames[cam.name].shape == (h, w, 3) and plates[cam.name].shape == (h, w, 3)
        person = masks[cam.name] > 0
        assert person.sum() > 0.002 * w * h, cam.name  # the person is in every view
        diff = cv2.absdiff(frames[cam.name], plates[cam.name]).max(axis=2)
        assert np.median(diff[person]) > 10, cam.name  # and drawn where the mask says


def test_a_takes_recorded_draw_renders_it_again(tmp_path):
    n = _mixed()
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["studio", "--variety", str(n), "--motion", "kick", "--seconds", "0.2",
                 "--frames", "--quiet", "--out", str(a)]) == 0
    meta = yaml.safe_load((a / "variety.yaml").read_text())
    assert meta["variety"] == n and meta["drawn"]["number"] == n
    assert main(["studio", "--rig", str(a / "rig.yaml"), "--body", str(a / "body.yaml"),
                 "--scene", str(a / "scene.yaml"), "--motion", "kick", "--seconds", "0.2",
                 "--frames", "--quiet", "--out", str(b)]) == 0
    files = sorted(p.relative_to(a) for p in a.rglob("*.png"))
    assert len(files) > 6
    for f in files:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    assert (a / "truth.jsonl").read_text() == (b / "truth.jsonl").read_text()
    assert not (b / "variety.yaml").exists()


def test_variety_with_rig_or_body_is_refused(capsys):
    assert main(["studio", "--variety", "3", "--body", "configs/body.yaml",
                 "--sheet", "/tmp/x.png"]) == 1
    assert "--variety draws the rig, body and scene" in capsys.readouterr().err


def test_a_bad_variety_number_is_refused(capsys):
    assert main(["studio", "--variety", "-1", "--sheet", "/tmp/none.png"]) == 1
    assert "--variety: expected an integer >= 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: not an integer
        main(["studio", "--variety", "x", "--sheet", "/tmp/none.png"])
