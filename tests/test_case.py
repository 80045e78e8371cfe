"""Case files: one hopper and one material in TOML, every command takes them (--case),
options override them, bad files are refused naming the file, the key and what is
allowed, and every JSON output echoes the case it resolved so that it reruns."""

import json

import pytest

from hopperflow import Hopper, InputError, Material
from hopperflow.case import load_case, template, to_case, to_toml
from hopperflow.cli import build_parser, main

CASE = """
[hopper]
geometry = "cone"
half_angle_deg = 30.0
outlet_diameter_m = 0.032
r1_over_r0 = 10.0

[material]
particle_diameter_m = 0.004
particle_density_kg_m3 = 2500.0
particle_friction = 0.3
"""
OPTIONS = ["--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032", "--r1", "10"]
OPTIONS += ["--particle-diameter", "0.004", "--particle-density", "2500"]


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_a_case_file_maps_one_to_one_onto_the_domain_objects(tmp_path):
    hopper, material, extras = load_case(write(tmp_path, CASE))
    assert hopper == Hopper.cone(30.0, outlet_diameter=0.032, r1=10.0)
    assert material == Material(particle_diameter=0.004, particle_density=2500.0,
                                particle_friction=0.3)  # fmt: skip
    assert extras == {}


def test_the_template_is_a_case_file_and_writing_one_reads_back_the_same(tmp_path):
    hopper, material, _ = load_case(write(tmp_path, template()))
    assert hopper.outlet_diameter == 0.032 and hopper.wall_friction == 0.3
    assert material.delta_deg == 35.0 and material.particle_density == 2500.0
    assert material.solids_fraction is None  # phi_c(mu), as on the command line
    from hopperflow.stress_field.jenike import FlowFunction

    m2 = material.replace(flow_function=FlowFunction.line(0.4, 120.0))
    text = to_toml(to_case(hopper, m2, {"dem": {"particles": 800, "periodic_depth": 0.04}}))
    again = load_case(write(tmp_path, text, "again.toml"))
    assert again == (hopper, m2, {"dem": {"particles": 800, "periodic_depth": 0.04}})


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[hopper]\n", "has no [material] table"),
        ("[material]\n", "has no [hopper] table"),
        ("", "has no [hopper] table"),
        ("[hopper]\nhalf_angle = 30\n[material]\n",
         "[hopper] half_angle: wrong or missing unit; allowed: in deg, spelled half_angle_deg"),
        ("[hopper]\noutlet_diameter_mm = 32\n[material]\n",
         "[hopper] outlet_diameter_mm: wrong or missing unit; allowed: in m, spelled "
         "outlet_diameter_m"),
        ("[hopper]\n[material]\nparticle_density_g_cm3 = 2.5\n",
         "in kg/m3, spelled particle_density_kg_m3"),
        ("[hopper]\ncolour = 'red'\n[material]\n", "[hopper] colour: unknown key; allowed in "
         "[hopper]: geometry, half_angle_deg"),
        ("[hopper]\nhalf_angle_deg = '30'\n[material]\n",
         "[hopper] half_angle_deg = '30': must be a number"),
        ("[hopper]\nhalf_angle_deg = true\n[material]\n", "must be a number"),
        ("[hopper]\ngeometry = 3\n[material]\n", "geometry = 3: must be a string"),
        ("[hopper]\n[material]\n[dem]\nparticles = 1.5\n", "particles = 1.5: must be a whole"),
        ("[hopper]\n[material]\n[material.flow_function]\nsigma1_pa = [1, 'x']\n",
         "must be a list of numbers"),
        ("[hopper]\n[material]\n[material.flow_function]\na = 0.4\n",
         "[material.flow_function]: takes sigma1_pa"),
        ("[hopper]\n[material]\n[material.mu_i]\nmu_s = 0.4\n", "takes all of mu_s, mu_2"),
        ("[hopper]\n[material]\n[oven]\n", "oven: unknown table or key; allowed: [hopper]"),
        ("hopper = 3\n[material]\n", "hopper = 3: must be a table [hopper]"),
        ("[hopper\n", "is not valid TOML"),
        ("[hopper]\ngeometry = 'wedge'\noutlet_diameter_m = 0.1\n[material]\n",
         "outlet_diameter_m: is a cone's; geometry = \"wedge\" takes outlet_width_m"),
        ("[hopper]\nhalf_angle_deg = 95.0\n[material]\n",
         "[hopper] half_angle_deg (hopper half-angle) must lie in (0, 90) deg; got 95"),
        ("[hopper]\n[material]\nsolids_fraction = 1.5\n",
         "[material] solids_fraction (solids volume fraction) must lie in (0, 1); got 1.5"),
        ("[hopper]\nr1_over_r0 = 10\nfill_height_m = 1\noutlet_diameter_m = 0.032\n"
         "[material]\n", "disagree"),
    ],
)  # fmt: skip
def test_a_bad_case_file_is_refused_naming_the_file_the_key_and_what_is_allowed(
    tmp_path, text, needle
):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_case(path)
    message = str(info.value)
    assert needle in message and path in message and "\n" not in message


