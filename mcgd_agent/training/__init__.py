"""The loop every algorithm shares: the train config, the algorithm table and the trainer."""
