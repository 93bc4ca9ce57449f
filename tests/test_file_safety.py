"""The CLI never loses or corrupts a user's file (cablers.output), and its errors are one line.

Every test works in its own temporary folder. A "snapshot" is the folder's names and bytes (links
as their targets), so "untouched" means byte for byte.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

import cablers
from cablers import output, paper
from cablers.cli import main
from cablers.output import COMMAND_FILES, MANIFEST_NAME, OutputDir, OutputError

#: A quick run file (about a second): deterministic response and modal data, 10 s.
QUICK = "[params]\nduration_s = 10.0\n[run]\nmoments = false\noutput_step_s = 0.5\n"
QUICK_FILES = {
    "fig2.png",
    "fig2.csv",
    "modal.png",
    "modal.csv",
    "summary.json",
    "report.md",
    "params.toml",
}
STUDY = (
    "[params]\nduration_s = 10.0\n[sweep]\ngrid = { tmd_stiffness_n_per_m = [100, 200, 2] }\n"
    "output_step_s = 0.5\n"
)


def snapshot(folder: Path) -> dict[str, Any]:
    """Names and contents of everything in ``folder`` (links as ``('link', target)``)."""
    out: dict[str, Any] = {}
    for p in sorted(folder.iterdir()):
        if p.is_symlink():
            out[p.name] = ("link", os.readlink(p))
        elif p.is_dir():
            out[p.name] = snapshot(p)
        else:
            out[p.name] = p.read_bytes()
    return out


def no_staging_left(parent: Path) -> bool:
    return not [p for p in parent.rglob("*") if ".cablers-" in p.name and p.is_dir()]


def one_line_error(err: str) -> bool:
    return err.startswith("cablers: error: ") and err.endswith("\n") and err.count("\n") == 1


@pytest.fixture
def quick(tmp_path: Path) -> Path:
    path = tmp_path / "quick.toml"
    path.write_text(QUICK, encoding="utf-8")
    return path


def run(*argv: str) -> int:
    return main([*argv, "--quiet"])


# --------------------------------------------------------------------------------------------
# the output folder
# --------------------------------------------------------------------------------------------


def test_fresh_folder_gets_files_and_manifest(tmp_path: Path, quick: Path) -> None:
    out = tmp_path / "a" / "b" / "out"  # missing parents are created
    assert run("run", str(quick), "--out", str(out)) == 0
    assert {p.name for p in out.iterdir()} == QUICK_FILES | {MANIFEST_NAME}
    manifest = json.loads((out / MANIFEST_NAME).read_text(encoding="utf-8"))
    assert set(manifest["files"]) == QUICK_FILES
    assert all(e["command"] == "run" for e in manifest["files"].values())
    assert no_staging_left(tmp_path)
    assert oct(out.stat().st_mode & 0o777) == oct(0o777 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_existing_user_folder_is_refused(
    tmp_path: Path, quick: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`cablers run experiment.toml` must not write into the user's own `experiment/`."""
    user = tmp_path / "quick"  # the default output folder of quick.toml
    user.mkdir()
    (user / "summary.json").write_text('{"mine": true}\n', encoding="utf-8")
    (user / "notes.txt").write_text("my notes\n", encoding="utf-8")
    before = snapshot(user)
    assert run("run", str(quick)) == 2
    err = capsys.readouterr().err
    assert one_line_error(err) and "did not write" in err and "--force" in err, err
    assert snapshot(user) == before
    assert no_staging_left(tmp_path)
    # --force writes; the user's other file stays
    assert run("run", str(quick), "--force") == 0
    assert (user / "notes.txt").read_text(encoding="utf-8") == "my notes\n"
    assert json.loads((user / "summary.json").read_text(encoding="utf-8"))["kind"] == "run"
    # from now on cablers owns its files, not notes.txt: a second run still needs --force
    assert run("run", str(quick)) == 2
    assert run("run", str(quick), "--force") == 0
    assert (user / "notes.txt").exists()


def test_the_run_file_is_never_replaced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    text = QUICK + "# my own comment\n"
    Path("params.toml").write_text(text, encoding="utf-8")
    for force in ((), ("--force",)):
        assert run("run", "params.toml", "--out", ".", *force) == 2
        err = capsys.readouterr().err
        assert one_line_error(err), err
    assert "replace the input file" in err
    assert Path("params.toml").read_text(encoding="utf-8") == text
    # the params.toml of an earlier run, run again into the same folder: also refused
    assert run("run", "params.toml", "--out", "out") == 0
    assert run("run", "out/params.toml", "--out", "out") == 2
    assert "replace the input file" in capsys.readouterr().err
    # through another spelling of the path, or a hard link
    os.link("out/params.toml", "hard.toml")
    assert run("run", "hard.toml", "--out", "./out/../out") == 2
    assert no_staging_left(tmp_path)


