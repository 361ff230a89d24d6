"""The networks: observation normaliser, graph-transformer denoiser and its maps, critics."""
