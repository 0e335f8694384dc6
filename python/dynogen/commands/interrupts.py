"""SIGINT and SIGTERM as an exception that the output staging sees.

`handled()` (around a whole command, in `dynogen.cli.main`) installs one handler for
both signals: it terminates this process's child processes (compilers, QEMU, the SIL
executable, worker processes) and every process below them, waits for them to end,
then raises `Interrupted`, so `staged_output` and every temporary folder's cleanup run
with nothing still writing into them. The exit status of an interrupted command is
128 + the signal's number (130 for SIGINT, 143 for SIGTERM).

- A second signal while the first is being handled is ignored: the cleanup finishes.
- Inside `deferred()` (a few renames that must all happen or none) a signal is held
  and raised when the block ends.
- A process forked from this one (the SIL figures) that receives the signal takes the
  default action (it ends) instead of raising in the copy of the command.
- When the process that started the command ends (the shell or script running it was
  stopped: its children are left behind), the command stops as on SIGTERM, instead of
  running on unseen and writing its output later. Not under `nohup` (SIGHUP ignored)
  nor when started without a parent (a daemon), which keep running.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from pathlib import Path
from typing import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: seconds the children get to end after SIGTERM before SIGKILL
CHILD_GRACE_S = 3.0

#: seconds between two looks at whether the parent process still runs
PARENT_POLL_S = 0.25


class Interrupted(KeyboardInterrupt):
    """The command was stopped by a signal (a KeyboardInterrupt, so that code handling
    Ctrl-C, e.g. subprocess's, handles SIGTERM the same way)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.name = signal.Signals(signum).name
        super().__init__(self.name)

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


_state = {"installed_by": None, "raised": False, "depth": 0, "pending": None,
          "orphaned": False}


def _children_map() -> dict[int, list[int]]:
    """ppid -> [pid] of the running processes (Linux /proc; empty elsewhere)."""
    kids: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return kids
    for name in entries:
        if not name.isdigit():
            continue
        try:
            stat = Path(f"/proc/{name}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        if len(fields) > 1 and fields[0] != "Z":
            kids.setdefault(int(fields[1]), []).append(int(name))
    return kids


def descendants(pid: int | None = None) -> list[int]:
    """The live processes below `pid` (default: this one), nearest first."""
    kids = _children_map()
    out, todo = [], [os.getpid() if pid is None else pid]
    while todo:
        for child in kids.get(todo.pop(0), []):
            out.append(child)
            todo.append(child)
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rfind(")") + 2:].split()[0] != "Z"


#: helper processes of multiprocessing that end by themselves when this process exits,
#: and whose early death makes multiprocessing print errors: left alone
KEEP = (b"multiprocessing.resource_tracker", b"multiprocessing.forkserver")


def _kept(pid: int) -> bool:
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return any(k in cmdline for k in KEEP)


def terminate_children(grace_s: float = CHILD_GRACE_S) -> None:
    """SIGTERM every process below this one (but multiprocessing's resource tracker);
    SIGKILL those still alive after `grace_s`."""
    procs = [p for p in descendants() if not _kept(p)]
    for pid in procs:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while procs and time.monotonic() < deadline:
        procs = [p for p in procs if _alive(p)]
        if procs:
            time.sleep(0.02)
    for pid in procs:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _interrupt(signum: int) -> None:
    _state["raised"] = True
    terminate_children()
    raise Interrupted(signum)


def _handler(signum, frame) -> None:
    if os.getpid() != _state["installed_by"]:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    if _state["raised"]:
        return
    if _state["depth"]:
        _state["pending"] = signum
        return
    _interrupt(signum)


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """Install the handler for SIGINT and SIGTERM for the block (main thread only; in
    any other thread the block runs with the signals as they are)."""
    try:
        previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    except ValueError:                 # not the main thread
        yield
        return
    saved = {k: v for k, v in _state.items() if k != "orphaned"}
    _state.update(installed_by=os.getpid(), raised=False, depth=0, pending=None, orphaned=False)
    stop = threading.Event()
    if os.getppid() != 1 and signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:
        threading.Thread(target=_watch_parent, args=(os.getppid(), stop), daemon=True,
                         name="dynogen-parent-watch").start()
    try:
        yield
    finally:
        stop.set()
        for s, h in previous.items():
            signal.signal(s, h)
        _state.update(saved)


def orphaned() -> bool:
    """True when the command was stopped because its parent process ended."""
    return bool(_state["orphaned"])


def _watch_parent(ppid: int, stop: threading.Event) -> None:
    while not stop.wait(PARENT_POLL_S):
        if os.getppid() != ppid:
            _state["orphaned"] = True
            os.kill(os.getpid(), signal.SIGTERM)
            return


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM for the block: raised at its end instead of inside it."""
    _state["depth"] += 1
    try:
        yield
    finally:
        _state["depth"] -= 1
    if not _state["depth"] and _state["pending"] is not None and not _state["raised"]:
        signum, _state["pending"] = _state["pending"], None
        _interrupt(signum)
