"""Smoke runs of the hopper in LAMMPS (the dem extra; CI installs it so these run).

Small hoppers, short discharges: W positive and steady, mass conserved through the
recycling, profiles finite, one rank reproducible bit for bit, the wedge and the other
protocols, a failure kept as incomplete data, and the same command under mpiexec.
"""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hopperflow import dem
from hopperflow.cli import main

if not dem.available():
    if "dem" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names dem, but LAMMPS is not installed")
    pytest.skip('needs the dem extra: pip install "hopperflow[dem]"', allow_module_level=True)

CONE = [
    "dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
    "--particle-diameter", "0.004",
]  # fmt: skip


def small(**kw):
    base = dict(mu=0.3, alpha_deg=30.0, outlet=0.032, particle_diameter=0.004, particles=800)
    return dem.DEMInputs(**{**base, **kw})


@pytest.fixture(scope="module")
def cone_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dem") / "cone"
    code = main([*CONE, "--particles", "2000", "--time", "0.3", "--out", str(out), "--json"])
    assert code == 0
    return out


def test_cone_run_discharges_steadily_with_finite_profiles(cone_run):
    res = dem.load(cone_run)
    assert res.complete and res.status == "complete" and res.protocol == "rain"
    assert res.W > 0 and res.W_err < 0.15 * res.W
    assert res.steady
    t0, t1 = res.steady_window_s
    assert 0 <= t0 < t1 == pytest.approx(0.3, abs=0.011)
    assert 1.2 < res.r1_hat < 5  # a few thousand particles: far below the paper's 10
    prof = res.profiles
    assert len(prof["r_over_r0"]) >= 4 and prof["r_over_r0"][0] > 1
    for k, v in prof.items():
        assert np.all(np.isfinite(v)), k
    assert np.all(prof["sigma_rr"] > 0) and np.all((prof["phi"] > 0.3) & (prof["phi"] < 0.75))
    assert np.all(np.abs(prof["A_rr"]) < 2 / 3)
    # Beverloo's C of a 30-degree cone with an 8 d outlet: order one
    assert 0.2 < res.C < 3


def test_recycling_conserves_mass_and_counts_every_particle(cone_run):
    res = dem.load(cone_run)
    ts = res.timeseries
    total = ts["total_mass"]
    np.testing.assert_allclose(total, total[0], rtol=1e-12)
    m = res.inputs.density * math.pi / 6 * res.inputs.particle_diameter**3
    np.testing.assert_allclose(ts["discharged_mass"], ts["discharged"] * m, rtol=1e-12)
    assert total[0] == pytest.approx(res.inputs.particles * m, rel=1e-12)
    assert np.all(np.diff(ts["discharged"]) >= 0)


