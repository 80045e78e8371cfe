"""Real signals to a continuum solve (the continuum extra): SIGINT and SIGTERM end it
within a couple of seconds in every phase, on one rank and under mpiexec, with exit 130
or 143, one message (rank 0's), the stages done kept and marked, and no scratch left.
Also the output directory's life: ``--out .`` updated in place, a user's files kept."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hopperflow import continuum

if not continuum.available():
    if "continuum" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names continuum, but it is not installed")
    pytest.skip("needs Python >= 3.12 and the continuum extra", allow_module_level=True)

#: A solve of ~20-40 s on one core (the default fabric mesh, walls 100 mm high).
LONG = ["continuum", "--model", "nsd", "--mu", "0.3", "--alpha", "30", "--outlet-diameter",
        "0.02", "--fill-height", "0.1", "--particle-diameter", "0.001",
        "--mesh-study", "none"]  # fmt: skip
#: A coarse solve of a few seconds.
SHORT = ["continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05",
         "--particle-diameter", "0.001", "--mesh-size", "0.00083"]  # fmt: skip
MESSAGE = {signal.SIGINT: "hopperflow: interrupted", signal.SIGTERM: "hopperflow: terminated"}
CODE = {signal.SIGINT: 130, signal.SIGTERM: 143}


@pytest.fixture(autouse=True)
def _floating_point_as_usual():
    old = np.seterr(all="warn")
    yield
    np.seterr(**old)


def _command(ranks):
    if ranks == 1:
        return [sys.executable, "-m", "hopperflow"]
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent))
    if mpiexec is None:
        pytest.skip("no mpiexec beside this Python")
    return [mpiexec, "-n", str(ranks), sys.executable, "-m", "hopperflow"]


def _signal_after(cmd, delay, sig, cwd):
    """Start ``cmd``, send ``sig`` after ``delay`` s; (exit code, stderr lines, seconds
    from the signal to the exit)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=cwd, env=env)  # fmt: skip
    time.sleep(delay)
    if proc.poll() is not None:
        pytest.fail(f"the solve ended before the signal: {proc.communicate()[1]}")
    proc.send_signal(sig)
    t0 = time.perf_counter()
    _, err = proc.communicate(timeout=60)
    latency = time.perf_counter() - t0
    # MPICH's launcher reports forwarding a Ctrl-C itself; the rest is hopperflow's
    lines = [x for x in err.strip().splitlines() if x and not x.startswith("[mpiexec@")]
    return proc.returncode, lines, latency


def _no_scratch(*dirs):
    for d in dirs:
        if d.is_dir():
            left = [p.name for p in d.iterdir() if p.name.startswith(".hopperflow-")]
            assert not left, left


@pytest.mark.parametrize(
    "ranks, sig, delay",
    [
        (1, signal.SIGINT, 9.0),  # Newton
        (1, signal.SIGTERM, 9.0),
        (1, signal.SIGINT, 2.5),  # imports, meshing, compiling and assembling the forms
        (2, signal.SIGINT, 11.0),
        (2, signal.SIGTERM, 11.0),
    ],
)
def test_a_signal_ends_the_solve_promptly_keeping_the_stages_done(tmp_path, ranks, sig, delay):
    out = tmp_path / "run"
    # on two ranks a finer mesh: the solve must outlast the delay on a quiet machine too
    finer = ["--mesh-size", "0.0003"] if ranks > 1 else []
    code, lines, latency = _signal_after([*_command(ranks), *LONG, *finer, "--out", str(out)],
                                         delay, sig, tmp_path)  # fmt: skip
    assert code == CODE[sig], lines
    assert len(lines) == 1 and lines[0].startswith(MESSAGE[sig]), lines  # once: rank 0's
    assert latency < 3.0
    _no_scratch(tmp_path, out)
    if not out.exists():  # interrupted before the first stage: nothing written
        assert delay < 5 and lines == [MESSAGE[sig]]
        return
    # the line says where the stages done are kept
    assert (
        lines[0] == f"{MESSAGE[sig]}; the stages done are in {str(out)!r} (converged: "
        "false); the same command solves it again"
    )
    data = json.loads((out / "result.json").read_text())
    assert data["converged"] is False
    assert data["status"].startswith(f"interrupted ({signal.Signals(sig).name}) during the ")
    manifest = json.loads((out / "hopperflow.json").read_text())
    assert manifest["complete"] is False and manifest["entries"] == ["result.json"]
    assert continuum.load(out).converged is False  # a valid result, marked


