"""What every algorithm builds on: run checkpoints, the joint-policy base, the update steps."""
