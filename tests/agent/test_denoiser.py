import pytest
import torch

from mcgd_agent.diffusion.edge_diffusion import edge_cross_entropy
from mcgd_agent.networks.denoiser import GraphDenoiser


def make_inputs(batch: int, agents: int, obs_dim: int = 6, act_dim: int = 3, seed: int = 0):
    stream = torch.Generator().manual_seed(seed)
    actions = torch.randn(batch, agents, act_dim, generator=stream)
    observations = torch.randn(batch, agents, obs_dim, generator=stream)
    adjacency = (torch.rand(batch, agents, agents, generator=stream) < 0.5).float()
    adjacency = torch.maximum(adjacency, adjacency.transpose(1, 2)) * (1 - torch.eye(agents))
    steps = torch.randint(1, 50, (batch,), generator=stream)
    return actions, adjacency, observations, steps


def predict(net, actions, adjacency, observations, steps):
    return net(actions, adjacency, net.encode(observations), net.embed_steps(steps))


def test_outputs_have_the_graph_shapes_and_bounded_actions():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=5, obs_dim=6, act_dim=3, hidden_dim=16, num_heads=2)
    logits, actions = predict(net, *make_inputs(7, 5))
    assert logits.shape == (7, 5, 5)
    assert actions.shape == (7, 5, 3)
    assert actions.abs().max() <= 1.0


def test_edge_logits_mask_the_diagonal_so_no_agent_predicts_itself():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=4, obs_dim=6, act_dim=3, hidden_dim=16)
    logits, _ = predict(net, *make_inputs(3, 4))
    probabilities = logits.softmax(-1)
    assert torch.isinf(logits.diagonal(dim1=1, dim2=2)).all()
    off_diagonal = logits.masked_select(~torch.eye(4, dtype=torch.bool).expand(3, 4, 4))
    assert torch.isfinite(off_diagonal).all()
    assert probabilities.diagonal(dim1=1, dim2=2).abs().max() == 0.0
    assert torch.allclose(probabilities.sum(-1), torch.ones(3, 4))


def test_actions_ignore_agents_outside_the_connected_component():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=4, obs_dim=6, act_dim=3, hidden_dim=16, num_layers=3)
    actions, _, observations, steps = make_inputs(2, 4)
    adjacency = torch.zeros(2, 4, 4)
    adjacency[:, 0, 1] = adjacency[:, 1, 0] = 1.0  # components {0, 1} and {2, 3}
    adjacency[:, 2, 3] = adjacency[:, 3, 2] = 1.0
    _, before = predict(net, actions, adjacency, observations, steps)
    actions[:, 3] += 5.0
    observations[:, 3] -= 3.0
    _, after = predict(net, actions, adjacency, observations, steps)
    assert torch.equal(before[:, :2], after[:, :2])
    assert (before[:, 2] - after[:, 2]).abs().max() > 1e-3


def test_an_edge_lets_information_through():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=3, obs_dim=6, act_dim=3, hidden_dim=16)
    actions, _, observations, steps = make_inputs(2, 3)
    isolated = torch.zeros(2, 3, 3)
    linked = isolated.clone()
    linked[:, 0, 2] = linked[:, 2, 0] = 1.0
    _, alone = predict(net, actions, isolated, observations, steps)
    _, together = predict(net, actions, linked, observations, steps)
    assert torch.equal(alone[:, 1], together[:, 1])
    assert (alone[:, 0] - together[:, 0]).abs().max() > 1e-3


def test_without_agent_ids_the_denoiser_is_permutation_equivariant():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=5, obs_dim=6, act_dim=3, hidden_dim=16, agent_ids=False)
    actions, adjacency, observations, steps = make_inputs(2, 5)
    order = torch.tensor([3, 0, 4, 1, 2])
    logits, predicted = predict(net, actions, adjacency, observations, steps)
    permuted_adjacency = adjacency[:, order][:, :, order]
    logits_p, predicted_p = predict(
        net, actions[:, order], permuted_adjacency, observations[:, order], steps
    )
    assert torch.allclose(predicted_p, predicted[:, order], atol=1e-5)
    assert torch.allclose(
        logits_p.softmax(-1), logits[:, order][:, :, order].softmax(-1), atol=1e-5
    )


def test_the_step_changes_the_prediction():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=3, obs_dim=6, act_dim=3, hidden_dim=16)
    actions, adjacency, observations, _ = make_inputs(2, 3)
    _, early = predict(net, actions, adjacency, observations, torch.tensor([1, 1]))
    _, late = predict(net, actions, adjacency, observations, torch.tensor([40, 40]))
    assert (early - late).abs().max() > 1e-3


def test_a_wrong_number_of_agents_is_refused():
    net = GraphDenoiser(num_agents=3, obs_dim=6, act_dim=3)
    with pytest.raises(ValueError, match="indices of 3 agents, got 4"):
        predict(net, *make_inputs(2, 4))


