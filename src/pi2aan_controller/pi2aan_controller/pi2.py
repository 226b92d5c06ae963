"""One PI² policy update over K exploration strides, eqs. (6a)-(11) of Sec. II-B.

A pure function of its arrays: no state, no randomness. The learner
(:mod:`pi2aan_controller.learner`) draws the noise, collects the costs (7) and
applies (12).
"""

from __future__ import annotations

import numpy as np

__all__ = ["projection_matrices", "cost_to_go", "path_probabilities", "segment_weights", "pi2_update",
           "pi2_cma_update", "bound_covariance"]


def _finite(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf: expected finite values")


def projection_matrices(psi: np.ndarray, R: np.ndarray) -> np.ndarray:
    """M_j = R⁻¹Ψ_jΨ_jᵀ / (Ψ_jᵀR⁻¹Ψ_j), eq. (6c), for every row Ψ_j of ``psi`` (N, P) → (N, P, P).

    With R = ρ·I (reading note 7, any ρ ≥ 0) R⁻¹ cancels and M_j = Ψ_jΨ_jᵀ/Ψ_jᵀΨ_j; this
    form is used whenever R is a multiple of the identity, so ρ = 0 is allowed.
    """
    psi = np.asarray(psi, dtype=float)
    R = np.asarray(R, dtype=float)
    P = psi.shape[1]
    if np.allclose(R, R[0, 0] * np.eye(P), rtol=0.0, atol=0.0):
        rinv_psi = psi
    else:
        try:
            rinv_psi = np.linalg.solve(R, psi.T).T
        except np.linalg.LinAlgError:
            raise ValueError("R is singular: expected an invertible matrix or a multiple of the identity") from None
    num = rinv_psi[:, :, None] * psi[:, None, :]
    den = np.einsum("np,np->n", psi, rinv_psi)
    return num / den[:, None, None]


def cost_to_go(r: np.ndarray, W: np.ndarray, R: np.ndarray) -> np.ndarray:
    """S(ξ_{n,k}) = Σ_{j≥n} r_{j,k} + ½ Σ_{j≥n} W_{j,k}ᵀ R W_{j,k}, eq. (6a); (K, N) from r (K, N), W (K, N, P)."""
    q = r + 0.5 * np.einsum("knp,pq,knq->kn", W, R, W)
    return np.flip(np.cumsum(np.flip(q, axis=1), axis=1), axis=1)


def path_probabilities(S: np.ndarray, h: float) -> np.ndarray:
    """ℙ(ξ_{n,k}) of (8) with the exponent normalised per n as in (9); (K, N), each column sums to 1.

    Where max_k S = min_k S the K strides tie and get 1/K each (reading note 7).
    """
    smin = S.min(axis=0)
    span = S.max(axis=0) - smin
    tied = span <= 0.0
    x = (S - smin) / np.where(tied, 1.0, span)
    e = np.exp(-float(h) * x)
    e[:, tied] = 1.0
    return e / e.sum(axis=0)


def segment_weights(N: int, weighting: str = "paper") -> np.ndarray:
    """Weight of segment n = 1…N in (11): N − n as printed ("paper", reading note 8) or N − n + 1 ("theodorou")."""
    n = np.arange(1, N + 1, dtype=float)
    if weighting == "paper":
        return N - n
    if weighting == "theodorou":
        return N - n + 1.0
    raise ValueError(f"weighting = {weighting!r}: expected 'paper' or 'theodorou'")


def _checked(w, eps, r, psi, R, h):
    w = np.asarray(w, dtype=float)
    eps = np.asarray(eps, dtype=float)
    r = np.asarray(r, dtype=float)
    psi = np.asarray(psi, dtype=float)
    R = np.asarray(R, dtype=float)
    if w.ndim != 1:
        raise ValueError(f"w has shape {w.shape}: expected (P,)")
    P = w.shape[0]
    if eps.ndim != 3 or eps.shape[2] != P:
        raise ValueError(f"eps has shape {eps.shape}: expected (K, N, P) with P = {P}")
    K, N = eps.shape[:2]
    if r.shape != (K, N):
        raise ValueError(f"r has shape {r.shape}: expected (K, N) = ({K}, {N})")
    if psi.shape != (N, P):
        raise ValueError(f"psi has shape {psi.shape}: expected (N, P) = ({N}, {P})")
    if R.shape != (P, P):
        raise ValueError(f"R has shape {R.shape}: expected (P, P) = ({P}, {P})")
    if not h > 0.0:
        raise ValueError(f"h = {h!r}: expected a number > 0")
    for name, a in (("w", w), ("eps", eps), ("r", r), ("psi", psi), ("R", R)):
        _finite(name, a)
    return w, eps, r, psi, R


def _terms(w, eps, r, psi, R, h):
    """M_j ε_{j,k} (K, N, P) and ℙ (K, N): (6)-(9)."""
    Mj = projection_matrices(psi, R)  # (6c)  (N, P, P)
    Meps = np.einsum("npq,knq->knp", Mj, eps)  # M_j ε_{j,k}  (K, N, P)
    W = w + Meps  # (6b)
    S = cost_to_go(r, W, R)  # (6a)  (K, N)
    return Meps, path_probabilities(S, h)  # (8)-(9)


def _mean_update(Meps, prob, psi, weighting):
    """(10)-(11) from the projected noise and the probabilities."""
    N = Meps.shape[1]
    dw_n = np.einsum("kn,knp->np", prob, Meps)  # (10)  (N, P)
    a = segment_weights(N, weighting)[:, None] * psi  # (N − n) ψ_i(φ_n)  (N, P)
    den = a.sum(axis=0)
    num = (a * dw_n).sum(axis=0)
    safe = den > 0.0
    return np.where(safe, num / np.where(safe, den, 1.0), 0.0)  # (11)


def pi2_update(
    w: np.ndarray,
    eps: np.ndarray,
    r: np.ndarray,
    psi: np.ndarray,
    R: np.ndarray,
    h: float = 10.0,
    weighting: str = "paper",
) -> np.ndarray:
    """δw of one PI² update, eqs. (6)-(11) exactly as the paper writes them.

    Arguments: ``w`` (P,) current parameters; ``eps`` (K, N, P) the exploration
    noise drawn per stride k and segment j; ``r`` (K, N) the immediate costs (7);
    ``psi`` (N, P) the kernels (5) evaluated at the segment centres φ_j; ``R``
    (P, P) the control-cost matrix; ``h`` of (9); ``weighting`` of (11).

    Steps: M_j (6c) → W_{j,k} = w + M_j ε_{j,k} (6b) → S (6a) → ℙ (8)-(9) →
    δw_n = Σ_k ℙ M_n ε_{n,k} (10) → δw_i = Σ_n a_n ψ_i(φ_n) δw_{n,i} / Σ_n a_n ψ_i(φ_n) (11).
    Every δw_i is thus a convex combination of the projected noise entries
    (M_n ε_{n,k})_i. A kernel that gets no weight in (11) (a zero denominator)
    gets δw_i = 0.
    """
    w, eps, r, psi, R = _checked(w, eps, r, psi, R, h)
    Meps, prob = _terms(w, eps, r, psi, R, h)
    return _mean_update(Meps, prob, psi, weighting)


def pi2_cma_update(
    w: np.ndarray,
    eps: np.ndarray,
    r: np.ndarray,
    psi: np.ndarray,
    R: np.ndarray,
    h: float = 10.0,
    weighting: str = "paper",
) -> tuple[np.ndarray, np.ndarray]:
    """δw as :func:`pi2_update`, and the exploration covariance of PI²-CMA from the same samples.

    PI²-CMA (Stulp & Sigaud 2012, "Path Integral Policy Improvement with Covariance Matrix
    Adaptation", Sec. 3, the covariance step of PI²-CMA): per segment n the probability-weighted
    second moment of the explored parameters about the current mean,
    Σ_n = Σ_k ℙ(ξ_{n,k}) (M_n ε_{n,k})(M_n ε_{n,k})ᵀ, averaged over the segments with the weights
    of (11) (N − n, or N − n + 1): Σ = Σ_n a_n Σ_n / Σ_n a_n. The samples are the projected noise
    M_n ε_{n,k}, the same ones (10) averages, so Σ is what the PI² update itself judged good. It is
    returned unbounded; :func:`bound_covariance` keeps it in the learner's range.
    """
    w, eps, r, psi, R = _checked(w, eps, r, psi, R, h)
    Meps, prob = _terms(w, eps, r, psi, R, h)
    N = Meps.shape[1]
    a = segment_weights(N, weighting)
    sigma_n = np.einsum("kn,knp,knq->npq", prob, Meps, Meps)  # (N, P, P)
    total = float(a.sum())
    covar = np.einsum("n,npq->pq", a, sigma_n) / total if total > 0.0 else sigma_n.mean(axis=0)
    return _mean_update(Meps, prob, psi, weighting), covar


def bound_covariance(covar: np.ndarray, previous: np.ndarray, sigma_min: float, sigma_max: float,
                     learning_rate: float = 1.0) -> np.ndarray:
    """The covariance the learner keeps: low-pass filtered, C = (1 − α)·C_prev + α·C_new (dmpbbo's
    ``learning_rate``), then symmetrised with its eigenvalues clipped to [σ_min², σ_max²], so that
    exploration never collapses (premature convergence) nor explodes (Stulp & Sigaud 2012 bound
    the eigenvalues from below for the same reason)."""
    covar = np.asarray(covar, dtype=float)
    previous = np.asarray(previous, dtype=float)
    if covar.shape != previous.shape or covar.ndim != 2 or covar.shape[0] != covar.shape[1]:
        raise ValueError(f"covariances of shape {covar.shape} and {previous.shape}: expected the same (P, P)")
    if not 0.0 < sigma_min <= sigma_max:
        raise ValueError(f"sigma bounds ({sigma_min!r}, {sigma_max!r}): expected 0 < sigma_min <= sigma_max")
    if not 0.0 <= learning_rate <= 1.0:
        raise ValueError(f"learning_rate = {learning_rate!r}: expected in [0, 1]")
    _finite("covar", covar)
    c = (1.0 - learning_rate) * previous + learning_rate * covar
    c = 0.5 * (c + c.T)
    vals, vecs = np.linalg.eigh(c)
    vals = np.clip(vals, sigma_min * sigma_min, sigma_max * sigma_max)
    return (vecs * vals) @ vecs.T
