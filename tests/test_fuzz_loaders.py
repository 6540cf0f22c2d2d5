"""Every file reader, fed random, truncated and mutated input (property tests): it reads
the file or raises an InputError that names the file; never a traceback from inside
numpy, yaml or OpenCV."""

import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.cli import main
from app.studio.scene import Scene
from app.take import Take
from mocap.calibration.board import BoardSpec
from mocap.errors import InputError
from mocap.model import Body, Recording, Rig
from physics.config import PhysicsConfig
from physics.golden import load_expectation

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
RECORDINGS = ROOT / "assets" / "recordings"
YAML_LOADERS = {
    "rig": (CONFIGS / "studio.yaml", Rig.load),
    "body": (CONFIGS / "body.yaml", Body.load),
    "scene": (CONFIGS / "scene.yaml", Scene.load),
    "board": (CONFIGS / "board.yaml", BoardSpec.load),
    "physics": (CONFIGS / "physics.yaml", PhysicsConfig.load),
    "golden": (RECORDINGS / "kick_synthetic.expect.yaml", load_expectation),
}
RECORDING_LINES = (RECORDINGS / "kick_synthetic.jsonl").read_text().splitlines()[:12]
FUZZ = settings(max_examples=int(os.environ.get("KICKCAP_FUZZ_EXAMPLES", 40)), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**9, 10**9),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
    st.lists(st.one_of(st.floats(allow_nan=True), st.integers(-5, 5), st.none()), max_size=5),
    st.lists(st.lists(st.floats(-10, 10), max_size=4), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(-3, 3), max_size=2),
)


def reads_or_says_which_file(load, path: Path) -> None:
    try:
        load(path)
    except InputError as err:
        assert path.name in str(err), f"the error does not name {path.name}: {err}"


def paths(obj, prefix=()):
    """Every place in a parsed YAML/JSON document: (path, container) pairs."""
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += paths(v, (*prefix, i))
    return out


def mutate(doc, where, value, delete: bool):
    if not where:
        return value
    parent = doc
    for key in where[:-1]:
        parent = parent[key]
    if delete and isinstance(parent, dict):
        del parent[where[-1]]
    else:
        parent[where[-1]] = value
    return doc


def in_folder(tmp: Path, name: str, source: Path) -> Path:
    """Where a fuzzed copy of ``source`` goes (a golden expectation keeps its
    recording beside it)."""
    if name == "golden":
        shutil.copy(RECORDINGS / "kick_synthetic.jsonl", tmp)
    return tmp / source.name


@pytest.mark.parametrize("name", sorted(YAML_LOADERS))
@FUZZ
@given(data=st.binary(max_size=300))
def test_random_bytes(name, data):
    source, load = YAML_LOADERS[name]
    with tempfile.TemporaryDirectory() as tmp:
        path = in_folder(Path(tmp), name, source)
        path.write_bytes(data)
        reads_or_says_which_file(load, path)


@pytest.mark.parametrize("name", sorted(YAML_LOADERS))
@FUZZ
@given(cut=st.floats(0.0, 1.0))
def test_truncated(name, cut):
    source, load = YAML_LOADERS[name]
    text = source.read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        path = in_folder(Path(tmp), name, source)
        path.write_bytes(text[: int(cut * len(text))])
        reads_or_says_which_file(load, path)


@pytest.mark.parametrize("name", sorted(YAML_LOADERS))
@FUZZ
@given(data=st.data())
def test_a_field_replaced_or_removed(name, data):
    source, load = YAML_LOADERS[name]
    doc = yaml.safe_load(source.read_text())
    where = data.draw(st.sampled_from(paths(doc)))
    doc = mutate(doc, where, data.draw(values), data.draw(st.booleans()))
    with tempfile.TemporaryDirectory() as tmp:
        path = in_folder(Path(tmp), name, source)
        path.write_text(yaml.safe_dump(doc))
        reads_or_says_which_file(load, path)


@FUZZ
@given(data=st.data())
def test_pose_recordings(data):
    lines = list(RECORDING_LINES)
    how = data.draw(st.sampled_from(["bytes", "cut", "field", "line"]))
    if how == "bytes":
        raw = data.draw(st.binary(max_size=300))
    else:
        text = "\n".join(lines) + "\n"
        if how == "cut":
            raw = text.encode()[: data.draw(st.integers(0, len(text)))]
        else:
            k = data.draw(st.integers(0, len(lines) - 1))
            if how == "line":
                lines[k] = data.draw(st.text(max_size=40))
            else:
                doc = json.loads(lines[k])
                where = data.draw(st.sampled_from(paths(doc)))
                doc = mutate(doc, where, data.draw(values), data.draw(st.booleans()))
                lines[k] = json.dumps(doc)
            raw = ("\n".join(lines) + "\n").encode()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "poses.jsonl"
        path.write_bytes(raw)
        reads_or_says_which_file(Recording.load, path)


@pytest.fixture(scope="module")
def small_take(tmp_path_factory):
    out = tmp_path_factory.mktemp("take") / "t"
    assert main(["studio", "--seconds", "0.2", "--out", str(out), "--quiet"]) == 0
    return out


TAKE_FILES = ["rig.yaml", "body.yaml", "truth.jsonl", "background/h1.png", "video/h2.mp4",
              "background", "video"]


@settings(max_examples=int(os.environ.get("KICKCAP_FUZZ_EXAMPLES", 40)), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_take_directories(small_take, data):
    with tempfile.TemporaryDirectory() as tmp:
        take = Path(tmp) / "take"
        shutil.copytree(small_take, take)
        victim = take / data.draw(st.sampled_from(TAKE_FILES))
        how = data.draw(st.sampled_from(["delete", "bytes", "cut", "field"]))
        if victim.is_dir():
            shutil.rmtree(victim)
        elif how == "delete":
            victim.unlink()
        elif how == "bytes":
            victim.write_bytes(data.draw(st.binary(max_size=200)))
        elif how == "cut":
            raw = victim.read_bytes()
            victim.write_bytes(raw[: int(data.draw(st.floats(0, 1)) * len(raw))])
        elif victim.suffix == ".yaml":
            doc = yaml.safe_load(victim.read_text())
            where = data.draw(st.sampled_from(paths(doc)))
            victim.write_text(yaml.safe_dump(mutate(doc, where, data.draw(values),
                                                    data.draw(st.booleans()))))
        try:
            t = Take.open(take)
            for _ in t.frames():
                pass
        except InputError as err:
            assert "take" in str(err), f"the error does not name the take: {err}"
