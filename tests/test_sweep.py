import io
import json

import numpy as np
import pytest

import hopperflow as hf
from hopperflow import InputError, sweep
from hopperflow.cli import main


def test_parse_values():
    assert sweep.parse_values("mu", "0:1:101").size == 101
    assert sweep.parse_values("mu", "0.3").tolist() == [0.3]
    assert sweep.parse_values("r1", "2, 5,10").tolist() == [2.0, 5.0, 10.0]
    assert sweep.parse_values("mu", "0.2:0.2:1").tolist() == [0.2]


@pytest.mark.parametrize("text", ["0:1", "0:1:0", "0:1:x", "a,b", "", "0:1:2:3", "nan", "0:1:1"])
def test_bad_ranges(text):
    with pytest.raises(InputError, match="--mu"):
        sweep.parse_values("mu", text)


def test_sweep_rows_match_solve():
    cols = sweep.sweep([0.1, 0.3], [5.0, 10.0], ("nsd", "hgt"), alpha_deg=30.0)
    assert len(cols["mu"]) == 8 and list(cols) == list(sweep.COLUMNS)
    for i in range(8):
        sol = hf.solve(cols["mu"][i], str(cols["model"][i]), r1=cols["r1"][i])
        for k in ("V_hat", "K_top", "K_bottom", "f_top", "f_bottom"):
            assert cols[k][i] == pytest.approx(getattr(sol, k), rel=1e-12)
        assert cols["C_small_angle"][i] == pytest.approx(
            hf.beverloo_coefficient(sol.V_hat, 30.0, "small-angle"), rel=1e-14
        )


def test_large_sweep_is_vectorised_and_chunked(monkeypatch):
    monkeypatch.setattr(sweep, "CHUNK", 1000)
    seen = []
    cols = sweep.sweep(np.linspace(0, 1, 2501), [10.0], ("no-nsd",), progress=seen.append)
    assert sum(seen) == 2501 and len(seen) == 3
    assert np.all(np.isfinite(cols["V_hat"])) and np.all(np.diff(cols["V_hat"]) < 0)


def test_progress_bar_only_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        update, close = sweep.progress_bar(10, file=stream, delay=0)
        update(10)
        close()
    assert "10" in tty.getvalue() and pipe.getvalue() == ""


def test_cli_csv_and_json(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["sweep", "--mu", "0:1:11", "--r1", "2,10", "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(sweep.COLUMNS) and len(lines) == 1 + 11 * 2 * 3
    js = tmp_path / "s.json"
    assert main(["sweep", "--mu", "0.3", "--model", "nsd", "--alpha", "20", "--out", str(js)]) == 0
    data = json.loads(js.read_text())
    (row,) = data["rows"]
    assert row["model"] == "nsd" and row["alpha_deg"] == 20.0
    assert row["V_hat"] == pytest.approx(1.8678462924, rel=1e-9)
    capsys.readouterr()
    assert main(["sweep", "--mu", "0:1:3", "--model", "nsd"]) == 0
    assert capsys.readouterr().out.count("\n") == 4  # header + 3 rows on stdout


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["sweep", "--mu", "0:1"], "--mu"),
        (["sweep", "--mu", "-1:1:3"], "mu"),
        (["sweep", "--mu", "0:1:3", "--r1", "1"], "r1"),
        (["sweep", "--mu", "0:1:3", "--out", "x.txt"], ".csv or .json"),
        (["sweep", "--mu", "0:1:3", "--alpha", "90"], "half-angle"),
        (["sweep", "--mu", "0:1:3", "--model", "x"], "unknown model"),
    ],
)
def test_cli_bad_input_writes_nothing(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_files_are_written_in_blocks_with_progress(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep, "CHUNK", 7)
    cols = sweep.sweep(np.linspace(0, 1, 10), [5.0, 10.0], ("nsd",))
    inputs = {"mu": "0:1:10"}
    # the streamed JSON is the document json.dumps would write in one go
    whole = {
        "inputs": inputs,
        "columns": list(sweep.COLUMNS),
        "rows": [
            dict(zip(sweep.COLUMNS, r, strict=True))
            for r in zip(*[np.asarray(cols[c]).tolist() for c in sweep.COLUMNS], strict=True)
        ],
    }
    assert sweep.to_json(cols, inputs) == json.dumps(whole) + "\n"
    for name in ("s.csv", "s.json"):
        seen = []
        sweep.write(cols, tmp_path / name, inputs, progress=seen.append)
        assert seen == [7, 7, 6]
    assert (tmp_path / "s.csv").read_text() == sweep.to_csv(cols)
    assert len(json.loads((tmp_path / "s.json").read_text())["rows"]) == 20


def test_a_failed_write_leaves_no_file(tmp_path):
    cols = sweep.sweep([0.3], [10.0], ("nsd",))
    cols["V_hat"] = np.array([np.nan])  # JSON refuses NaN halfway through the rows
    with pytest.raises(ValueError):
        sweep.write(cols, tmp_path / "s.json", {})
    assert list(tmp_path.iterdir()) == []


def test_a_range_gives_its_values_as_typed_not_with_floating_point_noise():
    # linspace gives 0.30000000000000004 and 0.09999999999999999: written into the CSV so
    from hopperflow.sweep import parse_values

    assert parse_values("mu", "0.2:0.4:3").tolist() == [0.2, 0.3, 0.4]
    assert parse_values("wall-friction", "0:0.3:4").tolist() == [0.0, 0.1, 0.2, 0.3]
