"""Reading the project's YAML files with errors that name the file."""

from __future__ import annotations

from pathlib import Path


def read_yaml(path: str | Path, error: type[Exception], what: str):
    """The parsed content of a YAML file; a missing file or bad YAML raises ``error``
    with a message naming the file (``what`` says which kind of file it is)."""
    import yaml

    path = Path(path)
    # libyaml's safe loader where PyYAML has it (the same documents, ~8x faster)
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        return yaml.load(path.read_text(), Loader=loader)
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror})") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file (expected {what} in YAML)") from None
    except yaml.YAMLError as err:
        raise error(f"{path}: not valid YAML: {err}") from None
