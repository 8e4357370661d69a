"""`python -m avoidctl ARGS` for the tests, started by forking an interpreter that has
already imported avoidctl: each command is still a process of its own (its own pid,
working folder, environment, standard streams, exit status and signals; `main()` runs in
it as in a fresh one), without paying for numpy, pydantic and typer's imports each time,
which on this project's two-core machines were most of the suite's time.

The server is one process per test process, started on first use. A request is one JSON
line on its standard input: argv, cwd, env, the files to read stdin from and write
stdout / stderr to, and a timeout; it forks, the child runs the command, and the server
answers with the exit status (or "timeout", the child killed). A command a test talks to
while it runs (``spawn``: a live run it signals, whose output it reads as it comes) is
forked the same way, its output on named pipes the test reads, and answered at once with
its pid; the test then asks the server whether it has ended (``Forked``, a
``subprocess.Popen`` in what the tests use of one). Tests of start-up itself (what
`--help` imports, a missing extra) keep starting fresh interpreters.
"""

from __future__ import annotations

import atexit
import contextlib
import gc
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import IO, Any, NoReturn

_server: subprocess.Popen[str] | None = None
_one_at_a_time = threading.Lock()  # a test's threads share the one server


def run(
    argv: list[str],
    cwd: Path | None,
    env: dict[str, str],
    stdin: str | None,
    timeout: float,
    name: str | None = None,
) -> subprocess.CompletedProcess[str]:
    """One command in a forked process; as ``subprocess.run(..., capture_output=True,
    text=True)`` gives it (TimeoutExpired after ``timeout``). ``name``: the program's name
    it sees (``sys.argv[0]``), as an installed console script's is (``avoidctl``, which
    shell completion goes by); else this interpreter's."""
    with tempfile.TemporaryDirectory(prefix="avoidctl-cli-") as folder:
        streams = {name: Path(folder) / name for name in ("stdin", "stdout", "stderr")}
        streams["stdin"].write_text(stdin or "", encoding="utf-8")
        request = {
            "argv": argv,
            "cwd": str(cwd) if cwd is not None else os.getcwd(),
            "env": env,
            "timeout": timeout,
            "name": name or sys.executable,
            **{stream: str(path) for stream, path in streams.items()},
        }
        answer = _ask(request)
        out = streams["stdout"].read_text(encoding="utf-8", errors="replace")
        err = streams["stderr"].read_text(encoding="utf-8", errors="replace")
    command = [sys.executable, "-m", "avoidctl", *argv]
    if answer["status"] == "timeout":
        raise subprocess.TimeoutExpired(command, timeout, out, err)
    return subprocess.CompletedProcess(command, answer["status"], out, err)


def spawn(argv: list[str], cwd: Path, env: dict[str, str]) -> Forked:
    """``python -m avoidctl ARGV`` forked and left running, its standard input empty, its
    output read by the test as it comes."""
    folder = Path(tempfile.mkdtemp(prefix="avoidctl-spawn-"))
    ends = {}
    for name in ("stdout", "stderr"):
        os.mkfifo(folder / name)  # opened here first, so the child's opening never waits
        ends[name] = os.open(folder / name, os.O_RDONLY | os.O_NONBLOCK)
    request = {"op": "spawn", "argv": argv, "cwd": str(cwd), "env": env, "stdin": os.devnull}
    answer = _ask({**request, **{name: str(folder / name) for name in ends}})
    for name in ends:
        (folder / name).unlink()
        os.set_blocking(ends[name], True)
    folder.rmdir()
    command = [sys.executable, "-m", "avoidctl", *argv]
    streams = [open(ends[n], encoding="utf-8", errors="replace") for n in ("stdout", "stderr")]  # noqa: SIM115
    return Forked(command, answer["pid"], *streams)


class Forked:
    """A spawned command, as the tests use a ``subprocess.Popen``: its pid, its output as
    text streams, signals, and its exit status, which only the server (its parent) can
    collect and so is asked for."""

    def __init__(self, args: list[str], pid: int, stdout: IO[str], stderr: IO[str]) -> None:
        self.args, self.pid, self.stdout, self.stderr = args, pid, stdout, stderr
        self.returncode: int | None = None
        self._read: dict[str, list[str]] = {}
        self._readers: list[threading.Thread] = []

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = _ask({"op": "poll", "pid": self.pid})["status"]
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
            time.sleep(0.01)
        assert self.returncode is not None
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:  # never a pid that may have been given to another
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None) -> tuple[str, str]:
        """The rest of both streams (each read to its end in a thread of its own, as
        ``Popen.communicate`` does, so a full pipe never stops the command) and the exit."""
        if not self._readers:
            for name in ("stdout", "stderr"):
                stream, chunks = getattr(self, name), self._read.setdefault(name, [])
                reader = threading.Thread(target=_drain, args=(stream, chunks), daemon=True)
                reader.start()
                self._readers.append(reader)
        deadline = None if timeout is None else time.monotonic() + timeout
        for reader in self._readers:
            reader.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
            if reader.is_alive():
                raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        self.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
        return "".join(self._read["stdout"]), "".join(self._read["stderr"])


