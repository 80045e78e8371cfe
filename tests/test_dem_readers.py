"""The DEM readers on unfinished runs and on the refusals before a run starts (no LAMMPS:
the run directories are copies of a stored reference run, edited to be unfinished)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from hopperflow.cli import main

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "src/hopperflow/validation/dem/cone-n3000-mu0.3-w0-s1"
HOPPER = ["--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
          "--particle-diameter", "0.004", "--particle-density", "2500"]  # fmt: skip
INTERRUPTED = "interrupted (SIGINT) in the discharge phase"


def _unfinished(tmp_path, status=INTERRUPTED, settling=False) -> Path:
    run = tmp_path / "run"
    shutil.copytree(RUN, run)
    data = json.loads((run / "result.json").read_text())
    data["complete"], data["status"] = False, status
    if settling:  # stopped before the outlet opened: nothing measured
        for k in ("W", "W_err", "C", "C_err", "C_no_annulus", "phi_bulk", "bulk_density",
                  "r1_hat", "steady_window_s", "steady", "trend_sigma"):  # fmt: skip
            data[k] = None
        (run / "profiles.csv").write_text("\n")  # as `dem run` writes no profile
        (run / "fields.csv").unlink()
    (run / "result.json").write_text(json.dumps(data))
    return run


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("status", [INTERRUPTED, "running"])
def test_compare_refuses_an_unfinished_run_saying_how_to_continue_it(status, tmp_path, capsys):
    run = _unfinished(tmp_path, status)
    code, _out, err = _run(["compare", *HOPPER, "--dem", run], capsys)
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "not finished" in err and status in err and "--resume" in err, err


def test_rough_chart_refuses_an_unfinished_run_too(tmp_path, capsys):
    run = _unfinished(tmp_path)
    code, _out, err = _run(["rough-chart", "--mu", "0.3", "--dem", run, "--out",
                            tmp_path / "o"], capsys)  # fmt: skip
    assert code == 2 and "not finished" in err and not (tmp_path / "o").exists(), err


def test_dem_compare_and_fields_mark_an_unfinished_run(tmp_path, capsys):
    run = _unfinished(tmp_path)
    code, out, err = _run(["dem", "compare", run], capsys)
    assert code == 0, err
    # the record of the stored run ends at 0.5 s of its 0.5 s
    assert "incomplete (interrupted at t = 0.5 s of 0.5 s" in out, out
    code, out, err = _run(["dem", "compare", run, "--json"], capsys)
    assert json.loads(out)["runs"][0]["incomplete"].startswith("incomplete"), out
    code, out, err = _run(["dem", "fields", run, "--out", tmp_path / "f.png"], capsys)
    assert code == 0 and "incomplete (interrupted at t" in out, (out, err)


def test_the_figures_of_an_unfinished_run_say_so(tmp_path):
    from hopperflow.dem import load
    from hopperflow.dem.compare import _title
    from hopperflow.dem.plots import describe

    res = load(_unfinished(tmp_path))
    assert "incomplete (interrupted at t" in _title([res])
    assert "incomplete (interrupted at t" in describe(res)


@pytest.mark.parametrize("argv", [["dem", "compare", "RUN"],
                                  ["dem", "fields", "RUN", "--out", "OUT/f.png"]])  # fmt: skip
def test_a_run_stopped_while_settling_is_called_unfinished(argv, tmp_path, capsys):
    run = _unfinished(tmp_path, "interrupted (SIGINT) in the settle phase", settling=True)
    argv = [str(run) if a == "RUN" else a.replace("OUT", str(tmp_path / "out")) for a in argv]
    code, _out, err = _run(argv, capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "not finished" in err and "settle phase" in err and "--resume" in err, err
    assert "free surface" not in err and "field maps existed" not in err, err
    assert not (tmp_path / "out").exists()


def test_too_few_particles_are_refused_before_lammps_with_the_rule(tmp_path, capsys):
    from hopperflow.dem import DEMInputs

    p = DEMInputs(mu=0.3, alpha_deg=30, outlet=0.032, particle_diameter=0.004)
    n = p.min_particles()
    # the rule as a closed form: the truncated cone from the outlet to 3 d above it,
    # apex 0.016/tan 30 deg below the outlet, at a solids fraction 0.6
    import math

    t, a, h = math.tan(math.radians(30)), 0.016 / math.tan(math.radians(30)), 0.012
    vol = math.pi / 3 * t * t * ((a + h) ** 3 - a**3)
    assert n == math.ceil(vol * 0.6 / (math.pi / 6 * 0.004**3))
    run = ["dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
           "--particle-diameter", "0.004", "--time", "0.25"]  # fmt: skip
    code, _out, err = _run([*run, "--particles", n - 1, "--out", tmp_path / "r"], capsys)
    assert code == 2 and f"at least {n}" in err and "3 particle diameters" in err, err
    assert not (tmp_path / "r").exists()
    camp = ["dem", "campaign", "--mu", "0.3", "--particles", "10", "--dry-run"]
    code, _out, err = _run([*camp, "--out", tmp_path / "c"], capsys)
    assert code == 2 and "too few" in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("argv", [
    ["dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
     "--particle-diameter", "0.004", "--out", "reference:cone-n3000-mu0.3-w0-s1"],
    ["dem", "rerun", "reference:cone-n3000-mu0.3-w0-s1", "--out", "reference:x"],
    ["dem", "campaign", "--mu", "0.3", "--dry-run", "--out", "reference:c"],
    ["dem", "fields", "reference:cone-n3000-mu0.3-w0-s1", "--out", "reference:f.png"],
    ["dem", "compare", "reference:cone-n3000-mu0.3-w0-s1", "--out", "reference:f.png"],
])  # fmt: skip
def test_an_out_named_reference_is_refused(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _out, err = _run(argv, capsys)
    assert code == 2 and "reference:" in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_a_dry_run_of_one_case_says_case(tmp_path, capsys):
    argv = ["dem", "campaign", "--mu", "0.3", "--particles", "800", "--time", "0.4",
            "--out", tmp_path / "c", "--dry-run"]  # fmt: skip
    code, out, err = _run(argv, capsys)
    assert code == 0, err
    assert "to run: 1 case (0 finished)" in out, out


def test_rerun_reads_only_the_inputs_of_its_source(tmp_path):
    from hopperflow.cli.dem import _inputs_of_source
    from hopperflow.dem import load

    src = tmp_path / "src"
    shutil.copytree(RUN, src)
    data = json.loads((src / "result.json").read_text())
    data["W"] = float("nan")  # a damaged result: dem compare refuses it, rerun needs no W
    (src / "result.json").write_text(json.dumps(data))
    assert _inputs_of_source(str(src)) == load(RUN).inputs
    data["inputs"]["mu"] = -1.0  # damaged inputs are still refused
    (src / "result.json").write_text(json.dumps(data))
    from hopperflow.errors import InputError

    with pytest.raises(InputError, match="inputs"):
        _inputs_of_source(str(src))


def test_dem_reference_says_a_wedge_rate_is_over_the_periodic_depth(capsys):
    from hopperflow.dem import load, reference

    code, out, _err = _run(["dem", "reference"], capsys)
    assert code == 0
    for line in out.splitlines():
        name = line.split(":")[1]
        p = load(reference.PREFIX + name).inputs
        said = f"kg/s over the {p.slot:g} m periodic depth" in line
        assert said == (p.geometry == "wedge"), line


def test_campaign_spells_the_outlets_as_the_rest_of_the_cli(tmp_path):
    from hopperflow.cli import build_parser
    from hopperflow.cli.dem_more import campaign_cases
    from hopperflow.errors import InputError

    def cases(*extra):
        argv = ["dem", "campaign", "--mu", "0.3", "--geometry", "cone,wedge", "--out", tmp_path]
        args = build_parser().parse_args([str(a) for a in (*argv, *extra)])
        return {c.inputs.geometry: c.inputs.outlet for c in campaign_cases(args)}

    assert cases() == {"cone": 0.032, "wedge": 0.032}
    assert cases("--outlet-diameter", "0.04") == {"cone": 0.04, "wedge": 0.032}
    assert cases("--outlet-width", "0.02") == {"cone": 0.032, "wedge": 0.02}
    assert cases("--outlet", "0.036") == {"cone": 0.036, "wedge": 0.036}
    with pytest.raises(InputError, match="not both"):
        cases("--outlet", "0.036", "--outlet-width", "0.02")


def test_a_run_that_fails_before_measuring_leaves_no_directory_it_made(tmp_path, monkeypatch):
    from hopperflow import dem
    from hopperflow.dem import _engine, simulation
    from hopperflow.errors import SolverError

    class Unsettled:  # the simulation as it fails in the fill: a scratch checkpoint begun
        rank = 0

        def __init__(self, inputs, store=None, **kw):
            self.store = store

        def run(self):
            self.store.begin()
            raise simulation.RunFailed("the fill did not settle")

    monkeypatch.setattr(_engine, "lammps_module", lambda: None)
    monkeypatch.setattr(simulation, "HopperSimulation", Unsettled)
    p = dem.DEMInputs(mu=0.3, alpha_deg=30, outlet=0.032, particle_diameter=0.004)
    with pytest.raises(SolverError, match="did not settle"):
        dem.run(p, tmp_path / "new" / "run")
    assert not (tmp_path / "new" / "run").exists()
    (tmp_path / "mine").mkdir()  # a directory the user made is left as it was
    with pytest.raises(SolverError):
        dem.run(p, tmp_path / "mine")
    assert (tmp_path / "mine").is_dir() and list((tmp_path / "mine").iterdir()) == []


@pytest.mark.parametrize(
    "option, value, spelled",
    [("--particles", "5000000", "--particles (particle count)"),
     ("--time", "-1", "--time (simulated discharge time)"),
     ("--restitution", "2", "--restitution (coefficient of restitution)"),
     ("--seed", "0", "--seed (random seed)")],
)  # fmt: skip
def test_dem_run_messages_name_the_option_typed(option, value, spelled, tmp_path, capsys):
    code, _out, err = _run(["dem", "run", *HOPPER, option, value, "--out", tmp_path / "r"], capsys)
    assert code == 2 and err.startswith(f"hopperflow: error: {spelled} must"), err
    assert not (tmp_path / "r").exists()


def test_fit_and_discharge_messages_name_the_option_typed(capsys):
    code, _out, err = _run(["fit", "--C", "-1"], capsys)
    assert code == 2 and "--C (measured Beverloo C) must be > 0" in err, err
    code, _out, err = _run(["discharge", *HOPPER[:6], "--particle-diameter", "0.2",
                            "--particle-density", "2500"], capsys)  # fmt: skip
    assert code == 2 and "--outlet-diameter (outlet diameter) must exceed k" in err, err


def test_a_continuum_solve_without_a_manifest_is_named_as_one_not_as_a_damaged_run(tmp_path):
    # the stored continuum example has no manifest (written before there were): the DEM
    # reader took its result.json for a run's and called the directory damaged
    import shutil
    from pathlib import Path

    from hopperflow import dem
    from hopperflow.errors import InputError

    src = Path(__file__).resolve().parents[1] / "examples" / "data" / "continuum_cone"
    shutil.copytree(src, tmp_path / "solve")
    with pytest.raises(InputError, match="holds a hopperflow continuum result, not a dem-run"):
        dem.load(tmp_path / "solve")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "result.json").write_text("{}")  # a run's, its other files missing
    with pytest.raises(InputError, match=r"missing timeseries\.csv"):
        dem.load(tmp_path / "run")


@pytest.mark.parametrize(
    "key, value", [("C", 5.0), ("C_no_annulus", 1e308), ("bulk_density", 999.0)]
)
def test_a_stored_C_that_does_not_follow_from_the_stored_rate_is_refused(tmp_path, key, value):
    # an edited C was printed as stored by dem compare while compare --dem recomputed it
    # from W: the two commands disagreed about one run
    import json
    import shutil
    from pathlib import Path

    from hopperflow import dem
    from hopperflow.errors import InputError

    src = Path(__file__).resolve().parents[1] / "examples" / "data" / "dem_small"
    run = tmp_path / "run"
    shutil.copytree(src, run)
    assert dem.load(run).C is not None  # as stored: its C follows from its W
    data = json.loads((run / "result.json").read_text())
    data[key] = value
    (run / "result.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match=rf"{key} = .* does not follow from the rate"):
        dem.load(run)