def test_symlinks_are_never_followed(tmp_path: Path, quick: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n", encoding="utf-8")
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    assert run("run", str(quick), "--out", str(link)) == 2  # a link as the folder
    assert list(real.iterdir()) == []
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out)) == 0
    (out / "fig2.png").unlink()
    (out / "fig2.png").symlink_to(victim)  # a link where an output file goes
    assert run("run", str(quick), "--out", str(out)) == 2  # not a file cablers wrote
    assert run("run", str(quick), "--out", str(out), "--force") == 0
    assert victim.read_text(encoding="utf-8") == "precious\n"
    assert not (out / "fig2.png").is_symlink()
    assert (out / "fig2.png").read_bytes()[:4] == b"\x89PNG"


def test_stale_files_of_the_same_command_are_removed(tmp_path: Path, quick: Path) -> None:
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out), "--svg") == 0
    assert (out / "fig2.svg").exists()
    assert run("run", str(quick), "--out", str(out)) == 0
    assert {p.name for p in out.iterdir()} == QUICK_FILES | {MANIFEST_NAME}
    manifest = json.loads((out / MANIFEST_NAME).read_text(encoding="utf-8"))
    assert set(manifest["files"]) == QUICK_FILES


def test_a_file_changed_by_the_user_is_theirs(
    tmp_path: Path, quick: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out)) == 0
    (out / "report.md").write_text("my edited report\n", encoding="utf-8")
    before = snapshot(out)
    assert run("run", str(quick), "--out", str(out)) == 2
    assert "`report.md`" in capsys.readouterr().err
    assert snapshot(out) == before


def test_each_command_has_its_own_file_names(tmp_path: Path, quick: Path) -> None:
    groups = list(COMMAND_FILES.values())
    for i, a in enumerate(groups):
        for b in groups[i + 1 :]:
            assert not a & b
    study = tmp_path / "study.toml"
    study.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out)) == 0
    summary = (out / "summary.json").read_bytes()
    assert run("sweep", str(study), "--out", str(out)) == 0
    assert run("convergence", "--max-modes", "1", "--out", str(out)) == 0
    assert (out / "summary.json").read_bytes() == summary  # sweep wrote sweep.json
    names = {p.name for p in out.iterdir()}
    assert names == QUICK_FILES | COMMAND_FILES["sweep"] | COMMAND_FILES["convergence"] | {
        MANIFEST_NAME
    }
    # a later run of one command replaces only its own files
    assert run("run", str(quick), "--out", str(out)) == 0
    assert {p.name for p in out.iterdir()} == names
    manifest = json.loads((out / MANIFEST_NAME).read_text(encoding="utf-8"))
    assert {e["command"] for e in manifest["files"].values()} == {"run", "sweep", "convergence"}


