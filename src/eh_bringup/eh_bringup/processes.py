"""Start and stop the stack's nodes as separate processes, never leaving an orphan behind.

Each node runs as its own process in its own process group (a new session),
with the environment of a leased ROS domain (``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, see :mod:`eh_msgs_py.runtime.environment`).
Stopping is SIGINT to the group (rclpy shuts down cleanly, the recorder
finishes its bag), a bounded wait, then SIGKILL to the group. Every child
also gets ``EH_PARENT_PID``: it stops itself cleanly when this process dies,
however it dies (:func:`eh_msgs_py.runtime.signals.stop_with_parent`).
:class:`ProcessGroup` is a context manager that stops everything it started
on exit, also when the body raised, so tests and the bringup share one
cleanup path.

Parameters go to the nodes as a generated ROS params file (``--ros-args
--params-file``), which carries any value type (a ``-p`` argument would be
parsed as YAML and turn a mapping-valued string into a dict).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from eh_msgs_py.runtime.signals import PARENT_PID_ENV
from eh_msgs_py.topics import DEFAULT_NAMESPACE

STOP_TIMEOUT_S = 10.0
"""Bounded wait after SIGINT before SIGKILL [s]."""


def executable(name: str) -> str:
    """Path of a console script: next to this interpreter (the venv's bin), else on PATH."""
    beside = Path(sys.executable).parent / name
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"executable {name!r} not found beside {sys.executable} nor on PATH")
    return found


def params_section(node: str) -> str:
    """The params-file section of ``node``: ``/**/<node>``, which applies in any namespace (a plain
    ``<node>`` section would only reach the node in the root namespace); ``/**`` and full names stay."""
    return node if node.startswith("/") else f"/**/{node}"


