"""What every algorithm builds on: the task, run checkpoints, the policy base, update steps."""
