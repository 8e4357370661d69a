"""The real sketches of firmware/ on a simulated ATmega328P: what `avoidctl sim firmware`
serves and the firmware tests measure.

firmware/build.sh builds a sketch for the UNO and firmware/sim/harness.c, which runs
that build on simavr at 16 MHz, plays the HC-SR04s (and hcsr04_ir's Sharp) wired to
it and puts its UART on a pseudo-terminal. Here a sketch is built once per version of
its sources (a cache keyed on their hash), the harness is started and told what each
sensor sees, and its events (each TRIG and ECHO edge, each line the sketch prints,
with its simulated time) are read. This runs the sketch's own code, where the virtual
Arduino (arduino.py) only speaks its protocol.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import queue
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal, Self

from avoidctl.errors import InputError, Problem
from avoidctl.step.rate import FPS

FIRMWARE = Path(__file__).resolve().parents[3] / "firmware"
SKETCHES = ("hcsr04", "hcsr04_multi", "hcsr04_ir")
# What the sketches' comments say is wired where: (TRIG, ECHO) per HC-SR04, in order.
SONAR_PINS = {"hcsr04": ((9, 10),), "hcsr04_ir": ((9, 10),)}
MULTI_PINS = ((2, 3), (4, 5), (6, 7), (8, 9))
MULTI_DEFAULT = 3  # hcsr04_multi's SENSOR_COUNT when none is given
# Each thing the build needs, and the Debian package that brings it.
NEEDED = (
    ("make", "make"),
    ("gcc", "gcc"),
    ("avr-gcc", "gcc-avr"),
    ("/usr/share/arduino/Arduino.mk", "arduino-mk"),
    ("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h", "arduino-core-avr"),
    ("/usr/lib/avr/include/avr/io.h", "avr-libc"),
    ("/usr/include/simavr/sim_avr.h", "libsimavr-dev"),
)
PACKAGES = "arduino-mk arduino-core-avr gcc-avr avr-libc simavr libsimavr-dev"

Seen = float | None | Literal["dead"]  # a distance in cm, nothing in range, or unplugged


@dataclass(frozen=True, slots=True)
class Sketch:
    """A sketch and the sensors wired to it: HC-SR04s (TRIG, ECHO) and maybe a Sharp."""

    name: str
    sonars: tuple[tuple[int, int], ...]
    ir: bool = False

    @classmethod
    def named(cls, name: str, sensors: int | None = None) -> Sketch:
        """``name`` as shipped; hcsr04_multi with ``sensors`` HC-SR04s (its SENSOR_COUNT)."""
        if name not in SKETCHES:
            raise InputError(
                Problem(f"expected one of {', '.join(SKETCHES)}, not {name!r}", field="--sketch")
            )
        if name == "hcsr04_multi":
            return cls(name, MULTI_PINS[: sensors or MULTI_DEFAULT])
        if sensors not in (None, 1):
            raise InputError(
                Problem(f"{name} has one HC-SR04; --sensors is for hcsr04_multi", field="--sensors")
            )
        return cls(name, SONAR_PINS[name], ir=name == "hcsr04_ir")

    @property
    def count(self) -> int:
        """Values per line: one per HC-SR04, then the Sharp's."""
        return len(self.sonars) + self.ir

    @property
    def defines(self) -> tuple[str, ...]:
        return (f"SENSOR_COUNT={len(self.sonars)}",) if self.name == "hcsr04_multi" else ()

    def harness_args(self) -> list[str]:
        wiring = [arg for trig, echo in self.sonars for arg in ("--sonar", f"{trig}:{echo}")]
        return [*wiring, *(["--ir"] if self.ir else [])]


@dataclass(frozen=True, slots=True)
class Built:
    sketch: Sketch
    elf: Path
    harness: Path


