"""The documentation cannot rot: every ```python / ```bash block of README.md and docs/**/*.md is
collected from the Markdown; every command a block names is parsed by its own argparse parser (so a
renamed flag or subcommand fails here), the cheap blocks are run page by page in a temporary folder
(so a renamed environment id, key or file fails here), and the leaderboard tables and the generated
reference pages are checked against what generates them.

A block opts out of running with a ``<!-- no-test: why -->`` comment on the line before it (it is
still parsed). A command is *expensive*, and only parsed, when it trains, searches the ceiling,
installs packages, runs the test suite or the docs build, or evaluates more than
:data:`CHEAP_EPISODES` episodes.
"""

from __future__ import annotations

import html
import importlib
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

#: evaluations up to this many episodes are run; longer ones are only parsed
CHEAP_EPISODES = 20
#: python -m modules that are never run here (each is parsed when it has a build_parser)
EXPENSIVE_MODULES = {"agents.train", "agents.ceiling", "agents.train_select", "agents.fit_scheduled",
                     "agents.single_schedule", "agents.optimize_open_loop", "pytest", "sphinx", "pip"}
#: programs a runnable block may call besides python and the package's commands
SHELL_TOOLS = {"cat", "ls", "echo", "head", "tail", "mkdir", "cd", "test", "wc"}
SKIP_DIRS = ("_build", "generated", "benchmark")


@dataclass
class Block:
    path: Path
    line: int
    lang: str
    code: str
    no_test: str | None  # the reason given in <!-- no-test: ... -->, or None

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def doc_files() -> list[Path]:
    files = [ROOT / "README.md"]
    files += sorted(p for p in DOCS.rglob("*.md") if not any(part in SKIP_DIRS for part in p.relative_to(DOCS).parts))
    return files


_FENCE = re.compile(r"^(`{3,})(\w+)\s*$")
_NO_TEST = re.compile(r"^<!--\s*no-test:\s*(.+?)\s*-->\s*$")


