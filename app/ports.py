"""The studio's two ports, checked before anything starts: a taken one fails at once, by name."""

from __future__ import annotations

import errno
import socket


class PortInUseError(Exception):
    """A port the studio needs is taken; the message names it and the option that changes it."""

    def __init__(self, host: str, port: int, option: str) -> None:
        super().__init__(
            f"port {port} on {host} is in use by another program: stop it or choose another port "
            f"with {option} (0: any free port)"
        )
        self.host, self.port, self.option = host, port, option


def _bound(host: str, port: int, option: str) -> socket.socket:
    """A TCP socket bound to ``(host, port)`` as servers bind (reusing a closed connection's port).

    Its protocol is named (``IPPROTO_TCP``, not the default 0): asyncio sets ``TCP_NODELAY`` only
    on accepted sockets that say so, and without it every small response waits ~40 ms for the
    client's delayed ACK (Nagle).
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        if error.errno == errno.EADDRINUSE:
            raise PortInUseError(host, port, option) from error
        raise
    return sock


def listen(host: str, port: int, option: str) -> socket.socket:
    """A listening socket on ``(host, port)`` (0: a free port), for the server to accept on.

    Raises:
        PortInUseError: If another program holds the port.
    """
    sock = _bound(host, port, option)
    sock.listen(socket.SOMAXCONN)
    return sock


def ensure_free(host: str, port: int, option: str) -> None:
    """Checks that a server can bind ``(host, port)`` now; port 0 always can.

    Raises:
        PortInUseError: If another program holds the port.
    """
    if port:
        _bound(host, port, option).close()


def reserve(host: str, port: int, viser_host: str, viser_port: int | None) -> socket.socket:
    """The REST socket, listening, once the 3D studio's port was found free too.

    Args:
        host, port: REST address (``--host``, ``--port``; port 0: a free one).
        viser_host, viser_port: The 3D studio's address (``--viser-host``, ``--viser-port``;
            None: no 3D studio). viser binds it itself, later: this only checks it.

    Raises:
        PortInUseError: For the first of the two ports that another program holds.
    """
    rest = listen(host, port, "--port")
    try:
        if viser_port is not None:
            ensure_free(viser_host, viser_port, "--viser-port")
    except BaseException:
        rest.close()
        raise
    return rest