def missing_tools() -> str | None:
    """What the build lacks, as one line naming the Debian packages; None if nothing."""
    missing = [
        (what, package)
        for what, package in NEEDED
        if not (Path(what).exists() if what.startswith("/") else shutil.which(what))
    ]
    if not missing:
        return None
    lacking = ", ".join(f"{what} ({package})" for what, package in missing)
    return (
        f"the firmware simulation needs the AVR toolchain and simavr; missing {lacking}: "
        f"sudo apt-get install make gcc {PACKAGES}"
    )


def cache_root() -> Path:
    """Where builds are kept: the user cache folder's firmware/."""
    from avoidctl.config.library import cache_dir

    return cache_dir() / "firmware"


def sources_hash(sketch: Sketch) -> str:
    """The build's key: the sketch's source, the build files, the harness and the defines."""
    digest = hashlib.sha256()
    files = [FIRMWARE / "build.sh", FIRMWARE / "uno.mk", FIRMWARE / "sim" / "harness.c"]
    for path in [*files, FIRMWARE / sketch.name / f"{sketch.name}.ino"]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(" ".join(sketch.defines).encode())
    return digest.hexdigest()[:16]


def build(sketch: Sketch, root: Path | None = None) -> Built:
    """The sketch and the harness, built by firmware/build.sh into ``root`` (the cache)
    unless this version of their sources is there already. A lock on the folder lets
    several processes ask at once: one builds, the others wait and use it."""
    if not (FIRMWARE / "build.sh").is_file():
        raise InputError(
            Problem(
                "the sketches' sources are not here (avoidctl sim firmware runs from a "
                "checkout of avoidctl, which has firmware/)",
                source=str(FIRMWARE),
            )
        )
    missing = missing_tools()
    if missing:
        raise InputError(missing)
    root = root or cache_root()
    root.mkdir(parents=True, exist_ok=True)
    folder = root / f"{sketch.name}-{len(sketch.sonars)}-{sources_hash(sketch)}"
    built = Built(sketch, folder / f"{sketch.name}.elf", folder / "harness")
    with (root / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if built.harness.exists():
            return built
        work = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
        defines = [arg for define in sketch.defines for arg in ("-D", define)]
        result = subprocess.run(
            [str(FIRMWARE / "build.sh"), "-o", str(work), *defines, sketch.name],
            capture_output=True,
            text=True,
        )
        if result.returncode != 0:
            (work / "build.out").write_text(result.stdout + result.stderr)
            last = (result.stderr.strip() or result.stdout.strip()).splitlines()[-1:]
            raise InputError(
                Problem(
                    f"the build failed ({' '.join(last)}); its output is in {work}/build.out",
                    source=sketch.name,
                )
            )
        shutil.rmtree(work / "obj")
        work.rename(folder)
    return built


@dataclass(frozen=True, slots=True)
class Event:
    """One of the harness's events: ``kind`` (trig, echo, line, rx, set) at ``time_us`` of
    simulated time; ``sensor`` and ``level`` for an edge, ``text`` for a line, a byte the
    UART received (its code) or a set."""

    kind: str
    time_us: float
    sensor: int = 0
    level: int = 0
    text: str = ""

    @classmethod
    def parse(cls, line: str) -> Event:
        kind, time_us, *rest = line.rstrip("\n").split(" ", 2)
        if kind in ("trig", "echo"):
            sensor, level = rest[0].split()
            return cls(kind, float(time_us), int(sensor), int(level))
        return cls(kind, float(time_us), text=rest[0] if rest else "")


class Firmware:
    """A built sketch running on the harness: its pty, what its sensors see, and (with
    ``events``) its events, read as they come. By default it keeps to the wall clock, as
    the board would; ``fast`` runs it as fast as the host can, for measuring in simulated
    time."""

    def __init__(
        self, built: Built, *, fast: bool = False, events: bool = False, link: Path | None = None
    ) -> None:
        if link is not None and (link.exists() or link.is_symlink()):
            raise InputError(
                Problem("already exists; choose a free path for --link", source=str(link))
            )
        self.built = built
        self.link = link
        self.command = [
            str(built.harness),
            *(["--fast"] if fast else []),
            *(["--events"] if events else []),
            *built.sketch.harness_args(),
            str(built.elf),
        ]
        self.events = events
        self._events: queue.Queue[Event | None] = queue.Queue()
        self.device = ""
        self._stop = threading.Event()
        self._player: threading.Thread | None = None
        self._write = threading.Lock()

    @property
    def path(self) -> str:
        return str(self.link) if self.link is not None else self.device

    def start(self) -> Self:
        self.process = subprocess.Popen(
            self.command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
        )
        first = self._stdout.readline()
        if not first.startswith("pty "):
            self.process.wait()
            raise InputError(
                Problem(f"the simulation did not start (exit {self.process.returncode})")
            )
        self.device = first.split(" ", 1)[1].strip()
        if self.link is not None:
            self.link.symlink_to(self.device)
        if self.events:
            threading.Thread(target=self._read_events, name="firmware-events", daemon=True).start()
        return self

    @property
    def _stdout(self) -> IO[str]:
        assert self.process.stdout is not None
        return self.process.stdout

    def see(self, values: Sequence[Seen]) -> None:
        """From now on sensor k sees ``values[k]``: a distance in cm, None for nothing in
        range, "dead" for a module that never answers."""
        self._send(
            ",".join("none" if v is None else v if v == "dead" else f"{v:g}" for v in values)
        )

    def _send(self, line: str) -> None:
        assert self.process.stdin is not None
        with self._write, contextlib.suppress(BrokenPipeError, ValueError):
            self.process.stdin.write(line + "\n")
            self.process.stdin.flush()

    def probe(self) -> None:
        """Ask for the simulated time: answered by a ``set`` event with no text."""
        self._send("")

    def next_event(self, timeout_s: float = 30.0) -> Event:
        """The harness's next event (with ``events``), waiting ``timeout_s`` at most."""
        try:
            event = self._events.get(timeout=timeout_s)
        except queue.Empty:
            raise TimeoutError(f"no event from the simulation in {timeout_s} s") from None
        if event is None:
            raise EOFError(f"the simulation ended (exit {self.process.poll()})")
        return event

    def _read_events(self) -> None:
        for line in self._stdout:
            self._events.put(Event.parse(line))
        self._events.put(None)

    def play(
        self, scene: Sequence[float | tuple[float | None, ...] | None], loop: bool = True
    ) -> None:
        """Play a scene of distances, a frame every 1/FPS s of wall time, in a thread: a
        plain distance is seen by every HC-SR04, a tuple gives each its own; the Sharp
        (hcsr04_ir) sees what the first HC-SR04 sees, as they face the same way."""
        sketch = self.built.sketch
        sonars = [d if isinstance(d, tuple) else (d,) * len(sketch.sonars) for d in scene]
        frames = [values + values[:1] if sketch.ir else values for values in sonars or [(None,)]]

        def player() -> None:
            start = time.monotonic()
            shown: tuple[float | None, ...] | None = None
            while not self._stop.is_set():
                index = int((time.monotonic() - start) * FPS)
                frame = frames[index % len(frames) if loop else min(index, len(frames) - 1)]
                if frame != shown:
                    self.see(frame)
                    shown = frame
                self._stop.wait(1 / FPS / 4)

        self._player = threading.Thread(target=player, name="firmware-scene", daemon=True)
        self._player.start()

    def stop(self) -> None:
        """End the simulation (its stdin closed, then a TERM if it lingers)."""
        self._stop.set()
        if self._player is not None:
            self._player.join(timeout=2)
        with self._write, contextlib.suppress(BrokenPipeError, OSError):
            assert self.process.stdin is not None
            self.process.stdin.close()
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.process.terminate()
            self.process.wait(timeout=5)
        if self.process.stdout is not None:
            self.process.stdout.close()
        if self.link is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