def collect_blocks(path: Path) -> list[Block]:
    """The python and bash fenced blocks of one Markdown file, in order."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, lang, start = m.group(1), m.group(2), i
        j = i + 1
        while j < len(lines) and lines[j].strip() != fence:
            j += 1
        if lang in ("python", "bash"):
            prev = next((lines[k] for k in range(start - 1, -1, -1) if lines[k].strip()), "")
            nt = _NO_TEST.match(prev.strip())
            blocks.append(Block(path, start + 1, lang, "\n".join(lines[start + 1:j]) + "\n", nt.group(1) if nt else None))
        i = j + 1
    return blocks


def all_blocks() -> list[Block]:
    return [b for f in doc_files() for b in collect_blocks(f)]


def shell_commands(code: str) -> list[list[str]]:
    """The simple commands of a bash block, each as its argv: continuation lines joined, heredoc
    bodies and comments left out, split at ``&&``, ``||``, ``;``, ``|`` and ``&``."""
    logical, buf, heredoc = [], "", None
    for raw in code.splitlines():
        if heredoc is not None:
            if raw.strip() == heredoc:
                heredoc = None
            continue
        m = re.search(r"<<-?\s*['\"]?(\w+)['\"]?", raw)
        if m:
            heredoc = m.group(1)
            raw = raw[: m.start()]
        if raw.rstrip().endswith("\\"):
            buf += raw.rstrip()[:-1] + " "
            continue
        logical.append(buf + raw)
        buf = ""
    if buf:
        logical.append(buf)
    commands = []
    for line in logical:
        lex = shlex.shlex(line, posix=True, punctuation_chars=True)
        lex.whitespace_split = True
        lex.commenters = "#"
        cur: list[str] = []
        for tok in lex:
            if tok in ("&&", "||", ";", "|", "&"):
                if cur:
                    commands.append(cur)
                cur = []
            elif tok.startswith((">", "<")) or tok in ("2>", "2>&1"):
                cur.append(None)  # a redirection: its target follows
            else:
                cur.append(tok)
        if cur:
            commands.append(cur)
    # drop redirections and their targets
    out = []
    for cmd in commands:
        argv, skip = [], False
        for tok in cmd:
            if tok is None:
                skip = True
                continue
            if skip:
                skip = False
                continue
            argv.append(tok)
        if argv:
            out.append(argv)
    return out


def command_module(argv: list[str]) -> tuple[str | None, list[str], str]:
    """(the module whose ``build_parser`` parses it, its arguments, the program's name)."""
    if argv[0] in ("python", "python3") and len(argv) > 2 and argv[1] == "-m":
        return argv[2], argv[3:], argv[2]
    if argv[0] == "tether-aerocapture":
        return "tether_env.cli", argv[1:], argv[0]
    if argv[0] == "tether-agents" and len(argv) > 1:
        from agents.__main__ import COMMANDS

        name = argv[1].replace("_", "-")
        if name not in COMMANDS:
            raise AssertionError(f"tether-agents: no command {argv[1]!r} (expected one of {', '.join(COMMANDS)})")
        return COMMANDS[name][0], argv[2:], f"tether-agents {name}"
    return None, argv[1:], argv[0]


def check_command(argv: list[str]):
    """Parse one command with its own parser; AssertionError naming the flag if it is refused.
    Returns the parsed namespace (None for a program without a parser here)."""
    module, args, prog = command_module(argv)
    if module is None or module in ("pytest", "sphinx", "pip"):
        return None
    mod = importlib.import_module(module)
    parser = getattr(mod, "build_parser", None)
    if parser is None:
        return None
    parser = parser()
    parser.exit_on_error = False
    try:
        return parser.parse_args(args)
    except SystemExit as exc:
        raise AssertionError(f"{prog}: its parser refuses {shlex.join(args)!r} (exit {exc.code})") from None
    except Exception as exc:  # argparse.ArgumentError with exit_on_error=False
        raise AssertionError(f"{prog}: its parser refuses {shlex.join(args)!r}: {exc}") from None


def is_expensive(argv: list[str]) -> bool:
    module, args, _ = command_module(argv)
    if argv[0] == "pip" or module in EXPENSIVE_MODULES:
        return True
    if module == "agents.evaluate":
        ns = check_command(argv)
        return ns is None or ns.episodes > CHEAP_EPISODES
    if module is None and argv[0] not in SHELL_TOOLS:
        return True  # a program this test does not know how long it takes
    return False


def runnable(block: Block) -> bool:
    if block.no_test:
        return False
    if block.lang == "python":
        return True
    return not any(is_expensive(c) for c in shell_commands(block.code))


BLOCKS = all_blocks()
BASH = [b for b in BLOCKS if b.lang == "bash"]
PYTHON = [b for b in BLOCKS if b.lang == "python"]


def _id(b: Block) -> str:
    return b.where


# --- collected from the Markdown -------------------------------------------------------------


def test_blocks_are_collected_from_the_readme_and_the_docs():
    files = {b.path.relative_to(ROOT).as_posix() for b in BLOCKS}
    assert "README.md" in files
    assert {"docs/getting-started.md", "docs/tutorials/train-ppo.md", "docs/tutorials/studies.md"} <= files
    readme = [b for b in BLOCKS if b.path.name == "README.md" and b.lang == "bash"]
    # the Quick start: the install + main job, then the test suite (what .ci/run runs)
    ci = (ROOT / ".ci" / "run").read_text()
    assert readme[0].code.strip() in ci and readme[1].code.strip() in ci
    assert sum(runnable(b) for b in BLOCKS) >= 10


@pytest.mark.parametrize("block", BASH, ids=_id)
def test_every_command_parses_with_its_parser(block):
    for argv in shell_commands(block.code):
        check_command(argv)


@pytest.mark.parametrize("block", PYTHON, ids=_id)
def test_every_python_block_compiles(block):
    compile(block.code, block.where, "exec")


def test_a_broken_flag_fails():
    """The check catches a renamed flag: the README's main job with --episodes misspelt."""
    main_job = next(c for b in BASH if b.path.name == "README.md" for c in shell_commands(b.code)
                    if c[:3] == ["python", "-m", "agents.evaluate"])
    check_command(main_job)
    broken = ["--episodez" if a == "--episodes" else a for a in main_job]
    with pytest.raises(AssertionError, match="agents.evaluate: its parser refuses"):
        check_command(broken)
    bad_sub = ["tether-aerocapture", "simulat", "paper_calibrated"]
    with pytest.raises(AssertionError, match="tether-aerocapture"):
        check_command(bad_sub)


def test_no_test_comments_give_a_reason():
    for b in BLOCKS:
        assert b.no_test is None or len(b.no_test.split()) >= 2, f"{b.where}: <!-- no-test: ... --> needs a reason"


# --- run ------------------------------------------------------------------------------------------

PAGES = sorted({b.path for b in BLOCKS if runnable(b)}, key=lambda p: p.as_posix())


def _run(block: Block, cwd: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "MPLBACKEND": "Agg"}
    if block.lang == "python":
        cmd = [sys.executable, "-c", block.code]
    else:
        cmd = ["bash", "-euo", "pipefail", "-c", block.code]
    bindir = str(Path(sys.executable).parent)  # python, tether-aerocapture of this interpreter first
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_the_cheap_blocks_run(page, tmp_path):
    """Each page's runnable blocks, in order, in one temporary folder (a later block may read what
    an earlier one wrote)."""
    for block in (b for b in BLOCKS if b.path == page and runnable(b)):
        res = _run(block, tmp_path)
        assert res.returncode == 0, f"{block.where} failed ({block.lang}):\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"


@pytest.mark.slow
def test_a_broken_env_id_fails_when_run(tmp_path):
    block = next(b for b in PYTHON if b.path.name == "README.md")
    broken = Block(block.path, block.line, "python", block.code.replace("TetherAerocapture-v1", "TetherAerocapture-v9"),
                   None)
    assert broken.code != block.code
    assert _run(broken, tmp_path, timeout=300).returncode != 0


# --- generated from the code ----------------------------------------------------------------------


def test_the_readme_leaderboard_is_the_generated_one():
    import leaderboard

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert leaderboard.readme_current(text) == leaderboard.readme_block(), \
        "README.md's leaderboard differs from docs/results: run python docs/_ext/leaderboard.py --write"


def test_every_results_file_makes_a_table():
    import leaderboard

    tables = leaderboard.all_tables()
    assert set(leaderboard.SETTINGS) <= set(tables)
    for name, text in tables.items():
        res = leaderboard.load(name)
        for policy, s in res["summaries"].items():
            if not s.get("ceiling"):
                assert leaderboard.label(policy) in text and f"{s['within_limits_rate']:.3f}" in text, (name, policy)
    specs = leaderboard.policies_table()
    for name in tables:
        for policy, s in leaderboard.load(name)["summaries"].items():
            assert s.get("ceiling") or f"`{policy}`" in specs, policy


def test_the_scenario_key_page_follows_the_schema(monkeypatch):
    import dataclasses

    import tether_docs

    from tether_env import scenario as S

    page = tether_docs.scenario_keys_page()
    for section, cls in S._SECTIONS.items():
        for f in dataclasses.fields(cls):
            assert f"`{section}.{f.metadata['key']}`" in page
    # a changed default changes the page (no hand edit)
    f = next(f for f in dataclasses.fields(S.MissionConfig) if f.metadata["key"] == "tension_limit_fraction")
    meta = dict(f.metadata, default=0.77)
    monkeypatch.setattr(f, "metadata", meta)
    assert "`0.77`" in tether_docs.scenario_keys_page() and "`0.77`" not in page


def test_the_env_pages_carry_the_docstring_sections():
    import tether_docs

    from tether_env.envs import ENV_SPECS
    from tether_env.envs.aerocapture import TetherAerocaptureEnv

    _, sections = tether_docs.docstring_sections(TetherAerocaptureEnv.__doc__)
    wanted = {"Action Space", "Observation Space", "Rewards", "Episode End", "Info", "Arguments", "Version History"}
    assert wanted <= set(sections)
    for env_id in ENV_SPECS:
        page = tether_docs.env_page(env_id)
        assert page.startswith(f"(env-{env_id.lower()})=\n# {env_id}\n")
        for head in sections:
            assert f"\n## {head}\n" in page


def test_the_cli_page_names_every_command():
    import tether_docs

    from agents.__main__ import COMMANDS

    page = tether_docs.cli_page()
    assert ":module: tether_env.cli" in page
    for module, _ in COMMANDS.values():
        assert f":module: {module}" in page
        assert hasattr(importlib.import_module(module), "build_parser"), module


@pytest.mark.slow
def test_the_docs_build_without_warnings(tmp_path):
    """The site builds with -W -n (warnings are errors, every reference resolves), and the command
    reference shows a help text read from the parser itself."""
    for mod in ("sphinx", "myst_parser", "furo", "sphinxarg"):
        pytest.importorskip(mod, reason='the docs extra: pip install -e ".[docs]"')
    out = tmp_path / "html"
    res = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-b", "html",
                          "-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-5000:]
    for page in ("index", "getting-started", "tutorials/train-ppo", "reference/generated/env-TetherAerocapture-v1",
                 "reference/generated/scenario-keys", "reference/generated/cli", "reference/api/generated/tether_env",
                 "explanation/physics", "explanation/benchmark", "results/index", "changelog"):
        assert (out / f"{page}.html").is_file(), page
    from agents.evaluate import build_parser

    helptext = next(a.help for a in build_parser()._actions if "--episodes" in a.option_strings)
    assert html.escape(helptext, quote=False) in (out / "reference/generated/cli.html").read_text()
