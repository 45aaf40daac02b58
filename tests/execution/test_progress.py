"""Progress without a terminal: periodic plain log lines read from the workers' files."""

from __future__ import annotations

import logging

from wetshear.execution.progress import Progress
from wetshear.execution.runner import run_store

from .helpers import toy_run


def test_plain_progress_lines_report_strain_of_active_runs(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("WETSHEAR_PROGRESS_SECONDS", "0")
    run = toy_run(stop=4.0)
    run_store(tmp_path, run.run_id).write_progress(strain=1.5, target=4.0)
    progress = Progress(tmp_path, [run], tty=False)
    with caplog.at_level(logging.INFO, logger="wetshear.run"):
        progress.poll([run.run_id])
    assert f"run {run.run_id}: strain 1.5/4" in caplog.text
    progress.close()
