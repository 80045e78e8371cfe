"""Campaigns (hopperflow.dem.campaign, .cost) without LAMMPS: the product and its names,
lists refused before any work, a directory of another campaign refused, the summary's
rows and the seeds' mean and spread, and the cost estimate from measured runs."""

import csv
import json
import math

import numpy as np
import pytest
from test_dem import synthetic_run

from hopperflow import InputError
from hopperflow.cli import main
from hopperflow.dem import campaign as K
from hopperflow.dem import cost, save
from hopperflow.dem.result import analyse

COMMON = dict(alpha_deg=30.0, outlet=0.032, particle_diameter=0.004, time=0.4)


def test_the_product_in_order_with_names():
    cs = K.cases([0.1, 0.3], ["same", 0.0], 2, ["wedge", "cone"], [3000], **COMMON)
    assert len(cs) == 16
    assert cs[0].name == "wedge-n3000-mu0.1-wsame-s1" and cs[-1].name == "cone-n3000-mu0.3-w0-s2"
    same = [c for c in cs if c.wall == "same"]
    assert all(c.inputs.mu_wall == c.inputs.mu for c in same)
    assert all(c.inputs.mu_wall == 0.0 for c in cs if c.wall == "0")
    assert len({c.name for c in cs}) == 16


@pytest.mark.parametrize(
    "text, convert, said",
    [("0.1,,0.3", float, "empty value"), ("0.3,0.3", float, "repeats 0.3"),
     ("", float, "empty value"), ("x", float, "'x' is not a valid value"),
     ("same,-1", K.wall_value, "'-1' is not a valid value; allowed: a comma list of 'same'")],
)  # fmt: skip
def test_a_bad_list_is_refused(text, convert, said):
    with pytest.raises(InputError, match=said):
        K.parse_list(text, "--mu", convert)


def test_bad_campaign_inputs_are_refused_before_any_work(tmp_path, capsys):
    base = ["dem", "campaign", "--out", str(tmp_path / "c"), "--dry-run"]
    for extra, said in (
        (["--mu", "0.3", "--ranks", "99"], "--ranks must lie in [1, "),
        (["--mu", "0.3,0.3"], "repeats"),
        (["--mu", "0.3", "--seeds", "0"], "--seeds must be"),
        (["--mu", "0.3", "--geometry", "cone,sphere"], "unknown geometry"),
        (["--mu", "0.1,0.3", "--wall-friction", "same,0.3"], "are the same wall at mu = 0.3"),
        (["--mu", "0.3", "--particles", "3000,,20000"], "empty value"),
        (["--mu", "0.3", "--checkpoint-interval", "0"], "checkpoint interval"),
        (["--mu", "0.3", "--checkpoint-interval", "9", "--time", "0.5"], "longer than the run"),
    ):
        assert main([*base, *extra]) == 2
        err = capsys.readouterr().err
        assert said in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


def fake_campaign(tmp_path, W=(0.40, 0.42, 0.38)):
    cs = K.cases([0.3], ["same"], len(W), ["cone"], [800], **COMMON)
    d = K.prepare(K.claim(tmp_path / "camp", cs), cs, ["hopperflow", "dem", "campaign"])
    for c, w in zip(cs, W, strict=True):
        raw = synthetic_run(W=w, seed=c.inputs.seed)
        raw.inputs = c.inputs
        save(analyse(raw, {}), d / "cases" / c.name)
    return cs, d


def test_a_clogged_case_is_a_result_kept_out_of_the_means_and_the_fits(tmp_path, capsys):
    """A run that clogged is finished (not run again, the campaign complete), its row says
    when, and the seeds' mean and the fits leave it out, naming it."""
    from test_dem import clogged_run

    from hopperflow.cli.dem_more import unfinished

    cs, d = fake_campaign(tmp_path)
    raw = clogged_run()
    raw.inputs = cs[0].inputs
    save(analyse(raw, {}), d / "cases" / cs[0].name)
    data = K.write_summary(d, cs)
    rows = {r["case"]: r for r in data["cases"]}
    first = rows[cs[0].name]
    assert first["status"] == "clogged" and first["clogged_at"] == pytest.approx(0.25)
    assert first["W"] > 0  # the rate before the clog, kept beside its time
    (g,) = data["groups"]
    assert g["finished"] == 2 and g["clogged"] == 1
    others = [r["W"] for r in data["cases"] if r["status"] == "done"]
    assert g["W"] == pytest.approx(np.mean(others))
    assert unfinished(data) == 0 and K.case_state(d / "cases" / cs[0].name) == "done"
    assert K.checked_state(d / "cases" / cs[0].name) == "clogged"  # what --dry-run shows
    assert json.loads((d / "hopperflow.json").read_text())["complete"] is True