def test_a_missing_or_unreadable_case_file_is_named(tmp_path):
    for path, needle in ((tmp_path / "nowhere.toml", "does not exist"), (tmp_path, "directory")):
        with pytest.raises(InputError, match=needle):
            load_case(path)


def test_a_command_with_a_case_file_gives_what_the_same_options_give(tmp_path, capsys):
    path = write(tmp_path, CASE)
    code, out, _ = run(capsys, "compare", "--case", path, "--json")
    code2, out2, _ = run(capsys, "compare", *OPTIONS, "--json")
    assert code == code2 == 0 and json.loads(out) == json.loads(out2)
    same = {
        "discharge": OPTIONS,
        "solve": ["--mu", "0.3", "--r1", "10"],
        "rough": ["--mu", "0.3", "--alpha", "30", "--r1", "10"],
    }
    for command, options in same.items():
        extra = ["--wall-friction", "0.2"] if command == "rough" else []
        a = run(capsys, command, "--case", path, *extra, "--json")
        b = run(capsys, command, *options, *extra, "--json")
        data_a, data_b = json.loads(a[1]), json.loads(b[1])
        # the echoed cases differ only in what the file holds and the command does not use
        data_a["inputs"].pop("case"), data_b["inputs"].pop("case")
        assert a[0] == b[0] == 0 and data_a == data_b, command


def test_options_override_the_case_file_one_quantity_at_a_time(tmp_path, capsys):
    path = write(tmp_path, CASE)
    code, out, _ = run(capsys, "case", path, "--alpha", "20", "--fill-height", "0.1", "--json")
    tables = json.loads(out)
    h = tables["hopper"]
    assert code == 0 and h["half_angle_deg"] == 20.0 and h["fill_height_m"] == 0.1
    # --fill-height replaced the file's r1_over_r0 (one quantity, two forms)
    assert h["r1_over_r0"] == pytest.approx(Hopper.cone(20.0, 0.032, fill_height=0.1).r1)


@pytest.mark.parametrize(
    "text, extra, needle",
    [
        (CASE.replace('"cone"', '"wedge"').replace("outlet_diameter_m", "outlet_width_m"),
         ["--outlet-diameter", "0.05"],
         "--outlet-diameter is a cone's; a wedge ({path}: [hopper] geometry) takes --outlet-width"),
        (CASE, ["--geometry", "wedge"],
         "{path}: [hopper] outlet_diameter_m is a cone's; a wedge (--geometry) takes "
         "--outlet-width"),
        (CASE + "solids_fraction = 0.6\n", ["--bulk-density", "1000"], "disagrees"),
        (CASE.replace("30.0", "95.0"), [], "{path}: [hopper] half_angle_deg (hopper half-angle)"),
    ],
)  # fmt: skip
def test_a_case_file_and_an_option_that_cannot_both_hold_are_refused(
    tmp_path, capsys, text, extra, needle
):
    path = write(tmp_path, text)
    code, out, err = run(capsys, "compare", "--case", path, *extra)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert needle.format(path=path) in err


