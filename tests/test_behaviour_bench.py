"""agribot eval behaviour: scenario families, seed splits, pooled intervals, the CLI run and its resumption."""

from __future__ import annotations

import contextlib
import copy
import io
import itertools
import json
import math
import shutil
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from agribot import behaviour_bench as bb
from agribot.mission import GestureAction, Turn

SEEDS = range(5)


@pytest.mark.parametrize("family", list(bb.FAMILIES))
def test_every_family_builds_a_valid_mission_of_40_to_120_s_for_several_seeds(family: str) -> None:
    for seed in SEEDS:
        m = bb.build_mission(family, seed)
        assert m.name == f"behaviour_{family}_{seed}" and m.seed == seed
        assert bb.MIN_DURATION <= m.duration <= bb.MAX_DURATION
        assert m.recognisers.gesture.family == "neural" and m.recognisers.activity.family == "neural"
        assert 1.5 <= m.workers[0].height <= 1.95 and 0.8 <= m.robot.length <= 2.0
        last = max((st.at or 0.0) for w in m.workers for st in w.script)
        assert last < m.duration


@pytest.mark.parametrize("family", list(bb.FAMILIES))
def test_every_scripted_gesture_faces_the_robot_first_and_is_held_2_to_3_s(family: str) -> None:
    for seed in SEEDS:
        for w in bb.build_mission(family, seed).workers:
            assert not isinstance(w.script[0], GestureAction)
            for before, step in itertools.pairwise(w.script):
                if isinstance(step, GestureAction):
                    assert isinstance(before, Turn) and before.turn == "robot", (family, seed, w.id)
                    assert 2.2 <= step.duration <= 3.0


def test_each_family_scripts_the_commands_it_is_named_for() -> None:
    wanted = {"harvest_cycles": {"left_hand_wave", "left_hand_come", "left_hand_raise"},
              "pause_come_unlock": {"left_fist", "left_hand_come"},
              "navigate_return": {"right_hand_wave", "right_fist"}, "estop": {"both_hands_wave"}}  # fmt: skip
    for family, gestures in wanted.items():
        m = bb.build_mission(family, 3)
        scripted = {st.gesture for w in m.workers for st in w.script if isinstance(st, GestureAction)}
        assert gestures <= scripted, family
    harvest = bb.build_mission("harvest_cycles", 3).workers[0].script
    assert any(getattr(st, "load", None) is not None for st in harvest)
    assert len(bb.build_mission("crossing", 3).workers) >= 2


def test_a_seed_always_builds_the_same_mission_and_other_seeds_differ() -> None:
    for family in bb.FAMILIES:
        assert bb.mission_dict(family, 7) == bb.mission_dict(family, 7)
        assert bb.mission_dict(family, 7)["workers"] != bb.mission_dict(family, 8)["workers"]


def test_oracle_option_swaps_only_the_recognisers() -> None:
    neural, oracle = bb.mission_dict("estop", 2), bb.mission_dict("estop", 2, oracle=True)
    assert oracle["recognisers"] == {"gesture": "oracle", "activity": "oracle"}
    assert {k: v for k, v in neural.items() if k != "recognisers"} == {k: v for k, v in oracle.items()
                                                                       if k != "recognisers"}  # fmt: skip


def test_drawn_cameras_stay_in_the_issue_ranges_and_mostly_see_a_raised_hand() -> None:
    seen = 0
    for family, seed in itertools.product(bb.FAMILIES, range(10)):
        m = bb.build_mission(family, seed)
        c = m.robot.camera
        assert 1.4 <= c.height <= 1.9 and 5.0 <= c.pitch_deg <= 20.0 and 420.0 <= c.fx <= 615.0 and c.fx == c.fy
        far = 1.4 + m.robot.length / 2.0 - 0.2
        seen += bb.camera_slack({"height": c.height, "pitch_deg": c.pitch_deg, "fx": c.fx}, m.workers[0].height,
                                far, None) > 0.0  # fmt: skip
    assert seen >= 55  # of 60: the rule falls back to the best of 64 draws only where none sees the hand


def test_camera_slack_is_the_hand_margin_at_the_image_top() -> None:
    # fx 420: half-height angle atan(240/420) = 29.745 deg; pitched 10 deg the top ray rises 19.745 deg,
    # at 2 m 0.7178 m above the 1.7 m camera; a raised hand of a 1.7 m worker is at 1.955 m
    got = bb.camera_slack({"height": 1.7, "pitch_deg": 10.0, "fx": 420.0}, 1.7, 2.0, None)
    assert got == pytest.approx(1.7 + 0.7178 - 1.955, abs=1e-3)


