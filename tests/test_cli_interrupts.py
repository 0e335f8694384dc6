"""Interrupts and unwritable output: SIGINT/SIGTERM during codegen, simulate, sil, verify
and pil, the parent shell killed, and a read-only output folder as a non-root user.

Each run is a `python -m dynogen` subprocess in its own session, with its own TMPDIR;
the signal is sent once the command is at the stage under test (its staging folder
exists, or the child process under test runs). Afterwards: exit 130 (SIGINT) or 143
(SIGTERM) with a one-line message and no traceback, the output folder's parent as it
was (no output, no `.OUT.*.partial`), TMPDIR empty, and no process of the session left.
"""
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from dynogen.commands import interrupts
from dynogen.commands.output import OutputError, staged_output

MESSAGE = "dynogen: interrupted by {}; unfinished output removed"


def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return [text[text.index("(") + 1:text.rindex(")")]] + text[text.rindex(")") + 2:].split()


def _session(sid: int) -> list[tuple[int, str]]:
    """(pid, name) of the live processes of session `sid`."""
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            st = _stat(int(name))
            if st and st[1] != "Z" and int(st[4]) == sid:
                out.append((int(name), st[0]))
    return out


def _handler_installed(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(l for l in status.splitlines() if l.startswith("SigCgt:")).split()[1], 16)
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def _wait_for(what, predicate, proc, timeout=240.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command ended (exit {proc.returncode}) before {what}:\n{err[-2000:]}")
        time.sleep(0.002)
    proc.kill()
    pytest.fail(f"timed out waiting for {what}")


def _start(argv, tmp_path):
    work = tmp_path / "work"
    tmpdir = tmp_path / "tmp"
    work.mkdir()
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "dynogen", *argv], cwd=work, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    return proc, work, tmpdir


def _staging(work: Path) -> bool:
    return any(p.name.endswith(".partial") for p in work.iterdir())


