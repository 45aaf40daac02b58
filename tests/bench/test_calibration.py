"""The machine's throughput calibration: stored per wetshear version in the user cache,
read back, the shipped default whenever there is none or it cannot be used."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from wetshear import __version__
from wetshear.bench import calibration as cal


@pytest.fixture
def cache(monkeypatch, tmp_path):
    monkeypatch.setenv("WETSHEAR_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def measured() -> cal.Calibration:
    return cal.DEFAULT.model_copy(update={
        "description": "test machine", "host": "h", "cores": 8,
        "dem": cal.DEFAULT.dem.model_copy(update={"particle_step_seconds": 1e-7})})


def test_the_cache_file_is_versioned_with_the_package(cache):
    assert cal.calibration_path() == cache / f"calibration-{__version__}.json"


def test_the_cache_falls_back_to_xdg_and_home(monkeypatch, tmp_path):
    monkeypatch.delenv("WETSHEAR_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cal.cache_dir() == tmp_path / "xdg" / "wetshear"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cal.cache_dir() == tmp_path / "home" / ".cache" / "wetshear"


def test_without_a_stored_calibration_the_shipped_default_is_used(cache):
    assert cal.load_calibration() is cal.DEFAULT
    assert cal.DEFAULT.source == "default"


def test_a_stored_calibration_reads_back(cache):
    path = cal.save_calibration(measured())
    back = cal.load_calibration()
    assert back.source == str(path)
    assert back.dem.particle_step_seconds == 1e-7 and back.cores == 8
    assert back.model_dump(exclude={"source"}) == measured().model_dump(exclude={"source"})


@pytest.mark.parametrize("change", [
    {"wetshear_version": "0.0.1"}, {"format": 99}, {"dem": {"particle_step_seconds": -1}},
])
def test_a_calibration_of_another_version_or_format_or_invalid_is_ignored(cache, change, caplog):
    path = cal.save_calibration(measured())
    record = json.loads(path.read_text())
    record.update(change)
    path.write_text(json.dumps(record))
    assert cal.load_calibration() is cal.DEFAULT
    assert "ignoring the calibration" in caplog.text


def test_a_corrupt_calibration_is_ignored(cache, caplog):
    cache.mkdir(parents=True)
    cal.calibration_path().write_text("{not json")
    assert cal.load_calibration() is cal.DEFAULT
    assert "ignoring the calibration" in caplog.text


def test_bench_calibrate_stores_what_it_measured(cache, monkeypatch):
    from wetshear.cli import main

    monkeypatch.setattr(cal, "measure_dem", lambda progress: measured().dem.model_dump())
    monkeypatch.setattr(cal, "measure_suspension",
                        lambda progress: cal.DEFAULT.suspension.model_dump())
    result = CliRunner().invoke(main, ["bench", "--calibrate", "--json"])
    assert result.exit_code == 0, result.output
    printed = json.loads(result.output)
    assert printed["source"] == str(cal.calibration_path())
    stored = cal.load_calibration()
    assert stored.dem.particle_step_seconds == 1e-7
    assert stored.wetshear_version == __version__ and stored.measured_utc
    text = CliRunner().invoke(main, ["bench", "--calibrate"])
    assert text.exit_code == 0 and "calibration stored in" in text.output
