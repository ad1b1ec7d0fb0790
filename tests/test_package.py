"""Packaging: a light ``import afford``, the Gymnasium registration in either import order, the
shipped configs as package data, and the package list of pyproject.toml."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import venv
import zipfile
from pathlib import Path
from typing import Any

import pytest
import yaml

import afford
from afford.errors import ConfigError
from afford.resources import config_dir, config_path, shipped_configs

ROOT = Path(__file__).resolve().parent.parent
#: Never imported by the CLI's light paths (the world, the stages, plotting, recording).
WORLD = ("gymnasium", "pymunk", "numpy", "matplotlib", "rerun", "mcap")
#: Not imported by `import afford`, `afford --help` or `afford --version` either.
HEAVY = (*WORLD, "pydantic", "yaml", "rich.console")


def _python(code: str, cwd: Path | None = None, env: dict[str, str] | None = None,
            python: str = sys.executable) -> str:
    r = subprocess.run([python, "-c", code], capture_output=True, text=True, cwd=cwd,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


def _heavy_after(code: str, heavy: tuple[str, ...] = HEAVY) -> list[str]:
    out = _python(code + f"\nimport json, sys; print(json.dumps([m for m in {heavy!r} if m in sys.modules]))")
    return json.loads(out.strip().splitlines()[-1])


def _cli(*commands: list[str]) -> str:
    return ("from afford.cli import app\n"
            f"for args in {list(commands)!r}:\n"
            "    try:\n        app(args)\n    except SystemExit as e:\n"
            "        assert e.code in (0, None), (args, e.code)\n")


# ---------------------------------------------------------------------------------------------
# Light imports
# ---------------------------------------------------------------------------------------------
def test_import_afford_is_light() -> None:
    assert _heavy_after("import afford") == []


def test_import_of_the_cli_is_light() -> None:
    assert _heavy_after("import afford.cli, afford.resources") == []


def test_help_and_version_are_light() -> None:
    assert _heavy_after(_cli(["--help"], ["--version"])) == []


def test_config_commands_and_command_help_do_not_import_the_world() -> None:
    """typer (>= 0.2x) coerces parameters with pydantic, so only the world's modules are out."""
    code = _cli(["config", "list"], ["config", "show", "world/foraging"], ["config", "--help"],
                ["simulate", "--help"], ["train-policy", "--help"], ["experiment", "--help"],
                ["report", "--help"])
    assert _heavy_after(code, WORLD) == []


# ---------------------------------------------------------------------------------------------
# Gymnasium registration
# ---------------------------------------------------------------------------------------------
def test_env_registered_when_gymnasium_is_imported_first() -> None:
    out = _python("import gymnasium, afford\n"
                  "print(gymnasium.spec('afford/Foraging-v0').entry_point)")
    assert out.strip() == "afford.envs:ForagingEnv"


def test_env_registered_when_gymnasium_is_imported_after() -> None:
    out = _python("import sys, warnings\nwarnings.simplefilter('error')\nimport afford\n"
                  "assert 'gymnasium' not in sys.modules\nimport gymnasium\n"
                  "print(gymnasium.spec('afford/Foraging-v0').entry_point)\n"
                  "print('pymunk' in sys.modules)")
    assert out.split() == ["afford.envs:ForagingEnv", "False"]  # the world is not imported


def test_registration_hook_is_one_shot() -> None:
    out = _python("import sys, afford\nfrom afford.registration import _AfterGymnasiumImport as H\n"
                  "import afford.registration as r\nr.register_lazily()\n"
                  "print(sum(isinstance(f, H) for f in sys.meta_path))\nimport gymnasium\n"
                  "print(sum(isinstance(f, H) for f in sys.meta_path))")
    assert out.split() == ["1", "0"]


@pytest.mark.parametrize("order", ["import afford, gymnasium", "import gymnasium, afford"])
def test_make_in_either_order(order: str) -> None:
    out = _python(f"{order}\nenv = gymnasium.make('afford/Foraging-v0')\n"
                  "obs, info = env.reset(seed=0)\nprint(env.action_space)")
    assert out.strip() == "Discrete(4)"


# ---------------------------------------------------------------------------------------------
# Shipped configs
# ---------------------------------------------------------------------------------------------
def test_shipped_configs_are_the_checkouts_configs_folder() -> None:
    on_disk = sorted(p.relative_to(ROOT / "configs").as_posix()
                     for p in (ROOT / "configs").rglob("*.yaml"))
    assert shipped_configs() == on_disk
    for name in on_disk:
        assert config_path(name).read_bytes() == (ROOT / "configs" / name).read_bytes()


def test_config_path_names() -> None:
    p = config_path("world/foraging.yaml")
    assert p.is_file() and p.name == "foraging.yaml"
    assert config_path("world/foraging") == p
    assert config_path("configs/world/foraging.yaml") == p
    assert config_path("conditions") == config_dir() / "conditions.yaml"


def test_unknown_config_is_a_one_line_error_listing_the_names() -> None:
    with pytest.raises(ConfigError) as e:
        config_path("world/nope")
    msg = str(e.value)
    assert "\n" not in msg and "'world/nope'" in msg
    assert all(n.removesuffix(".yaml") in msg for n in shipped_configs())


