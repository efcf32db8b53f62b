"""Sphinx configuration of the tether-aerocapture documentation.

Build: ``python -m sphinx -W --keep-going -n -b html docs docs/_build/html`` (``pip install -e ".[rl,docs]"``).
The environment pages, the scenario keys, the Python API pages, the leaderboard and the studies index
are generated at build time by ``docs/_ext/tether_docs.py`` into ``docs/**/generated/`` (not committed).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import tether_env  # noqa: E402

project = "tether-aerocapture"
author = "the tether-aerocapture authors"
copyright = "the tether-aerocapture authors, MIT licence"  # noqa: A001
release = version = tether_env.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "tether_docs",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
# physics.md is included by explanation/physics.md; results/generated/*.md by results/index.md
exclude_patterns = ["_build", "benchmark", "physics.md", "results/generated", "_scripts", "_ext",
                    "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath", "attrs_inline"]
myst_heading_anchors = 3
# "--flag" in prose stays two hyphens (no en dash), quotes stay straight
smartquotes = False

html_theme = "furo"
html_title = "tether-aerocapture"
html_static_path = ["_static"]
html_logo = None
html_theme_options = {"sidebar_hide_name": False}

autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
# gymnasium's own docstrings (Env.step, ...) are Google style and describe gymnasium, not this package
autodoc_inherit_docstrings = False
autodoc_mock_imports: list[str] = []

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_param = False
napoleon_use_rtype = False
napoleon_use_ivar = False
# an "Attributes" section is prose (name : what, unit), rendered as the parameters are (no type links)
napoleon_custom_sections = [("Attributes", "params_style")]

nitpicky = True
# third-party names in signatures and docstrings: the build is offline (no intersphinx inventories),
# so references into these packages are not links
_THIRD_PARTY = ("numpy", "np", "pathlib", "argparse", "collections", "abc", "typing", "sympy", "scipy", "numba",
                "gymnasium", "gym", "stable_baselines3", "torch", "dask", "distributed", "matplotlib", "concurrent",
                "multiprocessing", "dataclasses", "enum", "io", "os", "types", "yaml", "tqdm", "threadpoolctl", "cma")
nitpick_ignore_regex = [
    (r"py:.*", rf"~?({'|'.join(_THIRD_PARTY)})(\..*)?"),
    (r"py:.*", r"(Path|Iterable|Sequence|Mapping|Callable|Any|Generator|ArgumentParser|Namespace|ndarray|Env|VecEnv)"),
]
nitpick_ignore: list[tuple[str, str]] = []
