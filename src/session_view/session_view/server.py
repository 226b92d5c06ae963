"""The page's web server: Bokeh's server (tornado) on a thread and event loop of its own, no rclpy.

Bokeh serves its own BokehJS from the installed package (no internet at run time). Each browser
that opens the page gets a document (:mod:`session_view.page`) whose periodic callback, on this
thread, redraws from the latest frame; the ROS callbacks never wait on it.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from typing import Any

__all__ = ["PageServer"]

LOOPBACK = ("127.0.0.1", "localhost")


class PageServer:
    """Serve ``make_doc`` at ``http://address:port/``; :meth:`start` returns once it listens."""

    def __init__(self, make_doc: Callable[[Any], None], address: str, port: int) -> None:
        self.make_doc = make_doc
        self.address = address
        self.requested_port = port
        self.port = 0
        self.error: BaseException | None = None
        self._ready = threading.Event()
        self._loop: Any = None
        self._server: Any = None
        self._thread = threading.Thread(target=self._run, name="session-view-http", daemon=True)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.address in ("0.0.0.0", "::") else self.address
        return f"http://{host}:{self.port}/"

    def start(self, timeout_s: float = 30.0) -> None:
        """Bind and listen; raises OSError (port taken, bad address) with what was asked for."""
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise OSError(f"the web server did not start within {timeout_s} s")
        if self.error is not None:
            raise OSError(f"cannot serve on {self.address}:{self.requested_port}: {self.error}") from None

    def _run(self) -> None:
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import Server
        from tornado.ioloop import IOLoop

        asyncio.set_event_loop(asyncio.new_event_loop())
        self._loop = IOLoop.current()
        # the page's websocket must come from the address it is served on; off loopback, from anywhere
        origins = [f"{h}:{self.requested_port}" for h in LOOPBACK] if self.address in LOOPBACK else ["*"]
        try:
            self._server = Server({"/": Application(FunctionHandler(self.make_doc))}, io_loop=self._loop,
                                  address=self.address, port=self.requested_port,
                                  allow_websocket_origin=origins if self.requested_port else ["*"])
            self._server.start()
            self.port = int(self._server.port)
        except Exception as exc:  # OSError (address in use), bokeh's own refusals
            self.error = exc
            self._ready.set()
            return
        self._ready.set()
        self._loop.start()

    def stop(self) -> None:
        if self._loop is None or not self._thread.is_alive():
            return

        def _stop() -> None:
            if self._server is not None:
                self._server.stop()
            self._loop.stop()

        self._loop.add_callback(_stop)
        self._thread.join(timeout=5.0)
