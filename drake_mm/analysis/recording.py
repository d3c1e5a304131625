"""The Meshcat of a recorded run (``--html``): made without Drake's server line.

Drake's ``Meshcat`` starts a server and logs ``Meshcat listening for connections at
http://localhost:PORT`` (through the Python logger ``drake``).  A run with ``--html``
only records the animation into ``meshcat.html``, a page that plays on its own; its
server goes when the command ends, so that line would point the reader at a page that
is gone.  :func:`recording_meshcat` drops it and prints where the recording goes.
"""

from __future__ import annotations

import contextlib
import logging
import sys

#: The start of Drake's line when a Meshcat starts its server.
SERVER_LINE = "Meshcat listening for connections"


class _DropServerLine(logging.Filter):
    """Drops the ``drake`` logger's server line, keeps every other record."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.getMessage()).startswith(SERVER_LINE)


@contextlib.contextmanager
def without_server_line():
    """Within the block, Drake's ``Meshcat listening ...`` line is not logged."""
    logger = logging.getLogger("drake")
    drop = _DropServerLine()
    logger.addFilter(drop)
    try:
        yield
    finally:
        logger.removeFilter(drop)


def recording_meshcat(page, *, announce: bool = True, stream=None):
    """A Meshcat for recording a run into ``page``, without Drake's server line.

    Parameters
    ----------
    page : path-like
        Where the run's ``meshcat.html`` will be once the run is in place (named in
        the line printed instead of Drake's).
    announce : bool
        Print that line (False: print nothing, as a quiet run).
    stream : file-like, optional
        Where that line goes (default: ``sys.stdout``).

    Returns
    -------
    pydrake.geometry.Meshcat
        On localhost, at the first free port from 7000.
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    with without_server_line():
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    if announce:
        print(f"recording the animation into {page} (written at the end of the run; "
              "open the file, no server needed)", file=stream or sys.stdout, flush=True)
    return meshcat
