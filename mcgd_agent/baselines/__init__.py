"""The offline multi-agent baselines MCGD is compared against: MA-BC, MATD3+BC, OMAR, Diffusion-QL.

Each is trained by ``mcgd train --algo NAME`` and evaluated by ``mcgd eval`` like MCGD itself:

- ``bc`` (:mod:`~mcgd_agent.baselines.bc`): MA-BC, per-agent actors regressed on the data;
- ``matd3bc`` (:mod:`~mcgd_agent.baselines.matd3bc`): per-agent TD3+BC;
- ``omar`` (:mod:`~mcgd_agent.baselines.omar`): per-agent CQL critics and actors pulled towards
  the best action of a cross-entropy search;
- ``diffusion-ql`` (:mod:`~mcgd_agent.baselines.diffusion_ql`): an independent Diffusion-QL
  policy per agent, MCGD without its coordination graph.

All of them are decentralised: agent ``i``'s actor and critics read its own observation only.
The configs (:mod:`~mcgd_agent.baselines.config`) import no torch; the rest does.
"""
