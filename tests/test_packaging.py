"""The installed package as a user gets it: every ``hexrun`` subcommand it lists works from outside
the source tree (or, for those that need an extra that is not installed, says so in one line), the
subcommands of the distributions that declare some (entry-point group ``hexrun.commands``: the
repository's ``training/``, in the dev venv) are listed, its metadata (license, classifiers,
extras), and the optional dependencies' errors. The light venv of ``make test`` runs this on the built wheel, without any
extra installed; the main venv on the editable install with everything."""

from __future__ import annotations

import importlib.metadata as md
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled

from hexrun_gym.cli import ENTRY_POINT_GROUP, main
from hexrun_gym.optional import EXTRAS

#: A cheap real run of each subcommand (the output files go to the working directory).
RUNS: dict[str, list[str]] = {
    "fixed-point": ["--json"],
    "simulate": ["--t-end", "0.5", "--out", "run.csv"],
    "bench": ["--steps", "200", "--batch", "2", "--vec-steps", "200", "--no-mujoco"],
    "render": ["--out", "gait.gif", "--time", "0.5", "--size", "48x32"],
    "paper": ["--only", "fig4", "--quick", "--no-progress", "--out", "figs"],
    "baseline": ["--env", "flat", "--episodes", "1", "--no-plot", "--out", "baseline"],
    "evaluate": ["--pretrained", "terrain", "--episodes", "1"],
    "sweep": ["--grid", "frequency=0.45:0.55:2", "--max-strides", "5", "--no-progress", "--out", "sweep"],
}
_EXTRA_HINT = re.compile(r'pip install "hexrun\[(\w+)\]"')


def hexrun(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """The installed ``hexrun`` command (the console script beside this interpreter)."""
    script = Path(sys.executable).with_name("hexrun")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "hexrun_gym.cli"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def listed_subcommands(cwd: Path) -> list[str]:
    r = hexrun(["--help"], cwd)
    assert r.returncode == 0, r.stderr
    block = r.stdout.split("positional arguments:")[1].split("options:")[0]
    return re.findall(r"^    (\S+)", block, re.MULTILINE)


def plugin_commands() -> set[str]:
    """The subcommands of the installed distributions' entry points (hexrun-training's, if installed)."""
    eps = md.entry_points(group=ENTRY_POINT_GROUP)
    return {"train", "evaluate", "tune"} if any(ep.value == "training.cli" for ep in eps) else set()


def test_every_listed_subcommand_works_outside_the_source_tree(tmp_path: Path) -> None:
    names = listed_subcommands(tmp_path)
    assert {"fixed-point", "simulate", "bench", "render", "paper", "baseline", "evaluate", "sweep"} <= set(names)
    plugins = plugin_commands()
    assert plugins <= set(names)
    for name in names:
        r = hexrun([name, "--help"], tmp_path)
        assert r.returncode == 0 and r.stdout.startswith("usage: hexrun"), (name, r.stderr)
        if name in RUNS:
            r = hexrun([name, *RUNS[name]], tmp_path)
            err = r.stderr.strip()
            if r.returncode == 0:
                continue
            # Only a missing extra may stop it, and then in one line that names the extra.
            assert r.returncode == 2 and len(err.splitlines()) == 1, (name, err)
            assert err.startswith(f"hexrun {name}: error:") and _EXTRA_HINT.search(err), (name, err)
        else:
            assert name in plugins, f"{name}: add a cheap run of it to RUNS"
    if not plugins:
        # Without the training/ distribution's entry point, bench has no --train.
        r = hexrun(["bench", "--train"], tmp_path)
        assert r.returncode == 2 and "--train" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_metadata_license_classifiers_and_extras() -> None:
    meta = md.metadata("hexrun")
    assert meta["License"] == "MIT" or meta["License-Expression"] == "MIT"
    classifiers = meta.get_all("Classifier") or []
    assert "License :: OSI Approved :: MIT License" in classifiers and "Typing :: Typed" in classifiers
    files = [str(f) for f in md.files("hexrun") or []]
    if any("site-packages/hexrun_gym/" in f or f.startswith("hexrun_gym/") for f in files):  # a wheel install
        assert any(f.endswith("LICENSE") for f in files), files
    requires = meta.get_all("Requires-Dist") or []

    def extra(name: str) -> set[str]:
        out = set()
        for req in requires:
            if re.search(rf"extra\s*==\s*['\"]{name}['\"]", req):
                out.add(re.split(r"[\s<>=!~;\[(]", req, maxsplit=1)[0].lower())
        return out

    # What rendering and video need is one install away, and hexrun_gym.optional's table agrees.
    assert {"matplotlib", "imageio", "imageio-ffmpeg", "moviepy"} <= extra("render")
    for module, (dist, name) in EXTRAS.items():
        assert dist in extra(name), f"{module}: {dist} is not in the [{name}] extra"


def test_missing_optional_dependencies_name_the_extra(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hexrun_gym.envs import rendering

    def hide(top: str) -> None:  # as if not installed (its submodules too: they may be imported)
        for name in [m for m in sys.modules if m == top or m.startswith(top + ".")] + [top]:
            monkeypatch.setitem(sys.modules, name, None)

    for module in ("imageio", "moviepy", "matplotlib"):
        hide(module)
    frames = [np.zeros((8, 8, 3), np.uint8)] * 2
    with pytest.raises(DependencyNotInstalled, match=r'needs imageio, .*pip install "hexrun\[render\]"'):
        rendering.write_video(frames, tmp_path / "x.gif", 10.0)
    with pytest.raises(DependencyNotInstalled, match=r'RecordVideo needs moviepy, .*pip install "hexrun\[render\]"'):
        rendering.RecordVideo(None, str(tmp_path))  # type: ignore[arg-type]
    with pytest.raises(DependencyNotInstalled, match=r"hexrun\[render\]"):
        rendering.MatplotlibRenderer(8, 8)
    assert main(["render", "--out", str(tmp_path / "y.gif"), "--time", "0.2", "--size", "16x16"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hexrun render: error:") and 'pip install "hexrun[render]"' in err and "\n" not in err
    hide("stable_baselines3")
    monkeypatch.delitem(sys.modules, "hexrun_gym.envs.sb3", raising=False)
    with pytest.raises(DependencyNotInstalled, match=r'pip install "hexrun\[sb3\]"'):
        import hexrun_gym.envs.sb3  # noqa: F401
