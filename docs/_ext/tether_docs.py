"""Sphinx extension of the tether-aerocapture docs: the pages generated from the code.

At ``builder-inited`` it writes Markdown pages under ``docs/**/generated/`` (not committed; rewritten
only when their text changes, so incremental builds stay incremental):

- ``reference/generated/env-<id>.md``: one page per registered environment id, in Gymnasium's
  environment-page shape, from :class:`tether_env.envs.aerocapture.TetherAerocaptureEnv`'s docstring
  (its ``## Section`` blocks), the id's registration (:data:`tether_env.envs.ENV_SPECS`), its spaces and
  its scenario's limits;
- ``reference/generated/scenario-keys.md``: every scenario key from the schema in
  :mod:`tether_env.scenario` (the ``spec(...)`` metadata of each section's dataclass);
- ``reference/api/generated/<package>.md``: ``automodule`` of every module found in the packages;
- ``results/generated/leaderboard-<setting>.md``: the leaderboard tables from ``docs/results/*.json``
  (:mod:`leaderboard`);
- ``results/generated/studies.md``: the index of ``studies/<name>/README.md``.

It also converts the Markdown that some docstrings carry (``## Heading`` lines and pipe tables) into
reStructuredText for autodoc.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent

ENV_CLASS = "tether_env.envs.aerocapture.TetherAerocaptureEnv"

# ---------------------------------------------------------------------------------------------------
# helpers


def write_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` unless it already holds exactly that; True if written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return False
    path.write_text(text, encoding="utf-8")
    return True


_ROLE = re.compile(r":(?:py:)?(class|func|meth|attr|data|mod|exc|obj|const):`(~?)([^`<]+?)(?:\s*<([^>]+)>)?`")
_LITERAL = re.compile(r"``(.+?)``")


def rst_inline_to_myst(text: str, module: str, cls: str | None = None) -> str:
    """reST inline markup of a docstring in MyST: ````x```` -> `` `x` ``, ``:class:`X``` ->
    ``{py:class}`X``` with a bare name qualified by ``module`` (and ``cls`` for methods/attributes)."""

    def role(m: re.Match) -> str:
        kind, tilde, target, explicit = m.group(1), m.group(2), m.group(3).strip(), m.group(4)
        if explicit:
            return f"{{py:{kind}}}`{target} <{explicit.strip()}>`"
        if "." not in target.lstrip("~"):
            if kind in ("meth", "attr") and cls:
                target, tilde = f"{module}.{cls}.{target}", "~"
            elif kind != "mod":
                target, tilde = f"{module}.{target}", "~"
        return f"{{py:{kind}}}`{tilde}{target}`"

    text = _ROLE.sub(role, text)
    return _LITERAL.sub(lambda m: "`" + m.group(1) + "`", text)


def docstring_sections(doc: str) -> tuple[str, dict[str, str]]:
    """A Gymnasium-shaped docstring split at its ``## Heading`` lines: (summary, {heading: body})."""
    import inspect

    text = inspect.cleandoc(doc)
    parts = re.split(r"^## +(.+?)\s*$", text, flags=re.M)
    summary, sections = parts[0].strip(), {}
    for head, body in zip(parts[1::2], parts[2::2], strict=True):
        sections[head.strip()] = body.strip()
    return summary, sections


# ---------------------------------------------------------------------------------------------------
# environment pages


def _fmt_num(v: float, unit: str = "") -> str:
    s = f"{v:.4g}"
    return f"{s} {unit}".strip()