@pytest.mark.parametrize(
    "setup",
    ["file", "under a file", "too long"],
)
def test_impossible_folders_fail_before_computing(
    setup: str,
    tmp_path: Path,
    quick: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def never(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("computed before checking the output folder")

    monkeypatch.setattr(paper, "compute", never)
    (tmp_path / "f").write_text("x", encoding="utf-8")
    out = {
        "file": tmp_path / "f",
        "under a file": tmp_path / "f" / "out",
        "too long": tmp_path / ("x" * 300),
    }[setup]
    assert run("run", str(quick), "--out", str(out)) == 2
    assert one_line_error(capsys.readouterr().err)
    assert run("paper", "--out", str(out)) == 2
    assert one_line_error(capsys.readouterr().err)
    assert no_staging_left(tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_read_only_folder_fails_before_computing(
    tmp_path: Path, quick: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert run("run", str(quick), "--out", str(ro / "out")) == 2
        assert one_line_error(capsys.readouterr().err)
    finally:
        ro.chmod(0o755)


# --------------------------------------------------------------------------------------------
# failures while writing, and Ctrl-C: the target stays as it was
# --------------------------------------------------------------------------------------------


def _fail_on_third_file(monkeypatch: pytest.MonkeyPatch, exc: BaseException) -> None:
    real = OutputDir._path
    calls = {"n": 0}

    def path(self: OutputDir, name: str) -> Path:
        calls["n"] += 1
        if calls["n"] == 3:
            raise exc
        return real(self, name)

    monkeypatch.setattr(OutputDir, "_path", path)


@pytest.mark.parametrize(
    ("exc", "status"),
    [
        (OSError(errno.ENOSPC, "No space left on device"), 2),
        (KeyboardInterrupt(), 130),
        (MemoryError(), 2),
    ],
    ids=["full disk", "ctrl-c", "memory"],
)
def test_a_failure_while_writing_leaves_the_target_as_it_was(
    exc: BaseException,
    status: int,
    tmp_path: Path,
    quick: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out), "--svg") == 0
    before = snapshot(out)
    _fail_on_third_file(monkeypatch, exc)
    assert run("run", str(quick), "--out", str(out)) == status
    assert one_line_error(capsys.readouterr().err)
    assert snapshot(out) == before
    assert no_staging_left(tmp_path)
    fresh = tmp_path / "fresh"
    _fail_on_third_file(monkeypatch, exc)
    assert run("run", str(quick), "--out", str(fresh)) == status
    assert not fresh.exists()
    assert no_staging_left(tmp_path)


def test_a_failed_solve_writes_nothing(
    tmp_path: Path,
    quick: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def fail(*args: Any, **kwargs: Any) -> Any:
        raise cablers.IntegrationError("step size underflow", time_s=3.0)

    monkeypatch.setattr(paper, "compute", fail)
    assert run("run", str(quick), "--out", str(tmp_path / "out")) == 1
    assert one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()
    assert no_staging_left(tmp_path)


def test_ctrl_c_during_the_moves_is_held_until_they_are_done(
    tmp_path: Path, quick: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out), "--svg") == 0
    real = output._move
    calls = {"n": 0}

    def move(src: Path, dst: Path) -> None:
        calls["n"] += 1
        if calls["n"] == 2:
            os.kill(os.getpid(), signal.SIGINT)
        real(src, dst)

    monkeypatch.setattr(output, "_move", move)
    # A process started in the background may inherit SIGINT as ignored: use Python's handler.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert run("run", str(quick), "--out", str(out)) == 130  # delivered after the moves
    finally:
        signal.signal(signal.SIGINT, previous)
    manifest = json.loads((out / MANIFEST_NAME).read_text(encoding="utf-8"))
    assert set(manifest["files"]) == QUICK_FILES  # complete: new files, stale svg removed
    assert {p.name for p in out.iterdir()} == QUICK_FILES | {MANIFEST_NAME}
    assert no_staging_left(tmp_path)


LONG_RUN = """\
[params]
duration_s = 80.0
[run]
deterministic = false
moments = false
monte_carlo = true
mc_paths = 1000000
mc_threads = 1
"""


def test_ctrl_c_in_a_subprocess_leaves_the_target_as_it_was(tmp_path: Path, quick: Path) -> None:
    out = tmp_path / "out"
    assert run("run", str(quick), "--out", str(out)) == 0
    before = snapshot(out)
    long = tmp_path / "long.toml"
    long.write_text(LONG_RUN, encoding="utf-8")
    script = textwrap.dedent(
        """
        import signal, sys
        signal.signal(signal.SIGINT, signal.default_int_handler)
        from cablers.cli import main
        sys.exit(main(sys.argv[1:]))
        """
    )
    argv = [sys.executable, "-c", script, "run", str(long), "--out", str(out), "--force"]
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 30
        while no_staging_left(tmp_path) and time.monotonic() < deadline:
            time.sleep(0.05)  # wait until the output folder is prepared
        assert not no_staging_left(tmp_path), "the run did not start"
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 130, err
    assert one_line_error(err) and "interrupted" in err, err
    assert snapshot(out) == before
    assert no_staging_left(tmp_path)


def test_a_file_size_limit_fails_cleanly(tmp_path: Path, quick: Path) -> None:
    """Writing past RLIMIT_FSIZE (a `ulimit -f` as a full disk): one line, exit 2, no change."""
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST_NAME).write_text(output._manifest_text({}), encoding="utf-8")
    before = snapshot(out)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    proc = subprocess.run(
        [sys.executable, "-m", "cablers", "run", str(quick), "--out", str(out), "--quiet"],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=limit,
        cwd=tmp_path,
    )
    assert proc.returncode == 2, proc.stderr
    assert one_line_error(proc.stderr) and "too large" in proc.stderr.lower(), proc.stderr
    assert snapshot(out) == before
    assert no_staging_left(tmp_path)


# --------------------------------------------------------------------------------------------
# run files and other inputs
# --------------------------------------------------------------------------------------------


def _cli(argv: list[str], **kwargs: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cablers", *argv],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
        **kwargs,
    )


@pytest.mark.parametrize("kind", ["fifo", "device", "folder", "large"])
@pytest.mark.parametrize("command", ["run", "sweep", "convergence"])
def test_run_files_must_be_small_regular_files(kind: str, command: str, tmp_path: Path) -> None:
    path = tmp_path / "in.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        path = Path("/dev/zero")
    elif kind == "folder":
        path.mkdir()
    else:
        path.write_text("# " + "x" * (cablers.limits.MAX_RUN_FILE_BYTES + 10) + "\n")
    start = time.perf_counter()
    proc = _cli([command, str(path), "--out", str(tmp_path / "out")])
    assert time.perf_counter() - start < 30
    assert proc.returncode == 2, proc.stderr
    assert one_line_error(proc.stderr) and str(path) in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("a = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
        ("a = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n", "nested too deeply"),
        ("[params]\ncar_mass_kg = " + "9" * 5000 + "\n", "malformed TOML"),
        ("[params]\ncar_mass_kg = " + "9" * 400 + "\n", "car_mass_kg"),
        ("[params]\nrope_count = " + "9" * 30 + "\n", "rope_count"),
        ("[params]\nmode_count = 33\n", "mode_count"),
        ("[run]\noutput_step_s = 1e-6\n", "output_step_s"),
        ("[run]\nmc_threads = 100000\n", "mc_threads"),
        ("[run]\nrtol = 1.0\n", "rtol"),
    ],
)
def test_hostile_run_files_are_one_line_errors(
    text: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    start = time.perf_counter()
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert time.perf_counter() - start < 5
    err = capsys.readouterr().err
    assert one_line_error(err) and fragment in err and str(path) in err, err
    assert len(err) < 400, err
    assert not (tmp_path / "out").exists()


def test_broken_pipe_is_one_line() -> None:
    read, write = os.pipe()
    os.close(read)  # nobody reads: `cablers params | head -0`
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "cablers", "params"],
            check=False,
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    finally:
        os.close(write)
    assert proc.returncode == 2, proc.stderr
    assert one_line_error(proc.stderr) and "broken pipe" in proc.stderr, proc.stderr


def test_memory_and_recursion_errors_are_one_line(
    tmp_path: Path,
    quick: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for exc in (MemoryError(), RecursionError("maximum recursion depth exceeded")):

        def fail(*args: Any, _exc: BaseException = exc, **kwargs: Any) -> Any:
            raise _exc

        monkeypatch.setattr(paper, "compute", fail)
        assert run("run", str(quick), "--out", str(tmp_path / "out")) == 2
        assert one_line_error(capsys.readouterr().err)
        assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------------------------
# the library functions behind the commands
# --------------------------------------------------------------------------------------------


def test_library_functions_refuse_foreign_folders(tmp_path: Path) -> None:
    from cablers import config, design

    (tmp_path / "mine.txt").write_text("x", encoding="utf-8")
    options = config.RunOptions(moments=False, output_step_s=0.5)
    p = cablers.Params(duration_s=10.0)
    with pytest.raises(OutputError, match="force=True"):
        paper.run(p, options, tmp_path, quiet=True)
    study = tmp_path / "s.toml"
    study.write_text(STUDY, encoding="utf-8")
    loaded = design.load_study(study, "sweep")
    assert isinstance(loaded, design.SweepStudy)
    with pytest.raises(OutputError):
        design.run_sweep_study(loaded, tmp_path)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["mine.txt", "s.toml"]
    s = paper.run(p, options, tmp_path, quiet=True, force=True)
    assert set(s["files"]) == QUICK_FILES


def test_output_dir_rejects_names_of_other_commands(tmp_path: Path) -> None:
    with OutputDir(tmp_path / "o", "sweep") as out:
        with pytest.raises(ValueError, match=r"summary\.json"):
            out.write_text("summary.json", "{}")
        for bad in ("../x", "a/b", MANIFEST_NAME, ""):
            with pytest.raises(ValueError):
                out.write_text(bad, "x")
    assert not (tmp_path / "o").exists()
    assert no_staging_left(tmp_path)


def test_written_params_toml_is_valid_with_numpy_numbers(tmp_path: Path) -> None:
    import numpy as np

    from cablers import config

    # NumPy scalars on purpose: Params converts them to plain numbers.
    p = cablers.Params(
        car_mass_kg=np.float64(6768.0),
        rope_count=np.int64(6),  # type: ignore[arg-type]
        tmd_mass_kg=np.float32(382.5),  # type: ignore[arg-type]
        duration_s=10.0,
    )
    options = config.RunOptions(moments=False, output_step_s=np.float64(0.5))
    paper.run(p, options, tmp_path / "o", quiet=True)
    text = (tmp_path / "o" / "params.toml").read_text(encoding="utf-8")
    assert "np." not in text
    cfg = config.load(tmp_path / "o" / "params.toml")
    assert cfg.params == p and type(cfg.params.car_mass_kg) is float
