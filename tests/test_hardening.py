"""One test per class of defect the hardening issue found (each would have caught it)."""

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

import hopperflow as hf
from hopperflow import InputError, point
from hopperflow.cli import build_parser, main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code, out, err, expected_code=2):
    assert code == expected_code and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


# 1. hangs
@pytest.mark.parametrize("strain", ["1e-150", "1e-300", "1e9"])
def test_point_refuses_strains_it_cannot_finish(capsys, strain):
    _one_line_error(
        *run(capsys, "point", "--flow", "simple-shear", "--mu", "0.3", "--strain", strain)
    )


def test_point_extreme_initial_state_ends(capsys):
    code, out, err = run(capsys, "point", "--flow", "simple-shear", "--mu", "0.3", "--Z0", "1e300")
    _one_line_error(code, out, err)
    assert "Z0" in err
    with pytest.raises(hf.SolverError):
        point.simulate("simple-shear", 5.0, 0.3, params={"c2": -1e12})


# 2. output paths
@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--mu", "0:1:3", "--out", "/proc/x.csv"],
        ["sweep", "--mu", "0:1:3", "--out", "{dir}.csv"],
        ["point", "--flow", "simple-shear", "--mu", "0.3", "--out", "{dir}.csv"],
        ["point", "--flow", "simple-shear", "--mu", "0.3", "--plot", "{dir}.png"],
        ["figures", "--out", "/proc/nowhere"],
        ["reproduce", "--out", "/proc/nowhere"],
    ],
)
def test_unwritable_outputs_are_one_line_errors(capsys, tmp_path, argv):
    d = tmp_path / "existing"
    (tmp_path / "existing.csv").mkdir()
    (tmp_path / "existing.png").mkdir()
    argv = [a.replace("{dir}", str(d)) for a in argv]
    _one_line_error(*run(capsys, *argv))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing.csv", "existing.png"]


# 3. non-finite results
def test_overflowing_results_are_refused(capsys):
    argv = ["discharge", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "1e308"]
    for extra in ([], ["--json"]):
        code, out, err = run(capsys, *argv, "--particle-density", "2500", *extra)
        _one_line_error(code, out, err)
        assert "overflows" in err


@pytest.mark.parametrize(
    "outlet",
    [["--outlet-diameter", "1e-300"], ["--outlet-width", "1e-300", "--slot-length", "1"]],
)
def test_underflowing_rates_are_refused_not_zero(capsys, outlet):
    # D_o^2.5 = 1e-750 is 0 in floats: a W of 0 kg/s from positive inputs is no answer
    argv = ["discharge", "--mu", "0.3", "--alpha", "30", *outlet, "--particle-density", "2500"]
    code, out, err = run(capsys, *argv)
    _one_line_error(code, out, err)
    assert "underflows" in err and "allowed: --outlet-" in err
    from hopperflow.correlations import beverloo

    with pytest.raises(InputError, match="underflows"):
        beverloo(1500.0, 1e-300)


# 4. pipes and interrupts
def _command():
    script = Path(sys.executable).parent / "hopperflow"
    return [str(script)] if script.exists() else [sys.executable, "-m", "hopperflow"]


def test_closed_pipe_is_quiet():
    cmd = " ".join([*_command(), "sweep", "--mu", "0:1:20000", "--model", "nsd"])
    res = subprocess.run(
        f"{cmd} | head -c 20", shell=True, capture_output=True, text=True, timeout=120
    )
    assert res.stdout.startswith("model,mu") and "Traceback" not in res.stderr
    assert "BrokenPipe" not in res.stderr


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize(
    "argv", [["reproduce"], ["solve", "--mu", "0.3", "--json"], ["--help"], ["--version"]]
)
def test_a_full_disk_on_stdout_is_one_line_exit_2(argv):
    with open("/dev/full", "w") as full:
        res = subprocess.run(
            [*_command(), *argv], stdout=full, stderr=subprocess.PIPE, text=True, timeout=120
        )
    assert res.returncode == 2, res.stderr
    assert res.stderr == "hopperflow: error: cannot write the output: No space left on device\n"


