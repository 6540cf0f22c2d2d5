"""configs/physics.yaml is checked when it loads, with messages naming file and field."""

import copy

import pytest
import yaml

from physics.config import DEFAULT_PATH, PhysicsConfig, PhysicsConfigError

RAW = yaml.safe_load(DEFAULT_PATH.read_text())


def load(tmp_path, data):
    p = tmp_path / "physics.yaml"
    p.write_text(yaml.safe_dump(data))
    return PhysicsConfig.load(p)


def test_default_is_240_hz_with_16_steps_a_frame():
    cfg = PhysicsConfig.default()
    assert cfg.time.substeps == 16
    assert cfg.time.dt == pytest.approx(1 / 240)
    assert cfg.time.frame_dt == pytest.approx(1 / 15)
    assert cfg.ball.radius == 0.11 and cfg.ball.mass == 0.43


def test_a_frame_that_is_not_whole_physics_steps_is_refused(tmp_path):
    data = copy.deepcopy(RAW)
    data["time"]["physics_hz"] = 250
    with pytest.raises(ValueError, match=r"physics\.yaml: field 'time'.*integer number of physics"):
        load(tmp_path, data)
    data["time"]["physics_hz"] = 300  # 20 steps: fine
    assert load(tmp_path, data).time.substeps == 20


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["ball"].pop("mass"), r"field 'ball\.mass': missing"),
        (lambda d: d["ball"].update(colour="white"), r"field 'ball\.colour': unknown"),
        (lambda d: d["ball"].update(radius="big"), r"field 'ball\.radius': expected a number"),
        (lambda d: d["ball"].update(rest=[0.1]), r"field 'ball\.rest': expected a list of 2"),
        (lambda d: d["ball"].update(ccd="yes"), r"field 'ball\.ccd': expected true or false"),
        (lambda d: d["pitch"].update(restitution=1.5), r"field 'pitch\.restitution'"),
        (lambda d: d["avatar"]["radius"].pop("foot"),
         r"field 'avatar\.radius'.*missing \['foot'\]"),
        (lambda d: d["avatar"].update(max_bone_speed=60.0), r"max_bone_speed.*pass through"),
    ],
)
def test_bad_fields_are_named(tmp_path, edit, message):
    data = copy.deepcopy(RAW)
    edit(data)
    with pytest.raises(PhysicsConfigError, match=message):
        load(tmp_path, data)


def test_unreadable_file_is_a_clean_error(tmp_path):
    with pytest.raises(PhysicsConfigError, match="cannot read physics config"):
        PhysicsConfig.load(tmp_path / "nope.yaml")
    (tmp_path / "bad.yaml").write_text("time: [")
    with pytest.raises(PhysicsConfigError, match="not valid YAML"):
        PhysicsConfig.load(tmp_path / "bad.yaml")
