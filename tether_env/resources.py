"""Where the shipped configuration files are: ``configs/`` of a checkout, or the copy a wheel
installs as package data (``tether_env/_configs/``, built from the same ``configs/`` folder by
``pyproject.toml``'s ``package-dir``). A leaf module: it imports nothing from the package.

``configs/`` stays the documented location: from a checkout (editable install or ``PYTHONPATH``)
every ``configs/...`` path of the README works as it is, and the lookups below find the same files
in an installed wheel.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent  # tether_env/
#: a checkout's configs/ (beside the package, with the project's pyproject.toml)
CHECKOUT_CONFIGS = PACKAGE_DIR.parent / "configs"
#: the package-data copy of a wheel install
INSTALLED_CONFIGS = PACKAGE_DIR / "_configs"
#: the folders shipped as package data
SHIPPED = ("scenarios", "atmospheres", "policies", "ceiling", "ppo", "select")


def configs_dir() -> Path:
    """The configs folder in use: the installed copy where the package has one (a wheel install),
    else the checkout's ``configs/`` beside the package."""
    if INSTALLED_CONFIGS.is_dir():
        return INSTALLED_CONFIGS
    return CHECKOUT_CONFIGS


def config_path(*parts: str) -> Path:
    """``configs/<parts...>`` in the folder in use (the path may not exist)."""
    return configs_dir().joinpath(*parts)


def find(value, beside: str | Path | None = None) -> Path | None:
    """The file or folder a reference names, or None where nothing is there.

    ``value`` is absolute; or relative to ``beside``, the folder of the file that holds the
    reference (a reference inside a shipped file resolves against where that file lives), or, with
    no ``beside``, to the current folder (a path typed on a command line); or a *shipped name*,
    ``configs/<folder>/<file>``, found in the configs folder in use: so every ``configs/...`` path the
    docs give works from a checkout and from an installed wheel alike."""
    text = str(value)
    if not text.strip():
        return None
    path = Path(text).expanduser()
    if path.is_absolute():
        return path if path.exists() else None
    here = (Path(beside) if beside is not None else Path.cwd()) / path
    if here.exists():
        return here
    parts = path.parts
    if len(parts) > 1 and parts[0] == "configs":
        shipped = configs_dir().joinpath(*parts[1:])
        if shipped.exists():
            return shipped
    return None


def portable_name(path: str | Path) -> str:
    """How a record (a run directory's config) names a file it was made with: the shipped name
    ``configs/...`` where the file is in the configs folder in use (valid from a checkout and a wheel
    alike, :func:`find`), else its absolute path."""
    path = Path(path).resolve()
    try:
        return "configs/" + path.relative_to(configs_dir().resolve()).as_posix()
    except ValueError:
        return str(path)
