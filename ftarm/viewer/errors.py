"""The viewer's error: a server or a browser that does not do its job."""

from __future__ import annotations

from ftarm.exceptions import FtarmError


class ViewerError(FtarmError):
    """The meshcat server cannot be started or the browser cannot render a page."""

    exit_status = 1
