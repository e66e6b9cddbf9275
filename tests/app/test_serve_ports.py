"""`vmp-studio serve` checks both ports before it opens anything, and prints the ports it bound."""

from __future__ import annotations

import asyncio
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn
from typer.testing import CliRunner

from app.cli import app as cli
from app.main import AnnouncingServer, banner, create_app, free_port
from app.ports import PortInUseError, listen, reserve
from app.settings import Settings
from tests.support.waiting import wait_for

runner = CliRunner()


@pytest.fixture
def taken() -> Iterator[int]:
    """A loopback port another program listens on."""
    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        yield int(other.getsockname()[1])


@pytest.mark.parametrize("option", ["--port", "--viser-port"])
def test_a_taken_port_fails_at_once_naming_it_and_nothing_is_created(
    taken: int, option: str, tmp_path: Path
) -> None:
    db = tmp_path / "studio.sqlite3"
    ports = {"--port": str(free_port()), "--viser-port": str(free_port()), option: str(taken)}
    before = set(threading.enumerate())
    result = runner.invoke(cli, ["serve", *(a for item in ports.items() for a in item), "--db", str(db)])
    assert result.exit_code == 2, result.output
    assert f"cannot start: port {taken} on 127.0.0.1 is in use" in result.output
    assert f"choose another port with {option} " in result.output
    assert not db.exists() and list(tmp_path.iterdir()) == []
    assert set(threading.enumerate()) <= before  # no simulation, viser or uvicorn thread was started


def test_reserve_keeps_no_socket_open_when_the_viser_port_is_taken(taken: int) -> None:
    rest_port = free_port()
    with pytest.raises(PortInUseError, match=f"port {taken} .* with --viser-port") as refused:
        reserve("127.0.0.1", rest_port, "127.0.0.1", taken)
    assert (refused.value.port, refused.value.option) == (taken, "--viser-port")
    listen("127.0.0.1", rest_port, "--port").close()  # the REST port was given back


def test_the_banner_names_the_port_viser_moved_to(taken: int, tmp_path: Path) -> None:
    # viser takes the next free port when its own is taken (a race with the check above): the
    # banner, written once both servers listen, gives the ports bound and says what moved
    settings = Settings(port=0, viser_port=taken, simulate=False, seed_examples=False, db=tmp_path / "s.db")
    rest = listen("127.0.0.1", 0, "--port")
    app = create_app(settings.model_copy(update={"port": rest.getsockname()[1]}))
    said: list[str] = []
    server = AnnouncingServer(uvicorn.Config(app, log_level="warning"), app, said.append)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [rest]}, daemon=True)
    thread.start()
    try:
        wait_for(lambda: said, timeout=60, message="no banner")
        moved = app.state.front.port
        assert moved != taken
        assert said == [banner(app.state.settings, rest.getsockname()[1], moved)]
        lines = said[0].splitlines()
        assert lines[0] == f"VMP Studio: http://127.0.0.1:{rest.getsockname()[1]}  (API docs /docs)"
        assert lines[1] == f"3D studio: http://127.0.0.1:{moved}  (port {taken} was taken when it started)"
    finally:
        server.should_exit = True
        thread.join(30)
        rest.close()


def test_the_banner_says_nothing_moved_when_viser_got_its_port(tmp_path: Path) -> None:
    settings = Settings(port=8000, viser_port=8080, db=tmp_path / "s.db")
    assert banner(settings, 8000, 8080).splitlines() == [
        "VMP Studio: http://127.0.0.1:8000  (API docs /docs)",
        "3D studio: http://127.0.0.1:8080",
        f"skill store: {tmp_path / 's.db'}",
    ]
    assert banner(settings.model_copy(update={"viser_port": 0}), 8000, 43567).splitlines()[1] == (
        "3D studio: http://127.0.0.1:43567"
    )


def test_an_accepted_connection_sends_without_nagle() -> None:
    """asyncio turns Nagle off only on sockets whose protocol is IPPROTO_TCP: with proto 0 a
    small response waited ~40 ms for the client's delayed ACK (generate p50 48 ms vs 2.7 ms)."""
    listening = listen("127.0.0.1", 0, "--port")
    port = listening.getsockname()[1]
    nodelay: list[int] = []

    async def main() -> None:
        def accepted(_reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            nodelay.append(writer.get_extra_info("socket").getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY))
            writer.close()

        server = await asyncio.start_server(accepted, sock=listening)
        async with server:
            _, writer = await asyncio.open_connection("127.0.0.1", port)
            while not nodelay:
                await asyncio.sleep(0.01)
            writer.close()

    asyncio.run(asyncio.wait_for(main(), 10.0))
    assert nodelay == [1]
