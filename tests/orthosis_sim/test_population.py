

def test_person_set_fixes_parameters_after_the_draw():
    from gait_common.config import ConfigError
    from orthosis_sim.config import SimConfig

    drawn = SimConfig(subject_index=3, population_seed=2).make_subject()
    fixed = SimConfig(subject_index=3, population_seed=2,
                      person_set="torque_perception_nm=0.7, slack_rate=0.01").make_subject()
    assert (fixed.torque_perception_nm, fixed.slack_rate) == (0.7, 0.01)
    assert fixed == drawn.with_(torque_perception_nm=0.7, slack_rate=0.01)  # the rest as drawn
    for bad, match in (("torque_perseption_nm=1", "did you mean 'torque_perception_nm'"),
                       ("slack_rate=abc", "slack_rate = 'abc': expected a number"),
                       ("slack_rate", "expected name=value"),
                       ("torque_perception_nm=-1", "parameter 'torque_perception_nm' = -1.0: expected a number in (0")):
        try:
            SimConfig(person_set=bad)
        except ConfigError as exc:
            assert match in str(exc), (bad, exc)
        else:
            raise AssertionError(f"person_set={bad!r} accepted")
