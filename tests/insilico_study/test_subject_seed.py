"""closed_loop.subject_seed: the one rule that seeds subject i of a population."""

from insilico_study.closed_loop import subject_seed


def test_worked_values_and_distinct_within_a_population():
    assert subject_seed(1, 0) == 1000 and subject_seed(1, 9) == 1009 and subject_seed(3, 1) == 3001
    assert len({subject_seed(7, i) for i in range(1000)}) == 1000
