"""Pictures of MCGD's decisions: the coordination graphs of an episode, traced and drawn."""