def _drain(stream: IO[str], chunks: list[str]) -> None:
    if not stream.closed:
        with stream:
            chunks.extend(iter(lambda: stream.read(65536), ""))


def _ask(request: dict[str, Any]) -> dict[str, Any]:
    """One request to the server, one answer."""
    with _one_at_a_time:
        server = _started()
        assert server.stdin is not None and server.stdout is not None
        server.stdin.write(json.dumps(request) + "\n")
        server.stdin.flush()
        answer: dict[str, Any] = json.loads(server.stdout.readline())
        return answer


def _started() -> subprocess.Popen[str]:
    global _server
    if _server is None or _server.poll() is not None:
        _server = subprocess.Popen(
            [sys.executable, __file__],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},  # no thread pool to fork
        )
    return _server


def hide_packages() -> None:
    """AVOIDCTL_TEST_HIDE=matplotlib,scipy: these packages cannot be imported, as on a
    machine without them (the test process and the commands it runs alike)."""
    for name in filter(None, os.environ.get("AVOIDCTL_TEST_HIDE", "").split(",")):
        sys.modules[name] = None  # type: ignore[assignment]


def _serve() -> None:
    """Import what every command needs, then fork one child per request."""
    hide_packages()
    import importlib

    import avoidctl.analysis.replay.settings
    import avoidctl.config.pipeline  # noqa: F401
    from avoidctl.cli.app import ENTRIES

    for entry in ENTRIES:  # each command line builds its own command from its module
        importlib.import_module(entry.module)
    gc.collect()
    gc.freeze()  # what is imported is never walked again by a child's collections
    answers = sys.stdout
    for line in sys.stdin:
        answers.write(json.dumps(_answer(json.loads(line))) + "\n")
        answers.flush()


def _answer(request: dict[str, Any]) -> dict[str, Any]:
    """A command run to its end (its status), one spawned (its pid), or a spawned one's
    status asked for (None while it runs)."""
    op = request.get("op", "run")
    if op == "poll":
        done, status = os.waitpid(request["pid"], os.WNOHANG)
        return {"status": os.waitstatus_to_exitcode(status) if done else None}
    sys.stdout.flush()
    sys.stderr.flush()
    ready, told = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(ready)
        _child(request, told)
    os.close(told)
    os.read(ready, 1)  # its streams are open (or it has ended)
    os.close(ready)
    if op == "spawn":
        return {"pid": pid}
    return {"status": _wait(pid, request["timeout"])}


def _child(request: dict[str, Any], ready: int) -> None:
    """The command, in the forked process: its streams, folder and environment (told to
    the server on ``ready``), then avoidctl's own entry point; ends the process with its
    status, never returns."""
    code = 1
    try:
        os.setpgid(0, 0)  # its own group: a timeout kills what it started too
        writing = os.O_WRONLY | os.O_CREAT | os.O_TRUNC
        for fd, name, mode in (
            (0, "stdin", os.O_RDONLY),
            (1, "stdout", writing),
            (2, "stderr", writing),
        ):
            os.dup2(os.open(request[name], mode, 0o600), fd)
        os.write(ready, b"!")
        os.close(ready)
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        sys.argv = [request.get("name", sys.executable), *request["argv"]]
        sys.stdin = open(0, encoding="utf-8", closefd=False)  # noqa: SIM115
        from avoidctl.cli import main

        main()
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:
        import traceback

        traceback.print_exc()
        code = 1
    _exit(code)


def _exit(code: int) -> NoReturn:
    """End the forked command as the interpreter's own exit ends a fresh one, step for
    step, less the teardown of every module that comes last: the threads still running
    are waited for, the atexit handlers run (multiprocessing's join of its helpers), what
    is unreachable is collected (a file's last write), and standard output is flushed
    (exit status 120 if it cannot be, as Python's). That teardown touches every object
    the child shares with the server, so each of their pages is copied: a fifth of a
    second a command, most of what a short one costs."""
    threading._shutdown()  # type: ignore[attr-defined]  # what Py_Finalize calls first
    atexit._run_exitfuncs()
    gc.collect()
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        code = 120
    with contextlib.suppress(OSError, ValueError):
        sys.stderr.flush()
    os._exit(code)


def _wait(pid: int, timeout: float) -> int | str:
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        if time.monotonic() > deadline:
            os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return "timeout"
        time.sleep(0.005)


if __name__ == "__main__":
    _serve()