def test_experiment_references_resolve_inside_the_shipped_folder() -> None:
    """paper.yaml names its world / conditions / tasks relative to itself: they must be
    shipped configs, wherever the folder is installed."""
    exp = config_path("experiments/paper")
    data = yaml.safe_load(exp.read_text())
    refs = [data["world"], data["conditions"], data["figure1"]["world"], *data["tasks"]]
    root = config_dir().resolve()
    for ref in refs:
        target = (exp.parent / ref).resolve()
        assert target.is_file(), ref
        assert target.relative_to(root).as_posix() in shipped_configs(), ref


# ---------------------------------------------------------------------------------------------
# pyproject.toml
# ---------------------------------------------------------------------------------------------
def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_package_is_listed_in_pyproject() -> None:
    """The wheel holds only the listed packages: a new folder of modules must be added there."""
    setuptools = _pyproject()["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    on_disk = {"afford"} | {
        ".".join(d.relative_to(ROOT).parts) for d in (ROOT / "afford").rglob("*")
        if d.is_dir() and d.name != "__pycache__" and any(d.glob("*.py"))}
    assert on_disk - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"
    assert listed - on_disk == {"afford._configs"}, "listed packages without modules"
    assert setuptools["package-dir"] == {"afford._configs": "configs"}


def test_version_has_one_source() -> None:
    from importlib.metadata import version

    project = _pyproject()["project"]
    assert "version" in project["dynamic"]
    assert _pyproject()["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "afford.__version__"}
    assert version("afford") == afford.__version__


def test_license_file_and_classifiers() -> None:
    """The metadata says MIT: the LICENSE file ships with it (PEP 639 license-files)."""
    project = _pyproject()["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n")
    classifiers = project["classifiers"]
    assert "Programming Language :: Python :: 3.11" in classifiers
    assert not [c for c in classifiers if c.startswith("License ::")]  # PEP 639: the expression


def _setup_py() -> Any:
    import importlib.util

    spec = importlib.util.spec_from_file_location("afford_setup_py", ROOT / "setup.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # not __main__: defines long_description, runs no setup()
    return mod


#: A Markdown image and its target.
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")


def test_readme_images_exist_and_the_long_description_has_no_relative_image() -> None:
    """The README's relative images resolve in the checkout; the long description a package
    index shows has none (no public URL: their file names instead, or absolute links once
    setup.py's IMAGE_BASE_URL is set)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    relative = [t for t in IMAGE.findall(readme) if "://" not in t]
    for target in relative:
        assert (ROOT / target).is_file(), f"README.md: image {target} not found"
    setup_py = _setup_py()
    text = setup_py.long_description(readme)
    assert [t for t in IMAGE.findall(text) if "://" not in t] == []
    for target in relative:
        want = f"{setup_py.IMAGE_BASE_URL}{target}" if setup_py.IMAGE_BASE_URL else f"file {target} "
        assert want in text, target
    based = setup_py.long_description(readme, "https://host.example/afford/raw/main/")
    assert [t for t in IMAGE.findall(based) if not t.startswith("https://host.example/")] == []
    assert len(IMAGE.findall(based)) == len(IMAGE.findall(readme))
    # everything but the images is the README itself
    assert IMAGE.sub("", based) == IMAGE.sub("", readme)


@pytest.mark.slow
def test_built_metadata_has_authors_and_the_index_safe_long_description(tmp_path: Path) -> None:
    """The metadata pip builds (in its isolated build environment, setuptools >= 77): authors,
    the license, and setup.py's long description, not README.md verbatim."""
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, tmp_path / name)
    for name in ("afford", "configs"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--dry-run", "--no-deps",
                        "--ignore-installed", "--report", "-", str(tmp_path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (item,) = json.loads(r.stdout)["install"]
    meta = item["metadata"]
    assert meta["author"] == "the afford authors"
    assert meta["license_expression"] == "MIT"
    assert meta["description_content_type"] == "text/markdown"
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert meta["description"].strip() == _setup_py().long_description(readme).strip()
    assert [t for t in IMAGE.findall(meta["description"]) if "://" not in t] == []


def test_console_script() -> None:
    assert _pyproject()["project"]["scripts"] == {"afford": "afford.cli:run"}
    from afford.cli import app, run

    assert callable(run) and callable(app)


# ---------------------------------------------------------------------------------------------
# The built wheel (the CI script does the full smoke in a fresh venv with dependencies)
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_wheel_ships_the_configs(tmp_path: Path) -> None:
    src = tmp_path / "src"  # a copy: an in-tree build would leave build/ in the checkout
    src.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    for name in ("afford", "configs"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    dist = tmp_path / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist),
                        str(src)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (wheel,) = dist.glob("afford-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for name in shipped_configs():
        assert f"afford/_configs/{name}" in names
    assert [n for n in names if n.endswith(".dist-info/licenses/LICENSE")]
    # Installed without dependencies into a fresh venv: resources and the light commands work
    # from there (no gymnasium/numpy/pydantic needed for them).
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = str(env_dir / "bin" / "python")
    for args in (["--no-deps", str(wheel)], ["typer"]):
        r = subprocess.run([py, "-m", "pip", "install", "-q", *args], capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    run_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    out = _python("import afford.resources as r\nprint(r.config_dir())\n"
                  "from afford.cli import app\napp(['config', 'show', 'world/foraging'])",
                  cwd=tmp_path, env=run_env, python=py)
    first, rest = out.split("\n", 1)
    assert Path(first).is_relative_to(env_dir) and Path(first).name == "_configs"
    assert rest == (ROOT / "configs" / "world" / "foraging.yaml").read_text()
