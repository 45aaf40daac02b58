"""Every malformed campaign file gives exit status 2 and one sentence naming the file and
the key path where the offending value was written, with no traceback (PRODUCT.md)."""

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from wetshear.campaign.expand import load_campaign
from wetshear.cli import main
from wetshear.errors import InputError

GOOD_HEAD = "engine: dem\nstop: {strain: 2}\n"

# (case id, campaign text, key path expected in the message, other expected fragment)
MALFORMED = [
    ("zeta_above_one", GOOD_HEAD + "base: {zeta: 1.5}\n", "base.zeta", "0 <= zeta <= 1"),
    ("negative_friction", GOOD_HEAD + "base: {mu: -0.1}\n", "base.mu", "mu >= 0"),
    ("one_grain", GOOD_HEAD + "base: {N: 1}\n", "base.N", "N >= 2"),
    ("pstar_nan", GOOD_HEAD + "base: {Pstar: .nan}\n", "base.Pstar", "(got nan)"),
    ("negative_pstar_in_grid", GOOD_HEAD + "grid: {Pstar: [1, 2, -1]}\n", "grid.Pstar[2]",
     "Pstar > 0"),
    ("zero_volume_in_grid", GOOD_HEAD + "grid: {V: [0.0, 1.0e-3]}\n", "grid.V[0]", "V > 0"),
    ("bad_law_in_nested_base", GOOD_HEAD + "base: {capillary: {law: maugi}}\n",
     "base.capillary.law", "'maugis'"),
    ("logspace_arity", GOOD_HEAD + "grid: {I: {logspace: [-3, -1]}}\n", "grid.I.logspace",
     "[start, stop, num]"),
    ("logspace_num_zero", GOOD_HEAD + "grid: {I: {logspace: [-3, -1, 0]}}\n",
     "grid.I.logspace[2]", "num >= 1"),
    ("unknown_generator", GOOD_HEAD + "grid: {I: {logspce: [-3, -1, 3]}}\n",
     "grid.I.logspce", "did you mean 'logspace'"),
    ("empty_axis", GOOD_HEAD + "grid: {I: []}\n", "grid.I", "at least one value"),
    ("scalar_axis", GOOD_HEAD + "grid: {I: 0.1}\n", "grid.I", "a list"),
    ("unknown_axis", GOOD_HEAD + "grid: {Pstr: [1, 2]}\n", "grid.Pstr", "did you mean 'Pstar'"),
    ("unknown_nested_axis", GOOD_HEAD + "grid: {capillary.lw: [maugis]}\n", "grid.capillary.lw",
     "did you mean 'law'"),
    ("zip_unequal", GOOD_HEAD + "zip: {V: [1.0e-3, 1.0e-2], capillary.rupture: [0.1]}\n",
     "zip.capillary.rupture", "equal lengths"),
    ("exclude_unknown_axis", GOOD_HEAD + "grid: {Pstar: [1, .inf]}\nexclude: [{Pstr: 1}]\n",
     "exclude[0].Pstr", "did you mean 'Pstar'"),
    ("duplicate_grid_value", GOOD_HEAD + "grid: {Pstar: [1, 1.0]}\n", "grid.Pstar[1]",
     "duplicate"),
    ("include_duplicates_grid", GOOD_HEAD + "grid: {Pstar: [1, 2]}\ninclude: [{Pstar: 2}]\n",
     "include[0]", "same parameters"),
    ("chain_axis_not_in_grid", GOOD_HEAD + "grid: {I: [0.1, 0.01]}\ninit: {chain: Pstar}\n",
     "init.chain", "allowed: I"),
    ("chain_direction", GOOD_HEAD + "grid: {I: [0.1, 0.01]}\ninit: {chain: I, from: large}\n",
     "init.from", "'larger' or 'smaller'"),
    ("stop_without_strain", "engine: dem\nstop: {rel_error: 0.01}\n", "stop.strain", "missing"),
    ("stop_strain_zero", "engine: dem\nstop: {strain: 0}\n", "stop.strain", "strain > 0"),
    ("rel_error_above_one", "engine: dem\nstop: {strain: 5, rel_error: 1.5}\n",
     "stop.rel_error", "0 < rel_error < 1"),
    ("misspelled_stop_key", "engine: dem\nstop: {strain: 5, rel_eror: 0.1}\n",
     "stop.rel_eror", "did you mean 'rel_error'"),
    ("sample_interval_zero", GOOD_HEAD + "sample: {every_strain: 0}\n", "sample.every_strain",
     "every_strain > 0"),
    ("unknown_engine", "engine: dme\nstop: {strain: 2}\n", "engine", "did you mean 'dem'"),
    ("executor_kind", GOOD_HEAD + "executor: {kind: slurm}\n", "executor.kind",
     "'local' or 'dask'"),
    ("jobs_zero", GOOD_HEAD + "executor: {jobs: 0}\n", "executor.jobs", "jobs >= 1"),
    ("seed_not_integer", GOOD_HEAD + "seeds: [1, 2.5]\n", "seeds[1]", "integer"),
    ("seeds_empty", GOOD_HEAD + "seeds: []\n", "seeds", "at least 1"),
    ("misspelled_top_level", GOOD_HEAD + "gird: {I: [0.1]}\n", "gird", "did you mean 'grid'"),
    ("misspelled_base_key", GOOD_HEAD + "base: {zetta: 0.5}\n", "base.zetta",
     "did you mean 'zeta'"),
    ("missing_engine", "stop: {strain: 2}\n", "engine", "missing"),
    ("bad_name", "name: 'a b'\n" + GOOD_HEAD, "name", "letters, digits"),
    ("seed_as_grid_axis", GOOD_HEAD + "grid: {seed: [1, 2]}\n", "grid.seed", "'seeds'"),
    ("overlapping_axes", GOOD_HEAD + "grid: {capillary: [{law: soulie}], capillary.law: "
     "[maugis]}\n", "grid.capillary.law", "overlaps"),
    ("include_half_a_zip_group", GOOD_HEAD + "zip: {V: [1.0e-3, 1.0e-2], mu: [0.1, 0.2]}\n"
     "include: [{V: 0.05}]\n", "include[0]", "every axis of a zip group"),
    ("chain_and_packing", GOOD_HEAD + "grid: {I: [0.1, 0.01]}\n"
     "init: {chain: I, packing: random}\n", "init", "not both"),
]

