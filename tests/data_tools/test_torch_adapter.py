"""The torch views: seeded batches, single items, tensors on a device."""

from __future__ import annotations

import numpy as np
import torch

from data_tools import load


def test_dataloader_batches_cover_each_transition_once_per_pass(dataset_path):
    loader = load(dataset_path).dataloader(batch_size=8, shuffle=True, seed=0)
    batches = list(loader)
    assert [len(batch["actions"]) for batch in batches] == [8, 8, 4]
    assert batches[0]["observations"].shape == (8, 3, 18)
    assert batches[0]["attributes"]["speed"].shape == (8, 3)
    assert batches[0]["terminations"].dtype == torch.bool
    rewards = torch.cat([batch["team_rewards"] for batch in batches])
    expected = torch.as_tensor(load(dataset_path).team_rewards)
    assert torch.equal(torch.sort(rewards).values, torch.sort(expected).values)


def test_dataloader_order_is_fixed_by_the_seed(dataset_path):
    dataset = load(dataset_path)
    first = [b["actions"] for b in dataset.dataloader(5, seed=11)]
    again = [b["actions"] for b in dataset.dataloader(5, seed=11)]
    other = [b["actions"] for b in dataset.dataloader(5, seed=12)]
    assert all(torch.equal(a, b) for a, b in zip(first, again))
    assert not all(torch.equal(a, b) for a, b in zip(first, other))


def test_unshuffled_loader_keeps_time_order_and_drops_last(dataset_path):
    dataset = load(dataset_path)
    batches = list(dataset.dataloader(6, shuffle=False, drop_last=True))
    assert len(batches) == 3
    assert torch.equal(batches[1]["states"], torch.as_tensor(dataset.states[6:12]))


def test_torch_dataset_items_are_single_transitions(dataset_path):
    dataset = load(dataset_path)
    items = dataset.torch_dataset()
    assert len(items) == 20
    item = items[5]  # last step of episode 0
    assert item["observations"].shape == (3, 18)
    assert torch.equal(item["next_observations"], torch.as_tensor(dataset.next_observations[5]))
    default_loader = torch.utils.data.DataLoader(items, batch_size=4)
    assert next(iter(default_loader))["actions"].shape == (4, 3, 2)


def test_to_tensors_holds_every_array(dataset_path):
    dataset = load(dataset_path)
    tensors = dataset.to_tensors("cpu")
    assert torch.equal(tensors["observations"], torch.as_tensor(dataset.observations))
    assert torch.equal(tensors["next_states"], torch.as_tensor(dataset.next_states))
    assert tensors["attributes"]["friction"].shape == (20,)
    assert np.array_equal(tensors["rewards"].numpy(), dataset.rewards)
