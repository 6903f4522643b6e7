"""The meshcat server behind a viewer: its address checked, fork-safe windows on it, its stop.

A zmq context does not survive ``fork``, so every window here makes its sockets from this
process's own context; a server is stopped only by the process that started it. Times in s.
"""

from __future__ import annotations

import functools
import os
import re
from typing import Any

from flexchain.errors import SpecError, ViewerConnectionError

__all__ = ["check_zmq_url", "fork_safe_window", "stop_server"]


_ZMQ_URL = re.compile(r"^(tcp)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$|^ipc://.+$")


def check_zmq_url(zmq_url: str, timeout: float = 3.0) -> None:
    """Check that a meshcat server answers at ``zmq_url`` within ``timeout`` s.

    meshcat's own client sends a request and waits for the reply without a time limit, so a URL
    nobody answers would hang; a malformed one raises a bare ``zmq.ZMQError``.

    Raises
    ------
    SpecError
        ``zmq_url`` is not ``tcp://HOST:PORT`` (or ``ipc://PATH``).
    ViewerConnectionError
        Nothing answered the request for the server's web address within ``timeout`` s.
    """
    import zmq

    if not isinstance(zmq_url, str) or not _ZMQ_URL.match(zmq_url):
        raise SpecError("zmq_url", zmq_url, "a meshcat server address tcp://HOST:PORT")
    m = _ZMQ_URL.match(zmq_url)
    if m and m.group(3) is not None and not 0 < int(m.group(3)) < 65536:
        raise SpecError("zmq_url", zmq_url, "a port in 1..65535")
    context: zmq.Context[zmq.Socket[bytes]] = zmq.Context.instance()
    sock = context.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    sock.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        sock.recv()
    except zmq.Again:
        raise ViewerConnectionError(f"zmq_url = {zmq_url!r}: no meshcat server answered within "
                                    f"{timeout:g} s") from None
    except zmq.ZMQError as exc:
        raise SpecError("zmq_url", zmq_url, f"an address zmq accepts ({exc})") from None
    finally:
        sock.close(linger=0)


@functools.cache
def _window_class() -> type:
    """meshcat's ``ViewerWindow`` with its zmq sockets from this process's own zmq context.

    meshcat's ``ViewerWindow`` makes its sockets from one ``zmq.Context()`` created when meshcat
    is imported (a class attribute). A zmq context does not survive ``fork``: its I/O thread
    stays in the parent, so in a forked child (``os.fork``, ``multiprocessing``'s "fork" start
    method, mutmut's per-mutant runs) a socket made from it queues every message and the first
    reply is waited for forever, once any socket of that context was used before the fork.
    pyzmq's ``Context.instance()`` is made anew in each process. A window inherited across a
    fork reconnects (a new socket, to the same server) the first time it is used in the child.
    """
    import zmq
    from meshcat.visualizer import ViewerWindow

    class ProcessWindow(ViewerWindow):
        @property
        def context(self) -> Any:
            return zmq.Context.instance()

        @property
        def zmq_socket(self) -> Any:
            if self._socket_pid != os.getpid():
                self.connect_zmq()                   # the parent's socket is dead here
            return self._socket

        @zmq_socket.setter
        def zmq_socket(self, socket: Any) -> None:
            self._socket, self._socket_pid = socket, os.getpid()

    return ProcessWindow


def fork_safe_window(zmq_url: str | None) -> Any:
    """A fork-safe meshcat window on the server at ``zmq_url`` (None: start a server)."""
    return _window_class()(zmq_url=zmq_url, start_server=zmq_url is None, server_args=[])


def stop_server(proc: Any, owner: int) -> None:
    """Stop the server ``proc`` if it still runs and this is the process that started it
    (``owner``, a pid: a forked child's copy of a viewer leaves its parent's server alone)."""
    if proc is not None and os.getpid() == owner and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except Exception:  # pragma: no cover - last resort
            proc.kill()
            proc.wait(timeout=5)