def test_a_case_clogged_before_a_rate_is_a_finished_row_without_one(tmp_path, capsys):
    from types import SimpleNamespace

    from test_dem import clogged_run

    from hopperflow.cli.dem_more import _report

    cs, d = fake_campaign(tmp_path)
    raw = clogged_run(after=3)  # 144 grains left: no rate
    raw.inputs = cs[1].inputs
    save(analyse(raw, {}), d / "cases" / cs[1].name)
    data = K.write_summary(d, cs)
    row = next(r for r in data["cases"] if r["case"] == cs[1].name)
    assert row["status"] == "clogged" and row["W"] is None and row["clogged_at"] > 0
    (g,) = data["groups"]
    assert g["finished"] == 2 and g["clogged"] == 1
    assert _report(SimpleNamespace(json=False), data, d) == 0
    out = capsys.readouterr().out
    assert f"{cs[1].name:<32} clogged  W = - (no rate: at t = 0.03 s)" in out
    assert ": 2/3 seeds with a rate, 1 clogged, W = " in out


def test_the_summary_has_a_row_a_case_and_the_seeds_mean_and_spread(tmp_path):
    cs, d = fake_campaign(tmp_path)
    data = K.write_summary(d, cs)
    rows = data["cases"]
    assert [r["case"] for r in rows] == [c.name for c in cs]
    assert all(r["status"] == "done" and r["W"] > 0 and r["K_bulk"] is not None for r in rows)
    (g,) = data["groups"]
    Ws = np.array([r["W"] for r in rows])
    assert g["finished"] == g["seeds"] == 3
    assert g["W"] == pytest.approx(Ws.mean()) and g["W_spread"] == pytest.approx(Ws.std(ddof=1))
    with open(d / "campaign.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 3 and float(table[1]["W"]) == pytest.approx(rows[1]["W"])
    assert set(K.ROW) <= set(table[0])
    assert json.loads((d / "campaign.json").read_text()) == data
    from hopperflow.store import read_manifest

    assert read_manifest(d)["complete"] is True


def test_another_campaign_in_the_directory_is_refused_a_larger_one_extends_it(tmp_path):
    cs, d = fake_campaign(tmp_path)
    other = K.cases([0.5], ["same"], 3, ["cone"], [800], **COMMON)
    with pytest.raises(InputError, match="holds another campaign"):
        K.claim(d, other)
    fewer = K.cases([0.3], ["same"], 2, ["cone"], [800], **COMMON)
    with pytest.raises(InputError, match="holds another campaign"):
        K.claim(d, fewer)
    assert K.claim(d, cs).holds is not None  # the same one: resumed
    more = K.cases([0.3], ["same"], 4, ["cone"], [800], **COMMON)  # one more seed
    K.prepare(K.claim(d, more), more, ["hopperflow", "dem", "campaign", "--seeds", "4"])
    plan = json.loads((d / "plan.json").read_text())
    assert len(plan["cases"]) == 4 and len(plan["commands"]) == 2
    rows = K.write_summary(d, more)["cases"]
    assert [r["status"] for r in rows] == ["done", "done", "done", "pending"]


def test_a_campaign_recorded_by_an_earlier_version_is_extended_not_refused(tmp_path):
    # earlier versions recorded the periodic depth as slot_length: the same runs
    _, d = fake_campaign(tmp_path)
    plan = json.loads((d / "plan.json").read_text())
    for c in plan["cases"]:
        c["inputs"]["slot_length"] = c["inputs"].pop("periodic_depth")
    (d / "plan.json").write_text(json.dumps(plan))
    more = K.cases([0.3, 0.5], ["same"], 3, ["cone"], [800], **COMMON)
    assert K.claim(d, more).holds is not None
    other = K.cases([0.3], ["same"], 3, ["cone"], [900], **COMMON)
    with pytest.raises(InputError, match="holds another campaign"):
        K.claim(d, other)


def test_a_damaged_case_is_a_row_that_says_why_and_is_never_run_over(tmp_path, capsys):
    cs, d = fake_campaign(tmp_path)
    res = d / "cases" / cs[1].name / "result.json"
    damaged = res.read_text()[:200]
    res.write_text(damaged)  # truncated by hand or by a full disk
    data = K.write_summary(d, cs)
    rows = data["cases"]
    assert [r["status"] for r in rows] == ["done", "damaged", "done"]
    assert "result.json" in rows[1]["problem"] and rows[1]["W"] is None
    (g,) = data["groups"]
    assert g["finished"] == 2 and g["W"] == pytest.approx(np.mean([rows[0]["W"], rows[2]["W"]]))
    assert K.checked_state(d / "cases" / cs[1].name) == "damaged"
    argv = ["dem", "campaign", "--mu", "0.3", "--seeds", "3", "--particles", "800",
            "--time", "0.4", "--out", str(d), "--dry-run"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"{cs[1].name:<32} damaged" in out
    assert "to run: 0 cases (2 finished, 1 damaged (kept" in out
    assert res.read_text() == damaged  # nothing written over it


def test_a_damaged_plan_is_refused_with_what_is_safe(tmp_path, capsys):
    _, d = fake_campaign(tmp_path)
    (d / "plan.json").write_text("{")
    argv = ["dem", "campaign", "--mu", "0.3", "--seeds", "3", "--particles", "800",
            "--time", "0.4", "--out", str(d), "--dry-run"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "plan.json is missing or damaged" in err and "untouched" in err
    assert len(err.splitlines()) == 1


def test_a_dry_run_prints_the_plan_and_its_cost_from_the_measured_runs(tmp_path, capsys):
    cs, d = fake_campaign(tmp_path)
    for c in cs[1:]:  # two cases not done yet
        (d / "cases" / c.name / "hopperflow.json").unlink()
        (d / "cases" / c.name / "result.json").unlink()
    argv = ["dem", "campaign", "--mu", "0.3", "--seeds", "3", "--particles", "800",
            "--time", "0.4", "--out", str(d), "--dry-run"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "cone-n800-mu0.3-wsame-s1" in out and "done" in out and "pending" in out
    assert "to run: 2 cases (1 finished)" in out and "particle-steps" in out


def test_the_cost_estimate_scales_from_the_nearest_measured_run():
    from hopperflow.dem import DEMInputs

    p = DEMInputs(mu=0.3, geometry="wedge", particles=30000, fill="pack", **COMMON)
    known = [cost.Measured("wedge", "pack", 10000, 1, 1.5e6, 0.3, 0.25, 1.05, "ref"),
             cost.Measured("wedge", "pack", 2000, 2, 3.0e6, 0.2, 0.1, 1.1, "ref")]  # fmt: skip
    est = cost.estimate(p, 1, known)
    steps = round(0.4 / 0.01) * p.steps(0.01) + round(0.3 * math.sqrt(p.wall_height / 0.25) / p.dt)
    assert est["particle_steps"] == 30000 * steps
    assert est["wall_s"] == pytest.approx(est["particle_steps"] / 1.5e6 * 1.05)
    assert "1.5e+06 particle-steps/s measured on 1 rank(s)" in est["basis"]
    assert cost.estimate(p, 1, [])["wall_s"] is None


def test_a_size_sweep_scales_the_count_so_that_every_size_fills_alike():
    """--outlet-grains: outlets N d, the count scaled as the outlet cubed in a cone and
    squared in a periodic slot, so that the fill reaches the same r1/r0 at every size."""
    cs = K.cases([0.3], ["same"], 1, ["cone", "wedge"], [3000], outlet_grains=[5, 8, 16],
                 **COMMON)  # fmt: skip
    assert [c.name for c in cs] == [
        "cone-D5d-n732-mu0.3-wsame-s1", "cone-D8d-n3000-mu0.3-wsame-s1",
        "cone-D16d-n24000-mu0.3-wsame-s1", "wedge-D5d-n1172-mu0.3-wsame-s1",
        "wedge-D8d-n3000-mu0.3-wsame-s1", "wedge-D16d-n12000-mu0.3-wsame-s1",
    ]  # fmt: skip

    def bed(c):  # the grains' share of the hopper below two outlets' height
        p = c.inputs
        return p.particles * p.mean_particle_volume() / p.volume_below(2 * p.outlet)

    for c in cs:
        assert c.inputs.outlet / c.inputs.particle_diameter == pytest.approx(
            {732: 5, 1172: 5, 3000: 8, 24000: 16, 12000: 16}[c.inputs.particles]
        )
        ref = next(b for b in cs if b.inputs.geometry == c.inputs.geometry
                   and b.inputs.particles == 3000)  # fmt: skip
        # the same volume of grains for the hopper's size: a bed settled to the same
        # solids fraction stands as high in outlets (to the count's rounding)
        assert bed(c) == pytest.approx(bed(ref), rel=2e-3)
        assert c.inputs.fill_method == "pack"  # one fill for all: the largest's (auto)
    with pytest.raises(InputError, match="scales one --particles count"):
        K.cases([0.3], ["same"], 1, ["cone"], [3000, 6000], outlet_grains=[5, 8], **COMMON)


def test_a_size_sweep_is_refused_below_three_grains_and_named_from_the_command_line(
    tmp_path, capsys
):
    base = ["dem", "campaign", "--mu", "0.3", "--out", str(tmp_path / "c"), "--dry-run"]
    for extra, said in (
        (["--outlet-grains", "2,8"], "particle diameters wide: arches jam it"),
        (["--outlet-grains", "8,-1"], "allowed: a comma list of numbers > 0"),
        (["--outlet-grains", "8", "--particles", "3000,4000"], "scales one --particles"),
    ):
        assert main([*base, *extra]) == 2
        err = capsys.readouterr().err
        assert said in err and len(err.strip().splitlines()) == 1, err
    assert main([*base, "--outlet-grains", "6,8,12"]) == 0
    out = capsys.readouterr().out
    assert "cone-D6d-n1266-mu0.3-wsame-s1" in out and "cone-D12d-n10125" in out
    assert " MB" in out  # each case's memory estimate
    assert not (tmp_path / "c").exists()


def test_a_campaign_too_large_for_the_machine_is_refused_with_the_estimate(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(cost, "machine_memory_mb", lambda: 1024.0)  # a 1 GB machine
    argv = ["dem", "campaign", "--mu", "0.3", "--particles", "1000000", "--out",
            str(tmp_path / "c"), "--dry-run"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "the largest case, cone-n1000000-mu0.3-wsame-s1 (1000000 particles on 1 rank(s))" in err
    assert "needs about 2.48 GB; this machine has 1 GB" in err and len(err.splitlines()) == 1
    assert cost.memory_mb(K.cases([0.3], ["same"], 1, ["cone"], [1000000], **COMMON)[0].inputs,
                          1) == pytest.approx(100 + 1e6 * 2.5 / 1024)  # fmt: skip
    assert not (tmp_path / "c").exists()


def test_a_local_cluster_multiplies_the_memory_estimate_by_the_runs_at_once(
    tmp_path, capsys, monkeypatch
):
    pytest.importorskip("dask.distributed")  # --scheduler local:N needs the campaign extra
    monkeypatch.setattr(cost, "machine_memory_mb", lambda: 1024.0)  # a 1 GB machine
    argv = ["dem", "campaign", "--mu", "0.3", "--particles", "200000", "--out",
            str(tmp_path / "c"), "--dry-run", "--scheduler", "local:2"]  # fmt: skip
    assert main(argv) == 2
    assert "times 2 run at once" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_a_size_sweeps_summary_fits_beverloo_per_geometry_mu_and_wall():
    """The summary's fits: the law's own rates (with the rows' own bulk densities and a
    slot's periodic depth) give back C and k; an unfinished run (a clog) is left out and
    named; a set at fewer than three sizes has no fit."""
    from hopperflow.correlations import beverloo, beverloo_slot

    cs = K.cases([0.3], ["same", 0.0], 1, ["cone", "wedge"], [3000],
                 outlet_grains=[5, 6, 8, 12], **COMMON)  # fmt: skip
    rows = []
    for c in cs:
        p, rho = c.inputs, 1400.0 + 10 * c.inputs.outlet / c.inputs.particle_diameter
        C, k = (0.6, 1.4) if p.geometry == "cone" else (1.1, 1.8)
        W = (beverloo(rho, p.outlet, p.particle_diameter, C=C, k=k) if p.geometry == "cone"
             else beverloo_slot(rho, p.outlet, p.slot, p.particle_diameter, C=C, k=k))  # fmt: skip
        done = not (p.geometry == "cone" and c.wall == "0" and p.outlet < 0.021)  # clogged
        rows.append(dict(case=c.name, geometry=p.geometry, mu=p.mu, wall=c.wall,
                         outlet=p.outlet, particle_diameter=p.particle_diameter,
                         status="done" if done else "failed", W=W if done else None,
                         W_err=0.01 * W if done else None,
                         bulk_density=rho if done else None))  # fmt: skip
    fits = {(f["geometry"], f["wall"]): f for f in K.beverloo_fits(rows, cs)}
    assert len(fits) == 4
    for (geo, _), f in fits.items():
        C, k = (0.6, 1.4) if geo == "cone" else (1.1, 1.8)
        assert f["C"] == pytest.approx(C, rel=1e-9) and f["k"] == pytest.approx(k, abs=1e-8)
        assert f["weighted"] and f["C_err"] > 0
    assert fits[("cone", "0")]["left_out"] == ["cone-D5d-n732-mu0.3-w0-s1"]
    assert fits[("cone", "0")]["sizes"] == [6, 8, 12] and fits[("cone", "same")]["runs"] == 4
    assert K.beverloo_fits(rows[:2], cs) == []  # fewer than three sizes: no fit


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_every_size_of_a_sweep_reads_back_from_its_case_file(geometry):
    """A case file holds the walls' height resolved; read back, the packed fill must still
    fit in it (the wedge of 5 d once held 1171 of its 1172 grains by a rounding)."""
    from hopperflow.dem.inputs import DEMInputs

    grains = [5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 20]
    for n in (2000, 3000, 5000):
        for c in K.cases([0.3], ["same"], 1, [geometry], [n], outlet_grains=grains, **COMMON):
            back = DEMInputs.from_dict(c.inputs.to_dict())
            assert back.particles == c.inputs.particles
            assert back.wall_height == pytest.approx(c.inputs.wall_height)
