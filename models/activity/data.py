"""Where the activity network's runs and shipped weights live, and which synthetic data trains and
tests it: shared by training (:mod:`models.activity.train`) and evaluation
(:mod:`models.activity.evaluate`), so neither imports the other's module."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from models.activity.synth import Sequence, make_dataset, make_subjects

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "runs" / "activity"
SHIPPED = REPO / "models" / "weights" / "activity.pt"


@dataclass(frozen=True)
class DataSpec:
    """Which synthetic subjects and how many recordings; ids are disjoint between splits."""

    train_subjects: tuple[int, ...] = tuple(range(12))
    test_subjects: tuple[int, ...] = tuple(range(100, 108))
    train_sequences: int = 6
    test_sequences: int = 3
    seed: int = 0

    def train_set(self) -> list[Sequence]:
        return make_dataset(make_subjects(list(self.train_subjects), self.seed),
                            self.train_sequences, self.seed)  # fmt: skip

    def test_set(self) -> list[Sequence]:
        return make_dataset(make_subjects(list(self.test_subjects), self.seed),
                            self.test_sequences, self.seed + 1)  # fmt: skip
