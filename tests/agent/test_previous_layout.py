"""A run written by an earlier layout of the package (``previous_layout/mcgd``: a 2-step MCGD
run on scripted Spread data, with the actions it took then) still loads and acts as it did.

The actions were recorded on one machine; another CPU or BLAS build rounds the last bits of a
float32 differently, so they are compared within :data:`RECORDED_TOLERANCE`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mcgd_agent import MCGDPolicy
from mcgd_agent.training.algorithms import load_policy

RUN = Path(__file__).parent / "previous_layout" / "mcgd"
RECORDED_TOLERANCE = {"rtol": 1e-5, "atol": 1e-6}
"""A few float32 ulps of actions in [-1, 1]; a wrongly loaded weight moves them by far more."""


def test_a_run_of_the_previous_layout_acts_as_it_did() -> None:
    expected = json.loads((RUN / "expected_actions.json").read_text())
    observations = np.asarray(expected["observations"], dtype=np.float32)
    for policy in (MCGDPolicy.load(RUN, seed=0), load_policy(RUN, seed=0)):
        policy.reset(seed=0)
        actions = policy.act_batch(observations, observations.reshape(len(observations), -1))
        np.testing.assert_allclose(actions, expected["actions"], **RECORDED_TOLERANCE)
