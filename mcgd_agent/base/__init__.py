"""What every algorithm builds on: run checkpoints, devices, the joint-policy base, update steps."""
