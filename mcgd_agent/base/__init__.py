"""What every algorithm builds on: run checkpoints, the device, the joint-policy base, the update
steps."""
