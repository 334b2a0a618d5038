"""Infotaxis' decision, free of ROS, of a vehicle and of a frame: a posterior over cells, Bayes'
update with "not found here", and the move that minimises the expected entropy.

Vergassola, Villermaux & Shraiman, Nature 445, 406–409 (2007); as OTTO implements it (Loisy &
Eloy, C0PEP0D/otto: ``docs/pomdp_bayes.rst``, ``docs/policies_definitions.rst``). After each move
the searcher either finds the source (it is in the searcher's cell: the search ends) or observes
one of K classes (OTTO: 0, 1, 2, ≥ 3 hits; a binary fluorometer: miss, hit). Not finding it is
evidence too: the searcher's cell is zeroed (``p_find`` = 1; a smaller value keeps 1 − p_find of
it), then the posterior is multiplied by the class's likelihood (tempered by ``evidence_weight``)
and renormalised. The move taken is the candidate j with the smallest

    ΔS_j = (1 − P_j) · Σ_k ρ_k(j) S_k(j) − S

(P_j the chance the source is found at j, ρ_k the predicted probability of class k there, S_k the
entropy after it; ``kernels.entropy_change``); ties go to the first candidate.

Two drivers share it unchanged: the cpt layer (``core.infotaxis``: a vehicle in continuous
coordinates, the measured flow, a binary detector, candidate points around the vehicle) and OTTO's
2-D source-tracking POMDP (``core.otto``: the reference's ground, ``test_infotaxis_otto.py``). Each
computes its own observation model ``lik[j, k, i]`` = P(class k | searcher at candidate j, source in
cell i) and says which cell a candidate lies in.
"""

from __future__ import annotations

import numpy as np

from . import kernels as kn

__all__ = ["InfotaxisCore"]


class InfotaxisCore:
    """The posterior and the decision.

    Parameters
    ----------
    prior : P(source in cell i), any non-negative weights (normalised here).
    evidence_weight : exponent w of each observation's likelihood (1: independent observations).
    p_find : probability that a source in the searcher's cell would have been found (1: OTTO's).
    floor : cells below this probability are left out of the expected entropy (1e-12: their
        share of every sum is below 1e-12 x the cell count).
    """

    def __init__(self, prior: np.ndarray, evidence_weight: float = 1.0, p_find: float = 1.0,
                 floor: float = 1e-12) -> None:
        p = np.array(prior, dtype=np.float64).ravel()
        tot = float(p.sum())
        if not (tot > 0.0 and np.all(p >= 0.0) and np.isfinite(tot)):
            raise ValueError("prior: non-negative weights with a positive finite sum expected")
        self.p = p / tot
        self.weight = float(evidence_weight)
        self.p_find = float(p_find)
        self.floor = float(floor)
        self._out = np.empty(0)

    def observe(self, likelihood: np.ndarray, here: int) -> bool:
        """Bayes' rule for one observation: "not found" in cell ``here`` (−1: outside every cell),
        then ``likelihood[i]`` = P(the observation | source in cell i). False (posterior unchanged)
        for an observation the model calls impossible."""
        return kn.bayes_update(self.p, likelihood, int(here), self.weight, self.p_find) > 0.0

    def entropy(self) -> float:
        """Shannon entropy of the posterior, nats."""
        return float(kn.entropy(self.p))

    def entropy_changes(self, lik: np.ndarray, found: np.ndarray) -> np.ndarray:
        """ΔS of each candidate: ``lik`` (n_candidates, K, n_cells), ``found`` the candidates' cells."""
        n = lik.shape[0]
        if self._out.shape[0] < n:
            self._out = np.empty(n)
        out = self._out[:n]
        kn.entropy_change(self.p, lik, found, self.weight, self.p_find, self.floor, out)
        return out

    def choose(self, lik: np.ndarray, found: np.ndarray) -> int:
        """Index of the candidate with the most negative expected entropy change (ties: the first)."""
        return int(np.argmin(self.entropy_changes(lik, found)))
