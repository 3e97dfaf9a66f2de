"""Optional dependencies of the integrations: imported on demand, with the extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from ftarm.exceptions import FtarmError


class MissingExtraError(FtarmError, ImportError):
    """An integration needs a package that is not installed; the message names the extra.

    Attributes:
        package: The missing package's import name.
        extra: The ftarm extra that installs it.
    """

    def __init__(self, package: str, extra: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f'ftarm.integrations.{extra} needs the {package} package: pip install "ftarm[{extra}]"'
        )


def require(package: str, extra: str) -> ModuleType:
    """Import ``package``, or raise :class:`MissingExtraError` naming ``extra``."""
    try:
        return importlib.import_module(package)
    except ImportError:
        raise MissingExtraError(package, extra) from None
