"""The repository as a product: its text speaks of the project only (history lives in CHANGELOG.md
and the studies' READMEs), configs/ holds only what something shipped, tested or documented uses,
every study says its question, command, answer and date, and the package's habits are in place."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: where history may be told
HISTORY_PLACES = ("CHANGELOG.md", "studies/")
#: the work log's words: issue numbers, the rounds of work that wrote a line, throw-away studies
WORK_LOG = re.compile("|".join([
    r"\bissues?\s*#?\d+", r"\bsessions?\b", "scr" + "atch",
    r"\b(first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth) (round|pass of work)\b",
]), re.IGNORECASE)
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".cfg", ".ini", ".json", ""}


def _tracked() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [p for p in out.decode().split("\0") if p and (ROOT / p).is_file()]


def test_the_tracked_text_names_no_work_log():
    me = Path(__file__).resolve().relative_to(ROOT).as_posix()
    hits = []
    for rel in _tracked():
        if rel == me or rel.startswith(HISTORY_PLACES) or Path(rel).suffix not in TEXT_SUFFIXES:
            continue
        try:
            text = (ROOT / rel).read_text()
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if WORK_LOG.search(line):
                hits.append(f"{rel}:{n}: {line.strip()[:100]}")
    assert not hits, "the work log outside CHANGELOG.md and studies/:\n" + "\n".join(hits[:20])


def test_configs_hold_only_what_is_used():
    """Every file under configs/ is named by a shipped file, a test or a doc (its path or its name)."""
    tracked = _tracked()
    readers = [rel for rel in tracked if not rel.startswith("configs/") or rel.endswith((".yaml", ".json"))]
    corpus = []
    for rel in readers:
        if Path(rel).suffix in TEXT_SUFFIXES and not rel.startswith("studies/"):
            try:
                corpus.append((rel, (ROOT / rel).read_text()))
            except UnicodeDecodeError:
                continue
    from agents.evaluation.evaluate import ceiling_file, held_ceiling_file
    from tether_env.dispersions import names

    # the ceilings are read by their tier's name (agents.evaluate --ceiling auto)
    looked_up = {p.relative_to(p.parents[2]).as_posix() for tier in names()
                 for p in (ceiling_file("control_benchmark_v1", tier, "lumped"),
                           held_ceiling_file("control_benchmark_v1", tier, "lumped"))}
    unused = []
    for rel in tracked:
        if not rel.startswith("configs/") or rel in looked_up:
            continue
        name = Path(rel).name
        stem = Path(rel).stem
        used = any(other != rel and (name in text or f"{Path(rel).parent.name}/{stem}" in text
                                     or (rel.startswith("configs/scenarios/") and re.search(rf"\b{stem}\b", text)))
                   for other, text in corpus)
        if not used:
            unused.append(rel)
    assert not unused, f"configs/ files nothing shipped, tested or documented names: {unused}"


def test_every_study_says_its_question_command_answer_and_date():
    studies = sorted(p for p in (ROOT / "studies").iterdir() if p.is_dir() and not p.name.startswith((".", "_")))
    assert studies
    for study in studies:
        readme = study / "README.md"
        assert readme.is_file(), f"{study.name}: no README.md"
        text = readme.read_text()
        assert text.startswith("# "), f"{study.name}/README.md: starts with its title"
        for field in ("Question", "Command", "Answer", "Date"):
            assert re.search(rf"^\*\*{field}\.\*\*", text, re.M), f"{study.name}/README.md: no **{field}.** line"


def test_the_package_habits():
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text()
    for pkg in ("tether_env", "agents"):
        assert (ROOT / pkg / "py.typed").is_file()
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in changelog and "keepachangelog.com" in changelog
    from tether_env.envs import ENV_SPECS

    versions = {env_id.rsplit("-", 1)[1] for env_id in ENV_SPECS}
    section = changelog[changelog.index("## Environment versions"):]
    for v in sorted(versions):
        assert f"**{v}**" in section, f"CHANGELOG.md: no version history for {v}"
