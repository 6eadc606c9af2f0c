"""The Dask scheduler a campaign runs on (``ivs-drake campaign --scheduler ADDRESS``): its
address parsed (:func:`scheduler_address`) and a Client connected within a deadline
(:func:`connect_scheduler`), a server that is not a Dask scheduler included."""

from __future__ import annotations

import socket

from .rows import one_line


def scheduler_address(address: str) -> str:
    """The Dask scheduler ``address`` as ``tcp://HOST:PORT``: ``tcp://HOST:PORT`` or
    ``HOST:PORT`` (HOST a name, an IPv4 address or ``[IPv6]``, PORT in 1..65535);
    ValueError naming what is wrong otherwise (an empty address, another scheme: tls://
    needs certificates this command does not take, ws:// and ucx:// other transports)."""
    text = address.strip()
    if not text:
        raise ValueError(f"--scheduler: an empty address, got {address!r}: give "
                         "tcp://HOST:PORT, or leave --scheduler out to run locally")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme.lower() != "tcp":
        raise ValueError(f"--scheduler {address!r}: the scheme {scheme!r} is not supported: "
                         "give tcp://HOST:PORT (tls://, ws://, ucx:// and inproc:// are not)")
    host, colon, port = rest.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not colon or not port.isdigit() or not 1 <= int(port) <= 65535 or not host \
            or any(c in host for c in "/@?#[] ") or not host.isprintable():
        raise ValueError(f"--scheduler {address!r}: not an address: give tcp://HOST:PORT "
                         "(e.g. tcp://127.0.0.1:8786)")
    return f"tcp://[{host}]:{int(port)}" if ":" in host else f"tcp://{host}:{int(port)}"


def connect_scheduler(address: str, timeout_s: float = 5.0):
    """A dask.distributed Client of the scheduler at ``address``
    (:func:`scheduler_address`); ValueError when dask is not installed, the address is not
    one, or no Dask scheduler answers there within timeout_s seconds (a server of another
    protocol, which accepts the connection and never answers Dask's handshake, included)."""
    address = scheduler_address(address)
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs dask.distributed: pip install "
                         "'ivs_drake[cluster]'") from None
    try:
        _handshake(address, timeout_s)
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as error:
        raise ValueError(f"scheduler {address}: not reachable within {timeout_s:g} s "
                         f"({one_line(error)})") from None


def _handshake(address: str, timeout_s: float) -> None:
    """Open a Dask connection to ``address`` and close it, within ``timeout_s`` in all:
    Dask bounds the connection but not the handshake after it (a server that is not a Dask
    scheduler would keep the Client waiting); TimeoutError naming it otherwise."""
    import asyncio

    from distributed.comm import connect

    async def probe():
        comm = await connect(address, timeout=timeout_s)
        await comm.close()

    try:
        asyncio.run(asyncio.wait_for(probe(), timeout_s))
    except TimeoutError:
        host, _, port = address.removeprefix("tcp://").rpartition(":")
        try:  # is there a server at all?
            socket.create_connection((host.strip("[]"), int(port)), timeout=1.0).close()
        except OSError as error:
            raise TimeoutError(f"no connection ({error.strerror or error})") from None
        raise TimeoutError("a server answers there, but not as a Dask scheduler "
                           "(no handshake)") from None