def _tree(pid: int) -> list[tuple[int, str]]:
    """(pid, name) of the processes below `pid` (fast: only its own /proc entries)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except OSError:
            continue
        for t in tasks:
            try:
                kids = Path(f"/proc/{p}/task/{t}/children").read_text().split()
            except OSError:
                continue
            for k in map(int, kids):
                st = _stat(k)
                if st and st[1] != "Z":
                    out.append((k, st[0]))
                    todo.append(k)
    return out


def _children(proc, names=None) -> bool:
    return any(names is None or name.startswith(names) for _pid, name in _tree(proc.pid))


def _check_stopped(proc, work, tmpdir, signum, left=()):
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("the command did not stop within 60 s of the signal")
    assert proc.returncode == 128 + signum, err[-2000:]
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == MESSAGE.format(signal.Signals(signum).name), err
    assert sorted(p.name for p in work.iterdir()) == sorted(left)
    assert list(tmpdir.iterdir()) == []
    # the command waits for its children to end before it exits: none may be left now
    assert _session(proc.pid) == [], "processes left behind"


def test_sigterm_during_simulate_leaves_no_staging_folder(tmp_path):
    proc, work, tmpdir = _start(["simulate", "--scenario", "drive-cycle", "--no-plots",
                                 "--out", "run"], tmp_path)
    _wait_for("the staging folder", lambda: _staging(work), proc)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    _check_stopped(proc, work, tmpdir, signal.SIGTERM)


def test_sigint_during_simulate_keeps_the_previous_output(tmp_path):
    proc, work, tmpdir = _start(["simulate", "--scenario", "drive-cycle", "--no-plots",
                                 "--out", "run"], tmp_path)
    (work / "run").mkdir()
    (work / "run" / "old.txt").write_text("the previous run")
    _wait_for("the staging folder", lambda: _staging(work), proc)
    proc.send_signal(signal.SIGINT)
    _check_stopped(proc, work, tmpdir, signal.SIGINT, left=["run"])
    assert sorted(p.name for p in (work / "run").iterdir()) == ["old.txt"]


def test_sigterm_during_codegen_writes_nothing(tmp_path):
    proc, work, tmpdir = _start(["codegen", "--model", "all", "--out", "gen"], tmp_path)
    _wait_for("the signal handler", lambda: _handler_installed(proc.pid), proc)
    time.sleep(0.5)                                    # inside the generation
    proc.send_signal(signal.SIGTERM)
    _check_stopped(proc, work, tmpdir, signal.SIGTERM)


def test_sigterm_during_sil_ends_the_executable(tmp_path):
    # --realtime paces the loop at the control rate: the executable runs for 60 s
    proc, work, tmpdir = _start(["sil", "--scenario", "drive-cycle", "--duration", "60",
                                 "--realtime", "--no-plots", "--out", "run"], tmp_path)
    # the compiler when the executable is not cached yet, else the executable itself
    _wait_for("a child process", lambda: _children(proc), proc, timeout=400)
    proc.send_signal(signal.SIGTERM)
    _check_stopped(proc, work, tmpdir, signal.SIGTERM)


def test_sigterm_during_verify_ends_compilers_and_workers(tmp_path):
    proc, work, tmpdir = _start(["verify", "--quick", "--precision", "f64", "--jobs", "2",
                                 "--out", "v"], tmp_path)
    _wait_for("a child process", lambda: _staging(work) and _children(proc), proc)
    proc.send_signal(signal.SIGTERM)
    _check_stopped(proc, work, tmpdir, signal.SIGTERM)


def test_sigterm_during_pil_ends_qemu(tmp_path):
    # 40,000 steps: QEMU runs for seconds, far longer than subprocess waits on an interrupt
    import numpy as np
    from dynogen import registry
    from dynogen.verify.vectors import VectorSet, write_vectors
    names = tuple(s.name for s in registry.get("snpi-rbf").inputs)
    data = np.random.default_rng(1).normal(size=(40_000, len(names))) * 10.0
    vectors = write_vectors(tmp_path / "long.dgv", VectorSet(names, data, [("long", 40_000)]), "f32")
    proc, work, tmpdir = _start(["pil", "--target", "cortex-m4f", "--vectors", str(vectors),
                                 "--out", "p"], tmp_path)
    _wait_for("QEMU", lambda: _children(proc, ("qemu-system",)), proc, timeout=400)
    time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _check_stopped(proc, work, tmpdir, signal.SIGTERM)


def test_the_parent_shell_killed_stops_the_command(tmp_path):
    # `( cd DIR && dynogen ... )`: the signal reaches the shell, not the command
    work = tmp_path / "work"
    work.mkdir()
    shell = subprocess.Popen(["bash", "-c", f'cd "{work}" && "{sys.executable}" -m dynogen '
                              "simulate --scenario drive-cycle --no-plots --out run; true"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    _wait_for("the staging folder", lambda: _staging(work), shell)
    shell.send_signal(signal.SIGTERM)
    shell.wait(10)
    deadline = time.monotonic() + 20.0
    while (_session(shell.pid) or list(work.iterdir())) and time.monotonic() < deadline:
        time.sleep(0.05)
    err = shell.stderr.read()
    assert _session(shell.pid) == [], "the command runs on without its shell"
    assert list(work.iterdir()) == []
    assert "interrupted by SIGTERM (the process that started it ended)" in err, err


def _as_nobody():
    if os.geteuid() != 0:
        return []
    for tool in (["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"],
                 ["runuser", "-u", "nobody", "--"]):
        try:
            ok = subprocess.run(tool + ["true"], capture_output=True, timeout=30).returncode == 0
        except FileNotFoundError:
            ok = False
        if ok:
            return tool
    pytest.fail("cannot drop privileges to nobody (neither setpriv nor runuser works): the "
                "read-only folder would be writable for root")


@pytest.mark.parametrize("command, existing", [("simulate", False), ("simulate", True),
                                               ("sil", False)])
def test_read_only_output_folder_as_a_non_root_user(command, existing):
    prefix = _as_nobody()
    # pytest's own tmp_path sits in a folder only root may enter
    with tempfile.TemporaryDirectory(prefix="dynogen-ro-") as top:
        top = Path(top)
        os.chmod(top, 0o755)
        ro = top / "ro"
        ro.mkdir()
        out = ro / "run"
        if existing:            # the parent is writable, the output folder is not
            out.mkdir()
            (out / "old.txt").write_text("kept")
            os.chmod(out, 0o555)
            os.chmod(ro, 0o777)
        else:
            os.chmod(ro, 0o555)
        before = sorted(p.name for p in ro.iterdir())
        proc = subprocess.run(prefix + [sys.executable, "-m", "dynogen", command, "--scenario",
                                        "dlc", "--duration", "0.05", "--no-plots", "--out", str(out)],
                              capture_output=True, text=True, timeout=300, cwd=top,
                              env=dict(os.environ, TMPDIR=str(top)))
        assert proc.returncode == 1, proc.stderr
        assert "Traceback" not in proc.stderr
        assert (f"cannot replace {out}: the folder is not writable" if existing
                else f"cannot write into {ro}: Permission denied") in proc.stderr, proc.stderr
        assert sorted(p.name for p in ro.iterdir()) == before
        if existing:
            assert sorted(p.name for p in out.iterdir()) == ["old.txt"]
        os.chmod(ro, 0o755)
        if existing:
            os.chmod(out, 0o755)


# ------------------------------------------------------------ in-process, no subprocess


def test_staged_output_is_removed_on_any_exception(tmp_path):
    target = tmp_path / "out"
    with pytest.raises(interrupts.Interrupted):
        with staged_output(target) as stage:
            (stage / "half.csv").write_text("1,2\n")
            raise interrupts.Interrupted(signal.SIGTERM)
    assert list(tmp_path.iterdir()) == []
    with staged_output(target) as stage:
        (stage / "a.txt").write_text("new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert (target / "a.txt").read_text() == "new"
    assert (target.stat().st_mode & 0o777) == 0o777 & ~_umask()      # not mkdtemp's 0700
    with staged_output(target) as stage:                 # replaced whole, no old files kept
        (stage / "b.txt").write_text("newer")
    assert sorted(p.name for p in target.iterdir()) == ["b.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        with staged_output(tmp_path / "file"):
            pytest.fail("the block must not run")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_signal_inside_deferred_is_raised_after_it():
    done = []
    with interrupts.handled():
        with pytest.raises(interrupts.Interrupted) as exc:
            with interrupts.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                done.append("the block ran to its end")
        assert exc.value.exit_status == 143
    assert done == ["the block ran to its end"]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL     # the handler is removed