NOT_A_CAMPAIGN = [
    ("yaml_syntax", "engine: dem\nstop: {strain: 2\ngrid: x\n", "line 3"),
    ("not_a_mapping", "- engine\n- dem\n", "must be a mapping"),
    ("empty_file", "", "must be a mapping"),
    ("duplicate_yaml_key", "engine: dem\nstop: {strain: 2}\nengine: dem\n", "duplicate key"),
]


def _expand(path):
    return CliRunner().invoke(main, ["expand", str(path)])


def _assert_one_sentence_exit_2(result, path, *fragments):
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    text = result.stderr
    assert text.startswith("wetshear: error: ")
    assert str(path) in text
    for fragment in fragments:
        assert fragment in text, text
    assert "Traceback" not in result.output
    assert len(text.strip().splitlines()) == 1


@pytest.mark.parametrize("text,key,fragment", [c[1:] for c in MALFORMED],
                         ids=[c[0] for c in MALFORMED])
def test_malformed_campaign_names_file_and_key(write_campaign, text, key, fragment):
    path = write_campaign(text)
    _assert_one_sentence_exit_2(_expand(path), path, f"key '{key}'", fragment)


@pytest.mark.parametrize("text,fragment", [c[1:] for c in NOT_A_CAMPAIGN],
                         ids=[c[0] for c in NOT_A_CAMPAIGN])
def test_unreadable_campaign_names_file(write_campaign, text, fragment):
    path = write_campaign(text)
    _assert_one_sentence_exit_2(_expand(path), path, fragment)


def test_error_carries_key_value_allowed_and_hint(write_campaign):
    path = write_campaign(GOOD_HEAD + "base: {capillary: {law: maugis, hystersis: false}}\n")
    with pytest.raises(InputError) as info:
        load_campaign(path)
    err = info.value
    assert err.file == str(path)
    assert err.key == "base.capillary.hystersis"
    assert "hysteresis" in err.allowed
    assert err.hint == "did you mean 'hysteresis'?"


def test_grid_value_error_reports_the_value(write_campaign):
    path = write_campaign(GOOD_HEAD + "grid: {zeta: [0.5, 1.2]}\n")
    with pytest.raises(InputError) as info:
        load_campaign(path)
    assert info.value.key == "grid.zeta[1]"
    assert info.value.value == 1.2


def test_debug_flag_shows_the_traceback(write_campaign):
    path = write_campaign(GOOD_HEAD + "base: {zeta: 1.5}\n")
    result = CliRunner().invoke(main, ["--debug", "expand", str(path)])
    assert isinstance(result.exception, InputError)


def test_installed_command_exits_2_without_traceback(write_campaign):
    path = write_campaign(GOOD_HEAD + "grid: {Pstar: [1, -2]}\n")
    exe = Path(sys.executable).with_name("wetshear")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "wetshear.cli"]
    proc = subprocess.run([*cmd, "expand", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{path}, key 'grid.Pstar[1]'" in proc.stderr
    assert proc.stdout == ""
