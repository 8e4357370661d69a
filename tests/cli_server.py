"""`python -m avoidctl ARGS` for the tests, started by forking an interpreter that has
already imported avoidctl: each command is still a process of its own (its own pid,
working folder, environment, standard streams, exit status and signals; `main()` runs in
it as in a fresh one), without paying for numpy, pydantic and typer's imports each time,
which on this project's two-core machines were most of the suite's time.

The server is one process per test process, started on first use. A request is one JSON
line on its standard input: argv, cwd, env, the files to read stdin from and write
stdout / stderr to, and a timeout; it forks, the child runs the command, and the server
answers with the exit status (or "timeout", the child killed). Tests of start-up itself
(what `--help` imports, a missing extra) keep starting fresh interpreters.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

_server: subprocess.Popen[str] | None = None
_one_at_a_time = threading.Lock()  # a test's threads share the one server


def run(
    argv: list[str], cwd: Path | None, env: dict[str, str], stdin: str | None, timeout: float
) -> subprocess.CompletedProcess[str]:
    """One command in a forked process; as ``subprocess.run(..., capture_output=True,
    text=True)`` gives it (TimeoutExpired after ``timeout``)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="avoidctl-cli-") as folder:
        streams = {name: Path(folder) / name for name in ("stdin", "stdout", "stderr")}
        streams["stdin"].write_text(stdin or "", encoding="utf-8")
        request = {
            "argv": argv,
            "cwd": str(cwd) if cwd is not None else os.getcwd(),
            "env": env,
            "timeout": timeout,
            **{name: str(path) for name, path in streams.items()},
        }
        with _one_at_a_time:
            server = _started()
            assert server.stdin is not None and server.stdout is not None
            server.stdin.write(json.dumps(request) + "\n")
            server.stdin.flush()
            answer = json.loads(server.stdout.readline())
        out = streams["stdout"].read_text(encoding="utf-8", errors="replace")
        err = streams["stderr"].read_text(encoding="utf-8", errors="replace")
    command = [sys.executable, "-m", "avoidctl", *argv]
    if answer["status"] == "timeout":
        raise subprocess.TimeoutExpired(command, timeout, out, err)
    return subprocess.CompletedProcess(command, answer["status"], out, err)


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
    import avoidctl.analysis.replay.settings
    import avoidctl.cli
    import avoidctl.config.pipeline  # noqa: F401

    answers = sys.stdout
    for line in sys.stdin:
        request: dict[str, Any] = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(request)
        status = _wait(pid, request["timeout"])
        answers.write(json.dumps({"status": status}) + "\n")
        answers.flush()


def _child(request: dict[str, Any]) -> None:
    """The command, in the forked process: its streams, folder and environment, then
    avoidctl's own entry point; ends the process with its status, never returns."""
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
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        sys.argv = [sys.executable, *request["argv"]]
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
    # out through the interpreter's own exit, as a fresh process ends: atexit handlers
    # (multiprocessing's join of its helpers) and threads run to their end
    raise SystemExit(code)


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
