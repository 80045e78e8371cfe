import json
import subprocess
import sys
from pathlib import Path

import pytest

from hopperflow.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_table(capsys):
    code, out, err = run(capsys, "solve", "--mu", "0.3")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].startswith("mu = 0.3, r1 = 10")
    assert any(line.startswith("nsd ") and "1.8678" in line for line in lines)
    assert any(line.startswith("no-nsd ") and "1.5494" in line for line in lines)
    assert any(line.startswith("hgt ") for line in lines)


def test_solve_json(capsys):
    code, out, _ = run(capsys, "solve", "--mu", "0.3", "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"inputs", "models", "warnings"}
    assert data["warnings"] == []  # nothing implausible in a plain case
    assert set(data["models"]) == {"nsd", "no-nsd", "hgt"}
    keys = {
        "V_hat",
        "K_top",
        "K_bottom",
        "f_top",
        "f_bottom",
        "A_rr_bottom",
        "sigma_max",
        "r_at_sigma_max",
        "Kz_top",
        "Kz_bottom",
    }
    for m in data["models"].values():
        assert keys <= set(m)
    assert data["models"]["nsd"]["Kz_bottom"] == pytest.approx(data["models"]["nsd"]["K_bottom"])
    assert data["models"]["hgt"]["K"] == pytest.approx(1.778, abs=5e-4)
    assert data["models"]["nsd"]["V_hat"] == pytest.approx(1.8678, abs=1e-4)
    assert data["inputs"]["r1"] == 10 and data["inputs"]["mu"] == 0.3


def test_solve_single_model_and_options(capsys, tmp_path):
    params = tmp_path / "p.toml"
    params.write_text("c3 = 90.0\n")
    code, out, _ = run(
        capsys, "solve", "--mu", "0.3", "--model", "hgt", "--hgt-delta", "30", "--json"
    )
    assert code == 0 and json.loads(out)["models"]["hgt"]["K"] == pytest.approx(3.0)
    code, out, _ = run(
        capsys,
        "solve",
        "--mu",
        "0.3",
        "--model",
        "nsd",
        "--params",
        str(params),
        "--r1",
        "5",
        "--solids-fraction",
        "0.55",
        "--json",
    )
    data = json.loads(out)
    assert code == 0 and list(data["models"]) == ["nsd"]
    assert data["inputs"]["overrides"] == {"c3": 90.0} and data["inputs"]["phi"] == 0.55


def test_discharge_json(capsys):
    code, out, _ = run(
        capsys,
        "discharge",
        "--mu",
        "0.3",
        "--alpha",
        "30",
        "--outlet-diameter",
        "0.1",
        "--particle-density",
        "2500",
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    for m in ("nsd", "no-nsd", "hgt"):
        assert {"W", "C_small_angle", "C_exact"} <= set(data["models"][m])
    assert data["models"]["no-nsd"]["C_small_angle"] == pytest.approx(1.217, abs=1e-3)
    assert data["beverloo"]["C"] == 0.58 and data["beverloo"]["W"] > 0


def test_discharge_table(capsys):
    code, out, _ = run(
        capsys,
        "discharge",
        "--mu",
        "0.3",
        "--alpha",
        "30",
        "--outlet-diameter",
        "0.1",
        "--particle-density",
        "2500",
    )
    assert code == 0 and "Beverloo" in out and "W [kg/s]" in out


def test_reproduce(capsys):
    code, out, _ = run(capsys, "reproduce")
    assert code == 0
    assert "15/15 published numbers matched" in out and "FAIL" not in out and "MISS" not in out
    code, out, _ = run(capsys, "reproduce", "--json")
    assert code == 0 and json.loads(out)["ok"] is True


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["solve", "--mu", "-0.1"], "mu"),
        (["solve", "--mu", "nan"], "mu"),
        (["solve", "--mu", "abc"], "--mu"),
        (["solve"], "--mu"),
        (["solve", "--mu", "0.3", "--r1", "1"], "r1"),
        (["solve", "--mu", "0.3", "--solids-fraction", "1.5"], "--solids-fraction"),
        (["solve", "--mu", "0.3", "--model", "mohr"], "unknown model 'mohr'"),
        (["solve", "--mu", "0.3", "--hgt-k", "0.5"], "--hgt-k"),
        (["solve", "--mu", "0.3", "--hgt-delta", "90"], "delta"),
        (["solve", "--mu", "0.3", "--hgt-k", "2", "--hgt-delta", "30"], "not allowed with"),
        (
            ["solve", "--mu", "0.3", "--model", "nsd", "--hgt-k", "2"],
            "--hgt-k applies to model 'hgt' only",
        ),
        (["solve", "--mu", "0.3", "--params", "/nonexistent.toml"], "does not exist"),
        (
            [
                "discharge",
                "--mu",
                "0.3",
                "--alpha",
                "95",
                "--outlet-diameter",
                "0.1",
                "--particle-density",
                "2500",
            ],
            "half-angle",
        ),
        (
            [
                "discharge",
                "--mu",
                "0.3",
                "--alpha",
                "30",
                "--outlet-diameter",
                "-0.1",
                "--particle-density",
                "2500",
            ],
            "outlet diameter",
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
                "0",
            ],
            "density",
        ),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_one_line_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "text, needle",
    [
        ("c3 = [", "not valid TOML"),
        ("b1 = 0.9", "K diverges"),
        ("c1 = 0.52", "no real fixed point"),
    ],
)
def test_bad_params_file(capsys, tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    code, _, err = run(capsys, "solve", "--mu", "0.3", "--params", str(f))
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_extrapolation_warns_on_one_line(capsys):
    code, out, err = run(capsys, "solve", "--mu", "1.5", "--model", "nsd")
    assert code == 0 and out
    assert err.strip().startswith("hopperflow: warning: mu = 1.5 lies outside")


def _command():
    script = Path(sys.executable).parent / "hopperflow"
    return [str(script)] if script.exists() else [sys.executable, "-m", "hopperflow"]


def test_subprocess_smoke():
    res = subprocess.run(
        [*_command(), "solve", "--mu", "0.3", "--json"], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["models"]["no-nsd"]["V_hat"] == pytest.approx(1.5494, abs=1e-4)
    bad = subprocess.run(
        [*_command(), "solve", "--mu", "-1"], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_reproduce_exits_non_zero_on_a_miss(capsys, monkeypatch):
    from hopperflow.validation import sun_sundaresan_2012 as reproduce

    wrong = reproduce.Published("V_hat", "nsd", 1.900, 0.002, 3)  # not what the model gives
    monkeypatch.setattr(reproduce, "PUBLISHED", (*reproduce.PUBLISHED, wrong))
    assert main(["reproduce"]) == 1
    out = capsys.readouterr().out
    assert "MISS" in out and "15/16 published numbers matched" in out


def test_non_finite_result_is_one_line_exit_3(capsys, tmp_path):
    # a parameter set (found by fuzzing) with K = 29.8 over r1 = 1e6: the integrating
    # factor G underflows along the hopper and sigma cannot be represented
    f = tmp_path / "p.toml"
    f.write_text(
        "c1 = 0.7010057016130213\nc2 = -9.37626227854664\nc3 = -51.696272382162846\n"
        "b1 = 0.7487564355312741\nb2 = 0.13206925166359262\na3 = -1.0945005593125996\n"
    )
    code, out, err = run(capsys, "solve", "--mu", "0", "--r1", "1e6", "--params", str(f))
    assert code == 3 and out == ""
    (line,) = err.strip().splitlines()  # numpy's own warnings are not shown
    assert line.startswith("hopperflow: error: the stress ratio reaches K = 29.76")
    assert "underflows along the hopper" in line and "allowed:" in line


def test_solve_wedge_json_contract(capsys):
    code, out, err = run(capsys, "solve", "--mu", "0.3", "--geometry", "wedge", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["inputs"]["geometry"] == "wedge"
    keys = {"V_hat", "K_top", "K_bottom", "f_top", "f_bottom", "A_rr_bottom", "sigma_max"}
    keys |= {"r_at_sigma_max", "Kz_top", "Kz_bottom"}
    for m in ("nsd", "no-nsd", "hgt"):
        assert keys <= set(data["models"][m])
    nsd = data["models"]["nsd"]
    assert nsd["V_hat"] == pytest.approx(2.52997, abs=1e-5)
    assert nsd["Kz_bottom"] != pytest.approx(nsd["K_bottom"])  # a prediction of its own
    assert data["models"]["hgt"]["Kz_bottom"] is None


def test_discharge_wedge_json(capsys):
    argv = ["discharge", "--geometry", "wedge", "--mu", "0.3", "--alpha", "30"]
    argv += ["--outlet-width", "0.1", "--slot-length", "2", "--particle-density", "2500", "--json"]
    code, out, _ = run(capsys, *argv)
    assert code == 0
    data = json.loads(out)
    for m in ("nsd", "no-nsd", "hgt"):
        row = data["models"][m]
        assert {"W", "W_per_length", "C_exact", "C_small_angle"} <= set(row)
        assert row["W"] == pytest.approx(2 * row["W_per_length"], rel=1e-14)
        assert row["C_small_angle"] == pytest.approx(row["V_hat"], rel=1e-14)  # at 30 deg
    assert data["beverloo"]["W"] > 0 and data["inputs"]["length"] == 2


@pytest.mark.parametrize(
    "extra, needle",
    [
        (
            ["--outlet-diameter", "0.1", "--slot-length", "1"],
            "--outlet-diameter is a cone's; a wedge (--geometry) takes --outlet-width",
        ),
        (["--outlet-width", "0.1"], "needs --slot-length"),
        (["--slot-length", "1"], "needs the outlet: give --outlet-diameter or --outlet-width"),
    ],
)
def test_discharge_wedge_bad_input(capsys, extra, needle):
    argv = ["discharge", "--geometry", "wedge", "--mu", "0.3", "--alpha", "30"]
    code, out, err = run(capsys, *argv, "--particle-density", "2500", *extra)
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["solve", "--mu", "0.3", "--geometry", "slot"], "unknown geometry 'slot'"),
        (
            "discharge --mu 0.3 --alpha 30 --geometry cone --outlet-width 0.1 "
            "--particle-density 2500".split(),
            "--outlet-width is a wedge's; a cone (--geometry) takes --outlet-diameter",
        ),
        (  # without --geometry the outlet option says which: a slot, whose length is missing
            "discharge --mu 0.3 --alpha 30 --outlet-width 0.1 --particle-density 2500".split(),
            "a wedge needs --slot-length",
        ),
        (
            ["discharge", "--mu", "0.3", "--alpha", "30", "--particle-density", "2500"],
            "--outlet-diameter",
        ),
        (
            "discharge --mu 0.3 --alpha 0 --outlet-diameter 0.1 --particle-density 2500".split(),
            "half-angle",
        ),
        (["sweep", "--mu", "0:1:3", "--model", "nsd", "--hgt-k", "2"], "--hgt-k applies"),
        (["fit", "--C", "1.4", "--particle-density", "2500"], "--particle-density applies to"),
        (
            ["fit", "--W", "20", "--particle-density", "2500", "--geometry", "wedge"],
            "needs --slot-length",
        ),
        (["figures", "--geometry", "slot"], "unknown geometry"),
    ],
)
def test_geometry_bad_input_one_line_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_wedge_sweep_and_fit(capsys):
    code, out, _ = run(capsys, "sweep", "--mu", "0.3", "--model", "nsd", "--geometry", "wedge")
    assert code == 0
    row = out.splitlines()[1].split(",")
    assert float(row[4]) == pytest.approx(2.52997, abs=1e-5)
    code, out, _ = run(capsys, "fit", "--C", row[9], "--geometry", "wedge", "--json")
    assert code == 0 and json.loads(out)["value"] == pytest.approx(0.3, abs=1e-9)


def test_cite_prints_bibtex_of_what_the_command_uses(capsys):
    code, out, _ = run(capsys, "--cite", "solve", "--mu", "0.3", "--model", "hgt")
    assert code == 0
    keys = [line.split("{")[1].rstrip(",") for line in out.splitlines() if line.startswith("@")]
    assert keys[0] == "hopperflow"
    assert {"sun_sundaresan_2011", "savage_1965", "davidson_nedderman_1973"} <= set(keys)
    assert "doi = {10.1017/jfm.2011.251}" in out
    argv = ["--cite", "discharge", "--mu", "0.3", "--geometry", "wedge", "--alpha", "30"]
    code, out, _ = run(capsys, *argv, "--particle-density", "2500")
    assert code == 0 and "brennen_pearce_1978" in out and "beverloo_1961" in out


def test_bare_command_lists_the_commands(capsys):
    code, out, err = run(capsys)
    assert code == 0 and err == ""
    for command in ("solve", "discharge", "reproduce", "figures", "sweep", "fit", "point"):
        assert command in out
    assert "exit status" in out


def test_a_value_too_wide_for_its_column_is_set_off_by_a_space(capsys):
    # a near-flat cone (1e-10 degrees) gives C ~ 8e5: C_small_angle and C_exact had run
    # together into one number; compare's W and C, solve's A_rr_bottom and sigma_max too
    from hopperflow._text import column

    assert column("1.5", 6) == "   1.5" and column("123456", 6) == " 123456"
    hopper = ["--mu", "0.3", "--outlet-diameter", "0.1", "--particle-density", "2500"]
    for argv, fields in (
        (["discharge", *hopper, "--alpha", "1e-10"], 5),
        (["compare", *hopper, "--alpha", "1e-6", "--particle-diameter", "0.004"], 3),
        (["solve", "--mu", "0.3", "--model", "nsd", "--r1", "1e6"], 11),
    ):
        assert main(argv) == 0
        row = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("nsd "))
        numbers = row.split()[1:fields]
        assert len(numbers) == fields - 1 and all(float(x) > -1 for x in numbers), row


def test_a_format_list_with_an_empty_entry_is_refused_as_every_comma_list_is():
    from hopperflow.cli.figures import formats
    from hopperflow.errors import InputError

    assert formats("png, PDF") == ("png", "pdf")
    for bad in ("png,,pdf", "png,", "", "gif"):
        with pytest.raises(InputError, match="--format must be a comma list of"):
            formats(bad)


@pytest.mark.parametrize(
    "argv, said",
    [
        (["solve", "--mu", "-1e-3"], "must be >= 0; got -0.001"),
        (["discharge", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "-inf",
          "--particle-density", "2500"], "--outlet-diameter (outlet diameter) must be a finite"),
        (["sweep", "--mu", "-0.1:1:3"], "--mu (particle friction coefficient) must be >= 0"),
    ],
)  # fmt: skip
def test_a_negative_value_in_any_notation_is_a_value_the_option_refuses(capsys, argv, said):
    # argparse took -1e-3, -inf and -0.1:1:3 for options: "expected one argument"
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert said in err and "expected one argument" not in err