def env_page(env_id: str) -> str:
    """The reference page of one environment id."""
    import gymnasium as gym

    import tether_env  # noqa: F401  (registers the ids)
    from tether_env.envs import ENV_SPECS, aerocapture
    from tether_env.envs.core import OBS_BOUND, build_config
    from tether_env.scenario import load_scenario

    kind, scenario = ENV_SPECS[env_id]
    spec = gym.spec(env_id)
    module, cls = ENV_CLASS.rsplit(".", 1)
    summary, sections = docstring_sections(aerocapture.TetherAerocaptureEnv.__doc__)
    conv = lambda s: rst_inline_to_myst(s, module, cls)  # noqa: E731
    cfg_m = build_config(scenario=scenario, model=kind, observation="measured")
    cfg_f = build_config(scenario=scenario, model=kind, observation="full")
    scn = load_scenario(scenario)
    strength = scn.tether.strength_N
    melt = scn.tether.melting_temperature_K
    t_lim = scn.mission.temperature_limit_K or 0.8 * melt
    ctrl = scn.run.control_dt_s

    slug = env_id.lower()
    lines = [f"(env-{slug})=", f"# {env_id}", ""]
    model_words = {"lumped": "the 3-D thermo-elastic lumped-mass tether", "dumbbell": "the 2-D dumbbell"}[kind]
    lines += [f"{model_words[0].upper()}{model_words[1:]} on the `{scenario}` scenario.", ""]
    if summary:
        lines += [conv(summary), ""]
    if env_id.endswith("-v1"):
        lines += [f"```{{image}} /_static/env_frame_{slug}.png", f":alt: a rendered frame of {env_id}", "```", ""]
    lines += [
        "| property | value |", "|---|---|",
        "| Action space | `Box(-1.0, 1.0, (1,), float32)` |",
        f"| Observation space | `Box({-OBS_BOUND:.1f}, {OBS_BOUND:.1f}, ({cfg_m.obs_dim},), float32)` "
        f"(`observation=\"full\"`: `({cfg_f.obs_dim},)`) |",
        f"| Registered keywords | `model={kind!r}`, `scenario={scenario!r}` |",
        f"| Entry point | `{spec.entry_point}` |",
        f"| Vector entry point | `{spec.vector_entry_point}` |",
        f"| Make | `gymnasium.make(\"{env_id}\")`, `gymnasium.make_vec(\"{env_id}\", num_envs=n)` |",
        "",
        "The scenario's numbers that the spaces, the rewards and the limits below are scaled by "
        "(generated from the scenario file):",
        "",
        "| quantity | value |", "|---|---|",
        f"| control step (`run.ctrl_dt_s` or `run.output_dt_s`) | {_fmt_num(ctrl, 's')} |",
        f"| reel speed range (`deployer.max_speed_m_s`) | +-{_fmt_num(scn.deployer.max_speed_m_s, 'm/s')} |",
        f"| reel acceleration (`deployer.max_acceleration_m_s2`) | {_fmt_num(scn.deployer.max_acceleration_m_s2, 'm/s^2')} |",
        f"| tether length (`tether.length_km`) | {_fmt_num(scn.tether.length_m / 1e3, 'km')} |",
        f"| breaking strength | {_fmt_num(strength, 'N')} |",
        f"| working tension limit (`mission.tension_limit_fraction` = "
        f"{scn.mission.tension_limit_fraction:g}) | {_fmt_num(scn.mission.tension_limit_fraction * strength, 'N')} |",
        f"| melting temperature / working limit | {_fmt_num(melt, 'K')} / {_fmt_num(t_lim, 'K')} |",
        f"| tension check (`mission.tension_check`) | `{scn.mission.tension_check}` |",
        f"| density sigma of ln, nominal / hard (`dispersion.*`) | {scn.dispersion.density_sigma_ln:g} / "
        f"{scn.dispersion.hard_density_sigma_ln:g} |",
        f"| time limit (`run.max_time_s`) | {_fmt_num(scn.run.max_time_s, 's')} |",
        "",
    ]
    order = ["Description", "Action Space", "Observation Space", "Rewards", "Starting State", "Episode End",
             "Info", "Vectorised use", "Arguments", "Version History"]
    for head in order + [h for h in sections if h not in order]:
        if head not in sections:
            continue
        body = conv(sections[head])
        if head == "Arguments":
            body = body.replace('"TetherAerocapture-v1"', f'"{env_id}"')
            body += (f"\n\nThis id registers `model={kind!r}` and `scenario={scenario!r}`; keyword arguments "
                     f"given to `gymnasium.make` override them.")
        lines += [f"## {head}", "", body, ""]
        if head == "Episode End" and env_id.endswith("-v1"):
            lines += ["An episode of this id (the passive tether on evaluation seed 0, nominal dispersions), "
                      "read from `info` at every control step:", "",
                      f"```{{image}} /_static/episode_traces_{slug}.png",
                      f":alt: altitude, tension and temperature over one episode of {env_id}", "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def env_index(env_ids) -> str:
    lines = ["# Environments", "",
             "One page per registered id, generated from the environment's docstring, its registration and "
             "its scenario.", "",
             "| id | model | scenario |", "|---|---|---|"]
    from tether_env.envs import ENV_SPECS

    for env_id in env_ids:
        kind, scenario = ENV_SPECS[env_id]
        lines.append(f"| {{doc}}`{env_id} <env-{env_id}>` | {kind} | `{scenario}` |")
    lines += ["", "```{toctree}", ":hidden:", "", *[f"env-{e}" for e in env_ids], "```", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------
# scenario keys

_UNITS = [  # key suffix -> unit, longest first
    ("_m_s_per_N", "m/s per N"), ("_kg_m3", "kg/m^3"), ("_W_m_K", "W/(m K)"), ("_J_kg_K", "J/(kg K)"),
    ("_m_s2", "m/s^2"), ("_rad_s", "rad/s"), ("_per_K", "1/K"), ("_m_s", "m/s"), ("_GPa", "GPa"),
    ("_km", "km"), ("_mm", "mm"), ("_deg", "deg"), ("_kg", "kg"), ("_m2", "m^2"), ("_K", "K"),
    ("_N", "N"), ("_s", "s"),
]


def key_unit(key: str) -> str:
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return "-"


def _cell(v) -> str:
    if v is None:
        return "`null`"
    if isinstance(v, bool):
        return "`true`" if v else "`false`"
    if isinstance(v, float):
        return f"`{v:.10g}`"
    return f"`{v}`"


def scenario_keys_page() -> str:
    """Every scenario key, from the schema: path, unit, default, allowed values, meaning, and the
    value in benchmark v1's scenario."""
    from tether_env import scenario as S
    from tether_env.physics.planets import PLANETS

    v1 = S.to_dict(S.load_scenario("control_benchmark_v1"))
    lines = [
        "(scenario-keys)=",
        "# Scenario keys", "",
        "Every key a scenario file (`configs/scenarios/*.yaml`) or a `--set section.key=value` override "
        "accepts, generated from the schema in {py:mod}`tether_env.scenario`. Values are in the unit "
        "its name carries (converted to SI once, on loading). *required* means the file (or its `base:`) "
        "must give it; the last column is the value in `control_benchmark_v1`, the scenario of the v1 "
        "environments. Loading refuses an unknown key, a wrong type, a value outside its range and a "
        "missing key with a message naming the key.", "",
        "A file may start from another with `base: <file>.yaml` and override only what changes; "
        "`name:` and `description:` are free text. The sections "
        + ", ".join(f"`{s}`" for s in sorted(S._OPTIONAL_SECTIONS)) + " may be left out (every key has a "
        "default).", "",
        "## planet", "",
        "| key | unit | default | allowed | meaning | v1 |", "|---|---|---|---|---|---|",
        f"| `planet.name` | - | *required* | one of {', '.join(repr(p) for p in PLANETS)} | the planet's data "
        f"({{py:mod}}`tether_env.physics.planets`) | `{v1['planet']['name']}` |", "",
    ]
    for section, cls in S._SECTIONS.items():
        doc = " ".join((cls.__doc__ or "").split())
        lines += [f"## {section}", "", rst_inline_to_myst(doc, "tether_env.scenario"), "",
                  "| key | unit | default | allowed | meaning | v1 |", "|---|---|---|---|---|---|"]
        for f in dataclasses.fields(cls):
            meta = f.metadata
            typ = S._field_type(cls, f)
            default = "*required*" if meta["default"] is S._REQUIRED else _cell(meta["default"])
            allowed = S._allowed_text(meta, typ).replace("|", "\\|")
            meaning = (meta["doc"] or "").replace("|", "\\|")
            value = _cell(v1[section][meta["key"]])
            lines.append(f"| `{section}.{meta['key']}` | {key_unit(meta['key'])} | {default} | {allowed} | "
                         f"{meaning} | {value} |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


# ---------------------------------------------------------------------------------------------------
# command-line reference


def agent_commands() -> dict[str, tuple[str, str]]:
    """{command: (module, what it does)} of ``tether-agents`` (:mod:`agents.__main__`)."""
    try:
        from agents.__main__ import COMMANDS
    except ImportError:
        return {}
    return dict(COMMANDS)


def cli_page() -> str:
    """Every command, rendered by sphinx-argparse from its ``build_parser()``."""
    lines = ["(cli)=", "# Command line", "",
             "Generated from each command's argparse parser (`build_parser()`); `--help` prints the same.", "",
             "## `tether-aerocapture`", "",
             "The simulator's command (`tether_env.cli`): `simulate`, `sweep`, `corridor`, `reproduce`.", "",
             "```{eval-rst}", ".. argparse::", "   :module: tether_env.cli", "   :func: build_parser",
             "   :prog: tether-aerocapture", "```", ""]
    cmds = agent_commands()
    if cmds:
        lines += ["## The agents' commands", "",
                  "Each is `python -m <module>` from a checkout, or `tether-agents <command>` with the same "
                  "arguments:", "", "| command | module | what |", "|---|---|---|"]
        lines += [f"| {{ref}}`tether-agents {c} <{m.replace('.', '-')}>` | `python -m {m}` | {w} |"
                  for c, (m, w) in cmds.items()]
        lines.append("")
        for _c, (m, w) in cmds.items():
            lines += [f"({m.replace('.', '-')})=", f"### `python -m {m}`", "", f"{w[0].upper()}{w[1:]}.", "",
                      "```{eval-rst}", ".. argparse::", f"   :module: {m}", "   :func: build_parser",
                      f"   :prog: python -m {m}", "```", ""]
    return "\n".join(lines).rstrip() + "\n"


# ---------------------------------------------------------------------------------------------------
# Python API

API_PACKAGES = {
    "tether_env": "The simulator: scenarios, `simulate`, policies, outcomes, studies, the command line.",
    "tether_env.envs": "The Gymnasium layer: the single and vector environments, rollouts, sensors, rendering.",
    "tether_env.physics": "The physics kernels (numpy + numba, no gymnasium): models, atmosphere, orbit, "
                          "thermal, deployer, integration.",
    "agents": "Policies, training, evaluation and design tools for the benchmark.",
}
_SKIP_MODULES: set[str] = set()


def package_modules(package: str) -> list[str]:
    """The modules directly in ``package`` (subpackages listed separately in :data:`API_PACKAGES`,
    others recursed into)."""
    pkg = importlib.import_module(package)
    names = [package]
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        name = f"{package}.{info.name}"
        if name in API_PACKAGES or name in _SKIP_MODULES or info.name.startswith("_") and info.name != "_jit":
            continue
        if info.ispkg:
            names += [m for m in package_modules(name)]
        else:
            names.append(name)
    return names


def api_page(package: str) -> str:
    lines = [f"# `{package}`", "", API_PACKAGES[package], ""]
    for mod in package_modules(package):
        is_pkg = hasattr(importlib.import_module(mod), "__path__")
        lines += [*([f"## `{mod}`", ""] if mod != package else []), "```{eval-rst}", f".. automodule:: {mod}", "   :members:",
                  *(["   :ignore-module-all:"] if is_pkg else []), "```", ""]
    return "\n".join(lines).rstrip() + "\n"


# ---------------------------------------------------------------------------------------------------
# Markdown in docstrings -> reST (autodoc)

_TABLE_SEP = re.compile(r"^\s*\|(\s*:?-{3,}:?\s*\|)+\s*$")


def _split_row(line: str) -> list[str]:
    cells, cur, i, s = [], "", 0, line.strip()
    s = s[1:-1] if s.startswith("|") and s.endswith("|") else s
    while i < len(s):
        if s[i] == "\\" and i + 1 < len(s) and s[i + 1] == "|":
            cur += "|"
            i += 2
            continue
        if s[i] == "|":
            cells.append(cur.strip())
            cur = ""
        else:
            cur += s[i]
        i += 1
    cells.append(cur.strip())
    return cells


def markdown_to_rst_lines(lines: list[str]) -> list[str]:
    """``## Heading`` -> a rubric, pipe tables -> ``list-table`` (in place of the docstring's lines)."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = re.match(r"^(\s*)#{2,4} +(.+?)\s*$", line)
        if m:
            out += [f"{m.group(1)}.. rubric:: {m.group(2)}", ""]
            i += 1
            continue
        if line.strip().startswith("|") and i + 1 < len(lines) and _TABLE_SEP.match(lines[i + 1]):
            indent = line[: len(line) - len(line.lstrip())]
            rows = [_split_row(line)]
            i += 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append(_split_row(lines[i]))
                i += 1
            width = len(rows[0])
            if out and out[-1].strip():
                out.append("")
            out += [f"{indent}.. list-table::", f"{indent}   :header-rows: 1", ""]
            for row in rows:
                row = (row + [""] * width)[:width]
                for j, cell in enumerate(row):
                    out.append(f"{indent}   {'* -' if j == 0 else '  -'} {cell or ' '}".rstrip()
                               if cell else f"{indent}   {'* -' if j == 0 else '  -'}")
            out.append("")
            continue
        out.append(line)
        i += 1
    return out


_PIPE = re.compile(r"(``.*?``)|\|")


def escape_pipes(line: str) -> str:
    """``|x|`` in prose (a norm, ``|r x v|``) is a substitution reference in reST: escape the bars
    outside inline literals."""
    return _PIPE.sub(lambda m: m.group(1) or "\\|", line)


def process_docstring(app, what, name, obj, options, lines):
    if any(ln.lstrip().startswith(("|", "## ")) for ln in lines):
        lines[:] = markdown_to_rst_lines(list(lines))
    for i in range(1, len(lines)):  # a title underline shorter than its title
        ln, title = lines[i], lines[i - 1]
        if ln.strip() and set(ln.strip()) <= set("-=~^") and len(ln.strip()) >= 3 and title.strip() \
                and len(ln.rstrip()) < len(title.rstrip()) and not set(title.strip()) <= set("-=~^"):
            lines[i] = ln.rstrip()[0] * len(title.rstrip()) if not ln[0].isspace() else ln
    for i, ln in enumerate(lines):  # ``x: `` (a literal ending in a space) is not reST: trim it
        lines[i] = re.sub(r"``(.+?)``", lambda m: f"``{m.group(1).rstrip()}``", ln)
    for i, ln in enumerate(lines):
        if "|" in ln and not ln.lstrip().startswith(("* -", "- ", ".. ")) and not _TABLE_SEP.match(ln):
            lines[i] = escape_pipes(ln)


# ---------------------------------------------------------------------------------------------------
# references to re-exported names and to members named without their class


def _import_target(target: str):
    """The object a dotted name refers to, importing its module (None if there is none)."""
    parts = target.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except Exception:  # noqa: BLE001 - any import failure means: not this prefix
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


_OURS = ("tether_env", "agents")


def _undocumented(node, target: str, contnode):
    """A name that exists but is deliberately not in the API pages (a private helper, a member
    inherited from gymnasium or another third-party package) is shown as plain code; a name that
    does not exist stays a warning."""
    module = node.get("py:module") or ""
    cls = node.get("py:class") or ""
    for prefix in (f"{module}.{cls}." if cls else None, f"{module}." if module else None, ""):
        if prefix is None:
            continue
        name = prefix + target
        obj = _import_target(name)
        if obj is None and "." in name:  # a member of a class
            owner, _, attr = name.rpartition(".")
            holder = _import_target(owner)
            if holder is not None and attr in dir(holder):
                obj = getattr(holder, attr, None)
                defined = next((b for b in getattr(holder, "__mro__", ()) if attr in vars(b)), None)
                if defined is not None and not defined.__module__.startswith(_OURS):
                    return contnode  # inherited from a third-party base (gymnasium.Env.render_mode)
                if attr in getattr(holder, "__annotations__", {}) or defined is not None:
                    obj = obj if obj is not None else True
        if obj is None:
            continue
        last = name.rsplit(".", 1)[-1]
        home = getattr(obj, "__module__", None) or ""
        if last.startswith("_") or (home and not home.startswith(_OURS)):
            return contnode
        return contnode  # exists in our code but has no documented entry (undocumented data)
    if "." not in target:  # a bare name: a compiled kernel or helper of another of our modules
        import sys

        for modname, mod in list(sys.modules.items()):
            if modname.startswith(_OURS) and target in getattr(mod, "__dict__", {}):
                return contnode
    if "." in target:  # an instance attribute that a third-party base declares
        owner, _, attr = target.rpartition(".")
        for prefix in (f"{module}." if module else "", ""):
            holder = _import_target(prefix + owner)
            for base in getattr(holder, "__mro__", ())[1:]:
                if not base.__module__.startswith(_OURS) and (attr in dir(base) or attr in getattr(base, "__annotations__", {})):
                    return contnode
    if cls:
        holder = _import_target(f"{module}.{cls}")
        for base in getattr(holder, "__mro__", ())[1:]:
            if not base.__module__.startswith(_OURS) and (target in dir(base) or target in getattr(base, "__annotations__", {})):
                return contnode
    return None


def resolve_missing(app, env, node, contnode):
    """Resolve a Python reference the domain did not find: a re-exported name
    (``tether_env.envs.TetherAerocaptureEnv``) to where it is documented, and a bare name to the one
    documented object of that name in the same module (or, failing that, anywhere)."""
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    target = "".join(node["reftarget"].split()).lstrip("~.")
    objects = domain.objects
    candidates = []
    obj = _import_target(target) if "." in target else None
    if obj is not None:
        mod, qual = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(mod, str) and isinstance(qual, str) and f"{mod}.{qual}" in objects:
            candidates = [f"{mod}.{qual}"]
    if not candidates:
        last = target.rsplit(".", 1)[-1]
        suffix = "." + target
        pool = [n for n in objects if n.endswith(suffix)] or [n for n in objects if n.rsplit(".", 1)[-1] == last]
        module = node.get("py:module") or ""
        cls = node.get("py:class") or ""
        near = [n for n in pool if cls and n.startswith(f"{module}.{cls}.")] or \
               [n for n in pool if module and n.startswith(module + ".")] or pool
        if len(near) == 1:
            candidates = near
        elif len(set(near)) > 1 and cls:
            # a method named from a subclass: the one of a base class that is documented
            import inspect

            owner = _import_target(f"{module}.{cls}")
            for base in inspect.getmro(owner) if inspect.isclass(owner) else ():
                name = f"{base.__module__}.{base.__qualname__}.{last}"
                if name in objects:
                    candidates = [name]
                    break
    if not candidates:
        return _undocumented(node, target, contnode)
    entry = objects[candidates[0]]
    from sphinx.util.nodes import make_refnode

    return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, candidates[0])


# ---------------------------------------------------------------------------------------------------
# results and studies


def studies_index(studies_dir: Path) -> str:
    """One line per ``studies/<name>/README.md``: its title, question and answer (tolerates none)."""
    lines = ["| study | question | answer |", "|---|---|---|"]
    found = 0
    for readme in sorted(studies_dir.glob("*/README.md")) if studies_dir.is_dir() else []:
        text = readme.read_text(encoding="utf-8")
        title = re.search(r"^# +(.+?)\s*$", text, re.M)
        q = re.search(r"\*\*Question\.\*\*\s*(.+?)(?:\n\s*\n|\n\*\*|\Z)", text, re.S)
        a = re.search(r"\*\*Answer\.\*\*\s*(.+?)(?:\n\s*\n|\n\*\*|\Z)", text, re.S)

        def one(m, first: bool = True):
            if not m:
                return "-"
            text = " ".join(m.group(1).split())
            if first:  # the index shows the first sentence; the study's README has the rest
                cut = re.search(r"[.?!](?=\s+[A-Z(`*])", text)
                text = text[: cut.end()] if cut else text
            if text.endswith(":"):  # the answer goes on in a table
                text = text[:-1].rstrip() + ": see the study's table."
            return text.replace("|", "\\|")

        name = readme.parent.name
        head = one(title, first=False) if title else name
        lines.append(f"| **{head}** (`studies/{name}/`) | {one(q)} | {one(a)} |")
        found += 1
    if not found:
        return "No study records are in `studies/` yet.\n"
    return "\n".join(lines) + "\n"


def leaderboards_page() -> str:
    """Every results file's leaderboard under a heading of its tier and sensor setting."""
    import leaderboard

    tier_names = {"nominal": "Main tier (`nominal`)", "gram": "Mars-GRAM tier (`gram`)", "hard": "Hard tier (`hard`)"}
    lines = []
    for name, text in leaderboard.all_tables(DOCS / "results").items():
        tier, sensors = leaderboard.SETTINGS.get(name, (name, ""))
        head = f"{tier_names.get(tier, tier)}, {sensors} sensors" if sensors else name
        lines += [f"## {head}", "", text, ""]
    if lines:
        lines += ["## The policies", "", leaderboard.policies_table(DOCS / "results"), ""]
    return "\n".join(lines).rstrip() + "\n" if lines else "No results files are in `docs/results/` yet.\n"


def training_config_page() -> str:
    """Every key of an ``agents.train`` config, from the schema in :mod:`agents.training.schema`."""
    from agents.training.schema import schema_markdown

    return ("# Training configuration\n\n"
            "The keys a `python -m agents.train --config FILE` config may set under an environment id "
            "(rl-baselines3-zoo style: `TetherAerocapture-v1: {key: value, ...}`), generated from the schema in "
            "{py:mod}`agents.training.schema`. `python -m agents.train --config FILE --check` validates a file "
            "and writes nothing; every refusal is one line naming the file, the id, the key, the value and what "
            "is allowed.\n\n" + schema_markdown())


def generate(app=None) -> list[Path]:
    """Write every generated page; the paths written (changed) this time."""
    import leaderboard

    from tether_env.envs import ENV_SPECS

    pages: dict[Path, str] = {}
    env_ids = list(ENV_SPECS)
    env_ids = [e for e in env_ids if e.endswith("-v1")] + [e for e in env_ids if not e.endswith("-v1")]
    for env_id in env_ids:
        pages[DOCS / "reference" / "generated" / f"env-{env_id}.md"] = env_page(env_id)
    pages[DOCS / "reference" / "generated" / "envs.md"] = env_index(env_ids)
    pages[DOCS / "reference" / "generated" / "scenario-keys.md"] = scenario_keys_page()
    pages[DOCS / "reference" / "generated" / "cli.md"] = cli_page()
    pages[DOCS / "reference" / "generated" / "training-config.md"] = training_config_page()
    for package in API_PACKAGES:
        pages[DOCS / "reference" / "api" / "generated" / f"{package}.md"] = api_page(package)
    pages[DOCS / "results" / "generated" / "leaderboards.md"] = leaderboards_page()
    chart = DOCS / "results" / "generated" / "leaderboard.png"
    sources = list((DOCS / "results").glob("*.json")) + [Path(leaderboard.__file__)]
    if sources and (not chart.exists() or chart.stat().st_mtime < max(p.stat().st_mtime for p in sources)):
        leaderboard.plot(chart)
    pages[DOCS / "results" / "generated" / "studies.md"] = studies_index(ROOT / "studies")
    return [p for p, text in pages.items() if write_if_changed(p, text)]


def _napoleon_except_attributes(app) -> None:
    """Napoleon reads an attribute's first ``words: rest`` as a type and a description; the ``#:``
    comments here are prose ("what it is: why"), so napoleon is kept to functions, classes and modules."""
    from sphinx.ext import napoleon

    listeners = app.events.listeners.get("autodoc-process-docstring", [])
    for listener in list(listeners):
        if listener.handler is napoleon._process_docstring:
            app.disconnect(listener.id)

            def handler(app, what, name, obj, options, lines, _inner=napoleon._process_docstring):
                if what not in ("attribute", "data", "property"):
                    _inner(app, what, name, obj, options, lines)

            app.connect("autodoc-process-docstring", handler, priority=listener.priority)


def _argparse_help_as_text() -> None:
    """argparse help is plain text (``configs/ppo/*.yaml`` is not emphasis): sphinx-argparse would
    parse it as reStructuredText; render each help string as one paragraph of text instead."""
    from docutils import nodes
    from sphinxarg import ext

    def paragraph(text: str):
        # sphinx-argparse writes the default as ``value``: that part is code, the rest plain text
        para = nodes.paragraph()
        for k, piece in enumerate(re.split(r"``(.*?)``", " ".join(text.split()))):
            if piece:
                para += nodes.literal(piece, piece) if k % 2 else nodes.Text(piece)
        return para

    def render_list(items, markdown_help, settings=None):
        out = []
        for element in items:
            if isinstance(element, str):
                out += [paragraph(part) for part in element.split("\n\n") if part.strip()]
            elif isinstance(element, nodes.definition):
                out += element
        return out

    ext.render_list = render_list


def setup(app):
    app.setup_extension("sphinx.ext.napoleon")
    app.setup_extension("sphinxarg.ext")
    _argparse_help_as_text()
    _napoleon_except_attributes(app)
    app.connect("builder-inited", generate)
    app.connect("autodoc-process-docstring", process_docstring)
    app.connect("missing-reference", resolve_missing)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
