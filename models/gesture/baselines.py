"""Seed 002's six classical baselines on the same window features as the LSTM.

LR, LDA, KNN, CART, NB and SVM from scikit-learn (seed 002 §2.2.4, Table 2). Each sees one
window flattened to a vector (T x F values), standardised; defaults otherwise, as the seed
gives no hyper-parameters.
"""

from __future__ import annotations

import numpy as np
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.linear_model import LogisticRegression
from sklearn.naive_bayes import GaussianNB
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

BASELINES: tuple[str, ...] = ("LR", "LDA", "KNN", "CART", "NB", "SVM")


def make_baseline(name: str, seed: int = 0) -> Pipeline:
    """A fresh, unfitted baseline classifier by its seed-002 abbreviation."""
    models = {
        "LR": lambda: LogisticRegression(max_iter=2000),
        "LDA": lambda: LinearDiscriminantAnalysis(),
        "KNN": lambda: KNeighborsClassifier(n_neighbors=5),
        "CART": lambda: DecisionTreeClassifier(random_state=seed),
        "NB": lambda: GaussianNB(),
        "SVM": lambda: SVC(random_state=seed),
    }
    if name not in models:
        raise KeyError(f"unknown baseline {name!r}; known: {', '.join(BASELINES)}")
    return make_pipeline(StandardScaler(), models[name]())


def flatten(features: np.ndarray, columns: tuple[int, ...] | list[int]) -> np.ndarray:
    """(N, T, F_all) window features -> (N, T * F) rows for the classical models."""
    x = features[..., list(columns)]
    return x.reshape(len(x), -1)