@pytest.mark.skipif(sys.platform != "linux", reason="a file-size limit as on Linux")
@pytest.mark.parametrize("unbuffered", ["", "1"])
def test_a_file_size_limit_on_stdout_is_one_line_exit_2_not_a_cut_file(tmp_path, unbuffered):
    # Python run unbuffered (PYTHONUNBUFFERED, common in containers) takes a write the
    # file takes only in part as done: the CSV was cut at the limit with status 0
    import os
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = unbuffered
    with open(tmp_path / "rows.csv", "w") as out:
        res = subprocess.run(
            [*_command(), "sweep", "--mu", "0:1:1000"], stdout=out, stderr=subprocess.PIPE,
            text=True, timeout=120, preexec_fn=limit, env=env,
        )  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert (
        res.stderr.splitlines()[0] == "hopperflow: error: cannot write the output: File too large"
    )
    assert "Traceback" not in res.stderr


def test_interrupt_exits_130_without_a_partial_file(capsys, tmp_path, monkeypatch):
    from hopperflow import sweep

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "stream", interrupted)
    out = tmp_path / "s.csv"
    code, _, err = run(capsys, "sweep", "--mu", "0:1:5", "--out", str(out))
    assert code == 130 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


# 5. unbounded work
def test_huge_sweeps_are_refused_before_allocating(capsys):
    code, out, err = run(capsys, "sweep", "--mu", "0:1:1000000000")
    _one_line_error(code, out, err)
    assert "split the sweep" in err
    code, out, err = run(capsys, "sweep", "--mu", "0:1:4000000", "--r1", "2,3")
    _one_line_error(code, out, err)
    assert "refused" in err
    _one_line_error(
        *run(capsys, "point", "--flow", "simple-shear", "--mu", "0.3", "--points", "1e9")
    )


