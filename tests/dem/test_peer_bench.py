"""``wetshear bench`` (PRODUCT.md): the JSON contract and the benchmark start states."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wetshear.bench.dem import (
    bench_command,
    bench_state,
    make_simulation,
    peer_state_path,
    run_concurrency_control,
    run_interleaved,
)

needs_peer = pytest.mark.skipif(peer_state_path() is None,
                                reason="peer start state (shared/bench/lammps) missing")


def test_bench_json_has_the_documented_fields(capsys, warm_kernels):
    bench_command(N=64, steps=5, as_json=True, warmup=5)
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("engine", "N", "threads", "steps", "seconds", "particle_steps_per_s",
                "compile_seconds", "Pstar"):
        assert key in out
    assert out["engine"] == "dem" and out["N"] == 64 and out["steps"] == 5
    assert out["Pstar"] == "inf" and out["start"] == "packing"
    assert out["particle_steps_per_s"] == pytest.approx(64 * 5 / out["seconds"])


def test_interleaved_benchmark_times_every_case_each_round(warm_kernels):
    rows = run_interleaved([dict(N=64, threads=1), dict(N=64, threads=2)], rounds=2,
                           particle_steps=64 * 20, progress=lambda m: None, warmup=10)
    assert [r["threads"] for r in rows][0] == 1 and len(rows) == 2
    for r in rows:
        assert len(r["round_seconds"]) == 2 and r["steps"] == 50
        assert r["particle_steps_per_s"] == pytest.approx(64 * 50 / r["seconds"])
    # same physics on 1 and 2 threads (deterministic sums): the same sample
    assert rows[0]["mu"] == rows[1]["mu"] and rows[0]["Phi"] == rows[1]["Phi"]


def test_concurrency_control_times_alone_pair_and_two_threads_each_round(warm_kernels):
    """The 2-thread control: per round, one 1-thread process alone, two at once, 2 threads;
    the ratios are those of the returned seconds."""
    out = run_concurrency_control(64, math.inf, rounds=2, particle_steps=64 * 20, warmup=10,
                                  progress=lambda m: None)
    assert out["steps"] == 50 and out["rounds"] == 2
    sec = {k: np.array(v) for k, v in out["seconds"].items()}
    assert all(v.shape == (2,) and (v > 0).all() for v in sec.values())
    np.testing.assert_allclose(out["processes"]["rounds"], 2 * sec["alone"] / sec["pair"])
    np.testing.assert_allclose(out["threads"]["rounds"], sec["alone"] / sec["two_threads"])
    np.testing.assert_allclose(out["efficiency"]["rounds"],
                               np.array(out["threads"]["rounds"]) / out["processes"]["rounds"])
    assert out["threads"]["median"] == pytest.approx(np.median(out["threads"]["rounds"]))


def test_packing_start_state_is_dilated_to_the_benchmark_solid_fraction():
    pos, box, vel, om, delta, origin = bench_state(64, start="packing")
    assert origin == "packing" and delta == 0.0
    assert 64 * math.pi / 6 / np.prod(box) == pytest.approx(0.59)
    assert np.allclose(vel[:, 0], 0.1 * pos[:, 1])  # affine streaming profile


@needs_peer
def test_replicated_peer_state_is_a_periodic_image(warm_kernels):
    one, _ = make_simulation(4000, control="volume", start="lammps")
    four, _ = make_simulation(16000, control="volume", start="lammps")
    a, b = one.sample(), four.sample()
    # same solid fraction, same contacts per grain, same stresses: the replica (2 x 1 x 2
    # along flow and vorticity) is the same periodic system
    for key in ("Phi", "z_c", "sigma_22", "sigma_12"):
        assert b[key] == pytest.approx(a[key], rel=1e-9)