EDGE_HEAD = {"edge_query", "edge_key", "edge_input_weight", "edge_distance_log_scale"}
ACTION_HEAD = {"action_head"}


def parameters_the_edge_loss_reaches(detached_edge_head: bool) -> set[str]:
    torch.manual_seed(0)
    net = GraphDenoiser(
        num_agents=4, obs_dim=6, act_dim=3, hidden_dim=16, detached_edge_head=detached_edge_head
    )
    logits, _ = predict(net, *make_inputs(3, 4))
    targets = torch.zeros(3, 4, 4)
    targets[:, torch.arange(4), (torch.arange(4) + 1) % 4] = 1.0
    edge_cross_entropy(logits, targets).backward()
    return {
        name.split(".")[0]
        for name, parameter in net.named_parameters()
        if parameter.grad is not None and parameter.grad.abs().max() > 0
    }


def test_the_edge_loss_trains_only_the_edge_head():
    assert parameters_the_edge_loss_reaches(detached_edge_head=True) == EDGE_HEAD


def test_an_attached_edge_head_lets_the_edge_loss_train_the_shared_layers():
    reached = parameters_the_edge_loss_reaches(detached_edge_head=False)
    assert {"layers", "observation_encoder", "input", "output_norm"} <= reached
    assert EDGE_HEAD <= reached and not reached & ACTION_HEAD


def test_edge_logits_favour_nearer_agents_through_the_distance_weight():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=3, obs_dim=2, act_dim=2, hidden_dim=16)
    with torch.no_grad():
        net.edge_distance_log_scale.fill_(5.0)
    observations = torch.tensor([[[0.0, 0.0], [0.1, 0.0], [3.0, 0.0]]])
    actions, adjacency = torch.zeros(1, 3, 2), torch.zeros(1, 3, 3)
    logits, _ = predict(net, actions, adjacency, observations, torch.tensor([10]))
    assert logits.softmax(-1)[0].argmax(-1).tolist() == [1, 0, 1]


def module_reference(net, actions, adjacency, observations, steps):
    """The denoiser computed through its modules as the module docs describe it (concatenated
    input layer, module calls), independently of its maps in
    ``mcgd_agent.networks.layer_weights``."""
    inputs = torch.cat([observations, torch.eye(net.num_agents).expand(len(actions), -1, -1)], -1)
    features = net.observation_encoder(inputs)
    degree = adjacency.sum(-1, keepdim=True).clamp_min(1.0)
    pooled = adjacency @ features / degree
    nodes = net.input(torch.cat([actions, features, pooled], -1))
    nodes = nodes + net.step_embedding(steps).unsqueeze(1)
    eye = torch.eye(net.num_agents)
    edges = adjacency.unsqueeze(1)
    bias = edges * net.neighbour_bias.view(-1, 1, 1) + eye * net.self_bias.view(-1, 1, 1)
    bias = bias.masked_fill((edges + eye) <= 0, float("-inf"))
    for layer in net.layers:
        batch, count, dim = nodes.shape
        qkv = layer.qkv(layer.attention_norm(nodes)).view(batch, count, 3, layer.num_heads, -1)
        query, key, value = qkv.permute(2, 0, 3, 1, 4)
        mixed = torch.nn.functional.scaled_dot_product_attention(query, key, value, bias)
        nodes = nodes + layer.out(mixed.transpose(1, 2).reshape(batch, count, dim))
        nodes = nodes + layer.ffn(layer.ffn_norm(nodes))
    nodes = net.output_norm(nodes)
    logits = net.edge_query(nodes) @ net.edge_key(nodes).transpose(-1, -2) / dim**0.5
    logits = logits + net.edge_input_weight * adjacency
    logits = logits - net.edge_distance_log_scale.exp() * torch.cdist(observations, observations)
    return logits.masked_fill(eye.bool(), float("-inf")), torch.tanh(net.action_head(nodes))


def test_the_prediction_equals_the_modules_computation():
    torch.manual_seed(0)
    net = GraphDenoiser(num_agents=5, obs_dim=6, act_dim=3, hidden_dim=16, num_heads=2)
    with torch.no_grad():  # non-zero edge weights, so every term of the logits is checked
        net.edge_input_weight.fill_(0.7)
        net.edge_distance_log_scale.fill_(0.3)
        net.self_bias.copy_(torch.tensor([0.5, -0.2]))
        net.neighbour_bias.copy_(torch.tensor([-0.4, 0.9]))
    inputs = make_inputs(7, 5)
    logits, actions = predict(net, *inputs)
    expected_logits, expected_actions = module_reference(net, *inputs)
    torch.testing.assert_close(actions, expected_actions, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(logits, expected_logits, rtol=1e-5, atol=1e-5)
    assert torch.isinf(logits.diagonal(dim1=1, dim2=2)).all()
