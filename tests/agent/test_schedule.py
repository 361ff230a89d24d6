import math

import pytest
import torch

from mcgd_agent.diffusion.schedule import NoiseSchedule


def test_cumulative_quantities_follow_the_betas():
    schedule = NoiseSchedule(torch.tensor([0.1, 0.2, 0.5]))
    assert schedule.num_steps == 3
    torch.testing.assert_close(
        schedule.alpha_bars, torch.tensor([1.0, 0.9, 0.72, 0.36], dtype=torch.float64)
    )
    torch.testing.assert_close(
        schedule.taus, torch.tensor([0.0, 0.1, 0.3, 0.8], dtype=torch.float64)
    )


@pytest.mark.parametrize("num_steps", [50, 100, 200])
def test_linear_default_nearly_destroys_the_signal_for_any_step_count(num_steps):
    schedule = NoiseSchedule.linear(num_steps)
    assert schedule.betas[0].item() == pytest.approx(0.1 / num_steps)
    assert schedule.betas[-1].item() == pytest.approx(20 / num_steps)
    assert bool((schedule.betas.diff() > 0).all())
    assert 5e-6 < schedule.alpha_bars[-1].item() < 5e-5


def test_cosine_schedule_follows_the_squared_cosine():
    schedule = NoiseSchedule.cosine(100)
    fraction = torch.arange(101, dtype=torch.float64) / 100
    expected = torch.cos((fraction + 0.008) / 1.008 * math.pi / 2) ** 2
    expected = expected / expected[0]
    # Away from the clipped last betas, alpha_bar is the closed form.
    torch.testing.assert_close(schedule.alpha_bars[:90], expected[:90])
    assert schedule.alpha_bars[-1].item() < 1e-4
    assert schedule.betas.max().item() == pytest.approx(0.999)


def test_from_name_builds_the_named_schedule():
    torch.testing.assert_close(
        NoiseSchedule.from_name("cosine", 60).betas, NoiseSchedule.cosine(60).betas
    )
    with pytest.raises(ValueError, match="unknown noise schedule 'quadratic'"):
        NoiseSchedule.from_name("quadratic", 60)


def test_betas_outside_the_open_unit_interval_are_refused():
    with pytest.raises(ValueError, match="every beta must lie in"):
        NoiseSchedule.linear(10)  # default beta_end = 20 / 10 = 2
    with pytest.raises(ValueError, match="every beta must lie in"):
        NoiseSchedule(torch.tensor([0.0, 0.5]))
    with pytest.raises(ValueError, match="positive int"):
        NoiseSchedule.linear(0)


def test_step_tensor_expands_an_int_and_checks_the_range():
    schedule = NoiseSchedule.linear(50)
    assert schedule.step_tensor(7, 3).tolist() == [7, 7, 7]
    assert schedule.step_tensor(torch.tensor([0, 50]), 2).dtype == torch.long
    with pytest.raises(ValueError, match=r"must lie in 0\.\.50"):
        schedule.step_tensor(51, 2)
    with pytest.raises(ValueError, match="must be integers"):
        schedule.step_tensor(torch.tensor([1.5, 2.0]), 2)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        schedule.step_tensor(torch.tensor([1, 2]), 3)


def test_stride_defaults_to_one_step_and_refuses_going_forward():
    schedule = NoiseSchedule.linear(50)
    later, earlier = schedule.stride(torch.tensor([5, 9]), None, 2)
    assert later.tolist() == [5, 9] and earlier.tolist() == [4, 8]
    later, earlier = schedule.stride(10, 2, 2)
    assert earlier.tolist() == [2, 2]
    with pytest.raises(ValueError, match="earlier step s < k"):
        schedule.stride(4, 4, 1)
    with pytest.raises(ValueError, match="earlier_steps must lie"):
        schedule.stride(0, None, 1)


@pytest.mark.parametrize("count", [1, 3, 7, 30, 100])
def test_sampling_steps_run_from_K_to_zero_strictly_decreasing(count):
    steps = NoiseSchedule.linear(100).sampling_steps(count)
    assert len(steps) == count + 1
    assert steps[0] == 100 and steps[-1] == 0
    assert all(a > b for a, b in zip(steps, steps[1:], strict=False))
    with pytest.raises(ValueError, match="num_sampling_steps"):
        NoiseSchedule.linear(100).sampling_steps(101)


def test_vp_schedule_is_diffusion_qls_for_five_steps():
    # Diffusion-QL's vp_beta_schedule(5): t = 1..5, b_min 0.1, b_max 10
    expected = [1 - math.exp(-0.1 / 5 - 0.5 * (10 - 0.1) * (2 * t - 1) / 25) for t in range(1, 6)]
    schedule = NoiseSchedule.from_name("vp", 5)
    torch.testing.assert_close(schedule.betas, torch.tensor(expected, dtype=torch.float64))
    assert 0.19 < float(schedule.betas[0]) < 0.20 and 0.83 < float(schedule.betas[-1]) < 0.84
    assert float(schedule.alpha_bars[-1]) < 1e-2  # the last step leaves about 0.7 % signal
