"""Optional dependencies: an import that names the extra to install when the package is missing."""

from __future__ import annotations

import importlib
from types import ModuleType


def require(module: str, extra: str, what: str) -> ModuleType:
    """``import module``; if it is missing, ``ModuleNotFoundError`` saying which extra brings it
    (``pip install "./env-py[extra]"`` from a checkout, ``pip install "clutch_env[extra]"``)."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module.split(".")[0]:
            raise  # a dependency of the module is missing, not the module: its own message
        raise ModuleNotFoundError(
            f"{what} needs the {module.split('.')[0]!r} package, which the [{extra}] extra brings: "
            f"pip install \"./env-py[{extra}]\" (from a checkout) or pip install \"clutch_env[{extra}]\"",
            name=e.name,
        ) from None