# 6. options that would be ignored
@pytest.mark.parametrize(
    "argv, needle",
    [
        (
            [
                "fit",
                "--W",
                "25",
                "--particle-density",
                "2500",
                "--outlet-diameter",
                "0.1",
                "--g",
                "0",
            ],
            "g",
        ),
        (
            [
                "discharge",
                "--mu",
                "0.3",
                "--alpha",
                "30",
                "--outlet-diameter",
                "0.1",
                "--particle-density",
                "2500",
                "--beverloo-k",
                "-1",
            ],
            "Beverloo k",
        ),
        (["sweep", "--mu", "0:1:3", "--model", "nsd", "--hgt-k", "2"], "--hgt-k"),
        (["fit", "--C", "1.4", "--g", "9"], "--g applies"),
        (
            [
                "fit",
                "--W",
                "20",
                "--particle-density",
                "2500",
                "--outlet-diameter",
                "0.1",
                "--form",
                "exact",
            ],
            "--form applies",
        ),
        (["fit", "--C", "1.4", "--mu", "0.2"], "--mu is what --for mu fits"),
        (
            [
                "compare",
                "--mu",
                "0.3",
                "--alpha",
                "30",
                "--outlet-diameter",
                "0.04",
                "--particle-diameter",
                "0.004",
                "--particle-density",
                "2500",
                "--format",
                "png",
            ],
            "--format",
        ),
    ],
)
def test_options_take_effect_or_are_refused(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    _one_line_error(code, out, err)
    assert needle in err


def test_fit_uses_the_given_gravity(capsys):
    argv = ["fit", "--W", "25", "--particle-density", "2500", "--outlet-diameter", "0.1", "--json"]
    _, a, _ = run(capsys, *argv)
    _, b, _ = run(capsys, *argv, "--g", "4.0")
    assert json.loads(a)["value"] != json.loads(b)["value"]


# 7. the Python API
def test_api_refuses_what_makes_no_sense():
    with pytest.raises(InputError, match="cannot override mu"):
        hf.solve(0.3, params={"mu": 0.5})
    with pytest.raises(InputError, match="empty"):
        hf.flow_rate([])
    with pytest.raises(InputError, match="K"):
        hf.internal_friction(-1.0)
    # no cancellation at tiny angles: 2 pi (1 - cos a) = pi a^2 there
    a = math.radians(1e-9)
    C = hf.beverloo_coefficient(1.0, 1e-9, "exact")
    assert C == pytest.approx(math.pi * a * a / (2 * math.sin(a)) ** 2.5, rel=1e-9) and C > 0


# 8. messages
def test_messages_name_the_option_and_the_range(capsys):
    code, out, err = run(capsys, "fit", "--C", "1e20")
    _one_line_error(code, out, err)
    assert "from 0 to 0" not in err and "1.349" in err
    code, out, err = run(capsys, "sweep", "--mu", "0:1:1")
    _one_line_error(code, out, err)
    assert "count" in err and "cannot read" not in err
    code, out, err = run(capsys, "point", "--flow", "simple-shear", "--mu", "0.3", "--points", "1")
    assert "--points" in err


# 9. help
def test_every_option_has_help_with_its_default_and_the_exit_codes():
    from hopperflow.cli import _commands

    parser = build_parser()
    assert "exit status" in parser.format_help()
    for sp in _commands(parser):
        name = sp.prog
        assert sp.description, name
        assert "exit status" in sp.format_help(), name
        for action in sp._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, (name, action.option_strings)
            d = action.default
            if d not in (None, False):
                assert "default" in action.help or str(d) in action.help, (name, action.dest)


# 10. figures
def test_point_figure_labels_match_the_csv_and_use_fixed_colours():
    from hopperflow.plotting import plot_point

    res = point.simulate("simple-shear", 2.0, 0.3, n_out=20)
    ax = plot_point(res).axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["$A_{00}$", "$A_{11}$", "$A_{22}$", "$A_{01}$"]
    assert ax.get_lines()[0].get_color() == "#0072B2"


# 11. first run
def test_first_run_outputs_are_ignored_and_repr_is_short():
    ignore = (Path(__file__).parents[1] / ".gitignore").read_text()
    for entry in ("/figs/", "/report/", "/sweep.csv", "/run.csv", "/run.png"):
        assert entry in ignore
    assert len(repr(hf.solve(0.3))) < 200


# 12. report provenance
def test_report_records_constants_versions_and_date(tmp_path):
    import numpy

    from hopperflow.validation import report
    from hopperflow.validation import sun_sundaresan_2012 as paper

    report.write_report(paper.run(), tmp_path, ("png",))
    page = (tmp_path / "report.html").read_text()
    assert "Provenance" in page and f"<td>numpy</td><td>{numpy.__version__}</td>" in page
    assert "date (UTC)" in page and "c3 = 100" in page


def test_sigterm_ends_a_command_with_143_and_one_line(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    # a sweep of many rows runs for seconds: terminate it while it works
    out = tmp_path / "s.csv"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hopperflow",
            "sweep",
            "--mu",
            "0:1:400000",
            "--r1",
            "2,5,10",
            "--out",
            str(out),
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert err.strip().splitlines() == ["hopperflow: terminated"]
    assert list(tmp_path.iterdir()) == []  # no partial file


def test_only_rank_0_prints_under_mpiexec(monkeypatch, capsys):
    from hopperflow.cli import main

    monkeypatch.setenv("PMI_RANK", "1")
    assert main(["solve", "--mu", "-1"]) == 2
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("PMI_RANK", "0")
    assert main(["solve", "--mu", "-1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


_DISCHARGE = ["discharge", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.1"]
_CONTINUUM = ["continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05",
              "--particle-diameter", "0.001"]  # fmt: skip


@pytest.mark.parametrize(
    "argv, said",
    [
        ([*_DISCHARGE, "--particle-density", "2500", "--bulk-density=5e-324"],
         "--bulk-density (bulk density) = 4.94066e-324 kg/m^3 over --particle-density"),
        ([*_DISCHARGE, "--bulk-density", "1500", "--solids-fraction=5e-324"],
         "gives a particle density beyond the largest number"),
        ([*_DISCHARGE, "--particle-density", "2500", "--solids-fraction=5e-324"],
         "allowed: --solids-fraction above"),  # it had advised the outlet
        ([*_DISCHARGE, "--particle-density", "2500", "--beverloo-c=5e-324"],
         "allowed: --beverloo-c above"),
        ([*_DISCHARGE, "--particle-density", "2500", "--hgt-k=1e300"],
         "allowed: --hgt-k below 153 at this r1"),
        ([*_CONTINUUM, "--mesh-size", "0"],
         "--mesh-size (element size at the outlet) must be > 0 m"),
        ([*_CONTINUUM, "--surcharge", "-5"],
         "--surcharge (normal stress on the top) must be >= 0 Pa"),
    ],
)  # fmt: skip
def test_an_error_names_the_option_typed_and_a_way_out_that_exists(capsys, argv, said):
    # a review's findings: the bulk density's underflow was said of --solids-fraction,
    # never typed; --r1 below 1 offered; the continuum's mesh size and surcharge unnamed
    code, out, err = run(capsys, *argv)
    _one_line_error(code, out, err)
    assert said in err and (argv[-1] != "--hgt-k=1e300" or "--r1" not in err)