def test_run_directory_is_reused_and_the_json_has_the_contract(cone_run, capsys):
    code = main([*CONE, "--particles", "2000", "--time", "0.3", "--out", str(cone_run), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("inputs", "W", "W_err", "C", "steady_window_s", "protocol", "timings"):
        assert key in data
    assert {"r_over_r0", "K", "K_err", "f", "sigma_rr", "phi", "A_rr"} <= set(data["profiles"])
    # the run directory's result, with the case it ran echoed (a case file reruns it)
    case = data["inputs"].pop("case")
    assert data.pop("warnings") == []  # the command's, not the run's: not stored
    assert data == dem.load(cone_run).to_json()
    assert case["material"]["particle_friction"] == 0.3 and case["dem"]["particles"] == 2000
    t = data["timings"]
    assert t["python_overhead"] < 0.5 and t["steps_per_s"] > 0


def test_compare_draws_the_run_beside_the_models(cone_run, tmp_path, capsys):
    fig = tmp_path / "cmp.png"
    assert main(["dem", "compare", str(cone_run), "--out", str(fig)]) == 0
    out = capsys.readouterr().out
    assert fig.stat().st_size > 10_000 and "nsd" in out and "r1/r0" in out


def test_one_rank_is_reproducible_bit_for_bit(tmp_path):
    p = small(particles=500, time=0.1)
    a = dem.run(p, tmp_path / "a")
    b = dem.run(p, tmp_path / "b")
    for k in a.timeseries:
        assert np.array_equal(a.timeseries[k], b.timeseries[k]), k
    assert (tmp_path / "a" / "profiles.csv").read_bytes() == (
        tmp_path / "b" / "profiles.csv"
    ).read_bytes()


def test_wedge_periodic_along_the_slot(tmp_path):
    p = dem.DEMInputs(
        mu=0.3, alpha_deg=30.0, outlet=0.024, particle_diameter=0.004, geometry="wedge",
        particles=700, time=0.2,
    )  # fmt: skip
    res = dem.run(p, tmp_path / "w")
    assert res.complete and res.W > 0 and res.W_per_length == pytest.approx(res.W / p.slot)
    np.testing.assert_allclose(
        res.timeseries["total_mass"], res.timeseries["total_mass"][0], rtol=1e-12
    )


@pytest.mark.parametrize("protocol", ["periodic", "drain"])
def test_other_protocols_are_named_and_run(tmp_path, protocol):
    res = dem.run(small(particles=500, time=0.15, protocol=protocol), tmp_path / protocol)
    assert res.protocol == protocol and res.to_json()["protocol"] == protocol
    ts = res.timeseries
    if protocol == "drain":
        # removed, not recycled: the mass left is what was loaded less what came out
        np.testing.assert_allclose(
            ts["total_mass"] + ts["discharged_mass"], ts["total_mass"][0], rtol=1e-12
        )
        assert ts["in_hopper"][-1] < ts["in_hopper"][1]
    else:
        np.testing.assert_allclose(ts["total_mass"], ts["total_mass"][0], rtol=1e-12)


def test_a_blow_up_stops_with_one_line_and_keeps_partial_data(tmp_path, capsys, monkeypatch):
    from hopperflow.dem import simulation as S

    calls = {"n": 0}
    real = S.HopperSimulation._check

    def failing(self, snap):
        calls["n"] += 1
        if calls["n"] > 6:
            snap["v"][0] = np.nan
        return real(self, snap)

    monkeypatch.setattr(S.HopperSimulation, "_check", failing)
    out = tmp_path / "bad"
    code = main([*CONE, "--particles", "400", "--time", "0.2", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and "blew up" in err and len(err.strip().splitlines()) == 1
    res = dem.load(out)
    assert not res.complete and res.status.startswith("incomplete")
    assert len(res.timeseries["t"]) == 7  # the opening and six intervals


def test_a_recycling_run_through_three_grains_clogs_and_stops(tmp_path, capsys):
    # D_o = 3 d with frictional grains (mu = 1) arches over the outlet within a few
    # seconds (of seeds 1-3, at 0.12 s, 2.49 s and earlier than 1 s): the run stops there,
    # a result with its time (with the rate before it, or none where fewer than 200 grains
    # had left); not a run of the whole time at a zero rate
    out = tmp_path / "clog"
    argv = ["dem", "run", "--mu", "1", "--wall-friction", "1", "--alpha", "30",
            "--outlet-diameter", "0.012", "--particle-diameter", "0.004", "--particles",
            "400", "--time", "6", "--seed", "2", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    captured = capsys.readouterr()
    res = dem.load(out)
    assert res.complete and res.clogged_at is not None and (res.W is None or res.W > 0)
    t = res.timeseries["t"]
    assert t[-1] == pytest.approx(res.clogged_at + res.inputs.clog_after, abs=0.02)
    assert t[-1] < 6 - 0.5  # it stopped, it did not run to the end
    assert "CLOGGED at t = " in captured.out


def test_mpiexec_two_ranks(tmp_path):
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent))
    if mpiexec is None:
        pytest.skip("no mpiexec beside this Python (the mpich wheel provides one)")
    out = tmp_path / "mpi"
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "hopperflow", *CONE]
    cmd += ["--particles", "600", "--time", "0.15", "--out", str(out), "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)  # one JSON object: only rank 0 reports
    assert data["timings"]["ranks"] == 2 and data["W"] > 0
    data["inputs"].pop("case")
    assert data.pop("warnings") == []  # the command's (plausibility), not the run's
    assert dem.load(out).to_json() == data


def test_a_size_spread_keeps_each_particle_and_its_mass(tmp_path):
    p = small(particles=500, time=0.1, size_spread=0.1)
    res = dem.run(p, tmp_path / "spread")
    ts = res.timeseries
    np.testing.assert_allclose(ts["total_mass"], ts["total_mass"][0], rtol=1e-12)
    mono = p.particles * p.density * math.pi / 6 * p.particle_diameter**3
    # uniform diameters in d(1 +- 0.1): <d^3> = d^3 (1 + s^2) on average, to sampling error
    assert ts["total_mass"][0] == pytest.approx(mono * (1 + 0.1**2), rel=0.02)
    assert res.complete and res.W > 0


def test_the_smallest_reference_run_reruns_inside_its_error_band(tmp_path):
    # the CI smoke of the reference set: the same inputs again give the stored W within
    # the errors (on one rank, with the same library versions, to the last digit)
    from hopperflow.dem import reference
    from hopperflow.dem.result import reference_summary

    rows = [reference_summary(n) for n in reference.names()]
    if not rows:
        pytest.fail("no reference runs are installed")
    small = min(rows, key=lambda r: r["particles"] * r["time"])
    out = tmp_path / "again"
    code = main(["dem", "rerun", f"reference:{small['name']}", "--out", str(out), "--json"])
    assert code == 0
    again = dem.load(out)
    stored = dem.load(f"reference:{small['name']}")
    assert abs(again.W - stored.W) <= 3 * math.hypot(again.W_err, stored.W_err)