def test_the_working_directory_is_updated_in_place_and_a_users_files_kept(tmp_path):
    from hopperflow.cli import main

    (tmp_path / "notes.txt").write_text("mine")
    os.chdir(tmp_path)
    try:
        assert main([*SHORT, "--out", "."]) == 2  # a user's files are not a result
        (tmp_path / "notes.txt").unlink()
        assert main([*SHORT, "--out", ".", "--no-fields"]) == 0
        (tmp_path / "notes.txt").write_text("mine")  # a user's file beside the result
        assert main([*SHORT, "--out", "."]) == 0  # the result updated in place
    finally:
        os.chdir("/")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["axis_profiles.csv", "axis_profiles.png", "field_grid.csv", "fields.bp",
                     "fields.png", "hopperflow.json", "notes.txt", "result.json"]  # fmt: skip
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert continuum.load(tmp_path).converged


def test_a_failed_solve_writes_its_stages_and_says_where(tmp_path, capsys, monkeypatch):
    from hopperflow.cli import main
    from hopperflow.continuum import solver as S

    real = S.HopperSolver._step

    def failing(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        if kind == "eps" and eps < 0.1:
            st.converged = False
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing)
    out = tmp_path / "bad"
    code = main([*SHORT, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and len(err.strip().splitlines()) == 1
    assert "eps stage 0.03" in err and "the residual is largest at" in err
    assert str(out) in err and "partial results kept" not in err
    data = json.loads((out / "result.json").read_text())
    assert data["converged"] is False and data["status"].startswith("unconverged")
    assert json.loads((out / "hopperflow.json").read_text())["complete"] is False


def _files(d: Path) -> dict:
    return {str(p.relative_to(d)): p.read_bytes() for p in d.rglob("*") if p.is_file()}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_force_leaves_the_earlier_result_whole(tmp_path, sig):
    """``continuum --force`` over a complete result (hopperflow.store): interrupted, the
    earlier result is there, whole, and nothing of the new solve is left."""
    from hopperflow.cli import main

    out = tmp_path / "run"
    assert main([*SHORT, "--out", str(out), "--no-fields"]) == 0
    before = _files(out)
    code, lines, _ = _signal_after([*_command(1), *LONG, "--out", str(out), "--force"], 9.0,
                                   sig, tmp_path)  # fmt: skip
    assert code == CODE[sig], lines
    assert lines == [
        f"{MESSAGE[sig]}; the earlier result in {str(out)!r} is left whole (an unfinished "
        "solve does not replace it); the same command solves it again"
    ]
    assert _files(out) == before and continuum.load(out).converged
    _no_scratch(tmp_path, out)


def test_a_failed_force_leaves_the_earlier_result_whole(tmp_path, capsys, monkeypatch):
    from hopperflow.cli import main
    from hopperflow.continuum import solver as S

    out = tmp_path / "run"
    assert main([*SHORT, "--out", str(out), "--no-fields"]) == 0
    before = _files(out)
    real = S.HopperSolver._step

    def failing(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        st.converged = st.converged and not (kind == "eps" and eps < 0.1)
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing)
    capsys.readouterr()
    assert main([*SHORT, "--out", str(out), "--force"]) == 3
    err = capsys.readouterr().err
    assert f"the earlier result in {str(out)!r} is left whole" in err
    assert _files(out) == before
    _no_scratch(tmp_path, out)


def test_an_interrupted_solves_partial_result_keeps_the_inputs_notes(tmp_path, capsys,
                                                                    monkeypatch):  # fmt: skip
    """The rate-dependent model with the mu(I) of grains of another friction: the warning
    is dropped when the command does not succeed, so the partial result's notes say it (as
    a converged result's do)."""
    from hopperflow.cli import main
    from hopperflow.continuum import solver as S

    real = S.HopperSolver._step

    def step(self, problem, kind, *args, **kw):
        if kind == "eps":  # the signal stands in: it comes at the first eps stage
            self.interrupts.pending = signal.SIGINT
            raise KeyboardInterrupt
        return real(self, problem, kind, *args, **kw)

    monkeypatch.setattr(S.HopperSolver, "_step", step)
    out = tmp_path / "run"
    argv = [*SHORT[:-2], "--mesh-size", "0.00125", "--model", "nsd", "--mu", "1",
            "--rate-dependence", "--material", "dem-hertz-mu0.3", "--mesh-study", "none",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 130
    assert "warning" not in capsys.readouterr().err
    data = json.loads((out / "result.json").read_text())
    assert data["status"].startswith("interrupted (SIGINT)")
    assert any(n.endswith("the model is at mu = 1: two materials") for n in data["notes"])


@pytest.mark.parametrize("where", ["building the second mesh", "after the second's solve"])
def test_a_signal_during_the_mesh_study_keeps_the_converged_solve(
    where, tmp_path, capsys, monkeypatch
):
    """A signal once the solve has converged ends its mesh study, not the solve: the
    result is written whole with the meshes done, said in its notes and in the one line,
    its mesh error from those (the signal stands in: it comes while the second coarser
    mesh is being built, or once it has been solved, as its row is made: a signal there
    had been taken for one during the solve, and the converged solve lost)."""
    from hopperflow.cli import main
    from hopperflow.continuum import run as R

    real, coarse, real_row = R.make_solver, [], R._study_row

    def make(P, comm, progress, intr):
        if P.mesh_study == ():  # the study's coarser meshes
            coarse.append(P.mesh_size)
            if len(coarse) == 2 and where.startswith("building"):
                intr.pending = signal.SIGINT
                raise KeyboardInterrupt
        return real(P, comm, progress, intr)

    def row(P, factor, solver, sol, failure):
        if len(coarse) == 2 and where.startswith("after"):
            solver.interrupts.pending = signal.SIGINT
            raise KeyboardInterrupt
        return real_row(P, factor, solver, sol, failure)

    monkeypatch.setattr(R, "make_solver", make)
    monkeypatch.setattr(R, "_study_row", row)
    out = tmp_path / "run"
    capsys.readouterr()
    assert main([*SHORT, "--out", str(out), "--no-fields"]) == 130
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [
        f"hopperflow: interrupted; the converged solve is in {str(out)!r} without the rest of "
        "its mesh study (1 of 2 coarser meshes: the mesh error is from that one); the same "
        "command solves it again"
    ]
    res = continuum.load(out)
    assert res.converged and res.status == "converged"
    assert len(res.mesh_study) == 2  # the solve's own mesh and the first coarser one
    assert any("mesh study was interrupted (SIGINT) after 1 of 2" in n for n in res.notes)
    # two meshes: an error without an observed order (uncertainty.mesh_error)
    assert res.uncertainty["mesh_study"]["meshes"] == 2
    assert res.uncertainty["mesh_study"]["method"].startswith("two meshes")
    assert json.loads((out / "hopperflow.json").read_text())["complete"] is True
    _no_scratch(tmp_path, out)


def test_a_problem_never_factorised_leaves_no_petsc_warning_on_stdout():
    # a signal between a Newton problem's construction and its first factorisation left
    # its MUMPS options unread, and PETSc's exit printed a warning about them on stdout
    script = (
        "from hopperflow.continuum._engine import modules\n"
        "dolfinx, ufl, _, _, MPI, PETSc = modules()\n"
        "from dolfinx.fem.petsc import NonlinearProblem\n"
        "from dolfinx.mesh import create_unit_square\n"
        "msh = create_unit_square(MPI.COMM_WORLD, 2, 2)\n"
        "V = dolfinx.fem.functionspace(msh, ('Lagrange', 1))\n"
        "u, v = dolfinx.fem.Function(V), ufl.TestFunction(V)\n"
        "opts = {'ksp_type': 'preonly', 'pc_type': 'lu', 'pc_factor_mat_solver_type': 'mumps',\n"
        "        'mat_mumps_icntl_14': 400}\n"
        "NonlinearProblem(u**2 * v * ufl.dx, u, petsc_options_prefix='t_', petsc_options=opts)\n"
        "print('built')\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout == "built\n"
