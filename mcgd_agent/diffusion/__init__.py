"""The noise processes, free of networks: schedules, heat kernel, graph, edge and node diffusion."""
