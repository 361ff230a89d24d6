"""An update never waits on its device: no algorithm reads a tensor back to the host inside
``update`` (after its first steps), so on a GPU the step runs without a sync."""

import pytest
import torch

from benchmarks.training_step import host_reads_per_update, make_learner, random_batch
from mcgd_agent.diffusion.schedule import NoiseSchedule
from mcgd_agent.diffusion.value_checks import trusted_values
from mcgd_agent.training.algorithms import ALGORITHMS


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_an_update_reads_nothing_back_to_the_host(algo):
    learner, batch = make_learner(algo), random_batch(batch_size=32)
    for _ in range(2):  # the first actor step and the cached step grids
        learner.update(batch)
    assert host_reads_per_update(lambda: learner.update(batch)) == 0


def test_value_checks_still_refuse_bad_input_outside_an_update():
    schedule = NoiseSchedule.from_name("cosine", 5)
    with pytest.raises(ValueError, match=r"steps must lie in 0..5 \(K = 5\), got values 0..9"):
        schedule.step_tensor(torch.tensor([0, 9]), 2)
    with trusted_values():
        assert schedule.step_tensor(torch.tensor([0, 9]), 2).tolist() == [0, 9]
    with pytest.raises(ValueError, match="steps must lie in 0..5"):
        schedule.step_tensor(torch.tensor([0, 9]), 2)
