"""Bad-input corpus, part 4: signals and concurrent runs, with real processes (the only slow part).

A run is started as ``python scripts/run_gait.py`` into the folder of a previous good output; when
its progress shows the phase under test, a signal is sent. The run must exit with 128 + the
signal's number, one ``error:`` line and no Traceback, leave the world byte-identical (no staging
folder, no lock, the previous output unchanged) and no process behind: every process started
with the test's environment tag (the run, its forked plot workers, the meshcat server) is gone.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from corpus_tools import World, make_world, snapshot

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "run_gait.py"
TIMEOUT = 600.0  # a hang guard for a loaded 2-core machine, not a speed requirement


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> World:
    return make_world(tmp_path_factory.mktemp("world"))


def tagged_processes(tag: str) -> list[int]:
    """Live processes whose environment holds ``HEXAPOD_CORPUS_TAG=tag``."""
    found = []
    needle = f"HEXAPOD_CORPUS_TAG={tag}".encode()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
                if state != "Z":
                    found.append(int(entry.name))
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
    return found


class Run:
    """``run_gait.py argv`` in ``cwd`` with a fresh environment tag; read its stdout line by line."""

    def __init__(self, argv: list[str], cwd: Path) -> None:
        self.tag = uuid.uuid4().hex
        env = {**os.environ, "HEXAPOD_CORPUS_TAG": self.tag, "PYTHONPATH": str(ROOT)}
        self.proc = subprocess.Popen([sys.executable, str(SCRIPT), *argv], cwd=cwd, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []

    def wait_for(self, text: str) -> None:
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()  # type: ignore[union-attr]
            if not line and self.proc.poll() is not None:
                raise AssertionError(f"exited {self.proc.returncode} before {text!r}: {self.lines} "
                                     f"{self.proc.stderr.read()}")  # type: ignore[union-attr]
            self.lines.append(line)
            if text in line:
                return
        raise AssertionError(f"no {text!r} within {TIMEOUT} s")

    def finish(self) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=TIMEOUT)
        return self.proc.returncode, "".join(self.lines) + out, err


def _assert_clean_exit(run: Run, signum: int, world: World, before: dict) -> None:
    code, out, err = run.finish()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 128 + signum, (code, err)
    assert len(lines) == 1 and lines[0].startswith("error: ") and signal.Signals(signum).name in lines[0], err
    assert "Traceback" not in err and "Traceback" not in out
    deadline = time.monotonic() + 10.0  # children get SIGTERM from the kernel when the run dies
    while tagged_processes(run.tag) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert tagged_processes(run.tag) == [], "a child process was left behind"
    assert snapshot(world.root) == before, "the world changed (staging folder, lock or the previous output)"


def test_concurrent_run_refused_then_sigterm_in_the_step_loop(world: World) -> None:
    before = snapshot(world.root)
    argv = ["--scenario", "flat_floor", "--cycles", "3", "--out", "out/flat_floor"]
    first = Run(argv, world.root)
    first.wait_for("planning the motion")
    second = Run([*argv, "--no-plots"], world.root)
    code, _, err = second.finish()
    assert code == 2 and "another run" in err and str(first.proc.pid) in err and err.count("\n") == 1, err
    first.proc.send_signal(signal.SIGTERM)
    _assert_clean_exit(first, signal.SIGTERM, world, before)


@pytest.mark.parametrize("signum", [signal.SIGHUP, signal.SIGINT])
def test_signal_in_the_plot_phase(world: World, signum: int) -> None:
    before = snapshot(world.root)
    run = Run(["--scenario", "flat_floor", "--cycles", "1", "--out", "out/flat_floor"], world.root)
    run.wait_for("writing results")  # printed once the plot workers are running
    assert len(tagged_processes(run.tag)) >= 2, "the plot workers run"
    run.proc.send_signal(signum)
    _assert_clean_exit(run, signum, world, before)


def test_sigterm_during_the_live_replay(world: World) -> None:
    """--replay-only --replay serves the folder live; SIGTERM stops it and its server, folder untouched."""
    before = snapshot(world.root)
    run = Run(["--replay-only", "out/flat_floor", "--replay"], world.root)
    run.wait_for("press Ctrl-C")
    assert len(tagged_processes(run.tag)) >= 2, "the meshcat server runs"
    run.proc.send_signal(signal.SIGTERM)
    code, out, err = run.finish()
    assert code == 0 and "Traceback" not in err, err  # stopping the replay is its normal end
    deadline = time.monotonic() + 10.0
    while tagged_processes(run.tag) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert tagged_processes(run.tag) == [], "the meshcat server was left running"
    assert snapshot(world.root) == before


def test_broken_pipe_is_quiet(tmp_path: Path) -> None:
    """``run_gait --list | head -1``: no BrokenPipeError traceback."""
    proc = subprocess.run(f"'{sys.executable}' '{SCRIPT}' --list | head -1", shell=True, cwd=tmp_path,
                          capture_output=True, text=True, timeout=TIMEOUT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.count("\n") == 1 and proc.stderr == "", proc.stderr


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (absent or a zombie: it ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


@pytest.mark.parametrize("die", [True, False], ids=["die_with_parent", "control"])
def test_a_child_started_with_die_with_parent_ends_with_its_parent(tmp_path: Path, die: bool) -> None:
    """lifecycle.die_with_parent as a preexec_fn (the live replay's server): when the process that
    started the child exits, the child gets SIGTERM; without it (control) the child outlives it."""
    starter = (
        f"import subprocess, sys; sys.path.insert(0, {str(ROOT)!r})\n"
        "from hexapod_pin.lifecycle import die_with_parent\n"
        "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'], stdout=subprocess.DEVNULL, "
        f"stderr=subprocess.DEVNULL, preexec_fn={'die_with_parent' if die else 'None'})\n"
        "print(p.pid, flush=True)\n"
    )
    proc = subprocess.run([sys.executable, "-c", starter], capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    pid = int(proc.stdout.split()[0])
    try:
        deadline = time.monotonic() + 30.0
        while _alive(pid) and time.monotonic() < deadline and die:
            time.sleep(0.05)
        if not die:
            time.sleep(1.0)
        assert _alive(pid) is not die
    finally:
        if _alive(pid):
            os.kill(pid, signal.SIGKILL)
