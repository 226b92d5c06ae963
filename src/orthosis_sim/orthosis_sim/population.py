"""A population of simulated subjects drawn by seed from documented distributions.

Subject i of seed s is drawn from its own stream, ``SeedSequence([s, i])``, so it is the same
subject whatever the population size. The distributions (docs/person_model.md, "Population") are
centred on :meth:`Subject.default` and spread as each field of orthosis_sim.subject.Subject declares
(its ``Draw``: the cited between-subject variability, or for the parameters that data do not pin
down the published or stated range of docs/person_model.md); every draw is clipped to its range.
One normal variate per scalar (six for the shape series), in the declaration's order.

``draw_subject(seed, i, kind="non-learner")`` is the same subject with every learning rate zero
(b_fast, b_slow and the knowledge rate): the control population that must keep an
assist-as-needed controller in intervention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .human import Subject

__all__ = ["KINDS", "Population", "as_non_learner", "draw_subject"]


#: the kinds of population: as drawn, or the same subjects unable to learn
KINDS = ("default", "non-learner")


def as_non_learner(subject: Subject) -> Subject:
    """The same subject with every learning rate zero (b_fast, b_slow, the knowledge rate)."""
    return subject.with_(b_fast=0.0, b_slow=0.0, knowledge_rate=0.0)


def draw_subject(seed: int, index: int, kind: str = "default") -> Subject:
    """Subject ``index`` of the population of ``seed`` (a fixed number of draws, in a fixed order)."""
    if index < 0:
        raise ValueError(f"subject index = {index}: expected >= 0")
    if kind not in KINDS:
        raise ValueError(f"population kind = {kind!r}: expected one of {', '.join(KINDS)}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))
    d = Subject.default()
    values = {}
    for f in Subject.drawn():
        draw = f.metadata["draw"]
        values[f.name] = draw.value(getattr(d, f.name), rng.standard_normal(draw.draws))
    subject = d.with_(name=f"S{index:02d}", **values)
    if kind == "non-learner":
        return as_non_learner(subject).with_(name=f"S{index:02d}-nl")
    return subject


@dataclass(frozen=True)
class Population:
    """N subjects of one seed: ``Population(10, seed=0)[3]`` is the same as ``draw_subject(0, 3)``."""

    n: int
    seed: int = 0
    kind: str = "default"

    def __post_init__(self) -> None:
        if self.n < 1:
            raise ValueError(f"Population n = {self.n}: expected >= 1")
        if self.kind not in KINDS:
            raise ValueError(f"Population kind = {self.kind!r}: expected one of {', '.join(KINDS)}")

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> Subject:
        if not -self.n <= i < self.n:
            raise IndexError(f"subject {i} of a population of {self.n}")
        return draw_subject(self.seed, i % self.n, self.kind)

    def __iter__(self):
        return (self[i] for i in range(self.n))

    @property
    def subjects(self) -> list[Subject]:
        return list(self)