def write_params_file(path: Path, node_params: Mapping[str, Mapping[str, Any]]) -> Path:
    """Write ``{/**/node: {ros__parameters: params}}`` as a ROS params file; return ``path``."""
    data = {params_section(node): {"ros__parameters": dict(params)} for node, params in node_params.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def ros_argv(
    executable_name: str,
    params_files: Sequence[Path] = (),
    extra: Sequence[str] = (),
    args: Sequence[str] = (),
    namespace: str | None = DEFAULT_NAMESPACE,
) -> list[str]:
    """Command line of a node: its console script, its own ``args``, then ``--ros-args -r
    __ns:=<namespace> --params-file F ...`` (``extra``: more ROS arguments; ``namespace`` None or
    empty: none pushed). ``__ns`` applies to every node of the process (the container's too)."""
    argv = [executable(executable_name), *args]
    ros: list[str] = ["-r", f"__ns:={namespace}"] if namespace else []
    for path in params_files:
        ros += ["--params-file", str(path)]
    ros += list(extra)
    return argv + (["--ros-args", *ros] if ros else [])


@dataclass
class ManagedProcess:
    """One started node: its name, process and log file."""

    name: str
    argv: list[str]
    popen: subprocess.Popen[bytes]
    log_path: Path | None
    _log: IO[bytes] | None = field(default=None, repr=False)
    _interrupted: bool = field(default=False, repr=False)

    @property
    def pid(self) -> int:
        """Process id (also the process group id)."""
        return self.popen.pid

    def running(self) -> bool:
        """True while the process has not exited."""
        return self.popen.poll() is None

    def _signal_group(self, sig: int) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, sig)

    def interrupt(self) -> None:
        """SIGINT the group (a clean ROS shutdown) without waiting."""
        if self.running() and not self._interrupted:
            self._interrupted = True
            self._signal_group(signal.SIGINT)

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT the group, wait up to ``timeout`` [s], then SIGKILL it; return the exit code."""
        if self.running():
            # One SIGINT only: a second one could interrupt a clean shutdown in progress.
            self.interrupt()
            try:
                self._reap(timeout)
            except subprocess.TimeoutExpired:
                self._signal_group(signal.SIGKILL)
                # SIGKILL cannot be ignored: reaping takes only as long as the kernel needs.
                self._reap(STOP_TIMEOUT_S)
        # Children the node started (none today) would share the group: make sure none outlive it.
        self._signal_group(signal.SIGKILL)
        if self._log is not None:
            self._log.close()
            self._log = None
        return int(self.popen.returncode)

    def _reap(self, timeout: float) -> None:
        """Wait up to ``timeout`` [s] for the process to end (TimeoutExpired after), as Popen.wait, but
        with ``os.waitpid`` itself: a stop signal raised inside ``Popen.poll`` (the run's Interrupted,
        eh_bringup.bringup.signals) between its lock's acquire and its ``try`` leaves that lock held, and
        every later ``Popen.wait`` then times out on a process long gone (a fresh-clone run of
        2026-12-22: eh-bringup ended with a traceback and exit status 1 instead of 130)."""
        end = time.monotonic() + timeout
        while self.popen.returncode is None:
            try:
                pid, status = os.waitpid(self.popen.pid, os.WNOHANG)
            except ChildProcessError:  # reaped meanwhile by Popen, which set returncode
                self.popen.poll()
                return
            if pid:
                self.popen.returncode = os.waitstatus_to_exitcode(status)
                return
            if time.monotonic() >= end:
                raise subprocess.TimeoutExpired(self.popen.args, timeout)
            time.sleep(0.005)

    def kill(self) -> None:
        """SIGKILL the group at once (fault injection); reaps the process."""
        self._signal_group(signal.SIGKILL)
        self.popen.wait(timeout=STOP_TIMEOUT_S)

    def log_text(self) -> str:
        """What the process wrote so far (empty without a log file)."""
        if self.log_path is None or not self.log_path.exists():
            return ""
        return self.log_path.read_text(encoding="utf-8", errors="replace")


def start_process(
    name: str, argv: Sequence[str], env: Mapping[str, str], log_dir: Path | None = None
) -> ManagedProcess:
    """Start ``argv`` in a new session (own process group); output to ``log_dir/<name>.log``."""
    log_path = None if log_dir is None else log_dir / f"{name}.log"
    log: IO[bytes] | None = None
    if log_path is not None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        log = log_path.open("wb")
    # The child stops itself (SIGTERM, its clean path) when this process dies, even by SIGKILL.
    child_env = {**env, PARENT_PID_ENV: str(os.getpid())}
    popen = subprocess.Popen(
        list(argv),
        env=child_env,
        stdin=subprocess.DEVNULL,
        stdout=log if log is not None else subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    return ManagedProcess(name, list(argv), popen, log_path, log)


class ProcessGroup:
    """The processes of one run; stops them all (last started first) on exit, whatever happened."""

    def __init__(self, env: Mapping[str, str], log_dir: Path | None = None) -> None:
        self.env = dict(env)
        self.log_dir = log_dir
        self.processes: dict[str, ManagedProcess] = {}

    def start(self, name: str, argv: Sequence[str]) -> ManagedProcess:
        """Start one process under ``name`` (a previous one of that name must have exited)."""
        old = self.processes.get(name)
        if old is not None and old.running():
            raise RuntimeError(f"{name} is already running (pid {old.pid})")
        proc = start_process(name, argv, self.env, self.log_dir)
        self.processes[name] = proc
        return proc

    def __getitem__(self, name: str) -> ManagedProcess:
        return self.processes[name]

    def wait_any_exit(self, names: Sequence[str], timeout: float, poll: float = 0.05) -> str | None:
        """Wait until one of ``names`` exits; its name, or None after ``timeout`` [s]."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for name in names:
                if not self.processes[name].running():
                    return name
            time.sleep(poll)
        return None

    def stop_all(self, timeout: float = STOP_TIMEOUT_S, order: Sequence[str] | None = None) -> dict[str, int]:
        """SIGINT every process (``order`` first, then the rest, newest first), one shared bounded
        wait, then SIGKILL whatever is left; exit codes by name."""
        first = [n for n in (order or ()) if n in self.processes]
        names = first + [n for n in reversed(self.processes) if n not in first]
        for name in names:
            self.processes[name].interrupt()
        end = time.monotonic() + timeout
        return {name: self.processes[name].stop(max(0.0, end - time.monotonic())) for name in names}

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


__all__ = [
    "STOP_TIMEOUT_S",
    "ManagedProcess",
    "ProcessGroup",
    "executable",
    "ros_argv",
    "start_process",
    "write_params_file",
]
