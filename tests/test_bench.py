"""agribot bench: the timing helpers, FLOP counts, the tick's stage profile and the scenario."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from agribot.flops import lstm_stack_flops, matmul_gflops
from agribot.mission import load_mission
from agribot.runtime import MissionRunner, TickTimes
from agribot.tickbench import bench_mission, measure_ticks
from agribot.timing import Accumulator, percentiles_ms, time_calls

MISSIONS_DIR = Path(__file__).resolve().parents[1] / "missions"


def test_percentiles_are_in_milliseconds() -> None:
    p50, p99 = percentiles_ms([0.001] * 99 + [0.1])
    assert p50 == pytest.approx(1.0) and 1.0 < p99 <= 100.0


def test_time_calls_drops_the_warm_up_and_calls_in_order() -> None:
    seen: list[int] = []
    out = time_calls(seen.append, 5, warmup=2)
    assert seen == list(range(7)) and len(out) == 5 and all(t >= 0.0 for t in out)


def test_accumulator_sums_wrapped_calls_and_resets() -> None:
    acc = Accumulator()
    f = acc.wrap(lambda x: 2 * x)
    assert f(3) == 6 and f(4) == 8 and acc.calls == 2
    assert acc.take() > 0.0 and acc.take() == 0.0


def test_lstm_flops_count_gates_and_agree_with_torch_for_linear_layers() -> None:
    net = nn.Sequential(nn.LSTM(5, 8, batch_first=True), nn.Linear(8, 3))
    assert lstm_stack_flops(net, steps=10) == 2 * 4 * (5 + 8) * 8 * 10 + 2 * 8 * 3
    head = nn.Sequential(nn.Linear(8, 16), nn.ReLU(), nn.Linear(16, 3))
    with FlopCounterMode(display=False) as counter:
        head(torch.zeros(1, 8))
    assert lstm_stack_flops(head, steps=1) == counter.get_total_flops()


def test_matmul_rate_is_measured_on_one_thread() -> None:
    threads = torch.get_num_threads()
    r = matmul_gflops(n=128, repeats=5)
    assert r["gflops_best"] >= r["gflops_median"] > 0.0 and torch.get_num_threads() == threads


def test_profiling_does_not_change_a_run_and_the_stages_add_up() -> None:
    m = load_mission(MISSIONS_DIR / "follow_one_worker.yaml").model_copy(update={"duration": 12.0})
    plain = MissionRunner(m)
    a = [plain.tick() for _ in range(100)]
    prof = MissionRunner(m, profile=True)
    b = [prof.tick() for _ in range(100)]
    assert a == b and len(prof.times) == 100 and plain.times == []
    for t in prof.times:
        assert isinstance(t, TickTimes) and 0.0 < t.robot < t.total
        assert t.total == pytest.approx(sum(getattr(t, k) for k in TickTimes.__dataclass_fields__))


def test_bench_scenario_has_the_people_asked_for() -> None:
    assert [len(bench_mission(n).workers) for n in (1, 5)] == [1, 5]
    with pytest.raises(ValueError):
        bench_mission(6)


def test_five_people_profile_counts_five_in_view_and_parts_fit_their_stage() -> None:
    r = measure_ticks(5, duration=10.0, keep_records=True)
    assert r["ticks"] >= 30 and r["locked_ticks"] > 0  # five tracked people, the lead locked the robot
    keys = {s["key"] for s in r["stages"]}
    assert {"geometry", "tracking", "kalman", "fusion", "gesture", "activity", "tree", "control", "robot"} <= keys
    for rec in r["records"]:
        assert rec["kalman"] + rec["fusion"] <= rec["tracking"] + 1e-6
        assert rec["gesture"] + rec["activity"] <= rec["recognisers"] + 1e-6
        assert rec["stsgcn"] <= rec["fusion"] + 1e-6
        assert rec["robot"] <= rec["total"]
    assert max(rec["activity"] for rec in r["records"]) > 0.0 and min(rec["gesture"] for rec in r["records"]) > 0.0
