"""The docs as a product: every page within its size cap, every relative link to a file that
exists, and no page that refers to the steering folder outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted([ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").rglob("*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_each_page_is_within_its_size_cap(page):
    cap = 16_000 if page.name == "README.md" and page.parent == ROOT else 30_500
    assert page.stat().st_size <= cap, f"{page.relative_to(ROOT)}: split it or trim it"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_reaches_a_file(page):
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code is not links
    missing = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        path = target.split("#")[0]
        if path and not (page.parent / path).exists():
            missing.append(target)
    assert not missing, f"{page.relative_to(ROOT)} links to missing {missing}"


def test_nothing_refers_to_the_folder_outside_the_repository():
    for page in PAGES:
        assert "../shared" not in page.read_text(encoding="utf-8"), page


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_config_comments_are_a_few_lines_and_a_link(config):
    """Why each setting is set lives in docs/configs.md, which every config's section is in."""
    comments = [line for line in config.read_text().splitlines() if line.startswith("#")]
    assert len(comments) <= 5, f"{config.name}: move the reasons to docs/configs.md"
    assert f"## `{config.stem}`" in (ROOT / "docs" / "configs.md").read_text()


CURRENT = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]  # research/ is history
COMMAND = re.compile(r"uavdqn (train|sweep|evaluate|bench|fly|select)\b([^`\n]*)")


def _fields_used(text: str) -> list[tuple[str, str, str]]:
    """(command, kind, key) of every ``key=value`` a ``uavdqn`` command in ``text`` gives:
    kind ``train`` for a training override (or a sweep's ``--grid``), ``env`` for ``--set``."""
    used = []
    for command, rest in COMMAND.findall(text):
        tokens = rest.split(" #")[0].split()  # not a shell comment after it
        for i, token in enumerate(tokens):
            if "=" not in token or token.startswith(("-", "$", "'", '"')):
                continue
            key = token.split("=", 1)[0]
            if not re.fullmatch(r"[a-z_]+", key):
                continue
            before = tokens[i - 1] if i else ""
            if before == "--set":
                used.append((command, "env", key))
            elif before == "--grid" or command in ("train", "sweep"):
                used.append((command, "train", key))
    return used


@pytest.mark.parametrize("page", CURRENT, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_command_in_the_docs_uses_fields_that_exist(page):
    """A reader who pastes a command must not meet 'unknown field' (the research log keeps
    its commands as they were run)."""
    import dataclasses

    from uavdqn.dqn.config import TrainConfig
    from uavdqn.envs.config import EnvConfig

    train = {f.name for f in dataclasses.fields(TrainConfig)}
    env = set(EnvConfig.options())
    used = _fields_used(page.read_text(encoding="utf-8"))
    unknown = sorted({f"{c} {kind}:{k}" for c, kind, k in used
                      if k not in (train if kind == "train" else env)})
    assert not unknown, f"{page.relative_to(ROOT)}: {unknown}"


def test_the_command_check_sees_overrides_and_env_options():
    text = ("`uavdqn train --config tiny seed=2 threads=1` and `uavdqn evaluate RUN "
            "--set wind_gust_std=2.0 --set nope=1`")
    assert _fields_used(text) == [("train", "train", "seed"), ("train", "train", "threads"),
                                  ("evaluate", "env", "wind_gust_std"),
                                  ("evaluate", "env", "nope")]
