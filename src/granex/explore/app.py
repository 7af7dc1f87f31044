"""The bokeh server of ``granex explore``: one page with the model and the record views.

:func:`make_document` fills a bokeh Document (two tabs); :func:`serve` runs bokeh's server on
127.0.0.1 (by default) until interrupted. BokehJS comes from the server itself (bokeh's
default resources for a server): the page loads nothing from outside.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
from typing import Any

from bokeh.document import Document
from bokeh.layouts import column
from bokeh.models import Div, TabPanel, Tabs

from granex import __version__
from granex.errors import InputFileError
from granex.explore import DEFAULT_PORT
from granex.explore.model_page import ModelPage
from granex.explore.record_page import RecordPage

__all__ = ["DEFAULT_PORT", "UPLOAD_LIMIT", "make_document", "serve"]

#: The largest websocket message [bytes]: an upload travels in one, base64-encoded (4/3 of the
#: file), so files up to about 190 MB load through the page (bokeh's default, 20 MiB, about 15 MB);
#: a larger record is given on the command line (``granex explore RECORD``), read from disk.
UPLOAD_LIMIT = 256 * 1024**2

def make_document(doc: Document, record: str | os.PathLike | None = None) -> dict[str, Any]:
    """Fill ``doc`` with the two views (the record's tab first when ``record`` is given).

    Returns the pages by name (``"model"``, ``"record"``), for tests and benchmarks.
    """
    model = ModelPage(doc)
    rec = RecordPage(doc, record)
    tabs = Tabs(tabs=[TabPanel(child=model.layout, title="model"),
                      TabPanel(child=rec.layout, title="record")],
                active=1 if record is not None else 0)
    head = Div(text=f"<b>granex explore</b> {__version__}: the extreme-event model (D'Anna et "
                    "al., EPL 61, 60, 2003) and your record. Lengths in nm, angles in mrad, "
                    "times in s unless a label says otherwise.")
    doc.add_root(column(head, tabs))
    doc.title = "granex explore"
    if doc.session_context is not None:
        doc.on_session_destroyed(lambda ctx: rec.close())
    return {"model": model, "record": rec}


def serve(record: str | os.PathLike | None = None, *, port: int = DEFAULT_PORT,
          address: str = "127.0.0.1", open_browser: bool = True) -> None:
    """Serve the page at ``http://ADDRESS:PORT/`` until Ctrl-C (or SIGTERM).

    Only pages from that address and port may open the server's websocket.
    """
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import Server

    if record is not None:
        from granex import io

        io.check_input_file(record, what="record")
    app = Application(FunctionHandler(functools.partial(make_document, record=record)))
    origins = [f"{address}:{port}"] + ([f"localhost:{port}"] if address == "127.0.0.1" else [])
    try:
        server = Server({"/": app}, address=address, port=port,
                        allow_websocket_origin=origins, num_procs=1,
                        websocket_max_message_size=UPLOAD_LIMIT)
    except OSError as exc:  # the port is taken (or not ours to bind)
        raise InputFileError(f"cannot serve on {address}:{port}: {exc.strerror or exc}",
                             "give another --port") from exc
    server.start()
    url = f"http://{address}:{port}/"
    print(f"granex explore: serving {url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    if open_browser:
        server.io_loop.add_callback(server.show, "/")
    # SIGTERM stops the server as Ctrl-C does (there is no output to clean up); the handler
    # before it comes back after
    previous = signal.signal(signal.SIGTERM, lambda signum, frame:
                             server.io_loop.add_callback_from_signal(server.io_loop.stop))
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        server.stop()
        print("granex explore: stopped", file=sys.stderr)