def test_tune_and_eval_seeds_never_overlap() -> None:
    tune = set(bb.seeds_for("tune", 10_000))
    evaluation = set(bb.seeds_for("eval", 10_000)) | set(bb.seeds_for("eval", 50, start=123_456))
    assert len(tune) == 10_000 and not tune & evaluation
    with pytest.raises(ValueError, match="tuning split"):
        bb.seeds_for("tune", 2, start=9_999)


def test_families_are_stratified_over_consecutive_seeds() -> None:
    counts = Counter(bb.family_of(s) for s in bb.seeds_for("eval", 60))
    assert counts == {f: 10 for f in bb.FAMILIES}
    assert {bb.family_of(s, ("estop",)) for s in range(5)} == {"estop"}


def test_wilson_interval_of_9_of_10() -> None:
    cell = bb.wilson(9, 10)  # (0.9 + 0.19208 -+ 1.96 sqrt(0.009 + 0.009604)) / 1.38416
    assert cell["value"] == pytest.approx(0.9)
    assert cell["lo"] == pytest.approx(0.5958, abs=1e-4) and cell["hi"] == pytest.approx(0.9821, abs=1e-4)
    assert bb.wilson(0, 0)["value"] is None


def test_mean_interval_of_1_2_3() -> None:
    cell = bb.mean_ci([3.0, None, 1.0, 2.0])  # s = 1: 2 -+ 1.96 / sqrt(3)
    assert cell["value"] == pytest.approx(2.0) and cell["n"] == 3
    half = 1.96 / math.sqrt(3)
    assert cell["lo"] == pytest.approx(2.0 - half) and cell["hi"] == pytest.approx(2.0 + half)
    assert bb.mean_ci([5.0])["lo"] is None


def test_poisson_rate_of_no_event_has_the_exact_upper_bound() -> None:
    cell = bb.poisson_rate(0, 2.0)  # chi2(0.975, 2) / 2 = -ln(0.025) = 3.689 events
    assert cell["value"] == 0.0 and cell["lo"] == 0.0
    assert cell["hi"] == pytest.approx(-math.log(0.025) / 2.0, rel=1e-6)


def _row(family: str, loading: tuple[int, int], attempts: int, obeyed: int, drops: int = 0) -> dict[str, Any]:
    """A finished trial's row with the figures that matter to a test; the rest empty or zero."""
    empty_q = {"median": None, "p95": None, "n": 0}
    share = {"share": loading[0] / loading[1], "n": loading[1]} if loading[1] else {"share": None, "n": 0}
    return {"key": f"{family}|0|oracle", "family": family, "seed": 0, "crash": None, "sim_s": 60.0,
            "min_gap_m": 1.0, "collisions": 0, "invariant_violations": {"a": 0},
            "intent": {"goal": {"near_goal_loading": share, "far_goal_harvest": {"share": None, "n": 0},
                                "wrong_near": {"share": None, "n": 0},
                                "away_from_still": {"ticks": 0, "of": 0, "loading": 0, "harvest": 0},
                                "standoff_error_m": {"loading": empty_q, "harvest": empty_q}},
                       "ride": {"follow_s": 0.0, "reversing_still": 0, "accel_reversals_per_s": None, "rms_jerk": None,
                                "mean_dv": None},
                       "gestures": {"attempts": attempts, "obeyed_3s": obeyed / attempts if attempts else None,
                                    "by_command": {"lock": {"attempts": attempts, "obeyed": obeyed}}
                                    if attempts else {},
                                    "wrong_commands": 0.0 if attempts else None, "false_commands": 0},
                       "lock": {"locked_s": 1800.0, "lock_drops": drops, "locked_splits": 0,
                                "identity_switches": 0}}}  # fmt: skip


def test_steps_beyond_the_limit_are_totalled_and_told_apart_by_the_governor_rule() -> None:
    a, b = _row("estop", (0, 0), 0, 0), _row("crossing", (0, 0), 0, 0)
    a["intent"]["ride"] |= {"accel_steps": 3, "accel_steps_by": {"target lost": 2, "smoothed": 1}}
    b["intent"]["ride"] |= {"accel_steps": 1, "accel_steps_by": {"smoothed": 1}}
    by = {r["key"]: r for r in bb.aggregate([a, b], ["estop", "crossing"])}
    assert by["accel_steps"]["cells"]["all"]["value"] == 4 and by["accel_steps"]["meets"] is False
    assert by["accel_steps_smoothed"]["cells"]["all"]["value"] == 2
    assert bb.step_causes([a, b]) == {"target lost": 2, "smoothed": 2}


