"""agribot sweep on Ray: the same aggregates as the process pool, and resumable (skipped without ray)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

from agribot.sweep import aggregate, sweep

ray = pytest.importorskip("ray")

MISSION = Path(__file__).resolve().parents[1] / "missions" / "unreachable_site.yaml"
GRID = {"noise": [1.0, 2.0], "occlusion": [0.0]}


@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_sweep_matches_the_process_pool_and_resumes(tmp_path: Path, local_ray: None) -> None:
    pool = sweep([MISSION], seeds=2, **GRID, out=tmp_path / "pool", jobs=1, progress=False)
    first = sweep([MISSION], seeds=1, **GRID, out=tmp_path / "ray", jobs=2, ray_address="local", progress=False)
    log = tmp_path / "ray" / "trials.jsonl"
    before = log.read_text().splitlines()
    assert len(first) == len(before) == 2
    resumed = sweep([MISSION], seeds=2, **GRID, out=tmp_path / "ray", jobs=2, ray_address="local", progress=False)
    after = log.read_text().splitlines()
    assert after[:2] == before and len(after) == 4  # only the two new trials ran
    assert sorted(json.loads(line)["key"] for line in after) == sorted(t["key"] for t in pool)
    assert [t["key"] for t in resumed] == [t["key"] for t in pool]  # returned in spec order
    assert aggregate(resumed) == aggregate(pool)
    assert resumed == pool  # every trial's figures, not only the means


def test_ray_sweep_with_nothing_left_to_run_starts_no_tasks(tmp_path: Path, local_ray: None) -> None:
    sweep([MISSION], seeds=1, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=1, progress=False)
    again = sweep([MISSION], seeds=1, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=2, ray_address="local",
                  progress=False)  # fmt: skip
    assert len(again) == 1 and len((tmp_path / "trials.jsonl").read_text().splitlines()) == 1
