"""Similarity of policies in parameter space (seed §4.2.4) and classification by it."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cpsim.errors import InputError
from cpsim.policy.base import Policy


def similarity(a: Policy, b: Policy) -> float:
    """Normalised correlation w_a . w_b / (|w_a| |w_b|) of the flattened weight vectors, in [-1, 1].

    Both policies must have the same (n_dof, n_basis). Zero weight vectors give 0.
    """
    wa = np.asarray(a.weights, dtype=float).ravel()
    wb = np.asarray(b.weights, dtype=float).ravel()
    if a.weights.shape != b.weights.shape:
        raise InputError(
            "cannot compare policies with weights of shapes "
            f"{a.weights.shape} and {b.weights.shape}"
        )
    na, nb = np.linalg.norm(wa), np.linalg.norm(wb)
    if na == 0.0 or nb == 0.0:
        return 0.0
    return float(np.dot(wa, wb) / (na * nb))


def classify(pol: Policy, library: Mapping[str, Policy]) -> tuple[str, float]:
    """Label of the library policy most correlated with ``pol``, and that correlation."""
    if not library:
        raise InputError("library is empty; give at least one labelled policy")
    scores = {label: similarity(pol, p) for label, p in library.items()}
    best = max(scores, key=scores.__getitem__)
    return best, scores[best]
