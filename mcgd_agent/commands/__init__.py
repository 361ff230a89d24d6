"""The ``mcgd`` command: its entry point and every subcommand the agent package mounts."""