def test_aggregate_pools_ticks_and_attempts_over_runs_not_their_shares() -> None:
    rows = bb.aggregate([_row("estop", (10, 10), 2, 2, drops=1), _row("crossing", (0, 90), 8, 2)],
                        ["estop", "crossing"])  # fmt: skip
    by = {r["key"]: r for r in rows}
    assert by["near_goal_loading"]["cells"]["all"]["value"] == pytest.approx(0.1)  # 10 of 100 ticks, not (1 + 0) / 2
    assert by["near_goal_loading"]["cells"]["estop"]["value"] == pytest.approx(1.0)
    assert by["obeyed_lock"]["cells"]["all"]["value"] == pytest.approx(0.4)  # 4 of 10 attempts
    assert by["obeyed_lock"]["meets"] is False and by["near_goal_loading"]["meets"] is False
    assert by["lock_drops_per_10h"]["cells"]["all"]["value"] == pytest.approx(10.0)  # 1 drop in 1 h locked
    assert by["far_goal_harvest"]["cells"]["all"]["value"] is None and by["far_goal_harvest"]["meets"] is None


@pytest.fixture(scope="module")
def two_trials(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, int, str]:
    """One real two-mission run (tuning seeds 0-1, oracle recognisers) through ``main``."""
    out = tmp_path_factory.mktemp("behaviour")
    js = out / "figures.json"
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        rc = bb.main(["--split", "tune", "--seeds", "2", "--jobs", "1", "--oracle", "--out", str(out),
                      "--json", str(js)])  # fmt: skip
    return out, js, rc, text.getvalue()


def test_a_two_trial_run_writes_json_with_every_figure_and_prints_the_table(two_trials: tuple) -> None:
    out, js, rc, printed = two_trials
    assert rc == 0
    res = json.loads(js.read_text())
    assert res["split"] == "tune" and res["seeds"] == [0, 1] and res["recognisers"] == "oracle"
    assert {"tuned_on", "families", "figures", "trials", "crashes", "wall_s_per_mission"} <= set(res)
    assert [t["family"] for t in res["trials"]] == ["harvest_cycles", "lock_near_far"] and not res["crashes"]
    keys = {f["key"] for f in res["figures"]}
    assert {"near_goal_loading", "far_goal_harvest", "wrong_near", "away_from_still", "standoff_loading_median",
            "wrong_commands", "false_commands_per_10min", "lock_drops_per_10h", "locked_splits",
            "accel_reversals_per_s", "accel_steps", "accel_steps_smoothed", "invariant_violations",
            "min_gap_m"} <= keys  # fmt: skip
    assert "accel_steps_by" in res and all(isinstance(n, int) for n in res["accel_steps_by"].values())
    assert all(set(f["cells"]) == {"all", *bb.FAMILIES} for f in res["figures"])
    assert res["trials"][0]["intent"]["goal"]["near_goal_loading"]["n"] > 0  # harvest_cycles loads crates
    assert "split: tune" in printed and "near goal" in printed
    assert len((out / "trials.jsonl").read_text().splitlines()) == 2


def test_resuming_runs_only_the_trials_not_yet_finished(two_trials: tuple, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    out = tmp_path / "resumed"
    shutil.copytree(two_trials[0], out)
    log = out / "trials.jsonl"
    before = log.read_text().splitlines()
    first = json.loads(before[0])
    ran: list[tuple] = []

    def fake(spec: tuple) -> dict[str, Any]:
        ran.append(spec)
        family, seed, oracle = spec
        return copy.deepcopy(first) | {"key": bb.trial_key(family, seed, oracle), "family": family, "seed": seed}

    monkeypatch.setattr(bb, "run_trial", fake)
    assert bb.main(["--split", "tune", "--seeds", "3", "--jobs", "1", "--oracle", "--out", str(out)]) == 0
    assert ran == [("pause_come_unlock", 2, True)]
    after = log.read_text().splitlines()
    assert after[:2] == before and len(after) == 3


def test_a_crashed_trial_makes_the_exit_status_1(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def crash(spec: tuple) -> dict[str, Any]:
        family, seed, _ = spec
        return {"key": bb.trial_key(*spec), "family": family, "seed": seed, "crash": "the run stopped at t=1.0 s",
                "sim_s": 60.0, "wall_s": 0.1}  # fmt: skip

    monkeypatch.setattr(bb, "run_trial", crash)
    assert bb.main(["--split", "eval", "--seeds", "1", "--jobs", "1", "--out", str(tmp_path)]) == 1
