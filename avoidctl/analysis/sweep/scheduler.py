"""A client of a Dask scheduler, or one line saying why there is none.

Dask's own client, given an address that is not a scheduler's, can fail in ways a user
cannot read or wait out: a malformed address is tried anyway, and the half-made client
then stalls the exit for 20 s with a traceback; a service that reads and never answers
(a dashboard's port, a web server) keeps it waiting for ever, its timeout
notwithstanding; one that speaks first (ssh) is read as Dask's frames, a length of
exabytes. So the address is checked first, then whether anything listens there and, on
tcp://, what it says first (a scheduler greets a connection at once, in binary: a length
in eight bytes, its high ones zero; a text service's greeting has no zero byte), and the
client is made in a thread of its own that is given up on after ANSWER_S.
"""

from __future__ import annotations

import contextlib
import logging
import re
import socket
import threading
from collections.abc import Iterator
from typing import Any

from avoidctl.errors import InputError

CONNECT_S = 10.0  # for the scheduler's port to accept a connection
ANSWER_S = 5.0  # for it to answer as a scheduler, once connected, beyond CONNECT_S
GREETING_S = 2.0  # for the first bytes a tcp:// scheduler sends
ADDRESS = re.compile(r"(?:(tcp|tls|ws|wss|ucx)://)?(\[[0-9a-fA-F:.]+\]|[^:/\s\[\]]+):(\d{1,5})")
START_ONE = "start one with `dask scheduler` and give the address it prints (tcp://HOST:8786)"
QUIET = ("distributed", "distributed.client")  # Dask's loggers: what goes wrong is said here


@contextlib.contextmanager
def connected(address: str, named: str) -> Iterator[Any]:
    """A client of the scheduler at ``address`` while the block runs; ``named``: how the
    user gave it, for the message (the option, or the environment variable)."""
    host, port, scheme = _parsed(address, named)
    if scheme != "ucx":  # the others are TCP underneath
        _listening(host, port, named, greets=scheme == "tcp")
    levels = {name: logging.getLogger(name).level for name in QUIET}
    for name in QUIET:  # a lost scheduler is one line of ours, not pages of Dask's log
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        client = _client(address, host, port, named)
        try:
            yield client
        finally:
            client.close()
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


def one_line(exc: BaseException) -> str:
    """What an exception says, on one line (Dask's messages run over several)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def _parsed(address: str, named: str) -> tuple[str, int, str]:
    """(host, port, scheme) of a scheduler's address, as `dask scheduler` prints it."""
    if address.lower().startswith(("http://", "https://")):
        raise InputError(
            f"{named}: that is a web address; a Dask scheduler's is tcp://HOST:PORT (the "
            "dashboard is on http://, the scheduler on another port, 8786 by default)"
        )
    found = ADDRESS.fullmatch(address.strip())
    if found is None or not 0 < int(found[3]) < 65536:
        raise InputError(f"{named}: not a scheduler's address: expected tcp://HOST:PORT")
    return found[2].strip("[]"), int(found[3]), found[1] or "tcp"


def _listening(host: str, port: int, named: str, *, greets: bool) -> None:
    """Something accepts connections at host:port; with ``greets``, what it says first is
    no text (a service that greets in text, as ssh or a mail server, is not Dask's)."""
    try:
        with socket.create_connection((host, port), timeout=CONNECT_S) as probe:
            if not greets:
                return
            probe.settimeout(GREETING_S)
            with contextlib.suppress(TimeoutError):  # silent: the client's wait tells
                first = probe.recv(8)
                if first and 0 not in first:
                    shown = first.decode("ascii", "replace").strip()
                    raise InputError(
                        f"{named}: the service at {host}:{port} is not a Dask scheduler (it "
                        f"greets with {shown!r}); {START_ONE}"
                    )
    except OSError as exc:
        said = exc.strerror or str(exc) or "no answer"
        raise InputError(
            f"{named}: nothing answers at {host}:{port} ({said}); {START_ONE}"
        ) from None


def _client(address: str, host: str, port: int, named: str) -> Any:
    """Dask's client, made in a daemon thread: what it cannot make in ANSWER_S is given
    up on (and the thread with it, when this process ends)."""
    import distributed

    new_client: Any = distributed.Client  # untyped
    made: dict[str, Any] = {}
    done = threading.Event()

    def connect() -> None:
        try:
            made["client"] = new_client(address, timeout=f"{CONNECT_S}s", set_as_default=False)
        except BaseException as exc:  # whatever it is, the user is told in one line
            made["error"] = one_line(exc)
        done.set()

    threading.Thread(target=connect, name="avoidctl-dask-connect", daemon=True).start()
    if not done.wait(ANSWER_S + CONNECT_S):
        raise InputError(
            f"{named}: {host}:{port} accepts a connection but does not answer as a Dask "
            f"scheduler (a dashboard's or another service's port?); {START_ONE}"
        )
    if "error" in made:
        raise InputError(f"{named}: no Dask scheduler answers there ({made['error']}); {START_ONE}")
    return made["client"]