def test_every_json_output_echoes_a_case_that_reruns_it(tmp_path, capsys):
    code, out, _ = run(capsys, "compare", *OPTIONS, "--delta", "35", "--json")
    first = json.loads(out)
    echo = write(tmp_path, to_toml(first["inputs"]["case"]), "echo.toml")
    code2, out2, _ = run(capsys, "compare", "--case", echo, "--json")
    assert code == code2 == 0 and json.loads(out2)["theories"] == first["theories"]


@pytest.mark.parametrize(
    "extra", [["--alpha", "45"], ["--outlet-diameter", "0.05"], ["--fill-height", "0.1"]]
)
def test_a_resolved_case_file_takes_the_options_its_template_takes(tmp_path, capsys, extra):
    # the resolved file holds both forms of the fill (r1 and the fill height), which agree
    # for its own hopper only: a changed hopper keeps r1 as Hopper.replace does, the fill
    # height following, and gives what the template with the same option gives
    template_file = write(tmp_path, CASE)
    code, resolved, _ = run(capsys, "case", template_file)
    assert code == 0 and "fill_height_m" in resolved and "r1_over_r0" in resolved
    resolved_file = write(tmp_path, resolved, "resolved.toml")
    code, out, err = run(capsys, "discharge", "--case", resolved_file, *extra, "--json")
    assert code == 0, err
    code2, out2, _ = run(capsys, "discharge", "--case", template_file, *extra, "--json")
    assert code2 == 0 and json.loads(out)["models"] == json.loads(out2)["models"]


def commands_taking_a_hopper_or_material():
    from hopperflow.cli import _commands
    from hopperflow.cli._options import OPTIONS as SHARED

    parser = build_parser()
    for sp in _commands(parser):
        flags = {s for a in sp._actions for s in a.option_strings}
        if flags & set(SHARED) - {"--geometry"}:
            yield sp.prog.removeprefix("hopperflow "), flags


def test_every_command_that_takes_a_hopper_or_a_material_takes_a_case_file():
    found = dict(commands_taking_a_hopper_or_material())
    assert {"compare", "discharge", "rough", "jenike", "continuum", "dem run", "solve", "fit",
            "point", "rough-chart", "case"} <= set(found)  # fmt: skip
    # sweep sweeps mu and r1, jenike-chart charts delta, dem campaign runs lists of mu and
    # wall friction, continuum campaign lists of the hopper's: not one hopper or material;
    # dem shear measures grains without a hopper (its options are the grains' and the
    # cell's); dem compare's hopper and grains are its runs' (--material adds mu(I) rows)
    missing = [c for c, flags in found.items() if "--case" not in flags]
    assert set(missing) <= {"sweep", "jenike-chart", "dem campaign", "continuum campaign",
                            "dem shear", "dem compare"}  # fmt: skip


def test_case_template_prints_a_loadable_file(capsys, tmp_path):
    code, out, _ = run(capsys, "case", "--template")
    assert code == 0 and out == template()
    code, out, err = run(capsys, "case", "--template", "--alpha", "30")
    assert code == 2 and "takes no file or options" in err


def test_the_template_gives_the_solids_fraction_of_the_command_line(capsys, tmp_path):
    """The template's case and the same values as options resolve the solids fraction by
    one rule: phi_c(mu) (Sun & Sundaresan 2011) unless it is given."""
    from hopperflow.materials.sun_sundaresan import sun_sundaresan_parameters

    case = write(tmp_path, template())
    code, out, _ = run(capsys, "discharge", "--case", str(case), "--json")
    from_file = json.loads(out)["inputs"]
    argv = ["discharge", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032"]
    code2, out, _ = run(capsys, *argv, "--particle-density", "2500", "--json")
    from_options = json.loads(out)["inputs"]
    assert code == code2 == 0
    assert from_file["phi"] == from_options["phi"] == sun_sundaresan_parameters(0.3).phi_c
    assert from_file["phi_source"] == from_options["phi_source"] == "phi_c(mu)"
