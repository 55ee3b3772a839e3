"""The README's examples are valid as printed: every TOML block parses and builds its plan, and the
``info`` keys it lists are the keys an environment returns."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tuners.plans import plan_from_dict
from uuv_envs import MANUAL_GAINS
from uuv_envs.gains import N_GAINS

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def readme() -> str:
    return README.read_text(encoding="utf-8")


def _toml_blocks(text: str) -> list[str]:
    return re.findall(r"^```toml\n(.*?)^```", text, flags=re.S | re.M)


def test_every_toml_block_parses_and_builds_its_plan(readme):
    """The plan examples of the README and of docs/plans.md, where the README points for the format."""
    blocks = _toml_blocks(readme) + _toml_blocks((README.parent / "docs" / "plans.md").read_text())
    assert blocks, "neither the README nor docs/plans.md has a ```toml block"
    for block in blocks:
        data = tomllib.loads(block)  # raises on the TOML defect of old (`[0.0, ...]`)
        plan = plan_from_dict(data, source="README.md")
        assert plan.name == data["name"]
        assert [s.name for s in plan.stages] == [s["name"] for s in data["stages"]]
        for stage, raw in zip(plan.stages, data["stages"]):
            assert stage.env_id == raw["env"] and stage.max_evaluations == raw["max_evaluations"]
            if "base_gains" in raw:
                assert len(raw["base_gains"]) == N_GAINS
                assert np.array_equal(np.asarray(stage.base_gains, dtype=float), np.asarray(raw["base_gains"], dtype=float))


def _listed_info_keys(text: str) -> set[str]:
    """The backticked names of the README's sentence "`info` holds ... ;"."""
    (sentence,) = re.findall(r"`info` holds (.*?);", text, flags=re.S)
    return set(re.findall(r"`(\w+)`", sentence))


def test_listed_info_keys_are_the_step_envs_info_keys(readme):
    env = gym.make("UUVStep-yaw")
    env.reset(seed=0)
    info = env.step(MANUAL_GAINS[15:18])[4]
    assert _listed_info_keys(readme) == set(info)


ROOT = README.parent
DOCS = ROOT / "docs"
MODEL = DOCS / "model.md"


def _markdown_files() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def test_relative_links_of_the_readme_and_docs_resolve():
    broken = []
    for path in _markdown_files():
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            if not (path.parent / target).exists():
                broken.append(f"{path.relative_to(ROOT)} -> {target}")
    assert not broken, broken


def test_no_machine_path_in_the_readme_or_docs():
    """Nor in the package data (the instance table records its commands) or the OptunaHub package."""
    pattern = re.compile(r"(?<![\w.~-])/(?:work|tmp|home|root|Users)/")
    hits = []
    shipped = [*(ROOT / "tuners" / "data").iterdir(), *(ROOT / "optunahub").rglob("*")]
    texts = {".md", ".json", ".toml", ".py", ".csv"}
    for path in [README, *sorted(p for p in [*DOCS.rglob("*"), *shipped] if p.suffix in texts)]:
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}")
    assert not hits, hits


def _model_sections() -> set[str]:
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", MODEL.read_text(encoding="utf-8"), flags=re.M))


def test_model_md_keeps_numbered_sections_with_anchors():
    text = MODEL.read_text(encoding="utf-8")
    sections = _model_sections()
    assert {str(i) for i in range(11)} <= sections  # sections 0-10
    assert {"1.2", "2.4", "4.4", "5.5", "6.6", "7.3", "9.3"} <= sections
    for number in sections:
        assert f'<a id="section-{number.replace(".", "-")}"></a>' in text, number


def test_code_references_to_model_md_resolve():
    """Every "docs/model.md section 6.6" (or "sections 2.2, 2.5 and 9") in the code names a section that exists."""
    sections = _model_sections()
    missing = []
    ref = re.compile(r"docs/model\.md,? sections? (\d+(?:\.\d+)?(?:(?:,| and|, and) \d+(?:\.\d+)?)*)")
    for folder in ("uuv_envs", "tuners", "benchmarks", "tests"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for numbers in ref.findall(path.read_text(encoding="utf-8")):
                for number in re.findall(r"\d+(?:\.\d+)?", numbers):
                    if number not in sections:
                        missing.append(f"{path.relative_to(ROOT)}: section {number}")
    assert not missing, missing


def test_the_layout_page_names_every_module():
    """Each module and subpackage of the three packages is named (backquoted) in docs/layout.md, which the README links."""
    layout = (ROOT / "docs" / "layout.md").read_text(encoding="utf-8")
    assert "docs/layout.md" in (ROOT / "README.md").read_text(encoding="utf-8")
    named = {w.removesuffix(".py").removesuffix("/") for w in re.findall(r"`([\w./]+)`", layout)}
    missing = []
    for pkg in ("uuv_envs", "tuners", "benchmarks"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT / pkg).with_suffix("")
            parts = [p for p in rel.parts if p not in ("__init__", "__main__")]
            if parts and parts[-1] not in named:
                missing.append(f"{pkg}/{'/'.join(parts)}")
    assert not missing, f"not named in docs/layout.md: {missing}"
