"""Config validation: every user mistake is a one-line error naming file, key and expectation."""

from __future__ import annotations

from pathlib import Path

import pytest

from afford.worlds.foraging.config import WorldConfig, load_world
from afford.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "w.yaml"
    p.write_text(text)
    return p


def test_shipped_worlds_load() -> None:
    for name in ("foraging", "sparse"):
        cfg = load_world(ROOT / "configs" / "world" / f"{name}.yaml")
        assert cfg.name == name


def test_shipped_world_mirrors_model_defaults() -> None:
    # every key of the model appears in the commented YAML file
    import yaml

    data = yaml.safe_load((ROOT / "configs" / "world" / "foraging.yaml").read_text())
    model = WorldConfig().model_dump()
    for section, keys in model.items():
        if isinstance(keys, dict):
            assert set(data[section]) == set(keys), section


def test_every_key_commented() -> None:
    for p in (ROOT / "configs").rglob("*.yaml"):
        for i, line in enumerate(p.read_text().splitlines(), 1):
            s = line.strip()
            if not s or s.startswith("#") or s.startswith("- ") and "#" in s:
                continue
            if ":" in s and not s.endswith(":") and "#" not in s:
                pytest.fail(f"{p.name}:{i} key without a comment: {s}")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("camera:\n  fvo: 1.0\n", r"w\.yaml: unknown key 'camera\.fvo'"),
        ("gripper:\n  max_size: big\n", r"w\.yaml: key 'gripper\.max_size': input should be a valid number.*'big'"),
        ("gripper:\n  reach: -5\n", r"w\.yaml: key 'gripper\.reach': input should be greater than 0, got -5"),
        ("episode:\n  start_holding_prob: 0.5\n", r"key 'episode': episode rules are the task's"),
        ("objects:\n  colors: [red, mauve]\n", r"key 'objects': value error, colors: expected one of .*got 'mauve'"),
        ("objects:\n  size_min: 300\n  size_max: 200\n", r"size_max must be >= size_min"),
        ("physics:\n  dt: 0.05\n  control_rate: 40\n", r"at least one physics step per control tick"),
        ("- just\n- a list\n", r"expected a mapping of keys at the top level, got list"),
        ("camera: [unclosed\n", r"w\.yaml: not valid YAML at line"),
    ],
)
def test_config_errors(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as ei:
        load_world(_write(tmp_path, text))
    assert "\n" not in str(ei.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        load_world(tmp_path / "none.yaml")
